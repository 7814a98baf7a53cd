#!/usr/bin/env bash
# The Python package's tests: installs python/requirements.txt (pinned) into the environment of
# scripts/python_env.sh, builds the package with maturin from the Rust build's target directory (the
# dependencies `cargo test --release` built are reused; only PyO3 and the extension are compiled),
# installs the wheel and runs pytest on python/tests. Arguments go to pytest.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
py="$(bash "$root/scripts/python_env.sh")"
env_dir="$(dirname "$(dirname "$py")")"
stamp="$env_dir/.requirements"
if ! cmp -s "$root/python/requirements.txt" "$stamp"; then
    echo "python_tests.sh: installing python/requirements.txt" >&2
    "$py" -m pip install --quiet --disable-pip-version-check -r "$root/python/requirements.txt" >&2
    cp "$root/python/requirements.txt" "$stamp"
fi
wheels="$root/target/wheels"
rm -rf "$wheels"
echo "python_tests.sh: building the package" >&2
(cd "$root/python" && "$env_dir/bin/maturin" build --release --interpreter "$py" --out "$wheels" >&2)
"$py" -m pip install --quiet --disable-pip-version-check --force-reinstall --no-deps "$wheels"/swarmlens-*.whl >&2
cd "$root"
SWARMLENS_BIN="${SWARMLENS_BIN:-$root/target/release/swarmlens}" "$py" -m pytest -q -p no:cacheprovider python/tests "$@"
