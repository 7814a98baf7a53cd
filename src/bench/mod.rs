//! Benchmarks: throughput and cost figures of the simulation, the environment, training, the ARM, the
//! controllers and the SHAP explainers, one record per measurement.
//!
//! Each kind of measurement ([`Measurement`], `swarmlens bench --what KIND`) has its file; every
//! measurement yields one JSON object ([`run`] hands them to a callback, the command line prints each as
//! a line), and every object names what was measured (`what`) and the exact input (the world file's
//! SHA-256 as `world_hash`, the model, the config), so figures from different machines or commits can be
//! matched:
//! - [`sim`]: the bare simulation (random actions, no observations), one environment on one thread and a
//!   batch on every core;
//! - [`env`]: the same with every team's observations and rewards;
//! - [`rapier`]: the Rapier world of the same worlds stepped bare, the engine's share of the two above
//!   (whose records carry it as `rapier_agent_steps_per_s` and `ratio_to_rapier`);
//! - [`train`]: rollouts and gradient updates of every shipped training config;
//! - [`arm`]: a 200 x 200 Agent Response Map (`arm`: an actor's channel; `critic-arm`: the critic);
//! - [`controllers`]: each controller's cost per agent-step next to the physics;
//! - [`shap`]: the SHAP explainers' speed and error against a stored reference.
//!
//! [`BenchOptions::repeat`] runs the chosen measurement several times in one process, one record each,
//! for A/B comparisons.

pub mod arm;
pub mod controllers;
pub mod env;
pub mod rapier;
pub mod shap;
pub mod sim;
pub mod train;

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// A kind of measurement (`--what`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Measurement {
    /// The bare simulation ([`sim`]).
    Sim,
    /// The task environment with observations and rewards ([`env`]).
    Env,
    /// The bare Rapier world of the same worlds ([`rapier`]).
    Rapier,
    /// Training throughput of the shipped configs ([`train`]).
    Train,
    /// An actor's ARM ([`arm`]).
    Arm,
    /// The critic's ARM ([`arm`]).
    CriticArm,
    /// The controllers' cost per agent-step ([`controllers`]).
    Controllers,
    /// The SHAP explainers against the stored reference ([`shap`]).
    Shap,
}

impl Measurement {
    /// Every measurement, in the order `--help` lists them.
    pub const ALL: [Measurement; 8] = [
        Measurement::Sim,
        Measurement::Env,
        Measurement::Rapier,
        Measurement::Train,
        Measurement::Arm,
        Measurement::CriticArm,
        Measurement::Controllers,
        Measurement::Shap,
    ];

    /// Its `--what` name (also the `what` of its records).
    pub fn name(self) -> &'static str {
        match self {
            Measurement::Sim => "sim",
            Measurement::Env => "env",
            Measurement::Rapier => "rapier",
            Measurement::Train => "train",
            Measurement::Arm => "arm",
            Measurement::CriticArm => "critic-arm",
            Measurement::Controllers => "controllers",
            Measurement::Shap => "shap",
        }
    }

    /// The measurement called `name`; an error naming `--what` and every known name otherwise.
    pub fn from_name(name: &str) -> Result<Measurement> {
        Measurement::ALL
            .into_iter()
            .find(|m| m.name() == name)
            .ok_or_else(|| {
                let known: Vec<&str> = Measurement::ALL.iter().map(|m| m.name()).collect();
                Error::flag(
                    "--what",
                    format!("unknown measurement {name:?} (known: {})", known.join(", ")),
                )
            })
    }
}

/// What to measure and how: the settings of `swarmlens bench`.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchOptions {
    /// The measurement.
    pub what: Measurement,
    /// World files (`sim`, `env`, `rapier`, `controllers`; empty: the measurement's default worlds).
    pub worlds: Vec<PathBuf>,
    /// `KEY=VALUE` overrides of every world measured ([`crate::world::World::load_with`]).
    pub set: Vec<String>,
    /// Steps per environment (`train`: the most gradient updates timed).
    pub steps: u64,
    /// Threads of the batched `sim`, `env` and `rapier` measurement.
    pub threads: usize,
    /// Environments per thread in the batched `sim`, `env` and `rapier` measurement.
    pub envs_per_thread: usize,
    /// `shap`: the stored reference (default: `tests/data/shap_reference`).
    pub reference: Option<PathBuf>,
    /// Times the measurement runs, one record per run and measured item.
    pub repeat: usize,
}

impl BenchOptions {
    /// Options for `what` with the command line's defaults: the default worlds, 2000 steps, one thread per
    /// core, four environments per thread, one run.
    pub fn new(what: Measurement) -> Self {
        BenchOptions {
            what,
            worlds: Vec::new(),
            set: Vec::new(),
            steps: 2000,
            threads: std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1),
            envs_per_thread: 4,
            reference: None,
            repeat: 1,
        }
    }
}

/// Run the measurement of `opts` `opts.repeat` times, handing every record to `emit` as soon as it is
/// measured.
pub fn run(opts: &BenchOptions, emit: &mut dyn FnMut(serde_json::Value)) -> Result<()> {
    for _ in 0..opts.repeat {
        match opts.what {
            Measurement::Sim | Measurement::Env | Measurement::Rapier => sim::run(opts, emit)?,
            Measurement::Train => train::run(opts.steps, emit)?,
            Measurement::Arm => arm::run(arm::ArmCase::Actor, &opts.set, emit)?,
            Measurement::CriticArm => arm::run(arm::ArmCase::Critic, &opts.set, emit)?,
            Measurement::Controllers => controllers::run(opts, emit)?,
            Measurement::Shap => shap::run(&root("models"), opts.reference.as_deref(), emit)?,
        }
    }
    Ok(())
}

/// A record as a JSON object (keys sorted, as every record is printed).
fn record(row: &impl serde::Serialize) -> Result<serde_json::Value> {
    serde_json::to_value(row).map_err(|e| Error::Invalid(format!("bench record: {e}")))
}

/// The directory the shipped files are read from: the current directory where it has `dir` (`worlds`,
/// `models`), else the source tree.
pub fn root(dir: &str) -> PathBuf {
    if Path::new(dir).is_dir() {
        PathBuf::new()
    } else {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
    }
}

/// The shipped world files (`worlds/*.toml`), from the current directory or the source tree.
pub fn shipped_worlds() -> Result<Vec<PathBuf>> {
    let dir = root("worlds").join("worlds");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| Error::io(&dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    v.sort();
    Ok(v)
}

/// Run `f(index, item)` over `items` split into `threads` chunks on scoped threads; the maximum of the
/// results.
fn par_max<T: Send>(
    items: &mut [T],
    threads: usize,
    f: impl Fn(usize, &mut T) -> Result<f64> + Sync,
) -> Result<f64> {
    let chunk = items.len().div_ceil(threads.max(1)).max(1);
    let f = &f;
    std::thread::scope(|s| {
        let handles: Vec<_> = items
            .chunks_mut(chunk)
            .enumerate()
            .map(|(k, part)| {
                s.spawn(move || -> Result<f64> {
                    let mut m: f64 = 0.0;
                    for (e, item) in part.iter_mut().enumerate() {
                        m = m.max(f(k * chunk + e, item)?);
                    }
                    Ok(m)
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(Error::Invalid("bench thread panicked".into())))
            })
            .try_fold(0.0f64, |m, r| r.map(|w| m.max(w)))
    })
}
