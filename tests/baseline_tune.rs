//! Flee-parameter tuning (one grid, one objective for every baseline) and the controller benchmark.

mod common;

use swarmlens::baseline::{Baseline, BaselineConfig, Flee};
use swarmlens::bench::controllers::bench_controllers;
use swarmlens::cli::study::{parse_list, parse_seeds};
use swarmlens::control::{Controller, Random, Zero};
use swarmlens::study::tune_baselines::{
    episode_catches, header, tune_all, tune_flee, FleeGrid, TuneSettings,
};
use swarmlens::task::Env;
use swarmlens::Result;

fn world() -> swarmlens::world::World {
    common::shipped("pursuit_open.toml")
}

fn small_grid() -> TuneSettings {
    TuneSettings {
        grid: FleeGrid {
            gains: vec![0.0, 4.0],
            radii: vec![0.5],
        },
        seeds: vec![101, 102],
        steps: 150,
        extend: 0,
    }
}

#[test]
fn tuning_runs_against_zero_and_random_predators_on_one_grid() {
    let w = world();
    let base = BaselineConfig::default();
    let zero = |_: &Env, _: usize, _: u64| -> Result<Box<dyn Controller>> { Ok(Box::new(Zero)) };
    let random = |_: &Env, t: usize, seed: u64| -> Result<Box<dyn Controller>> {
        Ok(Box::new(Random::new(seed, t as u64)))
    };
    let s = small_grid();
    let (cfg, report) = tune_all(&w, &base, &zero, &s).unwrap();
    assert_eq!(report.results.len(), 3);
    assert_eq!(report.grid, s.grid, "extend = 0: the grid as given");
    assert_eq!(report.episodes, 2 * 2 * 3);
    for r in &report.results {
        assert_eq!(
            r.scores.len(),
            2,
            "{:?}: one score per grid point",
            r.baseline
        );
        assert!(r
            .scores
            .iter()
            .all(|x| x.catches_per_prey_step.is_finite() && x.catches_per_prey_step >= 0.0));
        let min = r
            .scores
            .iter()
            .map(|x| x.catches_per_prey_step)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(r.best_score, min);
        assert_eq!(cfg.flee(r.baseline), r.best);
    }
    // against random predators, and deterministic: the same scores twice
    let a = tune_flee(&w, &base, Baseline::Couzin, &random, &s).unwrap();
    let b = tune_flee(&w, &base, Baseline::Couzin, &random, &s).unwrap();
    assert_eq!(a, b);
}

#[test]
fn the_grid_extends_past_open_edges_only() {
    let g = FleeGrid {
        gains: vec![0.0, 1.0, 2.0],
        radii: vec![0.5, 1.0],
    };
    let f = |gain, radius| Flee { gain, radius };
    // gain 0: the closed lower end, whatever the radius
    assert!(!g.on_edge(f(0.0, 1.0)) && !g.on_edge(f(0.0, 0.5)));
    // the largest gain, the largest radius, the smallest radius
    assert!(g.on_edge(f(2.0, 0.5)) && g.on_edge(f(1.0, 1.0)) && g.on_edge(f(1.0, 0.5)));
    let wide = FleeGrid {
        gains: vec![0.0, 1.0, 2.0],
        radii: vec![0.5, 1.0, 1.5],
    };
    assert!(!wide.on_edge(f(1.0, 1.0)), "interior");
    let mut e = wide.clone();
    assert!(!e.extend_toward(f(1.0, 1.0)));
    assert_eq!(e, wide);
    // the corner (largest gain, largest radius): one more gain (doubled) and one more radius (+ last step)
    assert!(e.extend_toward(f(2.0, 1.5)));
    assert_eq!(e.gains, [0.0, 1.0, 2.0, 4.0]);
    assert_eq!(e.radii, [0.5, 1.0, 1.5, 2.0]);
    // the smallest radius: half of it in front
    assert!(e.extend_toward(f(1.0, 0.5)));
    assert_eq!(e.radii, [0.25, 0.5, 1.0, 1.5, 2.0]);
    // a grid of gain 0 alone grows to gain 1
    let mut z = FleeGrid {
        gains: vec![0.0],
        radii: vec![0.5],
    };
    assert!(!z.on_edge(f(0.0, 0.5)));
    z.gains = vec![0.5];
    assert!(z.extend_toward(f(0.5, 0.5)));
    assert_eq!(
        (z.gains.clone(), z.radii.clone()),
        (vec![0.5, 1.0], vec![0.25, 0.5, 1.0])
    );
    // bad grids are refused
    for bad in [
        FleeGrid {
            gains: vec![],
            radii: vec![0.5],
        },
        FleeGrid {
            gains: vec![1.0, 0.5],
            radii: vec![0.5],
        },
        FleeGrid {
            gains: vec![-1.0],
            radii: vec![0.5],
        },
        FleeGrid {
            gains: vec![1.0],
            radii: vec![0.0],
        },
    ] {
        assert!(bad.validate().is_err(), "{bad:?}");
    }
    assert!(FleeGrid::default().validate().is_ok());
}

#[test]
fn tuning_extends_one_grid_for_every_baseline_until_the_best_is_interior() {
    let w = world();
    let chaser =
        |_: &Env, _: usize, _: u64| -> Result<Box<dyn Controller>> { Ok(Box::new(common::Chaser)) };
    let base = BaselineConfig::default();
    // one radius: any best with a gain above 0 is on the grid's edge
    let mut s = TuneSettings {
        grid: FleeGrid {
            gains: vec![0.0, 1.0],
            radii: vec![0.5],
        },
        seeds: vec![101],
        steps: 150,
        extend: 0,
    };
    let (_, fixed) = tune_all(&w, &base, &chaser, &s).unwrap();
    assert!(
        fixed.results.iter().any(|r| !r.interior),
        "fleeing helps against chasers, so some best is at gain 1, on the edge: {:?}",
        fixed.results
    );
    s.extend = 3;
    let (cfg, grown) = tune_all(&w, &base, &chaser, &s).unwrap();
    println!(
        "grid after {} extension(s): gains {:?} x radii {:?}, {} episodes, {:.1} s",
        grown.extensions, grown.grid.gains, grown.grid.radii, grown.episodes, grown.seconds
    );
    assert!(grown.extensions >= 1);
    assert!(grown.grid.gains.len() > 2 && grown.grid.radii.len() > 1);
    let points = grown.grid.points();
    // every starting point is still there with the same score; every baseline on the whole final grid
    for (r, r0) in grown.results.iter().zip(&fixed.results) {
        assert_eq!(r.scores.len(), points.len(), "{:?}", r.baseline);
        for (sc, p) in r.scores.iter().zip(&points) {
            assert_eq!(sc.flee, *p);
        }
        for s0 in &r0.scores {
            assert!(r.scores.contains(s0), "{:?}: {s0:?} kept", r.baseline);
        }
        let min = r
            .scores
            .iter()
            .map(|x| x.catches_per_prey_step)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(r.best_score, min);
        assert!(r.best_score <= r0.best_score);
        assert_eq!(cfg.flee(r.baseline), r.best);
        assert_eq!(r.interior, !grown.grid.on_edge(r.best));
        if grown.extensions < s.extend {
            assert!(
                r.interior,
                "{:?}: stopped early but on the edge",
                r.baseline
            );
        }
    }
    // episodes: each point of the final grid once per seed and baseline, nothing scored twice
    assert_eq!(grown.episodes, points.len() * 3);
    let h = header(&grown, "M", "W");
    assert!(
        h.contains("against M in W") && h.lines().all(|l| l.starts_with('#')),
        "{h}"
    );
}

#[test]
fn command_line_lists_and_seeds_parse() {
    assert_eq!(parse_list("gains", "0, 0.5,16").unwrap(), [0.0, 0.5, 16.0]);
    let e = parse_list("radii", "0.5,big").unwrap_err().to_string();
    assert!(e.contains("--radii") && e.contains("big"), "{e}");
    assert_eq!(
        parse_seeds("10001-10003,7").unwrap(),
        [10001, 10002, 10003, 7]
    );
    assert!(parse_seeds("5-3").is_err());
    assert!(parse_seeds("x").is_err());
    assert!(parse_seeds("").is_err());
}

#[test]
fn fleeing_lowers_catches_by_chasing_predators() {
    let w = world();
    let chaser =
        |_: &Env, _: usize, _: u64| -> Result<Box<dyn Controller>> { Ok(Box::new(common::Chaser)) };
    for b in Baseline::ALL {
        let mut none = BaselineConfig::default();
        none.set_flee(
            b,
            Flee {
                gain: 0.0,
                radius: 0.5,
            },
        );
        let mut flee = BaselineConfig::default();
        flee.set_flee(
            b,
            Flee {
                gain: 4.0,
                radius: 0.5,
            },
        );
        let (mut c0, mut c1) = (0.0, 0.0);
        for seed in [201, 202] {
            c0 += episode_catches(&w, &none, b, &chaser, seed, 200).unwrap();
            c1 += episode_catches(&w, &flee, b, &chaser, seed, 200).unwrap();
        }
        println!(
            "{}: catches per prey-step without flee {c0:.5}, with {c1:.5}",
            b.name()
        );
        assert!(c0 > 0.0, "{}: the chasers should catch someone", b.name());
        assert!(c1 < c0, "{}: fleeing should help: {c1} vs {c0}", b.name());
    }
}

#[test]
fn tuning_needs_a_pursuit_world() {
    let w = world().without_team("predator");
    let zero = |_: &Env, _: usize, _: u64| -> Result<Box<dyn Controller>> { Ok(Box::new(Zero)) };
    let e = tune_flee(
        &w,
        &BaselineConfig::default(),
        Baseline::Vicsek,
        &zero,
        &small_grid(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("pursuit_open.toml"), "{e}");
}

#[test]
fn controller_benchmark_reports_every_controller_and_the_physics() {
    let w = world();
    let r = bench_controllers(&w, 60).unwrap();
    let names: Vec<&str> = r.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        ["zero", "random", "vicsek", "reynolds", "couzin", "env.step"]
    );
    for (n, ns) in &r {
        assert!(ns.is_finite() && *ns > 0.0, "{n}: {ns} ns per agent-step");
        println!("{n}: {ns:.0} ns per agent-step");
    }
    // an assembly world measures the assembly rule (with and without the Lloyd term) and the CAPT planner
    // instead of the pursuit baselines
    let star =
        swarmlens::world::World::load(common::root().join("worlds/star_assembly.toml")).unwrap();
    let r = bench_controllers(&star, 20).unwrap();
    let names: Vec<&str> = r.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        [
            "zero",
            "random",
            "meanshift",
            "meanshift+lloyd",
            "capt",
            "d-capt",
            "env.step"
        ]
    );
    for (n, ns) in &r {
        assert!(ns.is_finite() && *ns > 0.0, "{n}: {ns} ns per agent-step");
    }
}

#[test]
fn the_command_tunes_on_a_given_grid_and_writes_a_loadable_file() {
    let dir = common::tempdir();
    let out = dir.path().join("tuned.toml");
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_swarmlens"))
            .current_dir(common::root())
            .args([
                "tune-baselines",
                "--model",
                "models/pursuit_open",
                "--world",
                "worlds/pursuit_open.toml",
                "--out",
            ])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap()
    };
    let o = run(&[
        "--gains",
        "0,8",
        "--radii",
        "1",
        "--seeds",
        "10001",
        "--steps",
        "20",
        "--extend",
        "0",
        "--threads",
        "1",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(report["grid"]["gains"], serde_json::json!([0.0, 8.0]));
    assert_eq!(report["episodes"], 2 * 3);
    assert_eq!(report["results"].as_array().unwrap().len(), 3);
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.starts_with("# Baseline parameters"), "{text}");
    assert!(text.contains("gains [0, 8] x radii [1] m"), "{text}");
    let cfg = BaselineConfig::load(&out).unwrap();
    for (r, b) in report["results"]
        .as_array()
        .unwrap()
        .iter()
        .zip(Baseline::ALL)
    {
        assert_eq!(r["baseline"], b.name());
        assert_eq!(cfg.flee(b).gain, r["best"]["gain"].as_f64().unwrap());
    }
    // bad options: exit code 2, one line naming the option
    let o = run(&["--seeds", "5-3"]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("--seeds") && e.contains("5-3"), "{e}");
    let o = run(&["--radii", "1,0.5"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("radii"));
}
