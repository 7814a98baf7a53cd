//! Pseudo-realities: a model evaluated in its world and in worlds perturbed the ways reality differs
//! from a simulation (sensor noise and bias, unseen neighbours, mass, drag, the step, actuator delay,
//! gain and lag: [`crate::dynamics::perturb`]), and the drop of every metric, the reality gap of Ligot &
//! Birattari (2020, Swarm Intelligence 14).
//!
//! `samples` worlds are drawn, each key's value uniform in its `[LO, HI]` from a generator seeded by the
//! seed. The nominal world and every perturbed one run the same episodes (the episode runner,
//! [`super::run_episodes_in`], with the same episode seeds `seed + k`), so the runs are paired. A
//! metric's value in a world is the mean over the episodes of its final value; its drop in a perturbed
//! world is `(nominal - perturbed) / |nominal|` (positive: the metric fell; for a metric where lower is
//! better, such as contacts, a negative drop is the worse one, and `better` says which way is good where
//! the task says so). Where the nominal value is 0 the drop is 0 if the perturbed value is 0 too, else
//! undefined (`null`). The mean drop over the samples comes with its 95% t-interval
//! ([`crate::stats::mean_ci`]).
//!
//! Single-axis sweeps: each key alone at `sweep_points` evenly spaced values from LO to HI (a delay
//! rounded to whole steps, as it is applied), the other
//! keys at their nominal values, each point's drop with the 95% interval over the paired episodes of
//! `(nominal_k - perturbed_k) / |nominal|`.

use super::{run_episodes_in, EvalOptions, Rollouts};
use crate::dynamics::perturb::{self, Key, PerturbRange};
use crate::error::{Error, Result};
use crate::plot::{Figure, LinePlot, Series};
use crate::policy::model::Model;
use crate::stats::mean_ci;
use crate::world::World;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;

/// What `swarmlens robustness` runs.
#[derive(Debug, Clone)]
pub struct RobustnessOptions {
    /// The evaluation of every world: episodes, seed of the first, steps, controllers (its world file,
    /// overrides and model path are not read: the world and the model are given).
    pub eval: EvalOptions,
    /// The keys and their ranges.
    pub perturb: Vec<PerturbRange>,
    /// Perturbed worlds drawn (at least 2 for an interval).
    pub samples: usize,
    /// Values per single-axis sweep (0: no sweeps; otherwise at least 2).
    pub sweep_points: usize,
}

/// A mean with its 95% interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// The mean (`null` where there is no defined value).
    pub mean: Option<f64>,
    /// The interval's lower end.
    pub lo: Option<f64>,
    /// Its upper end.
    pub hi: Option<f64>,
}

impl Interval {
    fn of(values: &[f64]) -> Interval {
        let (m, lo, hi) = mean_ci(values);
        let f = |x: f64| x.is_finite().then_some(x);
        Interval {
            mean: f(m),
            lo: f(lo),
            hi: f(hi),
        }
    }
}

/// One metric's summary over the samples.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetricGap {
    /// The metric.
    pub metric: String,
    /// Which way it is better (`higher`, `lower`), where the task says so.
    pub better: Option<&'static str>,
    /// Its value in the nominal world.
    pub nominal: f64,
    /// The mean drop over the samples with its 95% interval (samples with an undefined drop left out).
    pub drop: Interval,
    /// Samples whose drop is defined.
    pub defined: usize,
}

/// One metric in one perturbed world.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SampleMetric {
    /// Its value.
    pub value: f64,
    /// `(nominal - value) / |nominal|` (`null` where undefined).
    pub drop: Option<f64>,
}

/// One perturbed world.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sample {
    /// The values drawn, by key.
    pub values: BTreeMap<&'static str, f64>,
    /// Every metric, by name.
    pub metrics: BTreeMap<String, SampleMetric>,
}

/// One metric along a sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepMetric {
    /// The metric.
    pub metric: String,
    /// Its value at every point.
    pub value: Vec<f64>,
    /// The drop at every point with the 95% interval over the paired episodes.
    pub drop: Vec<Interval>,
}

/// One key alone at evenly spaced values, the others nominal.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sweep {
    /// The key.
    pub key: &'static str,
    /// Its unit.
    pub unit: &'static str,
    /// The values, LO to HI.
    pub values: Vec<f64>,
    /// Every metric along them.
    pub metrics: Vec<SweepMetric>,
}

/// The content of `robustness.json`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Robustness {
    /// The world file the nominal world was read from.
    pub world: String,
    /// The perturbations, `KEY=LO:HI`.
    pub perturb: Vec<String>,
    /// Each key's value in the nominal world.
    pub nominal_values: BTreeMap<&'static str, f64>,
    /// Episodes per world.
    pub episodes: u64,
    /// The seed of the perturbations' generator and of the first episode.
    pub seed: u64,
    /// Steps per episode.
    pub steps: u64,
    /// The controllers.
    pub controller: String,
    /// How a drop is computed.
    pub drop_formula: &'static str,
    /// Every metric's summary over the samples.
    pub metrics: Vec<MetricGap>,
    /// Every perturbed world.
    pub samples: Vec<Sample>,
    /// The single-axis sweeps.
    pub sweeps: Vec<Sweep>,
}

/// Every metric's final value in every episode: `[metric][episode]`.
fn finals(r: &Rollouts) -> Vec<Vec<f64>> {
    let last = r.rows() - 1;
    (0..r.metrics.len())
        .map(|m| r.curves.iter().map(|e| e[last][m]).collect())
        .collect()
}

/// The mean of the finite values.
fn mean(v: &[f64]) -> f64 {
    mean_ci(v).0
}

/// `(nominal - value) / |nominal|`; 0 where both are 0, `None` where only the nominal is.
pub fn drop(nominal: f64, value: f64) -> Option<f64> {
    if !(nominal.is_finite() && value.is_finite()) {
        return None;
    }
    if nominal == 0.0 {
        return (value == 0.0).then_some(0.0);
    }
    Some((nominal - value) / nominal.abs())
}

/// Run the robustness study of `model` in `world` (the nominal world, deploy filters and overrides
/// applied): the nominal run, `o.samples` perturbed worlds and the sweeps, with a progress bar on stderr.
pub fn robustness(world: &World, model: &Model, o: &RobustnessOptions) -> Result<Robustness> {
    if o.perturb.is_empty() {
        return Err(Error::flag("--perturb", "give at least one KEY=LO:HI"));
    }
    if let Some(r) = o
        .perturb
        .iter()
        .find(|r| o.perturb.iter().filter(|q| q.key == r.key).count() > 1)
    {
        return Err(Error::flag(
            "--perturb",
            format!("{} is given more than once", r.key.name()),
        ));
    }
    for r in &o.perturb {
        r.check()
            .map_err(|m| Error::flag("--perturb", format!("{}: {m}", r.label())))?;
    }
    if o.samples < 2 {
        return Err(Error::flag("--samples", "needs at least 2 for an interval"));
    }
    if o.sweep_points == 1 {
        return Err(Error::flag(
            "--sweep-points",
            "needs 0 (no sweeps) or at least 2",
        ));
    }
    // every world built before any episode runs: one that cannot run refuses the whole study at once
    let mut rng = ChaCha8Rng::seed_from_u64(o.eval.seed);
    rng.set_stream(9);
    let drawn: Vec<Vec<(Key, f64)>> = (0..o.samples)
        .map(|_| perturb::draw(&o.perturb, &mut rng))
        .collect();
    let flag = |e: Error| match e {
        e @ Error::Flag { .. } => e,
        e => Error::flag("--perturb", e.to_string()),
    };
    let sample_worlds = drawn
        .iter()
        .map(|v| perturb::apply(world, v))
        .collect::<Result<Vec<_>>>()
        .map_err(flag)?;
    let sweep_values: Vec<Vec<f64>> = o
        .perturb
        .iter()
        .map(|r| {
            let [lo, hi] = r.range;
            let n = o.sweep_points;
            (0..n)
                .map(|i| {
                    r.key
                        .quantise(lo + (hi - lo) * i as f64 / (n - 1).max(1) as f64)
                })
                .collect()
        })
        .collect();
    let mut sweep_worlds = Vec::new();
    for (r, values) in o.perturb.iter().zip(&sweep_values) {
        let ws = values
            .iter()
            .map(|&v| perturb::apply(world, &[(r.key, v)]))
            .collect::<Result<Vec<_>>>()
            .map_err(flag)?;
        sweep_worlds.push(ws);
    }
    let runs = 1 + o.samples + o.perturb.len() * o.sweep_points;
    let bar = crate::io::progress(runs as u64, "worlds");
    let run = |w: &World| -> Result<Rollouts> {
        let r = run_episodes_in(w, Some(model), &o.eval);
        bar.inc(1);
        r
    };
    let nominal_run = run(world)?;
    let metrics = nominal_run.metrics.clone();
    let steps = (nominal_run.rows() - 1) as u64;
    let nominal_finals = finals(&nominal_run);
    let nominal: Vec<f64> = nominal_finals.iter().map(|v| mean(v)).collect();
    let mut samples = Vec::new();
    for (values, w) in drawn.iter().zip(&sample_worlds) {
        let f = finals(&run(w)?);
        samples.push(Sample {
            values: values.iter().map(|&(k, v)| (k.name(), v)).collect(),
            metrics: metrics
                .iter()
                .enumerate()
                .map(|(m, name)| {
                    let value = mean(&f[m]);
                    (
                        name.clone(),
                        SampleMetric {
                            value,
                            drop: drop(nominal[m], value),
                        },
                    )
                })
                .collect(),
        });
    }
    let mut sweeps = Vec::new();
    for ((r, values), ws) in o.perturb.iter().zip(&sweep_values).zip(&sweep_worlds) {
        let mut per: Vec<SweepMetric> = metrics
            .iter()
            .map(|m| SweepMetric {
                metric: m.clone(),
                value: Vec::new(),
                drop: Vec::new(),
            })
            .collect();
        for w in ws {
            let f = finals(&run(w)?);
            for (m, s) in per.iter_mut().enumerate() {
                s.value.push(mean(&f[m]));
                let paired: Vec<f64> = nominal_finals[m]
                    .iter()
                    .zip(&f[m])
                    .filter_map(|(&a, &b)| {
                        if nominal[m] == 0.0 {
                            drop(a, b)
                        } else {
                            (a.is_finite() && b.is_finite()).then(|| (a - b) / nominal[m].abs())
                        }
                    })
                    .collect();
                s.drop.push(Interval::of(&paired));
            }
        }
        sweeps.push(Sweep {
            key: r.key.name(),
            unit: r.key.unit(),
            values: values.clone(),
            metrics: per,
        });
    }
    bar.finish_and_clear();
    let gaps = metrics
        .iter()
        .enumerate()
        .map(|(m, name)| {
            let drops: Vec<f64> = samples
                .iter()
                .filter_map(|s| s.metrics[name].drop)
                .collect();
            MetricGap {
                metric: name.clone(),
                better: crate::task::metric_better(name),
                nominal: nominal[m],
                drop: Interval::of(&drops),
                defined: drops.len(),
            }
        })
        .collect();
    Ok(Robustness {
        world: crate::io::card_path(&world.file),
        perturb: o.perturb.iter().map(|r| r.label()).collect(),
        nominal_values: o
            .perturb
            .iter()
            .map(|r| (r.key.name(), r.key.nominal(world)))
            .collect(),
        episodes: o.eval.episodes,
        seed: o.eval.seed,
        steps,
        controller: o.eval.controller.clone(),
        drop_formula:
            "(nominal - perturbed) / |nominal|, of the mean over the episodes of the final value",
        metrics: gaps,
        samples,
        sweeps,
    })
}

/// `x` for a CSV cell: empty where undefined.
fn cell(x: Option<f64>) -> String {
    x.map(|v| format!("{v:.6}")).unwrap_or_default()
}

impl Robustness {
    /// `sweep_KEY.csv` of one sweep: `value,METRIC,METRIC_drop,METRIC_drop_lo,METRIC_drop_hi...`.
    pub fn sweep_csv(s: &Sweep) -> String {
        let mut out = String::from("value");
        for m in &s.metrics {
            let n = &m.metric;
            let _ = write!(out, ",{n},{n}_drop,{n}_drop_lo,{n}_drop_hi");
        }
        out.push('\n');
        for (i, v) in s.values.iter().enumerate() {
            let _ = write!(out, "{v}");
            for m in &s.metrics {
                let d = m.drop[i];
                let _ = write!(
                    out,
                    ",{:.6},{},{},{}",
                    m.value[i],
                    cell(d.mean),
                    cell(d.lo),
                    cell(d.hi)
                );
            }
            out.push('\n');
        }
        out
    }

    /// `samples.csv`: one row per perturbed world, the values drawn and every metric's drop.
    pub fn samples_csv(&self) -> String {
        let keys: Vec<&'static str> = self
            .samples
            .first()
            .map(|s| s.values.keys().copied().collect())
            .unwrap_or_default();
        let mut out = String::from("sample");
        for k in &keys {
            let _ = write!(out, ",{k}");
        }
        for m in &self.metrics {
            let _ = write!(out, ",{0},{0}_drop", m.metric);
        }
        out.push('\n');
        for (i, s) in self.samples.iter().enumerate() {
            let _ = write!(out, "{i}");
            for k in &keys {
                let _ = write!(out, ",{}", s.values[k]);
            }
            for m in &self.metrics {
                let x = s.metrics[&m.metric];
                let _ = write!(out, ",{:.6},{}", x.value, cell(x.drop));
            }
            out.push('\n');
        }
        out
    }

    /// One figure per sweep, `sweep_KEY.png`: every metric's drop against the key's value, with its 95%
    /// band over the paired episodes.
    pub fn figures(&self) -> Vec<(String, Figure)> {
        self.sweeps
            .iter()
            .map(|s| {
                let mut plot = LinePlot::new(
                    format!(
                        "{} alone, the other keys nominal ({} episodes per point, 95% bands)",
                        s.key, self.episodes
                    ),
                    format!("{} ({})", s.key, s.unit),
                    "drop: (nominal - perturbed) / |nominal|",
                );
                for m in &s.metrics {
                    let nan = |x: Option<f64>| x.unwrap_or(f64::NAN);
                    plot.push(
                        Series::new(
                            m.metric.clone(),
                            s.values.clone(),
                            m.drop.iter().map(|d| nan(d.mean)).collect(),
                        )
                        .with_band(
                            m.drop.iter().map(|d| nan(d.lo)).collect(),
                            m.drop.iter().map(|d| nan(d.hi)).collect(),
                        ),
                    );
                }
                (format!("sweep_{}.png", s.key), Figure::Lines(plot))
            })
            .collect()
    }
}
