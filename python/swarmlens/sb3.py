"""A :class:`swarmlens.VecEnv` as a Stable-Baselines3 vector environment, for parameter-shared training.

Every driven robot of every environment is one of SB3's sub-environments (``envs * agents`` of them): one
policy acts for all of them, the usual recipe for a swarm. Needs ``stable-baselines3`` (not a dependency
of the package)::

    from stable_baselines3 import PPO
    from swarmlens.sb3 import SB3VecEnv

    vec = swarmlens.VecEnv(model="models/pursuit_open", teams="prey", controllers="predator=policy",
                           num_envs=4, threads=2)
    model = PPO("MlpPolicy", SB3VecEnv(vec)).learn(200_000)
"""

from __future__ import annotations

from typing import Any, Optional, Sequence

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.vec_env.base_vec_env import VecEnv as _SB3VecEnv

from .vector import VecEnv

__all__ = ["SB3VecEnv"]


class SB3VecEnv(_SB3VecEnv):
    """SB3's ``VecEnv`` over a swarmlens ``VecEnv``: observations ``[envs * agents, obs]``, actions
    ``[envs * agents, channels]``. An ended episode reports ``infos[i]["terminal_observation"]``,
    ``"TimeLimit.truncated"`` and, as SB3's ``Monitor`` does, ``"episode": {"r", "l"}`` (the robot's own
    return and length), so ``ep_rew_mean`` appears in SB3's log."""

    def __init__(self, vec: VecEnv):
        self.vec = vec
        self.agents = vec.num_agents
        self.render_mode = None
        obs_space = spaces.Box(-np.inf, np.inf, shape=(vec.obs_len,), dtype=np.float32)
        act_space = spaces.Box(-1.0, 1.0, shape=(vec.act_width,), dtype=np.float32)
        super().__init__(vec.num_envs * vec.num_agents, obs_space, act_space)
        self._actions: Optional[np.ndarray] = None
        self._returns = np.zeros(self.num_envs, dtype=np.float64)
        self._lengths = np.zeros(self.num_envs, dtype=np.int64)
        self._empty = [{} for _ in range(self.num_envs)]

    def reset(self) -> np.ndarray:
        seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else None
        self._reset_seeds()
        obs, _ = self.vec.reset(seed)
        self._returns[:] = 0
        self._lengths[:] = 0
        return obs.reshape(self.num_envs, -1)

    def step_async(self, actions: np.ndarray) -> None:
        self._actions = np.asarray(actions, dtype=np.float32).reshape(self.vec.num_envs, self.agents, -1)

    def step_wait(self):
        obs, rewards, _, truncated, infos = self.vec.step(np.clip(self._actions, -1.0, 1.0))
        r = rewards.reshape(-1)
        self._returns += r
        self._lengths += 1
        dones = np.repeat(truncated, self.agents)
        if not truncated.any():
            return obs.reshape(self.num_envs, -1), r, dones, self._empty
        final = infos["final_observation"].reshape(self.num_envs, -1)
        out: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        for i in np.flatnonzero(dones):
            out[i] = {
                "terminal_observation": final[i],
                "TimeLimit.truncated": True,
                "episode": {"r": float(self._returns[i]), "l": int(self._lengths[i])},
            }
            self._returns[i] = 0
            self._lengths[i] = 0
        return obs.reshape(self.num_envs, -1), r, dones, out

    def close(self) -> None:
        self.vec.close()

    def get_attr(self, attr_name: str, indices=None) -> list[Any]:
        return [getattr(self.vec, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices=None) -> None:
        setattr(self.vec, attr_name, value)

    def env_method(self, method_name: str, *args, indices=None, **kwargs) -> list[Any]:
        return [getattr(self.vec, method_name)(*args, **kwargs)] * len(self._indices(indices))

    def env_is_wrapped(self, wrapper_class, indices=None) -> list[bool]:
        return [False] * len(self._indices(indices))

    def _indices(self, indices) -> Sequence[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices
