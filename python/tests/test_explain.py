"""Explaining from Python: a numpy re-implementation of a shipped actor, explained as a plain callable,
gives the ARM and the SHAP values of the Rust model (the same ghost probes, the same observation path)."""

import json
import struct

import numpy as np
import pytest

import swarmlens

MODEL = "models/pursuit_open"


def load_safetensors(path):
    with open(path, "rb") as f:
        n = struct.unpack("<Q", f.read(8))[0]
        header = json.loads(f.read(n))
        data = f.read()
    out = {}
    for name, t in header.items():
        if name == "__metadata__":
            continue
        assert t["dtype"] == "F32"
        a, b = t["data_offsets"]
        out[name] = np.frombuffer(data[a:b], dtype="<f4").reshape(t["shape"])
    return out


ACT = {
    "relu": lambda x: np.maximum(x, 0),
    "leaky_relu": lambda x: np.maximum(x, 0) + 0.01 * np.minimum(x, 0),
    "tanh": np.tanh,
    "none": lambda x: x,
}


def numpy_actor(model_dir, team):
    """The team's actor from its safetensors file, in float64 numpy: what a policy trained elsewhere is."""
    card = json.load(open(f"{model_dir}/model.json"))["teams"][team]
    w = load_safetensors(f"{model_dir}/{card['actor']}")
    net = card["actor_net"]
    layers = sorted({int(k.split(".")[0]) for k in w})

    def actor(obs):
        h = np.asarray(obs, dtype=np.float64)
        for i, k in enumerate(layers):
            h = h @ w[f"{k}.weight"].astype(np.float64).T + w[f"{k}.bias"]
            h = ACT[net["output_activation" if i == len(layers) - 1 else "hidden_activation"]](h)
        return h

    return actor


@pytest.fixture(scope="module")
def scene():
    env = swarmlens.parallel_env(model=MODEL, seed=3)
    policy = swarmlens.Policy(MODEL)
    obs, _ = env.reset()
    for _ in range(10):
        actions = {}
        for team in env.teams:
            agents = [a for a in env.agents if env.team_of(a) == team]
            actions.update(zip(agents, policy.act(np.stack([obs[a] for a in agents]), team)))
        obs, *_ = env.step(actions)
    return env, policy


def test_numpy_actor_matches_the_model(scene):
    env, policy = scene
    o = env.team_observations("prey")
    np.testing.assert_allclose(numpy_actor(MODEL, "prey")(o), policy.act(o, "prey"), atol=1e-5)


@pytest.mark.parametrize("channel", ["a_R", "a_F"])
def test_arm_of_a_python_policy_equals_the_rust_models(scene, channel):
    env, policy = scene
    calls = []

    def counted(obs):
        calls.append(obs.shape)
        return numpy_actor(MODEL, "prey")(obs)

    rust = swarmlens.arm(env, policy, "prey", channel, grid=(60, 50))
    python = swarmlens.arm(env, counted, "prey", channel, grid=(60, 50))
    assert rust.shape == python.shape == (50, 60)
    assert calls == [(3000, env.observation_space("prey_0").shape[0])], "one call per batch of probes"
    np.testing.assert_allclose(python, rust, atol=1e-5)
    assert rust.std() > 1e-3, "the map varies over the arena"


def test_critic_arm_and_probe_observations(scene):
    env, policy = scene
    q = swarmlens.arm(env, policy, "predator", "critic", grid=(20, 20))
    probes = swarmlens.arm_probes(env, "predator", grid=(20, 20))
    np.testing.assert_allclose(q.reshape(-1), policy.value(probes, "predator"), atol=1e-5)
    with pytest.raises(swarmlens.SwarmlensError, match="critic"):
        swarmlens.arm(env, numpy_actor(MODEL, "predator"), "predator", "critic")


def test_shap_of_a_python_policy_equals_the_rust_models(scene):
    env, policy = scene
    o = env.team_observations("prey")
    rows, background = o[:3], o[10:30]
    names = policy.obs_names("prey")
    groups = {}
    for i, n in enumerate(names):
        groups.setdefault(n.split(".")[0], []).append(i)
    groups = list(groups.items())
    rust = swarmlens.shap(policy, rows, background, method="exact", team="prey", groups=groups)
    python = swarmlens.shap(numpy_actor(MODEL, "prey"), rows, background, method="exact", groups=groups)
    assert rust.values.shape == python.values.shape == (3, len(groups), 2)
    assert rust.names == python.names == [g[0] for g in groups]
    np.testing.assert_allclose(python.values, rust.values, atol=1e-5)
    np.testing.assert_allclose(python.expected, rust.expected, atol=1e-5)
    # efficiency: the values add up to f(x) - E f
    fx = policy.act(rows, "prey")
    np.testing.assert_allclose(rust.values.sum(axis=1), fx - rust.expected, atol=1e-4)


def test_permutation_shap_is_seeded(scene):
    env, policy = scene
    o = env.team_observations("prey")
    a = swarmlens.shap(policy, o[:2], o[5:25], team="prey", seed=4)
    b = swarmlens.shap(policy, o[:2], o[5:25], team="prey", seed=4)
    np.testing.assert_array_equal(a.values, b.values)
    assert a.std_err is not None and a.std_err.shape == a.values.shape
    assert a.names[:2] == ["self.x", "self.y"]


def test_an_exception_in_a_python_policy_reaches_the_caller(scene):
    env, _ = scene
    o = env.team_observations("prey")

    def broken(obs):
        raise KeyError("my policy broke")

    with pytest.raises(KeyError, match="my policy broke"):
        swarmlens.shap(broken, o[:1], o[1:5], method="exact", groups=[("all", list(range(o.shape[1])))])
    with pytest.raises(KeyError):
        swarmlens.arm(env, broken, "prey", 0, grid=(4, 4))
