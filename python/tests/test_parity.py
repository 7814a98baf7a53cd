"""The same seed and the same actions give the same trajectory from Python as from `swarmlens sim`,
bit for bit: the shipped policies act through `swarmlens.Policy` on the observations the environment
returns, and every pose equals the one `sim` wrote to its log.csv (which reads back exactly)."""

import csv

import numpy as np
import pytest

import swarmlens

from conftest import run_cli


def sim_poses(tmp_path, model, seed, steps):
    out = tmp_path / "sim"
    run_cli("sim", "--model", model, "--controller", "policy", "--steps", steps, "--seed", seed, "--out", out)
    poses = {}
    with open(out / "log.csv") as f:
        for row in csv.DictReader(line for line in f if not line.startswith("#")):
            poses.setdefault(row["t"], []).append((int(row["id"]), float(row["x"]), float(row["y"]), float(row["theta"])))
    # the log holds one robot's track after the other: each time's rows in robot order
    return [np.array([p[1:] for p in sorted(poses[t])]) for t in sorted(poses, key=float)]


def python_poses(model, seed, steps):
    env = swarmlens.parallel_env(model=model, seed=seed)
    policy = swarmlens.Policy(model)
    obs, _ = env.reset()
    native = env.native
    out = [np.column_stack([native.positions(), native.headings()])]
    for _ in range(steps):
        actions = {}
        for team in env.teams:
            agents = [a for a in env.agents if env.team_of(a) == team]
            acts = policy.act(np.stack([obs[a] for a in agents]), team)
            actions.update(zip(agents, acts))
        obs, *_ = env.step(actions)
        out.append(np.column_stack([native.positions(), native.headings()]))
    return out


@pytest.mark.parametrize("model", ["models/pursuit_open", "models/assembly"])
def test_shipped_policy_from_python_retraces_sim_bit_for_bit(tmp_path, model):
    steps, seed = 25, 7
    expected = sim_poses(tmp_path, model, seed, steps)
    got = python_poses(model, seed, steps)
    assert len(got) == len(expected) == steps + 1
    for k, (g, e) in enumerate(zip(got, expected)):
        assert np.array_equal(g, e), f"step {k}: largest difference {np.abs(g - e).max()}"
