"""Many environments of one world stepped in Rust threads, exchanging whole numpy arrays."""

from __future__ import annotations

import os
from typing import Any, Mapping, Optional, Sequence

import numpy as np
from gymnasium import spaces

from . import _native
from .env import _path, set_strings

__all__ = ["VecEnv"]


class VecEnv:
    """``num_envs`` environments of a world, stepped together on ``threads`` Rust threads.

    Observations are ``[envs, agents, obs]`` float32, actions ``[envs, agents, channels]`` float32,
    rewards ``[envs, agents]``: no Python object per agent. ``agents`` are the members of the driven
    ``teams`` (default: every team), team by team; the other teams act by ``controllers`` (a
    ``--controller`` value such as ``"predator=policy"`` or ``"random"``, ``policy`` taking ``model``'s
    networks). When teams of different action widths are driven, ``channels`` is the widest and a team
    reads its first channels.

    An environment whose episode reaches its length is reset at once to its next episode (environment
    ``e``'s episode ``j`` runs with seed ``seed + j * num_envs + e``); ``step`` then reports it in
    ``truncated`` and gives its last observations and metrics in ``infos["final_observation"]`` and
    ``infos["final_metrics"]``. Results do not depend on ``threads``.
    """

    render_mode = None

    def __init__(
        self,
        world: Optional[os.PathLike | str] = None,
        num_envs: int = 8,
        threads: int = 1,
        seed: Optional[int] = None,
        overrides: Optional[Mapping[str, Any]] = None,
        model: Optional[os.PathLike | str] = None,
        teams: Optional[Sequence[str]] = None,
        controllers: str = "random",
        no_deploy: bool = False,
    ):
        if isinstance(teams, str):
            teams = [teams]
        self._env = _native.NativeVecEnv(
            world=_path(world),
            num_envs=int(num_envs),
            threads=int(threads),
            seed=seed,
            sets=set_strings(overrides),
            model=_path(model),
            teams=None if teams is None else list(teams),
            controllers=controllers,
            no_deploy=no_deploy,
        )
        self.num_envs, self.num_agents, self.obs_len, self.act_width = self._env.dims()
        self.teams: list[str] = self._env.driven_teams()
        self.agent_teams = np.asarray(self._env.agent_teams(), dtype=np.int64)
        self.agent_action_widths = np.asarray(self._env.agent_action_widths(), dtype=np.int64)
        self.metric_names: list[str] = self._env.metric_names()
        self.episode_steps: int = self._env.episode_steps()
        self.single_observation_space = spaces.Box(-np.inf, np.inf, shape=(self.obs_len,), dtype=np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(self.act_width,), dtype=np.float32)
        self.observation_space = spaces.Box(
            -np.inf, np.inf, shape=(self.num_envs, self.num_agents, self.obs_len), dtype=np.float32
        )
        self.action_space = spaces.Box(
            -1.0, 1.0, shape=(self.num_envs, self.num_agents, self.act_width), dtype=np.float32
        )

    def reset(self, seed: Optional[int] = None):
        """Every environment at its first episode; returns ``(obs, infos)``."""
        obs = self._env.reset(seed)
        return obs, {}

    def step(self, actions: np.ndarray):
        """Returns ``(obs, rewards, terminated, truncated, infos)``; see the class."""
        a = np.asarray(actions, dtype=np.float32)
        if a.ndim == 2 and self.act_width == 1:
            a = a[..., None]
        obs, rewards, dones, final_obs, final_metrics = self._env.step(np.ascontiguousarray(a))
        infos: dict[str, Any] = {}
        if final_obs is not None:
            infos["final_observation"] = final_obs
            infos["final_metrics"] = final_metrics
            infos["_final"] = dones.copy()
        terminated = np.zeros_like(dones)
        return obs, rewards, terminated, dones, infos

    def metrics(self) -> np.ndarray:
        """Every environment's metrics now, ``[envs, metrics]`` in ``metric_names`` order."""
        return self._env.metrics()

    def episode_seed(self, env: int, episode: int) -> int:
        """The seed of environment ``env``'s episode ``episode``."""
        return self._env.episode_seed(env, episode)

    def sample_actions(self, rng: np.random.Generator) -> np.ndarray:
        """Uniform random actions in ``[-1, 1]`` of the batch's shape."""
        return rng.uniform(-1.0, 1.0, size=self.action_space.shape).astype(np.float32)

    def close(self):
        pass
