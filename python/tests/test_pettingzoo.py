"""PettingZoo's own API and seed tests on every world of worlds/, and what a user sees of the spaces,
the layouts, the infos and the rendering."""

import numpy as np
import pytest
from pettingzoo.test import parallel_api_test, parallel_seed_test

import swarmlens

from conftest import WORLDS

# short episodes, so that the tests reach the truncation of every world
SHORT = {"task.episode_steps": 8}


@pytest.mark.parametrize("world", WORLDS, ids=lambda p: p.stem)
def test_parallel_api_on_every_world(world):
    env = swarmlens.parallel_env(str(world), overrides=SHORT)
    parallel_api_test(env, num_cycles=20)


@pytest.mark.parametrize("world", WORLDS, ids=lambda p: p.stem)
def test_parallel_seed_on_every_world(world):
    parallel_seed_test(lambda: swarmlens.parallel_env(str(world), overrides=SHORT), num_cycles=20)


def test_episode_truncates_at_the_episode_length_and_infos_carry_the_metrics():
    env = swarmlens.parallel_env("worlds/pursuit_open.toml", seed=3, overrides={"task.episode_steps": 5})
    obs, infos = env.reset()
    assert len(env.agents) == 53 and set(obs) == set(env.agents)
    assert set(infos["prey_0"]["metrics"]) == set(env.metric_names)
    for step in range(5):
        actions = {a: env.action_space(a).sample() for a in env.agents}
        obs, rew, term, trunc, infos = env.step(actions)
        assert not any(term.values())
        assert all(trunc.values()) == (step == 4)
    assert env.agents == []
    assert "catches" in infos["predator_0"]["metrics"]
    with pytest.raises(swarmlens.SwarmlensError, match="reset"):
        env.step({})


def test_every_team_has_its_layout_names_and_action_bounds():
    env = swarmlens.parallel_env("worlds/pursuit_walled.toml")
    env.reset()
    assert env.teams == ["predator", "prey"]
    names = env.obs_names("prey_0")
    assert len(names) == env.observation_space("prey_0").shape[0]
    assert names[:2] == ["self.x", "self.y"]
    assert env.action_names("predator_0") == ["a_R", "a_F"]
    space = env.action_space("prey_3")
    assert space.low.tolist() == [-1.0, -1.0] and space.high.tolist() == [1.0, 1.0]
    assert env.team_of("predator_2") == "predator"


def test_assembly_world_with_overrides():
    env = swarmlens.parallel_env(
        "worlds/star_assembly.toml", seed=2, overrides={"population.0.count": 12, "dynamics.filter.shield.range": 1.01}
    )
    obs, _ = env.reset()
    assert len(obs) == 12 + 15  # the first population resized, the second (clustered) as it is
    assert env.task == "assembly"
    assert "coverage" in env.metric_names


def test_rgb_array_render_shows_the_robots():
    env = swarmlens.parallel_env("worlds/pursuit_open.toml", render_mode="rgb_array", render_size=(240, 200))
    env.reset(seed=1)
    frame = env.render()
    assert frame.shape == (200, 240, 3) and frame.dtype == np.uint8
    # not blank: the arena's dark background, the robots' colours and the white margin all appear
    assert len(np.unique(frame.reshape(-1, 3), axis=0)) > 10
    assert swarmlens.parallel_env("worlds/pursuit_open.toml").render() is None


def test_prey_as_agents_against_the_shipped_predators():
    env = swarmlens.parallel_env(
        model="models/pursuit_open", teams=["prey"], controllers="predator=policy", overrides=SHORT
    )
    assert env.teams == ["prey"] and env.all_teams == ["predator", "prey"]
    assert len(env.possible_agents) == 50 and env.possible_agents[0] == "prey_0"
    parallel_api_test(env, num_cycles=20)
    # the predators move by themselves: zero prey actions still change their positions
    env.reset(seed=2)
    before = env.native.positions()[:3].copy()
    env.step({a: np.zeros(2, np.float32) for a in env.agents})
    assert not np.array_equal(before, env.native.positions()[:3])


def test_a_pickled_environment_is_a_fresh_copy_of_the_same_world():
    import pickle

    env = swarmlens.parallel_env("worlds/pursuit_open.toml", seed=4, overrides={"population.1.count": 10})
    first, _ = env.reset()
    env.step({a: np.ones(2, np.float32) for a in env.agents})
    copy = pickle.loads(pickle.dumps(env))
    again, _ = copy.reset()
    assert copy.possible_agents == env.possible_agents and len(copy.possible_agents) == 13
    for a in first:
        np.testing.assert_array_equal(first[a], again[a])
