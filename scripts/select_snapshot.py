#!/usr/bin/env python3
"""Choose the model snapshot of a training run on validation seeds, and copy it out as the model.

Usage: scripts/select_snapshot.py NAME RUN_DIR [--episodes 5] [--seed 2000] [--set KEY=VALUE]... [--probe-state nearest]
       [--install] [--reuse]
(the binary: $SWARMLENS_BIN, default target/release/swarmlens)

NAME is assembly, pursuit_open, pursuit_open_body or pursuit_walled; RUN_DIR is the `--out` of `swarmlens train` with
`snapshot_every` set (RUN_DIR/snapshots/epNNNNN/ plus the final RUN_DIR/model/). Every snapshot is run with
`swarmlens eval` on the validation seeds SEED..SEED+EPISODES-1 -- disjoint from the test seeds 1000-1009 that
scripts/evaluate_models.sh reports, so the selection does not see the test episodes -- and scored by the
issue's behaviour targets for the model:

- assembly: star and letter B (training shapes; the left-out hexagon is never looked at): targets coverage
  >= 0.8 and reward collisions < 0.05 per robot-step on each (issue 4), and the star's critic
  (`swarmlens explain critic`, the first 10 validation seeds, issue 5) with its in-shape mean above the
  out-shape mean at every step and the top-10% cells' distance from the boundary lower at the last step than
  at the first; tie-break: mean coverage.
- pursuit_open (and pursuit_open_body): final polarisation >= 0.7 and nearest-prey distance <= 0.75 of its start with predators;
  polarisation >= 0.7 and nearest-prey distance within 10% of step 50 without; tie-break: the sum of the
  two polarisations.
- pursuit_walled: milling >= 0.4 and wall contacts < 1% of prey-steps, with and without predators (issue
  4), and the confined-arena critic (`swarmlens explain confined --seed S` on each validation seed, issue 5)
  above its at-wall value in >= 90% of prey-steps on average; tie-break: the sum of the two millings.

`--set KEY=VALUE` (repeatable) overrides a setting of every world the snapshots are run in, as `swarmlens
eval --set` does (e.g. `task.shield_range=1.01` for a policy trained under the safety shield).

`--probe-state` is the ghost probes' own state in the critic and confined analyses (`swarmlens explain
--state`). It defaults to `nearest`, the state every committed selection.csv was made with,
although `explain` itself now defaults to `fixed`; pass `--probe-state fixed` to score
snapshots by the figures the docs now show.

The snapshot meeting most targets (on the validation means) wins; ties go to the tie-break. The table of
every snapshot is written to RUN_DIR/selection.csv and the choice to RUN_DIR/selection.json; with
--install the chosen directory is copied over models/NAME (keeping its train.toml, README.md, eval/ and
other files that are not the model's own).
"""
import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.environ.get("SWARMLENS_BIN", os.path.join(ROOT, "target", "release", "swarmlens"))
# `--set KEY=VALUE` arguments for every eval and explain run (main fills it)
SET_ARGS = []
# `--state S` for the explain runs (main fills it)
STATE_ARGS = []


def evaluate(model, world, episodes, seed, extra, tmp):
    out = os.path.join(tmp, "eval")
    cmd = [BIN, "eval", "--model", model, "--world", os.path.join(ROOT, world),
           "--episodes", str(episodes), "--seed", str(seed), "--out", out] + extra + SET_ARGS
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def m(summary, section, key):
    return summary[section][key]["mean"]


def score(name, model, episodes, seed, tmp):
    """(targets met, tie-break, row of figures) for one model directory."""
    if name == "assembly":
        row, met, tie = {}, 0, 0.0
        for w in ("star_assembly", "letter_b_assembly"):
            s = evaluate(model, f"worlds/{w}.toml", episodes, seed, ["--steps", "300"], tmp)
            cov = m(s, "final", "coverage")
            col = m(s, "derived", "reward_collisions_per_robot_step")
            row[f"{w}_coverage"] = cov
            row[f"{w}_reward_collisions"] = col
            met += (cov >= 0.8) + (col < 0.05)
            tie += cov
        # issue 5's critic targets on the star: in-shape mean above out-shape at every step, and the top-10%
        # cells' distance from the boundary falling (first step against last)
        out = os.path.join(tmp, "critic")
        subprocess.run([BIN, "explain", "critic", "--model", model,
                        "--world", os.path.join(ROOT, "worlds/star_assembly.toml"), "--seed", str(seed),
                        "--seeds", str(min(episodes, 10)), "--out", out] + SET_ARGS + STATE_ARGS, check=True,
                       stdout=subprocess.DEVNULL)
        with open(os.path.join(out, "summary.json")) as f:
            c = json.load(f)
        row["critic_in_above_out"] = float(c["in_shape_mean_above_out_shape_at_every_step"])
        row["critic_top10_distance_first"] = c["top10_cells_boundary_distance_first_m"]
        row["critic_top10_distance_last"] = c["top10_cells_boundary_distance_last_m"]
        met += (row["critic_in_above_out"] == 1.0) + (
            row["critic_top10_distance_last"] < row["critic_top10_distance_first"])
        return met, tie, row
    world = f"worlds/{name}.toml"
    full = evaluate(model, world, episodes, seed, [], tmp)
    alone = evaluate(model, world, episodes, seed, ["--without-team", "predator"], tmp)
    if name in ("pursuit_open", "pursuit_open_body"):
        row = {
            "polarisation": m(full, "final", "polarisation"),
            "nnd_final_over_start": m(full, "derived", "nearest_prey_distance_final_over_start"),
            "no_predators_polarisation": m(alone, "final", "polarisation"),
            "no_predators_nnd_final_over_step50":
                m(alone, "derived", "nearest_prey_distance_final_over_step50"),
        }
        met = ((row["polarisation"] >= 0.7) + (row["nnd_final_over_start"] <= 0.75)
               + (row["no_predators_polarisation"] >= 0.7)
               + (abs(row["no_predators_nnd_final_over_step50"] - 1.0) <= 0.1))
        return met, row["polarisation"] + row["no_predators_polarisation"], row
    if name == "pursuit_walled":
        row = {
            "milling": m(full, "mean_over_steps", "milling"),
            "wall_contacts_per_prey_step": m(full, "derived", "wall_contacts_per_prey_step"),
            "no_predators_milling": m(alone, "mean_over_steps", "milling"),
            "no_predators_wall_contacts_per_prey_step":
                m(alone, "derived", "wall_contacts_per_prey_step"),
        }
        fractions = []
        for s in range(seed, seed + episodes):
            out = os.path.join(tmp, "confined")
            subprocess.run([BIN, "explain", "confined", "--model", model, "--world", os.path.join(ROOT, world),
                            "--seed", str(s), "--out", out] + SET_ARGS + STATE_ARGS, check=True,
                           stdout=subprocess.DEVNULL)
            with open(os.path.join(out, "summary.json")) as f:
                fractions.append(json.load(f)["fraction_critic_above_wall_value"])
        row["confined_critic_above_wall"] = sum(fractions) / len(fractions)
        met = ((row["milling"] >= 0.4) + (row["wall_contacts_per_prey_step"] < 0.01)
               + (row["no_predators_milling"] >= 0.4)
               + (row["no_predators_wall_contacts_per_prey_step"] < 0.01)
               + (row["confined_critic_above_wall"] >= 0.9))
        return met, row["milling"] + row["no_predators_milling"], row
    sys.exit(f"unknown model name {name!r}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("name")
    ap.add_argument("run")
    ap.add_argument("--episodes", type=int, default=5)
    ap.add_argument("--seed", type=int, default=2000)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="override a setting of every world the snapshots run in (swarmlens eval --set)")
    ap.add_argument("--probe-state", choices=["fixed", "nearest", "mean"], default="nearest",
                    help="the probes' own state in the explain runs (swarmlens explain --state)")
    ap.add_argument("--install", action="store_true")
    ap.add_argument("--reuse", action="store_true",
                    help="take the figures from an earlier run's RUN_DIR/selection.csv instead of evaluating")
    a = ap.parse_args()
    for kv in a.set:
        SET_ARGS.extend(["--set", kv])
    STATE_ARGS.extend(["--state", a.probe_state])
    snaps = os.path.join(a.run, "snapshots")
    dirs = sorted(os.path.join(snaps, d) for d in os.listdir(snaps)) if os.path.isdir(snaps) else []
    final = os.path.join(a.run, "model")
    if os.path.isdir(final):
        dirs.append(final)
    if not dirs:
        sys.exit(f"{a.run}: no snapshots/ and no model/")
    rows = []
    if a.reuse:
        with open(os.path.join(a.run, "selection.csv")) as f:
            rows = [{k: (v if k == "model" else float(v)) for k, v in r.items()} for r in csv.DictReader(f)]
        dirs = []
    with tempfile.TemporaryDirectory() as tmp:
        for d in dirs:
            met, tie, row = score(a.name, d, a.episodes, a.seed, tmp)
            rows.append({"model": os.path.relpath(d, a.run), "targets_met": met, "tie_break": tie, **row})
            print(json.dumps(rows[-1]), flush=True)
    best = max(rows, key=lambda r: (r["targets_met"], r["tie_break"]))
    keys = list(rows[0].keys())
    with open(os.path.join(a.run, "selection.csv"), "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)
    choice = {"chosen": best["model"], "validation_seeds": [a.seed, a.seed + a.episodes - 1],
              "episodes": a.episodes, "set": a.set, "figures": best}
    with open(os.path.join(a.run, "selection.json"), "w") as f:
        json.dump(choice, f, indent=2)
    print("chosen:", json.dumps(choice))
    if a.install:
        src = os.path.join(a.run, best["model"])
        dst = os.path.join(ROOT, "models", a.name)
        for fname in os.listdir(src):
            shutil.copy2(os.path.join(src, fname), os.path.join(dst, fname))
        shutil.copy2(os.path.join(a.run, "selection.csv"), os.path.join(dst, "selection.csv"))
        shutil.copy2(os.path.join(a.run, "selection.json"), os.path.join(dst, "selection.json"))
        print("installed", src, "->", dst)


if __name__ == "__main__":
    main()
