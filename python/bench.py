"""Throughput of swarmlens's environments from Python, side by side in one run with the Rust environment
and with MPE2's simple_tag (and VMAS where it is installed), on the 53-agent pursuit workload (3 predators,
50 prey) with random actions. Prints one JSON line per measurement, then a table with the ratios.

    python python/bench.py [--steps 300] [--envs 8] [--threads 2] [--repeat 3]

The Rust figure is `swarmlens bench --what env` (observations and rewards of every team, random actions,
`--envs-per-thread envs/threads`), run from this script; `SWARMLENS_BIN` names the binary (default:
target/release/swarmlens). MPE2 (PyPI `mpe2`) and VMAS (PyPI `vmas`) are measured when they import.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import time

import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent
# the installed package, not its source folder beside this script (which lacks the built extension)
sys.path = [p for p in sys.path if pathlib.Path(p or ".").resolve() != HERE]
WORLD = "worlds/pursuit_open.toml"
AGENTS = 53


def rust_env(steps: int, envs: int, threads: int) -> float:
    exe = os.environ.get("SWARMLENS_BIN", str(ROOT / "target" / "release" / "swarmlens"))
    out = subprocess.run(
        [exe, "bench", "--what", "env", "--world", WORLD, "--steps", str(steps), "--threads", str(threads),
         "--envs-per-thread", str(max(1, envs // threads))],
        cwd=ROOT, capture_output=True, text=True, check=True,
    ).stdout
    lines = [json.loads(x) for x in out.splitlines() if x.startswith("{")]
    batched = [x for x in lines if x["envs"] > 1] or lines
    return batched[-1]["agent_steps_per_s"]


def vec_env(steps: int, envs: int, threads: int) -> float:
    import swarmlens

    env = swarmlens.VecEnv(WORLD, num_envs=envs, threads=threads, seed=1)
    rng = np.random.default_rng(0)
    env.reset()
    actions = [env.sample_actions(rng) for _ in range(16)]
    t = time.perf_counter()
    for k in range(steps):
        env.step(actions[k % 16])
    return steps * envs * env.num_agents / (time.perf_counter() - t)


def parallel_env(steps: int) -> float:
    import swarmlens

    env = swarmlens.parallel_env(WORLD, seed=1)
    env.reset()
    rng = np.random.default_rng(0)
    pool = rng.uniform(-1, 1, size=(16, len(env.possible_agents), 2)).astype(np.float32)
    t = time.perf_counter()
    done = 0
    for k in range(steps):
        if not env.agents:
            env.reset()
        a = pool[k % 16]
        env.step({ag: a[i] for i, ag in enumerate(env.agents)})
        done += 1
    return done * AGENTS / (time.perf_counter() - t)


def mpe2(steps: int) -> float | None:
    try:
        from mpe2 import simple_tag_v4
    except ImportError:
        return None
    env = simple_tag_v4.parallel_env(num_good=50, num_adversaries=3, num_obstacles=0, max_cycles=10**9,
                                     continuous_actions=True)
    env.reset(seed=1)
    rng = np.random.default_rng(0)
    shapes = {a: env.action_space(a).shape for a in env.agents}
    pool = [{a: rng.uniform(0, 1, size=shapes[a]).astype(np.float32) for a in env.agents} for _ in range(16)]
    t = time.perf_counter()
    for k in range(steps):
        env.step(pool[k % 16])
    return steps * AGENTS / (time.perf_counter() - t)


def vmas(steps: int, envs: int) -> float | None:
    try:
        import torch
        import vmas as vm
    except ImportError:
        return None
    env = vm.make_env("simple_tag", num_envs=envs, device="cpu", continuous_actions=True, seed=1,
                      num_good_agents=50, num_adversaries=3, num_landmarks=0)
    env.reset()
    acts = [torch.rand((envs, 2)) * 2 - 1 for _ in env.agents]
    t = time.perf_counter()
    for _ in range(steps):
        env.step(acts)
    return steps * envs * AGENTS / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=300, help="steps per measurement")
    ap.add_argument("--envs", type=int, default=8, help="environments of the batched measurements")
    ap.add_argument("--threads", type=int, default=2, help="threads of the batched measurements")
    ap.add_argument("--repeat", type=int, default=3, help="interleaved rounds; the medians are compared")
    a = ap.parse_args()
    os.chdir(ROOT)
    runs: dict[str, list[float]] = {}
    for r in range(a.repeat):
        for name, f in [
            ("rust_env", lambda: rust_env(a.steps, a.envs, a.threads)),
            ("vec_env", lambda: vec_env(a.steps, a.envs, a.threads)),
            ("parallel_env", lambda: parallel_env(a.steps)),
            ("mpe2_simple_tag", lambda: mpe2(max(20, a.steps // 10))),
            ("vmas_simple_tag", lambda: vmas(max(20, a.steps // 10), 256)),
        ]:
            v = f()
            if v is None:
                continue
            runs.setdefault(name, []).append(v)
            print(json.dumps({"what": name, "round": r, "agent_steps_per_s": v, "envs": a.envs if name in
                              ("rust_env", "vec_env") else (256 if name.startswith("vmas") else 1),
                              "threads": a.threads if name in ("rust_env", "vec_env") else 1}), flush=True)
    med = {k: statistics.median(v) for k, v in runs.items()}
    print(f"\n{'measurement':<18}{'agent-steps/s (median)':>24}")
    for k, v in med.items():
        print(f"{k:<18}{v:>24,.0f}")
    print()
    if "vec_env" in med:
        print(f"vec_env / rust_env         {med['vec_env'] / med['rust_env']:.2f}  (target >= 0.70)")
    if "mpe2_simple_tag" in med:
        print(f"parallel_env / mpe2        {med['parallel_env'] / med['mpe2_simple_tag']:.1f}  (target >= 20)")
    if "vmas_simple_tag" in med:
        print(f"vec_env / vmas (256 envs)  {med['vec_env'] / med['vmas_simple_tag']:.1f}")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
