"""Train the pursuit prey with parameter-shared PPO from Stable-Baselines3 against the shipped predators.

    pip install ./python stable-baselines3 supersuit      # once (SB3 pulls in PyTorch)
    python python/examples/train_prey_ppo.py --timesteps 2000000
    python python/examples/train_prey_ppo.py --backend supersuit --timesteps 2000000

One PPO policy acts for every prey robot (each robot is one of SB3's sub-environments); the three
predators act by the shipped policy of models/pursuit_open inside the step. `--backend swarmlens` feeds
PPO from `swarmlens.VecEnv` through `swarmlens.sb3.SB3VecEnv`; `--backend supersuit` from the
`ParallelEnv` through SuperSuit's PettingZoo-to-vector-env conversion, the usual recipe. The script
prints the mean episode return of a prey robot as training goes, the deterministic policy's return and
catches on fixed seeds before and after, and the wall time of each part.
"""

from __future__ import annotations

import argparse
import json
import pathlib
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path = [p for p in sys.path if pathlib.Path(p or ".").resolve() not in (HERE, HERE.parent)]

import swarmlens  # noqa: E402
import torch  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.callbacks import BaseCallback  # noqa: E402

MODEL = str(ROOT / "models" / "pursuit_open")
SETTINGS = dict(model=MODEL, teams="prey", controllers="predator=policy")


class Curve(BaseCallback):
    """The mean episode return of a prey robot after every rollout."""

    def __init__(self):
        super().__init__()
        self.rows: list[tuple[int, float, float]] = []
        self.start = time.perf_counter()

    def _on_step(self) -> bool:
        return True

    def _on_rollout_end(self) -> None:
        buf = self.model.ep_info_buffer
        if buf:
            r = float(np.mean([e["r"] for e in buf]))
            self.rows.append((self.num_timesteps, r, time.perf_counter() - self.start))
            print(f"  {self.num_timesteps:>9,d} agent-steps  ep_rew_mean {r:8.3f}  ({self.rows[-1][2]:6.1f} s)",
                  flush=True)


def evaluate(model: PPO, episode_steps: int, seeds: int = 4) -> dict[str, float]:
    """The policy on fixed seeds (not the training ones): a prey robot's mean return and the catches
    per episode, for the stochastic policy PPO optimises and for its mean action."""
    out = {}
    for deterministic in (False, True):
        vec = swarmlens.VecEnv(num_envs=seeds, threads=2, seed=10_000,
                               overrides={"task.episode_steps": episode_steps}, **SETTINGS)
        obs, _ = vec.reset()
        ret = np.zeros((seeds, vec.num_agents))
        model.policy.action_space.seed(0)
        torch.manual_seed(0)
        for _ in range(episode_steps):
            a, _ = model.predict(obs.reshape(-1, vec.obs_len), deterministic=deterministic)
            obs, r, _, done, infos = vec.step(np.clip(a, -1, 1).reshape(seeds, vec.num_agents, -1))
            ret += r
        catches = infos["final_metrics"][:, vec.metric_names.index("catches")]
        kind = "mean_action" if deterministic else "stochastic"
        out[f"{kind}_return"] = float(ret.mean())
        out[f"{kind}_catches"] = float(catches.mean())
    return out


def make_env(backend: str, envs: int, threads: int, episode_steps: int):
    overrides = {"task.episode_steps": episode_steps}
    if backend == "swarmlens":
        from swarmlens.sb3 import SB3VecEnv

        return SB3VecEnv(swarmlens.VecEnv(num_envs=envs, threads=threads, seed=1, overrides=overrides, **SETTINGS))
    import supersuit as ss

    par = swarmlens.parallel_env(seed=1, overrides=overrides, **SETTINGS)
    from stable_baselines3.common.vec_env import VecMonitor

    venv = ss.pettingzoo_env_to_vec_env_v1(par)
    # SuperSuit's vector environment reports no episodes: SB3's monitor counts them, as SB3VecEnv does
    return VecMonitor(ss.concat_vec_envs_v1(venv, envs, num_cpus=0, base_class="stable_baselines3"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--backend", choices=["swarmlens", "supersuit"], default="swarmlens")
    ap.add_argument("--timesteps", type=int, default=2_000_000, help="agent-steps of training")
    ap.add_argument("--envs", type=int, default=4)
    ap.add_argument("--threads", type=int, default=2, help="Rust threads (swarmlens backend)")
    ap.add_argument("--episode-steps", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=pathlib.Path, help="write the curve and the figures as JSON here")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    t0 = time.perf_counter()
    venv = make_env(a.backend, a.envs, a.threads, a.episode_steps)
    from stable_baselines3.common.utils import set_random_seed

    # SuperSuit's vector environment has no `seed` for SB3 to call: the networks are seeded here, the
    # environments by their own seed
    set_random_seed(a.seed)
    model = PPO("MlpPolicy", venv, n_steps=64, batch_size=3200, n_epochs=10, learning_rate=1e-3, gamma=0.95,
                ent_coef=0.0, seed=a.seed if a.backend == "swarmlens" else None, verbose=0, device="cpu",
                policy_kwargs=dict(log_std_init=-0.5))
    before = evaluate(model, a.episode_steps)
    print(f"before: {before}", flush=True)
    curve = Curve()
    t1 = time.perf_counter()
    model.learn(a.timesteps, callback=curve)
    train_s = time.perf_counter() - t1
    after = evaluate(model, a.episode_steps)
    print(f"after:  {after}")
    result = {
        "backend": a.backend, "timesteps": a.timesteps, "envs": a.envs, "agents_per_env": 50,
        "episode_steps": a.episode_steps, "train_seconds": train_s, "total_seconds": time.perf_counter() - t0,
        "agent_steps_per_s": a.timesteps / train_s, "before": before, "after": after,
        "curve": [{"agent_steps": s, "ep_rew_mean": r, "seconds": t} for s, r, t in curve.rows],
    }
    print(f"training: {train_s:.0f} s ({a.timesteps / train_s:,.0f} agent-steps/s with the PPO updates)")
    if a.out:
        a.out.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
