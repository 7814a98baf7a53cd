"""The PettingZoo environment over a swarmlens world."""

from __future__ import annotations

import os
from typing import Any, Mapping, Optional, Sequence

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv as _ParallelEnv

from . import _native

__all__ = ["ParallelEnv", "parallel_env", "set_strings"]


def _toml_value(v: Any) -> str:
    """A Python value as the TOML literal a ``--set KEY=VALUE`` takes."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, str):
        return v
    raise TypeError(f"overrides: {type(v).__name__} value {v!r} is not a TOML value")


def set_strings(overrides: Optional[Mapping[str, Any]]) -> list[str]:
    """``{"dynamics.filter.shield.range": 1.01}`` as the command line's ``--set`` strings."""
    if overrides is None:
        return []
    if isinstance(overrides, (list, tuple)):
        return [str(s) for s in overrides]
    return [f"{k}={_toml_value(v)}" for k, v in overrides.items()]


def _path(p: Optional[os.PathLike | str]) -> Optional[str]:
    return None if p is None else os.fspath(p)


class ParallelEnv(_ParallelEnv):
    """A swarmlens world as a PettingZoo ``ParallelEnv``.

    Agents are named ``"{team}_{k}"`` (``prey_0``, ``predator_2``), team by team in the world's order.
    Every agent of a team shares its observation layout (``obs_names(agent)``) and action channels
    (``action_names(agent)``); actions are clipped by the robots to the channels' bounds, which the
    action spaces state. Episodes end by truncation at the world's episode length. ``infos[agent]``
    holds the task's metrics of the current state under ``"metrics"``.

    ``world`` is a world file; ``model`` a model directory whose default world and deploy filters are
    used (``no_deploy=True`` leaves the filters out). ``overrides`` are the command line's ``--set``
    keys, ``{"population.0.count": 20}``. ``teams`` are the teams whose robots are agents (default:
    every team); the others act by ``controllers``, a ``--controller`` value (``"predator=policy"`` with
    ``model``, ``"predator=couzin"``, ``"random"``; ``swarmlens.controller_help()`` lists them).
    ``teams`` lists the agents' teams, ``all_teams`` every team of the world.
    """

    metadata = {"name": "swarmlens_v0", "render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        world: Optional[os.PathLike | str] = None,
        seed: Optional[int] = None,
        overrides: Optional[Mapping[str, Any]] = None,
        render_mode: Optional[str] = None,
        model: Optional[os.PathLike | str] = None,
        no_deploy: bool = False,
        render_size: tuple[int, int] = (480, 480),
        teams: Optional[Sequence[str]] = None,
        controllers: str = "random",
    ):
        self._init_args = dict(
            world=_path(world), seed=seed, overrides=dict(overrides) if isinstance(overrides, Mapping) else overrides,
            render_mode=render_mode, model=_path(model), no_deploy=no_deploy, render_size=tuple(render_size),
            teams=teams, controllers=controllers,
        )
        if render_mode not in (None, "rgb_array"):
            raise _native.SwarmlensError(
                f"render_mode: {render_mode!r} (swarmlens renders 'rgb_array' or None)"
            )
        self.render_mode = render_mode
        self._render_size = render_size
        if isinstance(teams, str):
            teams = [teams]
        self._env = _native.NativeEnv(
            world=_path(world),
            model=_path(model),
            seed=seed,
            sets=set_strings(overrides),
            no_deploy=no_deploy,
            teams=None if teams is None else list(teams),
            controllers=controllers,
        )
        self.all_teams: list[str] = self._env.team_names()
        self._driven: list[int] = self._env.driven()
        self.teams: list[str] = [self.all_teams[t] for t in self._driven]
        self._members = [self._env.members(t) for t in range(len(self.all_teams))]
        self.possible_agents = [f"{self.all_teams[t]}_{k}" for t in self._driven for k in range(len(self._members[t]))]
        self._agent_team = {f"{self.all_teams[t]}_{k}": (t, k) for t in self._driven for k in range(len(self._members[t]))}
        d = self._env.obs_len()
        self._obs_names = [self._env.obs_names(t) for t in range(len(self.all_teams))]
        self._channels = [self._env.action_channels(t) for t in range(len(self.all_teams))]
        self.observation_spaces = {
            a: spaces.Box(-np.inf, np.inf, shape=(d,), dtype=np.float32) for a in self.possible_agents
        }
        self.action_spaces = {}
        for a in self.possible_agents:
            ch = self._channels[self._agent_team[a][0]]
            low = np.array([c[1] for c in ch], dtype=np.float32)
            high = np.array([c[2] for c in ch], dtype=np.float32)
            self.action_spaces[a] = spaces.Box(low, high, dtype=np.float32)
        self.metric_names: list[str] = self._env.metric_names()
        self.episode_steps: int = self._env.episode_steps()
        self.task: str = self._env.task()
        self.world_file: str = self._env.world_file()
        self._seed = self._env.world_seed() if seed is None else int(seed)
        self._episode = 0
        self.agents: list[str] = []

    def __reduce__(self):
        # pickled (SuperSuit's vector environments, Ray) as its arguments: a copy is a fresh environment
        return (_rebuild, (self._init_args,))

    # --- PettingZoo API -------------------------------------------------------------------------------

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[agent]

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        """Start an episode: from ``seed``, else the next of the environment's seeds (its seed, then
        seed + 1, ...)."""
        if seed is not None:
            self._seed = int(seed)
            self._episode = 0
        episode_seed = self._seed + self._episode
        self._episode += 1
        self._env.reset(episode_seed)
        self.agents = list(self.possible_agents)
        obs = self._observations()
        infos = self._infos()
        return obs, infos

    def step(self, actions: Mapping[str, np.ndarray]):
        if not self.agents:
            raise _native.SwarmlensError("step after the episode ended: call reset()")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise _native.SwarmlensError(
                f"actions: no action for {len(missing)} agents ({', '.join(missing[:5])}{', ...' if len(missing) > 5 else ''})"
            )
        unknown = [a for a in actions if a not in self._agent_team]
        if unknown:
            raise _native.SwarmlensError(f"actions: unknown agents {unknown[:5]}")
        team_actions = []
        for t in self._driven:
            w = len(self._channels[t])
            rows = []
            team = self.all_teams[t]
            for k in range(len(self._members[t])):
                a = np.asarray(actions[f"{team}_{k}"], dtype=np.float32).reshape(-1)
                if a.shape != (w,):
                    raise _native.SwarmlensError(
                        f"actions: {team}_{k} has {a.size} values, its team takes {w} "
                        f"({', '.join(c[0] for c in self._channels[t])})"
                    )
                rows.append(a)
            team_actions.append(np.ascontiguousarray(np.stack(rows)) if rows else np.zeros((0, w), np.float32))
        rewards, done = self._env.step(team_actions)
        obs = self._observations()
        rew = {f"{self.all_teams[t]}_{k}": float(r) for t in self._driven for k, r in enumerate(rewards[t])}
        terminations = {a: False for a in self.agents}
        truncations = {a: bool(done) for a in self.agents}
        infos = self._infos()
        if done:
            self.agents = []
        return obs, rew, terminations, truncations, infos

    def render(self):
        if self.render_mode is None:
            return None
        w, h = self._render_size
        step = self._env.step_count()
        return self._env.render(w, h, f"step {step} (t = {step * self._env.dt():.1f} s)")

    def close(self):
        pass

    def state(self) -> np.ndarray:
        """The global state: every robot's position, velocity and heading, ``[n * 5]``."""
        p = self._env.positions()
        v = self._env.velocities()
        h = self._env.headings()[:, None]
        return np.concatenate([p, v, h], axis=1).astype(np.float32).reshape(-1)

    # --- swarmlens's additions ------------------------------------------------------------------------

    def obs_names(self, agent: str) -> list[str]:
        """The names of the agent's observation slots, in order (``swarmlens obs`` lists them)."""
        return list(self._obs_names[self._agent_team[agent][0]])

    def action_names(self, agent: str) -> list[str]:
        """The names of the agent's action channels (``a_R``, ``a_F``, ``f_x``, ...)."""
        return [c[0] for c in self._channels[self._agent_team[agent][0]]]

    def team_of(self, agent: str) -> str:
        return self.all_teams[self._agent_team[agent][0]]

    def metrics(self) -> dict[str, float]:
        """The task's metrics of the current state."""
        return dict(zip(self.metric_names, self._env.metrics()))

    def team_observations(self, team: str) -> np.ndarray:
        """The team's observations ``[members, obs]`` (the arrays ``Policy.act`` takes)."""
        return self._env.observe(self.all_teams.index(team))

    @property
    def native(self) -> "_native.NativeEnv":
        """The Rust environment (what ``swarmlens.arm`` reads)."""
        return self._env

    def _observations(self) -> dict[str, np.ndarray]:
        obs = {}
        for t in self._driven:
            o = self._env.observe(t)
            team = self.all_teams[t]
            for k in range(o.shape[0]):
                obs[f"{team}_{k}"] = o[k]
        return obs

    def _infos(self) -> dict[str, dict]:
        metrics = self.metrics()
        return {a: {"metrics": metrics} for a in self.agents}


def _rebuild(args: dict) -> ParallelEnv:
    return ParallelEnv(**args)


def parallel_env(
    world: Optional[os.PathLike | str] = None,
    seed: Optional[int] = None,
    overrides: Optional[Mapping[str, Any]] = None,
    render_mode: Optional[str] = None,
    **kwargs,
) -> ParallelEnv:
    """A swarmlens world as a PettingZoo ``ParallelEnv`` (see :class:`ParallelEnv`)."""
    return ParallelEnv(world=world, seed=seed, overrides=overrides, render_mode=render_mode, **kwargs)
