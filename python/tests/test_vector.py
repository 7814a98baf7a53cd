"""The vector API: shapes and spaces, automatic resets with their final observations, the same results
at any thread count, and the same steps as the single environment."""

import numpy as np
import pytest

import swarmlens

W = "worlds/pursuit_open.toml"


def rollout(env, steps, seed=0):
    rng = np.random.default_rng(seed)
    obs, _ = env.reset()
    trace = [obs]
    for _ in range(steps):
        obs, rew, term, trunc, infos = env.step(env.sample_actions(rng))
        trace += [obs, rew, trunc.astype(np.float32)]
    return trace


def test_shapes_dtypes_and_spaces_like_a_gymnasium_vector_env():
    env = swarmlens.VecEnv(W, num_envs=3, threads=2, seed=5)
    assert (env.num_envs, env.num_agents, env.act_width) == (3, 53, 2)
    obs, infos = env.reset()
    assert isinstance(infos, dict)
    assert obs.shape == (3, 53, env.obs_len) and obs.dtype == np.float32
    assert env.observation_space.contains(obs)
    a = env.sample_actions(np.random.default_rng(1))
    assert env.action_space.contains(a)
    obs, rew, term, trunc, infos = env.step(a)
    assert obs.shape == (3, 53, env.obs_len) and rew.shape == (3, 53) and rew.dtype == np.float32
    assert term.shape == trunc.shape == (3,) and term.dtype == trunc.dtype == np.bool_
    assert infos == {}
    assert env.metrics().shape == (3, len(env.metric_names))
    assert env.teams == ["predator", "prey"]
    assert (env.agent_teams == np.array([0] * 3 + [1] * 50)).all()


def test_auto_reset_gives_the_final_observation_and_starts_the_next_episode_seed():
    env = swarmlens.VecEnv(W, num_envs=2, threads=1, seed=11, overrides={"task.episode_steps": 4})
    env.reset()
    rng = np.random.default_rng(3)
    for k in range(4):
        obs, rew, term, trunc, infos = env.step(env.sample_actions(rng))
        assert trunc.all() == (k == 3)
    assert infos["_final"].all()
    assert infos["final_observation"].shape == obs.shape
    assert infos["final_metrics"].shape == (2, len(env.metric_names))
    assert not np.array_equal(infos["final_observation"], obs)
    # the new episodes are those of seeds seed + 1 * num_envs + e
    for e in range(2):
        single = swarmlens.parallel_env(W, overrides={"task.episode_steps": 4})
        first, _ = single.reset(seed=env.episode_seed(e, 1))
        assert env.episode_seed(e, 1) == 11 + 2 + e
        np.testing.assert_array_equal(np.stack([first[a] for a in single.agents]), obs[e])


def test_results_do_not_depend_on_the_thread_count():
    one = rollout(swarmlens.VecEnv(W, num_envs=4, threads=1, seed=2, overrides={"task.episode_steps": 6}), 9)
    two = rollout(swarmlens.VecEnv(W, num_envs=4, threads=2, seed=2, overrides={"task.episode_steps": 6}), 9)
    assert len(one) == len(two)
    for a, b in zip(one, two):
        np.testing.assert_array_equal(a, b)


def test_each_environment_steps_as_the_single_environment_does():
    vec = swarmlens.VecEnv(W, num_envs=2, threads=2, seed=20)
    obs, _ = vec.reset()
    single = swarmlens.parallel_env(W)
    sobs, _ = single.reset(seed=21)
    np.testing.assert_array_equal(obs[1], np.stack([sobs[a] for a in single.agents]))
    rng = np.random.default_rng(9)
    for _ in range(5):
        a = vec.sample_actions(rng)
        obs, rew, *_ = vec.step(a)
        sobs, srew, *_ = single.step({ag: a[1, i] for i, ag in enumerate(single.agents)})
        np.testing.assert_array_equal(obs[1], np.stack([sobs[x] for x in single.agents]))
        np.testing.assert_array_equal(rew[1], np.array([srew[x] for x in single.agents], dtype=np.float32))


def test_one_team_driven_while_the_shipped_predators_act():
    env = swarmlens.VecEnv(
        model="models/pursuit_open", num_envs=2, threads=2, teams="prey", controllers="predator=policy", seed=1
    )
    assert env.teams == ["prey"] and env.num_agents == 50
    obs, _ = env.reset()
    assert obs.shape == (2, 50, env.obs_len)
    obs, rew, *_ = env.step(np.zeros((2, 50, 2), np.float32))
    assert rew.shape == (2, 50)


def test_bad_actions_raise_with_the_expected_shape():
    env = swarmlens.VecEnv(W, num_envs=2)
    env.reset()
    with pytest.raises(swarmlens.SwarmlensError, match=r"expected \[2, 53, 2\]"):
        env.step(np.zeros((2, 52, 2), np.float32))
    a = np.zeros((2, 53, 2), np.float32)
    a[1, 7, 0] = np.nan
    with pytest.raises(swarmlens.SwarmlensError, match="must be finite"):
        env.step(a)
