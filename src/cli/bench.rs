//! `swarmlens bench`: throughput figures ([`crate::bench`]), one JSON line per measurement.

use crate::bench::shap::{write_reference, ReferenceSpec};
use crate::bench::{root, BenchOptions, Measurement};
use crate::error::{Error, Result};
use clap::{Args, ValueEnum};
use std::path::PathBuf;

/// Arguments of `swarmlens bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// World files (default: every shipped world in `worlds/`).
    #[arg(long)]
    pub world: Vec<PathBuf>,
    /// Override a setting of every world measured, `KEY=VALUE` (repeatable, as `swarmlens sim --set`;
    /// e.g. `dynamics.filter.shield.range=1.01` to time the safety shield).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Steps per environment.
    #[arg(long, default_value_t = 2000)]
    pub steps: u64,
    /// What to measure.
    #[arg(long, value_enum, default_value = "sim")]
    pub what: What,
    /// Threads for the batched measurement (default: every core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Environments per thread in the batched measurement.
    #[arg(long, default_value_t = 4)]
    pub envs_per_thread: usize,
    /// Run the measurement this many times in one process, one line per run (for A/B comparisons).
    #[arg(long, default_value_t = 1)]
    pub repeat: usize,
    /// SHAP: the stored reference to measure against (default: `tests/data/shap_reference`).
    #[arg(long)]
    pub reference: Option<PathBuf>,
    /// SHAP: instead of measuring, record new rows with the shipped pursuit model and write a new
    /// reference into this directory (once per model; minutes).
    #[arg(long)]
    pub write_reference: Option<PathBuf>,
    /// SHAP with `--write-reference`: antithetic permutation pairs per background row and explained row.
    #[arg(long, default_value_t = 500)]
    pub reference_pairs: usize,
    /// SHAP with `--write-reference`: explained rows.
    #[arg(long, default_value_t = 32)]
    pub reference_rows: usize,
}

/// The measurements of `--what`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum What {
    /// The bare simulation (random actions, no observations): agent-steps per second, one environment on
    /// one thread and a batch on every core.
    Sim,
    /// The same with every team's observations and rewards.
    Env,
    /// The bare Rapier world of the same worlds (same bodies, walls and integration parameters, random
    /// forces, nothing else): the engine's own agent-steps per second and ms per step. `sim` and `env`
    /// measure it too and print their ratio to it.
    Rapier,
    /// Rollouts and gradient updates per second of every shipped training config.
    Train,
    /// A 200 x 200 Agent Response Map of an actor's action channel.
    Arm,
    /// A 200 x 200 Agent Response Map of the critic.
    CriticArm,
    /// Each controller's cost per agent-step next to the physics.
    Controllers,
    /// The SHAP explainers' speed and error against the stored reference.
    Shap,
}

impl What {
    /// The library's measurement.
    pub fn measurement(self) -> Measurement {
        match self {
            What::Sim => Measurement::Sim,
            What::Env => Measurement::Env,
            What::Rapier => Measurement::Rapier,
            What::Train => Measurement::Train,
            What::Arm => Measurement::Arm,
            What::CriticArm => Measurement::CriticArm,
            What::Controllers => Measurement::Controllers,
            What::Shap => Measurement::Shap,
        }
    }
}

/// Run `swarmlens bench`.
pub fn run(a: &BenchArgs) -> Result<()> {
    for (flag, v) in [
        ("--steps", a.steps as usize),
        ("--threads", a.threads.unwrap_or(1)),
        ("--envs-per-thread", a.envs_per_thread),
        ("--repeat", a.repeat),
    ] {
        if v == 0 {
            return Err(Error::flag(flag, "must be > 0"));
        }
    }
    let what = a.what.measurement();
    if let (Measurement::Shap, Some(dir)) = (what, &a.write_reference) {
        crate::io::probe_dir("--write-reference", dir)?;
        let spec = ReferenceSpec {
            pairs: a.reference_pairs,
            rows: a.reference_rows,
            ..ReferenceSpec::default()
        };
        println!("{}", write_reference(&root("models"), &spec, dir)?);
        return Ok(());
    }
    let mut opts = BenchOptions::new(what);
    opts.worlds = a.world.clone();
    opts.set = a.set.clone();
    opts.steps = a.steps;
    opts.threads = a.threads.unwrap_or(opts.threads);
    opts.envs_per_thread = a.envs_per_thread;
    opts.reference = a.reference.clone();
    // one run at a time, so that the bar counts the records as they come
    opts.repeat = 1;
    let bar = crate::io::progress(a.repeat as u64, "runs");
    let mut records = 0usize;
    for _ in 0..a.repeat {
        crate::bench::run(&opts, &mut |line| {
            records += 1;
            bar.set_message(format!(
                "{records} measurements, the last {} {}",
                line["what"].as_str().unwrap_or(""),
                line["world"].as_str().unwrap_or("")
            ));
            bar.suspend(|| println!("{line}"));
        })?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(())
}
