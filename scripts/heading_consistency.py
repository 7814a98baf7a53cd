#!/usr/bin/env python3
"""Does a pursuit policy align its prey with each other, or steer them all to one compass heading?

Usage: scripts/heading_consistency.py MODEL [MODEL ...] [--world W] [--seeds FIRST COUNT] [--steps N]
       [--controller C] [--controller-config FILE]
(the binary: $SWARMLENS_BIN, default target/release/swarmlens)

Runs `swarmlens sim --controller C --model MODEL` (C default `policy`; e.g. `prey=vicsek,predator=policy`
with `--controller-config` for a rule-based baseline against the model's predators) on the seeds FIRST..FIRST+COUNT-1 (default the ablation
study's test seeds 100000-100019) and, at the final step of each episode, takes the prey's mean heading: its
direction and its length (the polarisation). It prints one JSON line per model:

- `polarisation`: the mean over episodes of the final polarisation;
- `headings_deg`: every episode's final mean heading in degrees (world frame, 0 = +x, 90 = +y);
- `consistency`: the length of the mean over episodes of the unit mean-heading vectors. Near 1 means every
  episode's herd ends up heading the same absolute direction (a compass heading learned from the prey's own
  world-frame orientation); near 0 means the direction varies from episode to episode, as it does for
  alignment with neighbours from random starts.
"""
import argparse
import csv
import json
import math
import os
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.environ.get("SWARMLENS_BIN", os.path.join(ROOT, "target", "release", "swarmlens"))


def final_heading(traj, steps, team):
    hx = hy = 0.0
    n = 0
    with open(traj) as f:
        for r in csv.DictReader(f):
            if int(r["step"]) == steps and r["team"] == team:
                th = float(r["theta"])
                hx += math.cos(th)
                hy += math.sin(th)
                n += 1
    if n == 0:
        sys.exit(f"{traj}: no {team} at step {steps}")
    return hx / n, hy / n


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("models", nargs="+")
    ap.add_argument("--world", default=os.path.join(ROOT, "worlds", "pursuit_open.toml"))
    ap.add_argument("--seeds", type=int, nargs=2, default=[100000, 20], metavar=("FIRST", "COUNT"))
    ap.add_argument("--steps", type=int, default=500)
    ap.add_argument("--team", default="prey")
    ap.add_argument("--controller", default="policy")
    ap.add_argument("--controller-config")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for model in a.models:
            vecs = []
            for s in range(a.seeds[0], a.seeds[0] + a.seeds[1]):
                out = os.path.join(tmp, "sim")
                extra = ["--controller-config", a.controller_config] if a.controller_config else []
                subprocess.run([BIN, "sim", "--world", a.world, "--steps", str(a.steps), "--seed", str(s),
                                "--controller", a.controller, "--model", model, "--out", out] + extra,
                               check=True, stdout=subprocess.DEVNULL)
                vecs.append(final_heading(os.path.join(out, "trajectory.csv"), a.steps, a.team))
            units = [(x / math.hypot(x, y), y / math.hypot(x, y)) for x, y in vecs]
            cx = sum(u[0] for u in units) / len(units)
            cy = sum(u[1] for u in units) / len(units)
            print(json.dumps({
                "model": model,
                "controller": a.controller,
                "seeds": a.seeds,
                "polarisation": sum(math.hypot(x, y) for x, y in vecs) / len(vecs),
                "consistency": math.hypot(cx, cy),
                "mean_direction_deg": math.degrees(math.atan2(cy, cx)),
                "headings_deg": [round(math.degrees(math.atan2(y, x))) for x, y in vecs],
            }), flush=True)


if __name__ == "__main__":
    main()
