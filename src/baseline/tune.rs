//! Tuning of the predator-avoidance term ([`super::Flee`]): the same grid and the same objective for every
//! baseline, so that the comparison with the learned prey is fair.
//!
//! Objective: fewest catches per prey-step, i.e. the number of predator-prey pairs in contact summed over the
//! steps of an episode, divided by (prey x steps), averaged over fixed validation seeds, with the prey team
//! driven by the baseline and the predator team by a given controller (the shipped, trained predators once
//! they exist; `zero` or `random` until then). Search: every `(gain, radius)` of [`FleeGrid`]; ties go to
//! the first in grid order (gains outer, radii inner, both increasing), so the smallest gain wins a tie.
//! The other parameters of the baseline stay as given.

use super::{Baseline, BaselineConfig, Flee};
use crate::control::Controller;
use crate::error::{Error, Result};
use crate::task::{Env, Task};
use crate::world::World;
use serde::{Deserialize, Serialize};

/// The grid of flee parameters searched.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FleeGrid {
    /// Gains (default 0, 0.5, 1, 2, 4, 8).
    pub gains: Vec<f64>,
    /// Radii in m (default 0.25, 0.5, 0.75, 1.0: up to half the 2 m arena).
    pub radii: Vec<f64>,
}

impl Default for FleeGrid {
    fn default() -> Self {
        FleeGrid {
            gains: vec![0.0, 0.5, 1.0, 2.0, 4.0, 8.0],
            radii: vec![0.25, 0.5, 0.75, 1.0],
        }
    }
}

impl FleeGrid {
    /// Every grid point, gains outer, radii inner.
    pub fn points(&self) -> Vec<Flee> {
        self.gains
            .iter()
            .flat_map(|&gain| self.radii.iter().map(move |&radius| Flee { gain, radius }))
            .collect()
    }
}

/// What the search evaluates on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuneSettings {
    /// The grid.
    pub grid: FleeGrid,
    /// Validation seeds (default 10001 to 10005, apart from any training seed).
    pub seeds: Vec<u64>,
    /// Steps per episode (default 500, the pursuit worlds' episode).
    pub steps: u64,
}

impl Default for TuneSettings {
    fn default() -> Self {
        TuneSettings {
            grid: FleeGrid::default(),
            seeds: (10_001..=10_005).collect(),
            steps: 500,
        }
    }
}

/// The score of one grid point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FleeScore {
    /// The flee parameters.
    pub flee: Flee,
    /// Catches per prey-step, averaged over the seeds.
    pub catches_per_prey_step: f64,
}

/// The result of tuning one baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuneResult {
    /// The baseline.
    pub baseline: Baseline,
    /// The best grid point.
    pub best: Flee,
    /// Its catches per prey-step.
    pub best_score: f64,
    /// Every grid point's score, in grid order.
    pub scores: Vec<FleeScore>,
}

/// Makes the predators' controller for an environment: `(env, predator team, seed)`.
pub type PredatorFactory<'a> = dyn Fn(&Env, usize, u64) -> Result<Box<dyn Controller>> + Sync + 'a;

/// The prey and predator team indices of a pursuit world, or an error naming the world file.
pub fn pursuit_teams(world: &World) -> Result<(usize, usize)> {
    let env = Env::new(world, world.spec.seed)?;
    match env.task() {
        Task::Pursuit(p) => match (p.prey, p.predator) {
            (Some(prey), Some(pred)) => Ok((prey, pred)),
            _ => Err(Error::input(
                &world.file,
                "task",
                "predator_team",
                "flee tuning needs both a prey and a predator team",
            )),
        },
        _ => Err(Error::input(
            &world.file,
            "task",
            "kind",
            "flee tuning needs a pursuit world",
        )),
    }
}

/// Catches (predator-prey pairs in contact) per prey-step of one episode of `steps` from `seed`, the prey
/// driven by baseline `b` with `cfg`, the predators by `predators`.
pub fn episode_catches(
    world: &World,
    cfg: &BaselineConfig,
    b: Baseline,
    predators: &PredatorFactory,
    seed: u64,
    steps: u64,
) -> Result<f64> {
    let (prey, pred) = pursuit_teams(world)?;
    let mut env = Env::new(world, seed)?;
    let teams = env.team_names().len();
    let mut ctls: Vec<Box<dyn Controller>> = Vec::with_capacity(teams);
    for t in 0..teams {
        ctls.push(if t == prey {
            Box::new(cfg.controller(b, t, seed))
        } else {
            predators(&env, t, seed)?
        });
    }
    let mut actions: Vec<Vec<f32>> = vec![Vec::new(); teams];
    let mut catches = 0u64;
    for _ in 0..steps {
        crate::control::act_all(&mut ctls, &mut env, &mut actions)?;
        let refs: Vec<&[f32]> = actions.iter().map(|v| v.as_slice()).collect();
        let info = env.step(&refs)?;
        let at = env.agent_teams();
        catches += info
            .contacts
            .pairs
            .iter()
            .filter(|&&(i, j)| {
                let (a, c) = (at[i as usize], at[j as usize]);
                (a == pred && c == prey) || (a == prey && c == pred)
            })
            .count() as u64;
    }
    let n_prey = env.members(prey).len().max(1) as f64;
    Ok(catches as f64 / (n_prey * steps.max(1) as f64))
}

/// Tune the flee term of baseline `b` (its other parameters from `base`) on `s` against `predators`.
/// Episodes run in parallel; the result does not depend on the thread count.
pub fn tune_flee(
    world: &World,
    base: &BaselineConfig,
    b: Baseline,
    predators: &PredatorFactory,
    s: &TuneSettings,
) -> Result<TuneResult> {
    use rayon::prelude::*;
    pursuit_teams(world)?;
    let points = s.grid.points();
    if points.is_empty() || s.seeds.is_empty() {
        return Err(Error::Invalid(
            "flee tuning needs at least one grid point and one seed".into(),
        ));
    }
    let jobs: Vec<(usize, u64)> = (0..points.len())
        .flat_map(|k| s.seeds.iter().map(move |&seed| (k, seed)))
        .collect();
    let vals: Vec<f64> = jobs
        .par_iter()
        .map(|&(k, seed)| {
            let mut cfg = base.clone();
            cfg.set_flee(b, points[k]);
            episode_catches(world, &cfg, b, predators, seed, s.steps)
        })
        .collect::<Result<_>>()?;
    let scores: Vec<FleeScore> = points
        .iter()
        .zip(vals.chunks(s.seeds.len()))
        .map(|(&flee, v)| FleeScore {
            flee,
            catches_per_prey_step: v.iter().sum::<f64>() / v.len() as f64,
        })
        .collect();
    let mut best = scores[0];
    for sc in &scores[1..] {
        if sc.catches_per_prey_step < best.catches_per_prey_step {
            best = *sc;
        }
    }
    Ok(TuneResult {
        baseline: b,
        best: best.flee,
        best_score: best.catches_per_prey_step,
        scores,
    })
}

/// Tune every baseline on the same grid, seeds and predators; the config with every flee term set to its
/// best, and the results.
pub fn tune_all(
    world: &World,
    base: &BaselineConfig,
    predators: &PredatorFactory,
    s: &TuneSettings,
) -> Result<(BaselineConfig, Vec<TuneResult>)> {
    let mut cfg = base.clone();
    let mut out = Vec::new();
    for b in Baseline::ALL {
        let r = tune_flee(world, base, b, predators, s)?;
        cfg.set_flee(b, r.best);
        out.push(r);
    }
    Ok((cfg, out))
}
