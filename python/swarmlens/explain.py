"""Trained models from Python, and the explanations of any policy: ARMs and SHAP values."""

from __future__ import annotations

import os
from typing import Callable, Optional, Sequence, Union

import numpy as np

from . import _native
from .env import ParallelEnv

__all__ = ["Policy", "arm", "arm_probes", "shap", "ShapValues"]

PolicyLike = Union["Policy", Callable[[np.ndarray], np.ndarray]]


class Policy:
    """A swarmlens model directory: its teams' actors (``act``) and critics (``value``).

    ``act(obs)`` takes ``[n, obs]`` observations (a team's rows from ``ParallelEnv.team_observations``
    or a ``VecEnv`` batch) and returns ``[n, channels]`` actions, exactly the actions ``swarmlens sim``
    takes for the same observations. ``team`` may be left out for a model of one team.
    """

    def __init__(self, model_dir: os.PathLike | str):
        self._p = _native.NativePolicy(os.fspath(model_dir))
        self.teams: list[str] = self._p.teams()
        self.dir: str = self._p.dir()

    def act(self, obs: np.ndarray, team: Optional[str] = None) -> np.ndarray:
        o = np.asarray(obs, dtype=np.float32)
        single = o.ndim == 1
        o = np.ascontiguousarray(o[None] if single else o)
        a = self._p.act(o, team)
        return a[0] if single else a

    def value(self, obs: np.ndarray, team: Optional[str] = None) -> np.ndarray:
        """The critic's ``Q(o, pi(o))`` of each observation row."""
        o = np.ascontiguousarray(np.asarray(obs, dtype=np.float32))
        return self._p.value(o, team)

    def obs_names(self, team: Optional[str] = None) -> list[str]:
        return self._p.obs_names(team)

    def action_names(self, team: Optional[str] = None) -> list[str]:
        return self._p.action_names(team)

    def as_callable(self, team: Optional[str] = None) -> Callable[[np.ndarray], np.ndarray]:
        """The team's actor as a function from ``[n, obs]`` to ``[n, channels]``."""
        return lambda obs: self.act(obs, team)

    def __repr__(self) -> str:
        return f"Policy({self.dir!r}, teams={self.teams})"


def _native_env(env) -> "_native.NativeEnv":
    if isinstance(env, ParallelEnv):
        return env.native
    if isinstance(env, _native.NativeEnv):
        return env
    raise _native.SwarmlensError(f"env: a swarmlens.ParallelEnv, not {type(env).__name__}")


def arm_probes(
    env,
    team: str,
    grid: tuple[int, int] = (200, 200),
    extent: Optional[Sequence[float]] = None,
    state: str = "fixed",
    seed: int = 0,
) -> np.ndarray:
    """The ghost probes' observations of an ARM at the environment's current step, ``[ny * nx, obs]``:
    one probe of ``team`` at the centre of every cell of the grid over ``extent`` (default: the arena),
    row-major from ``ymin``, observed through the world's own observation function.
    ``state``: the probe's own heading and velocity (``fixed``: heading 0 at rest; ``nearest``;
    ``mean``)."""
    return _native.arm_probes(
        _native_env(env), team, tuple(grid), None if extent is None else list(map(float, extent)), state, seed
    )


def arm(
    env,
    policy: PolicyLike,
    team: str,
    output: Union[str, int] = 0,
    grid: tuple[int, int] = (200, 200),
    extent: Optional[Sequence[float]] = None,
    state: str = "fixed",
    seed: int = 0,
) -> np.ndarray:
    """The Agent Response Map of ``team`` at the environment's current step, ``[ny, nx]`` (row 0 at the
    extent's ``ymin``; the default extent is the arena).

    ``policy`` is a :class:`Policy` (``output``: an action channel's name or index, or ``"critic"`` for
    ``Q(o, pi(o))``) or any callable from ``[n, obs]`` observations to ``[n, channels]`` actions, a
    PyTorch module wrapped to take and return numpy arrays, say (``output``: a channel index, or a name
    of the team's channels). A callable is called once, with every probe of the grid in one batch: the
    same probes a swarmlens model is explained with.
    """
    nx, ny = int(grid[0]), int(grid[1])
    ext = None if extent is None else list(map(float, extent))
    if isinstance(policy, Policy):
        if isinstance(output, (int, np.integer)):
            output = policy.action_names(team)[int(output)]
        return _native.arm_policy(_native_env(env), policy._p, team, output, (nx, ny), ext, state, seed)
    if not callable(policy):
        raise _native.SwarmlensError("policy: a swarmlens.Policy or a callable from [n, obs] to [n, actions]")
    if output == "critic":
        raise _native.SwarmlensError("output 'critic': a critic map needs a swarmlens.Policy")
    native = _native_env(env)
    if isinstance(output, str):
        t = native.team_names().index(team) if team in native.team_names() else None
        names = [c[0] for c in native.action_channels(t)] if t is not None else []
        if output not in names:
            raise _native.SwarmlensError(f"output: {output!r} is not one of team {team}'s channels {names}")
        output = names.index(output)
    probes = _native.arm_probes(native, team, (nx, ny), ext, state, seed)
    actions = np.asarray(policy(probes))
    if actions.ndim != 2 or actions.shape[0] != probes.shape[0]:
        raise _native.SwarmlensError(
            f"policy: returned shape {actions.shape} for {probes.shape[0]} probes (expected [n, channels])"
        )
    return actions[:, int(output)].astype(np.float64).reshape(ny, nx)


class ShapValues:
    """SHAP values: ``values[row, player, output]``, ``expected[output]`` (the background's mean
    output), ``names[player]`` and, for permutation sampling, ``std_err`` of the same shape."""

    def __init__(self, values, expected, names, std_err):
        self.values: np.ndarray = values
        self.expected: np.ndarray = expected
        self.names: list[str] = names
        self.std_err: Optional[np.ndarray] = std_err

    def __repr__(self) -> str:
        return f"ShapValues(rows={self.values.shape[0]}, players={len(self.names)}, outputs={self.values.shape[2]})"


def shap(
    policy: PolicyLike,
    rows: np.ndarray,
    background: np.ndarray,
    method: str = "permutation",
    team: Optional[str] = None,
    groups: Optional[Sequence[tuple[str, Sequence[int]]]] = None,
    feature_names: Optional[Sequence[str]] = None,
    seed: int = 0,
    pairs: Optional[float] = None,
    nsamples: Optional[int] = None,
) -> ShapValues:
    """SHAP values of a policy's actions for observation ``rows`` ``[n, obs]`` against ``background``
    ``[b, obs]``, by swarmlens's explainers (``exact``, ``kernel``, ``permutation``).

    ``policy`` is a :class:`Policy` (with ``team``; its masked slots are zeroed first, as it is run) or
    any callable from ``[n, obs]`` float32 to ``[n, outputs]``, called on batches of rows. ``groups``:
    ``[(name, [feature indices]), ...]`` as the players instead of single features (every feature in one
    group)."""
    p = policy._p if isinstance(policy, Policy) else policy
    r = np.ascontiguousarray(np.asarray(rows, dtype=np.float32))
    b = np.ascontiguousarray(np.asarray(background, dtype=np.float32))
    if r.ndim == 1:
        r = r[None]
    if r.ndim != 2 or b.ndim != 2:
        raise _native.SwarmlensError(f"rows {r.shape} and background {b.shape}: two-dimensional arrays [n, obs]")
    g = None if groups is None else [(str(n), [int(i) for i in idx]) for n, idx in groups]
    values, expected, names, std_err = _native.shap(
        p, r, b, method, team, g, None if feature_names is None else list(feature_names), seed, pairs, nsamples
    )
    return ShapValues(values, expected, names, std_err)
