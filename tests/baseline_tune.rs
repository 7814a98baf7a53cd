//! Flee-parameter tuning (one grid, one objective for every baseline) and the controller benchmark.

mod common;

use swarmlens::baseline::tune::{episode_catches, tune_all, tune_flee, FleeGrid, TuneSettings};
use swarmlens::baseline::{bench_controllers, unicycle_action, Baseline, BaselineConfig, Flee};
use swarmlens::control::{Controller, Random, Zero};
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
    }
}

/// A predator that turns toward its nearest prey at full speed (a stand-in for trained predators).
struct Chaser;

impl Controller for Chaser {
    fn act(&mut self, env: &mut Env, team: usize, out: &mut [f32]) -> Result<()> {
        let sim = env.sim();
        let arena = sim.arena();
        let prey: Vec<usize> = (0..sim.len())
            .filter(|&j| sim.agents()[j].team != team)
            .collect();
        for (k, &i) in env.members(team).iter().enumerate() {
            let p = sim.positions()[i];
            let mut best = ([1.0, 0.0], f64::INFINITY);
            for &j in &prey {
                let d = arena.delta(p, sim.positions()[j]);
                let l = d[0].hypot(d[1]);
                if l < best.1 {
                    best = (d, l);
                }
            }
            let a = unicycle_action(
                &sim.agents()[i].robot,
                sim.headings()[i],
                sim.velocities()[i],
                best.0,
                1.0,
                None,
                sim.physics().dt,
            );
            out[2 * k] = a[0] as f32;
            out[2 * k + 1] = a[1] as f32;
        }
        Ok(())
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
    let (cfg, results) = tune_all(&w, &base, &zero, &s).unwrap();
    assert_eq!(results.len(), 3);
    for r in &results {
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
fn fleeing_lowers_catches_by_chasing_predators() {
    let w = world();
    let chaser =
        |_: &Env, _: usize, _: u64| -> Result<Box<dyn Controller>> { Ok(Box::new(Chaser)) };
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
}
