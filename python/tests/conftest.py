"""Shared set-up of the Python tests: the repository's root, the swarmlens binary, the worlds."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
WORLDS = sorted(p for p in (ROOT / "worlds").glob("*.toml"))


def swarmlens_bin() -> pathlib.Path:
    """The command line built by `cargo build --release` (or $SWARMLENS_BIN)."""
    p = pathlib.Path(os.environ.get("SWARMLENS_BIN", ROOT / "target" / "release" / "swarmlens"))
    if not p.exists():
        subprocess.run(["cargo", "build", "--release", "--bin", "swarmlens"], cwd=ROOT, check=True)
    return p


def run_cli(*args, check=True):
    """Run the command line from the repository's root; returns the completed process."""
    r = subprocess.run([str(swarmlens_bin()), *map(str, args)], cwd=ROOT, capture_output=True, text=True)
    if check and r.returncode != 0:
        raise AssertionError(f"swarmlens {' '.join(map(str, args))} failed ({r.returncode}): {r.stderr}")
    return r


@pytest.fixture(autouse=True)
def _at_root(monkeypatch):
    """Relative paths (worlds/..., models/...) resolve from the repository's root, as in the docs."""
    monkeypatch.chdir(ROOT)
