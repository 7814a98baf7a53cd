//! Tuning of the predator-avoidance term ([`crate::baseline::Flee`]): the same grid and the same objective for every
//! baseline, so that the comparison with the learned prey is fair.
//!
//! Objective: fewest catches per prey-step, i.e. the number of predator-prey pairs in contact summed over the
//! steps of an episode, divided by (prey x steps), averaged over fixed validation seeds, with the prey team
//! driven by the baseline and the predator team by a given controller (the shipped, trained predators once
//! they exist; `zero` or `random` until then). Search: every `(gain, radius)` of [`FleeGrid`]; ties go to
//! the first in grid order (gains outer, radii inner, both increasing), so the smallest gain wins a tie.
//! The other parameters of the baseline stay as given.
//!
//! The grid grows until every baseline's best point is interior ([`FleeGrid::extend_toward`]): after the
//! grid has been scored, if some baseline's best sits on an open edge of it (the largest gain, the largest
//! radius, or the smallest radius, for a best with a gain above 0), the grid gets one more gain (twice the
//! largest) or radius (one step of the grid's last spacing further out, or half the smallest), and the new
//! points are scored for **every** baseline, so all baselines are always scored on one and the same grid.
//! This repeats at most [`TuneSettings::extend`] times. Gain 0 (no fleeing) is the grid's closed lower end.

use crate::baseline::{Baseline, BaselineConfig, Flee};
use crate::control::Controller;
use crate::error::{Error, Result};
use crate::task::{Env, Task};
use crate::world::World;
use serde::{Deserialize, Serialize};

/// The grid of flee parameters searched.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FleeGrid {
    /// Gains, increasing (default 0, 0.5, 1, 2, 4, 8, 16, 32).
    pub gains: Vec<f64>,
    /// Radii in m, increasing (default 0.25 to 1.5 in steps of 0.25; 1.5 m reaches every point of the 2 m
    /// torus, whose largest minimum-image distance is sqrt(2) m).
    pub radii: Vec<f64>,
}

impl Default for FleeGrid {
    fn default() -> Self {
        FleeGrid {
            gains: vec![0.0, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0],
            radii: vec![0.25, 0.5, 0.75, 1.0, 1.25, 1.5],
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

    /// Check the grid: non-empty, finite, gains `>= 0` and radii `> 0`, both strictly increasing.
    pub fn validate(&self) -> Result<()> {
        for (name, values) in [("gains", &self.gains), ("radii", &self.radii)] {
            Self::check_list(name, values)
                .map_err(|m| Error::Invalid(format!("flee grid: {name}: {m}")))?;
        }
        Ok(())
    }

    /// Why the list `name` (`gains` or `radii`) cannot be a grid axis, if it cannot: empty, not finite,
    /// below its bound (gains `>= 0`, radii `> 0`) or not strictly increasing.
    pub fn check_list(name: &str, values: &[f64]) -> std::result::Result<(), String> {
        let (min_allowed, op) = if name == "gains" {
            (true, ">=")
        } else {
            (false, ">")
        };
        if values.is_empty() {
            return Err("needs at least one value".into());
        }
        if let Some(v) = values
            .iter()
            .find(|&&v| !v.is_finite() || v < 0.0 || (v == 0.0 && !min_allowed))
        {
            return Err(format!("must be finite and {op} 0, got {v}"));
        }
        if values.windows(2).any(|w| w[0] >= w[1]) {
            return Err(format!("{values:?} is not increasing"));
        }
        Ok(())
    }

    /// Whether `best` lies on an open edge of the grid: a gain above 0 with the largest gain, the largest
    /// radius or the smallest radius. A best with gain 0 (no fleeing, where the radius does not matter) is
    /// never on an open edge: gain 0 is the grid's closed lower end.
    pub fn on_edge(&self, best: Flee) -> bool {
        self.edges(best) != (false, false, false)
    }

    /// `(largest gain, largest radius, smallest radius)`: which open edges `best` lies on.
    fn edges(&self, best: Flee) -> (bool, bool, bool) {
        if best.gain <= 0.0 {
            return (false, false, false);
        }
        let (g_max, r_max, r_min) = (
            self.gains[self.gains.len() - 1],
            self.radii[self.radii.len() - 1],
            self.radii[0],
        );
        (
            best.gain == g_max,
            best.radius == r_max,
            best.radius == r_min,
        )
    }

    /// Grow the grid by one step past every open edge that `best` lies on (see the module docs): a gain of
    /// twice the largest (1 when the largest is 0), a radius of the largest plus the last spacing (the
    /// largest again when there is one radius), or half the smallest radius. Returns whether it grew.
    pub fn extend_toward(&mut self, best: Flee) -> bool {
        let (g, r_hi, r_lo) = self.edges(best);
        if g {
            let last = self.gains[self.gains.len() - 1];
            self.gains.push(if last > 0.0 { 2.0 * last } else { 1.0 });
        }
        if r_hi {
            let n = self.radii.len();
            let step = if n > 1 {
                self.radii[n - 1] - self.radii[n - 2]
            } else {
                self.radii[0]
            };
            self.radii.push(self.radii[n - 1] + step);
        }
        if r_lo {
            self.radii.insert(0, 0.5 * self.radii[0]);
        }
        g || r_hi || r_lo
    }
}

/// What the search evaluates on.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuneSettings {
    /// The starting grid.
    pub grid: FleeGrid,
    /// Validation seeds (default 10001 to 10005, apart from any training seed).
    pub seeds: Vec<u64>,
    /// Steps per episode (default 500, the pursuit worlds' episode).
    pub steps: u64,
    /// At most this many extensions of the grid toward a best point on its edge (default 4; 0: the grid as
    /// given).
    pub extend: usize,
}

impl Default for TuneSettings {
    fn default() -> Self {
        TuneSettings {
            grid: FleeGrid::default(),
            seeds: (10_001..=10_005).collect(),
            steps: 500,
            extend: 4,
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
    /// Whether the best point is interior to the final grid (not on an open edge, [`FleeGrid::on_edge`]).
    pub interior: bool,
    /// Every grid point's score, in the final grid's order.
    pub scores: Vec<FleeScore>,
}

/// The whole search: the final grid (the same for every baseline), its cost and every baseline's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuneReport {
    /// The grid every baseline was scored on, after the extensions.
    pub grid: FleeGrid,
    /// The validation seeds.
    pub seeds: Vec<u64>,
    /// Steps per episode.
    pub steps: u64,
    /// How many times the grid was extended.
    pub extensions: usize,
    /// Episodes run (grid points x seeds x baselines).
    pub episodes: usize,
    /// Wall-clock seconds of the search.
    pub seconds: f64,
    /// One result per baseline tuned.
    pub results: Vec<TuneResult>,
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

/// Tune the flee term of baseline `b` alone (its other parameters from `base`) on `s` against `predators`
/// (its grid extended toward this baseline's best only; [`tune_all`] is the comparison on one grid).
pub fn tune_flee(
    world: &World,
    base: &BaselineConfig,
    b: Baseline,
    predators: &PredatorFactory,
    s: &TuneSettings,
) -> Result<TuneResult> {
    let (_, mut report) = tune(world, base, &[b], predators, s)?;
    Ok(report.results.remove(0))
}

/// Tune every baseline on the same grid (extended for all of them together), seeds and predators; the
/// config with every flee term set to its best, and the report.
pub fn tune_all(
    world: &World,
    base: &BaselineConfig,
    predators: &PredatorFactory,
    s: &TuneSettings,
) -> Result<(BaselineConfig, TuneReport)> {
    tune(world, base, &Baseline::ALL, predators, s)
}

/// Tune the flee terms of `baselines` (the other parameters from `base`) on one grid: score every point of
/// `s.grid` for every baseline, extend the grid while some baseline's best is on its edge (at most
/// `s.extend` times, scoring the new points for every baseline), and pick each baseline's best. Episodes run
/// in parallel on the current rayon pool; the result does not depend on the thread count.
pub fn tune(
    world: &World,
    base: &BaselineConfig,
    baselines: &[Baseline],
    predators: &PredatorFactory,
    s: &TuneSettings,
) -> Result<(BaselineConfig, TuneReport)> {
    use rayon::prelude::*;
    use std::collections::HashMap;
    let t0 = std::time::Instant::now();
    pursuit_teams(world)?;
    s.grid.validate()?;
    if s.seeds.is_empty() || baselines.is_empty() {
        return Err(Error::Invalid(
            "flee tuning needs at least one seed and one baseline".into(),
        ));
    }
    let key = |b: usize, f: Flee| (b, f.gain.to_bits(), f.radius.to_bits());
    let mut scored: HashMap<(usize, u64, u64), f64> = HashMap::new();
    let mut grid = s.grid.clone();
    let mut extensions = 0;
    let mut episodes = 0;
    loop {
        // the points of the grid not yet scored, for every baseline
        let todo: Vec<(usize, Flee)> = (0..baselines.len())
            .flat_map(|bi| grid.points().into_iter().map(move |f| (bi, f)))
            .filter(|&(bi, f)| !scored.contains_key(&key(bi, f)))
            .collect();
        let jobs: Vec<(usize, u64)> = (0..todo.len())
            .flat_map(|k| s.seeds.iter().map(move |&seed| (k, seed)))
            .collect();
        let vals: Vec<f64> = jobs
            .par_iter()
            .map(|&(k, seed)| {
                let (bi, flee) = todo[k];
                let mut cfg = base.clone();
                cfg.set_flee(baselines[bi], flee);
                episode_catches(world, &cfg, baselines[bi], predators, seed, s.steps)
            })
            .collect::<Result<_>>()?;
        episodes += jobs.len();
        for (&(bi, f), v) in todo.iter().zip(vals.chunks(s.seeds.len())) {
            scored.insert(key(bi, f), v.iter().sum::<f64>() / v.len() as f64);
        }
        let bests: Vec<FleeScore> = (0..baselines.len())
            .map(|bi| best_of(&grid, |f| scored[&key(bi, f)]))
            .collect();
        if extensions >= s.extend || !bests.iter().any(|b| grid.on_edge(b.flee)) {
            break;
        }
        let mut grown = false;
        for b in &bests {
            // every edge any baseline's best is on, each extended once per round
            let mut g = grid.clone();
            if g.extend_toward(b.flee) {
                for x in g.gains {
                    if !grid.gains.contains(&x) {
                        grid.gains.push(x);
                    }
                }
                for x in g.radii {
                    if !grid.radii.contains(&x) {
                        grid.radii.push(x);
                    }
                }
                grown = true;
            }
        }
        grid.gains.sort_by(f64::total_cmp);
        grid.radii.sort_by(f64::total_cmp);
        if !grown {
            break;
        }
        extensions += 1;
        eprintln!(
            "flee tuning: grid extended to gains {:?} x radii {:?} ({} episodes so far, {:.0} s)",
            grid.gains,
            grid.radii,
            episodes,
            t0.elapsed().as_secs_f64()
        );
    }
    let mut cfg = base.clone();
    let mut results = Vec::new();
    for (bi, &b) in baselines.iter().enumerate() {
        let scores: Vec<FleeScore> = grid
            .points()
            .into_iter()
            .map(|flee| FleeScore {
                flee,
                catches_per_prey_step: scored[&key(bi, flee)],
            })
            .collect();
        let best = best_of(&grid, |f| scored[&key(bi, f)]);
        cfg.set_flee(b, best.flee);
        results.push(TuneResult {
            baseline: b,
            best: best.flee,
            best_score: best.catches_per_prey_step,
            interior: !grid.on_edge(best.flee),
            scores,
        });
    }
    Ok((
        cfg,
        TuneReport {
            grid,
            seeds: s.seeds.clone(),
            steps: s.steps,
            extensions,
            episodes,
            seconds: t0.elapsed().as_secs_f64(),
            results,
        },
    ))
}

/// The grid point with the lowest score, the first in grid order on a tie.
fn best_of(grid: &FleeGrid, score: impl Fn(Flee) -> f64) -> FleeScore {
    let mut best: Option<FleeScore> = None;
    for flee in grid.points() {
        let c = score(flee);
        if best.is_none_or(|b| c < b.catches_per_prey_step) {
            best = Some(FleeScore {
                flee,
                catches_per_prey_step: c,
            });
        }
    }
    best.expect("a validated grid has points")
}

/// The comment block at the head of a tuned parameter file: what was tuned against what, on which grid and
/// seeds, and each baseline's best.
pub fn header(report: &TuneReport, model: &str, world: &str) -> String {
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut h = format!(
        "# Baseline parameters with the predator-avoidance term tuned by `swarmlens tune-baselines`\n\
         # against {model} in {world}: fewest catches per prey-step, {} validation seed(s) ({}), {} steps each.\n\
         # Grid (the same for every baseline, after {} extension(s)): gains [{}] x radii [{}] m;\n\
         # {} episodes in {:.0} s.\n",
        report.seeds.len(),
        seed_text(&report.seeds),
        report.steps,
        report.extensions,
        list(&report.grid.gains),
        list(&report.grid.radii),
        report.episodes,
        report.seconds,
    );
    for r in &report.results {
        h.push_str(&format!(
            "# {}: gain {}, radius {} m, {:.6} catches per prey-step ({}).\n",
            r.baseline.name(),
            r.best.gain,
            r.best.radius,
            r.best_score,
            if r.interior {
                "interior"
            } else {
                "ON THE GRID'S EDGE"
            }
        ));
    }
    h
}

/// `10001-10005` for a run of consecutive seeds, else the list.
fn seed_text(seeds: &[u64]) -> String {
    let consecutive = seeds.windows(2).all(|w| w[1] == w[0] + 1);
    match (seeds.first(), seeds.last()) {
        (Some(a), Some(b)) if consecutive && seeds.len() > 2 => format!("{a}-{b}"),
        _ => seeds
            .iter()
            .map(|s| s.to_string())
            .collect::<Vec<_>>()
            .join(", "),
    }
}
