#!/usr/bin/env python3
"""Grid search of the mean-shift assembly rule's gains (`--controller meanshift`), scored on validation seeds.

Every setting of the grid is run with `swarmlens eval` on each world (default: the star and the letter B,
never the left-out hexagon), over `--episodes` episodes from seed `--seed` (default 2000: the validation
seeds; the test seeds start at 1000), 300 steps, with the `--set` overrides (e.g.
`task.shield_range=1.01`). One CSV row per setting: the gains, then per world the final coverage, its 95%
lower bound and the close pairs (reward collisions) per robot-step. The rows are sorted by the summed
coverage (or, with `--score area_coverage`, area coverage) of the settings whose close pairs stay below
`--max-pairs` on every world; each world's area coverage is written too. The best is printed
and, with `--out-config`, written as a `--controller-config` file.

Usage: scripts/tune_meanshift.py --out grid.csv [--set task.shield_range=1.01] [--out-config best.toml]
Environment: SWARMLENS_BIN (default target/release/swarmlens).
"""
import argparse
import concurrent.futures
import csv
import itertools
import json
import os
import subprocess
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.environ.get("SWARMLENS_BIN", os.path.join(ROOT, "target/release/swarmlens"))
KEYS = ["enter", "explore", "avoid", "spacing", "speed", "lloyd", "site", "site_spacing"]


def floats(text):
    return [float(v) for v in text.split(",")]


def run(setting, worlds, args):
    """Evaluate one setting on every world: {world: (coverage, lower bound, pairs)}."""
    with tempfile.TemporaryDirectory() as tmp:
        config = os.path.join(tmp, "meanshift.toml")
        with open(config, "w") as f:
            f.write("[meanshift]\n" + "".join(f"{k} = {v}\n" for k, v in zip(KEYS, setting)))
        out = {}
        for w in worlds:
            cmd = [BIN, "eval", "--controller", "meanshift", "--controller-config", config,
                   "--world", os.path.join(ROOT, w), "--episodes", str(args.episodes),
                   "--seed", str(args.seed), "--steps", "300", "--out", os.path.join(tmp, "eval")]
            for s in args.set:
                cmd += ["--set", s]
            d = json.loads(subprocess.run(cmd, check=True, capture_output=True, text=True).stdout)
            cov = d["final"]["coverage"]
            area = d["final"].get("area_coverage", {"mean": float("nan")})["mean"]
            out[w] = (cov["mean"], cov["lo"], d["derived"]["reward_collisions_per_robot_step"]["mean"], area)
        return out


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--out", required=True, help="CSV of every setting")
    p.add_argument("--out-config", help="write the best setting here as a --controller-config file")
    p.add_argument("--worlds", default="worlds/star_assembly.toml,worlds/letter_b_assembly.toml")
    p.add_argument("--episodes", type=int, default=20)
    p.add_argument("--seed", type=int, default=2000)
    p.add_argument("--set", action="append", default=[], help="KEY=VALUE world override (repeatable)")
    p.add_argument("--max-pairs", type=float, default=0.05)
    p.add_argument("--score", choices=["coverage", "area_coverage"], default="coverage",
                   help="the metric summed over the worlds to rank settings (area_coverage: the covered "
                        "area, which does not depend on where the robots sit on the cell grid)")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--enter", type=floats, default=[1.0, 2.0, 4.0])
    p.add_argument("--explore", type=floats, default=[1.0, 2.0, 4.0, 8.0])
    p.add_argument("--avoid", type=floats, default=[0.0, 2.0, 4.0])
    p.add_argument("--spacing", type=floats, default=[1.0])
    p.add_argument("--speed", type=floats, default=[0.5, 0.75, 1.0])
    p.add_argument("--lloyd", type=floats, default=[0.0], help="gains of the Lloyd term (default 0: off)")
    p.add_argument("--site", type=floats, default=[0.0], help="gains of the lattice-site term (default 0: off)")
    p.add_argument("--site-spacing", type=floats, default=[1.02], help="lattice-site spacings in r_avoid")
    args = p.parse_args()
    worlds = args.worlds.split(",")
    grid = list(itertools.product(args.enter, args.explore, args.avoid, args.spacing, args.speed,
                                 args.lloyd, args.site, args.site_spacing))
    with concurrent.futures.ThreadPoolExecutor(args.jobs) as pool:
        results = list(pool.map(lambda s: run(s, worlds, args), grid))
    rows = []
    for setting, res in zip(grid, results):
        row = dict(zip(KEYS, setting))
        for w in worlds:
            name = os.path.splitext(os.path.basename(w))[0]
            (row[f"{name}_coverage"], row[f"{name}_coverage_lo"], row[f"{name}_pairs"],
             row[f"{name}_area_coverage"]) = res[w]
        row["spaced"] = int(all(res[w][2] < args.max_pairs for w in worlds))
        score = 3 if args.score == "area_coverage" else 0
        row[f"summed_{args.score}"] = sum(res[w][score] for w in worlds)
        rows.append(row)
    rows.sort(key=lambda r: (-r["spaced"], -r[f"summed_{args.score}"]))
    tmp = args.out + ".tmp"
    with open(tmp, "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=list(rows[0]))
        wr.writeheader()
        for r in rows:
            wr.writerow({k: (f"{v:.4f}" if isinstance(v, float) else v) for k, v in r.items()})
    os.replace(tmp, args.out)
    best = rows[0]
    print(json.dumps(best))
    if args.out_config:
        tmp = args.out_config + ".tmp"
        with open(tmp, "w") as f:
            f.write(f"# Mean-shift gains chosen by scripts/tune_meanshift.py: the most summed {args.score} on "
                    f"{', '.join(worlds)}\n# (seeds {args.seed}-{args.seed + args.episodes - 1}, "
                    f"300 steps, set {args.set}) with close pairs < {args.max_pairs} per robot-step on "
                    f"each; grid in {os.path.basename(args.out)}.\n[meanshift]\n")
            f.write("".join(f"{k} = {best[k]}\n" for k in KEYS))
        os.replace(tmp, args.out_config)


if __name__ == "__main__":
    main()
