"""Wrong input from Python raises a `swarmlens.SwarmlensError` with the message the command line prints
after `error: `; nothing panics across the boundary."""

import numpy as np
import pytest

import swarmlens

from conftest import run_cli


def cli_error(*args):
    r = run_cli(*args, check=False)
    assert r.returncode == 2, r.stderr
    line = r.stderr.strip().splitlines()[-1]
    assert line.startswith("error: ")
    return line[len("error: "):]


def test_a_missing_world_file_gives_the_clis_message(tmp_path):
    missing = "worlds/no_such_world.toml"
    expected = cli_error("sim", "--world", missing, "--steps", "1", "--out", tmp_path / "o")
    with pytest.raises(swarmlens.SwarmlensError) as e:
        swarmlens.parallel_env(missing)
    assert str(e.value) == expected
    assert "no_such_world.toml" in str(e.value)


def test_a_malformed_world_gives_the_clis_message(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(open("worlds/pursuit_open.toml").read().replace("size = 2.0", "size = -2.0"))
    expected = cli_error("sim", "--world", bad, "--steps", "1", "--out", tmp_path / "o")
    with pytest.raises(swarmlens.SwarmlensError) as e:
        swarmlens.VecEnv(str(bad), num_envs=2)
    assert str(e.value) == expected


def test_an_unknown_override_key_gives_the_clis_message(tmp_path):
    expected = cli_error(
        "sim", "--world", "worlds/pursuit_open.toml", "--set", "arena.sizes=3", "--steps", "1", "--out", tmp_path / "o"
    )
    with pytest.raises(swarmlens.SwarmlensError) as e:
        swarmlens.parallel_env("worlds/pursuit_open.toml", overrides={"arena.sizes": 3})
    assert str(e.value) == expected


def test_a_missing_model_gives_the_clis_message(tmp_path):
    expected = cli_error("sim", "--model", tmp_path / "nomodel", "--controller", "policy", "--out", tmp_path / "o")
    with pytest.raises(swarmlens.SwarmlensError) as e:
        swarmlens.Policy(tmp_path / "nomodel")
    assert str(e.value) == expected


def test_wrong_action_shapes_and_nan_actions_are_input_errors():
    env = swarmlens.parallel_env("worlds/pursuit_open.toml")
    env.reset()
    actions = {a: np.zeros(2, np.float32) for a in env.agents}
    with pytest.raises(swarmlens.SwarmlensError, match="prey_4 has 3 values"):
        env.step({**actions, "prey_4": np.zeros(3, np.float32)})
    with pytest.raises(swarmlens.SwarmlensError, match="no action for 1 agents"):
        env.step({a: v for a, v in actions.items() if a != "predator_1"})
    with pytest.raises(swarmlens.SwarmlensError, match="must be finite"):
        env.step({**actions, "prey_9": np.array([np.nan, 0.0], np.float32)})
    # the failed steps changed nothing: the episode goes on from step 0
    obs, *_ = env.step(actions)
    assert env.native.step_count() == 1


def test_policy_input_errors():
    p = swarmlens.Policy("models/pursuit_open")
    with pytest.raises(swarmlens.SwarmlensError, match="several teams"):
        p.act(np.zeros((1, 54), np.float32))
    with pytest.raises(swarmlens.SwarmlensError, match=r"expected \[n, 54\]"):
        p.act(np.zeros((1, 50), np.float32), "prey")
    with pytest.raises(swarmlens.SwarmlensError, match="no policy for team"):
        p.act(np.zeros((1, 54), np.float32), "wolf")
    with pytest.raises(swarmlens.SwarmlensError, match="must be finite"):
        p.act(np.full((1, 54), np.inf, np.float32), "prey")


def test_unknown_team_and_render_mode():
    env = swarmlens.parallel_env("worlds/pursuit_open.toml")
    env.reset()
    with pytest.raises(swarmlens.SwarmlensError, match="no team"):
        swarmlens.arm(env, swarmlens.Policy("models/pursuit_open"), "wolf", "a_R")
    with pytest.raises(swarmlens.SwarmlensError, match="render_mode"):
        swarmlens.parallel_env("worlds/pursuit_open.toml", render_mode="human")
    with pytest.raises(swarmlens.SwarmlensError, match="unknown controller"):
        swarmlens.VecEnv("worlds/pursuit_open.toml", teams=["prey"], controllers="predator=wolfpack")
