//! The command-line interface: thin wrappers that parse arguments and call the library.
//!
//! Every command returns a `Result`; `main` prints an error as one line on stderr and exits with code 2.
//! On success [`run`] gives the exit code: 0, except for a testbed check that rejects the run
//! ([`check::REJECT_EXIT`]).

pub mod bench;
pub mod check;
pub mod eval;
pub mod explain;
pub mod export;
pub mod log;
pub mod migrate;
pub mod models;
pub mod robustness;
pub mod sim;
pub mod study;
pub mod sweep;
pub mod sysid;
pub mod train;
pub mod transfer;

use crate::error::{Error, Result};
use crate::robot::RobotSpec;
use crate::task::Env;
use crate::world::World;
use clap::{Parser, Subcommand};
use std::path::PathBuf;

/// swarmlens: simulate, train and explain robot swarms.
#[derive(Debug, Parser)]
#[command(name = "swarmlens", version, about)]
pub struct Cli {
    /// The command to run.
    #[command(subcommand)]
    pub command: Command,
}

impl Cli {
    /// Whether the command trains networks (`train`, `bench --what train`). Their matrix products are
    /// small (batches of 256-512 rows, layers 64-180 wide): split over threads they run slower, about half
    /// the pursuit updates per second on this project's 2-core machine (the README's benchmark table,
    /// `bench --what train` with and without `RAYON_NUM_THREADS=2`). So `main` runs them on one
    /// thread unless `RAYON_NUM_THREADS` says otherwise; the results are the same bit for bit.
    pub fn trains(&self) -> bool {
        match &self.command {
            Command::Train(_) | Command::Sweep(_) => true,
            Command::Bench(a) => a.what == bench::What::Train,
            _ => false,
        }
    }
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Print the spec derived from a URDF file as one JSON object.
    Robot {
        /// The URDF file.
        file: PathBuf,
    },
    /// Print a team's observation layout as JSON: a list of `{index, name, group}`.
    Obs {
        /// The world file.
        #[arg(long)]
        world: PathBuf,
        /// The team (default: the world's first team).
        #[arg(long)]
        team: Option<String>,
    },
    /// Run a world with a controller and write its trajectory.
    Sim(sim::SimArgs),
    /// Train policies with MADDPG from a config file.
    Train(train::TrainArgs),
    /// Evaluate a model (or controllers) over episodes: metrics with 95% intervals.
    Eval(eval::EvalArgs),
    /// The explanation figures, one subcommand each: ARM, SGM, Voronoi boundary distances, critic statistics,
    /// the confined arena, Fig. 5f, SHAP, the causal ablations.
    Explain(Box<explain::ExplainArgs>),
    /// Train and evaluate a grid of training seeds x settings x worlds, one job each, on a local pool (or
    /// job by job for another scheduler: --list, --job, --gather); one table of every metric over the
    /// seeds with 95% intervals.
    Sweep(sweep::SweepArgs),
    /// Studies: ablations, snapshot selection, the baselines' and the mean-shift rule's tuning.
    Study(study::StudyArgs),
    /// The same as `study tune-baselines`: tune the baselines' predator avoidance against a model's
    /// predators.
    TuneBaselines(study::TuneBaselinesArgs),
    /// Draw the learning curve of a training log.
    Curve {
        /// The training log (`DIR/log.csv`).
        #[arg(long)]
        log: PathBuf,
        /// The PNG to write.
        #[arg(long)]
        out: PathBuf,
    },
    /// Measure throughput on world files (one JSON line per measurement).
    Bench(bench::BenchArgs),
    /// Rewrite files of an older spelling (training configs, world files, controller configs, model cards) into the
    /// current one, in place, comments kept.
    Migrate(migrate::MigrateArgs),
    /// List the model directories: purpose, task, default world, deploy filters, headline metrics.
    Models(models::ModelsArgs),
    /// Evaluate a model with its own robots and with swapped ones on the same seeds: every metric's
    /// paired difference with a 95% interval.
    Transfer(transfer::TransferArgs),
    /// Write a model's actors for an onboard controller: the weights, the observation spec (JSON and
    /// Markdown) and a reference controller in Python (numpy only); the deploy filters (the safety
    /// shield) are not part of it. Not `train --export`, which writes a training run's checkpoint as a
    /// model directory.
    Export(export::ExportArgs),
    /// Check a model's runs against a real-robot testbed's rules (e.g. the Robotarium's) before
    /// running it there: counts per rule and seed, and a verdict (exit code 0 for pass or warn, 1 for
    /// reject).
    Check(check::CheckArgs),
    /// Read a trajectory log of real robots (canonical CSV, MRCLAM, OptiTrack Motive CSV, ROS 2 bag in
    /// MCAP): a summary per robot, its issues on stderr, and the canonical CSV with `--out`.
    Log(log::LogArgs),
    /// Replay a log's commands open loop on a simulated robot, from the logged pose at the start of
    /// each window: the position and heading error at each horizon (`replay.json`) and the paths.
    Replay(sysid::ReplayArgs),
    /// Fit the actuator model (delay, gains, angular-rate bias, lag, noise) to logs by minimising the
    /// replay error, the model chosen among candidates on a validation part: `fit.json` (usable as
    /// `replay --params`) and the world-file lines that put it into a world.
    Sysid(sysid::SysidArgs),
    /// Evaluate a model in its world and in perturbed ones (sensor noise, mass, delay, ...): every
    /// metric's drop with a 95% interval, and single-axis sweeps.
    Robustness(robustness::RobustnessArgs),
}

/// The command line's parser: [`Cli`] with negative numbers taken as values by every option that takes
/// one, so that `--steps -5` is refused as a bad value of `--steps` rather than read as an unknown flag.
pub fn command() -> clap::Command {
    fn negative_values(c: clap::Command) -> clap::Command {
        c.mut_args(|a| {
            if a.get_action().takes_values() {
                a.allow_negative_numbers(true)
            } else {
                a
            }
        })
        .mut_subcommands(negative_values)
    }
    negative_values(<Cli as clap::CommandFactory>::command())
}

/// Parse the process's arguments with [`command`]: `Err` is clap's error (help and version included).
pub fn parse() -> std::result::Result<Cli, clap::Error> {
    use clap::FromArgMatches;
    command()
        .try_get_matches()
        .and_then(|m| Cli::from_arg_matches(&m))
}

/// A command-line parse error as one line: clap's message without the usage and the `--help` hint that
/// follow it, its continuation lines (the missing arguments, the possible values, a tip) joined to it.
pub fn parse_error_line(e: &clap::Error) -> String {
    e.render()
        .to_string()
        .lines()
        .take_while(|l| !l.starts_with("Usage:"))
        .map(str::trim)
        .filter(|l| !l.is_empty() && !l.starts_with("For more information"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Run a parsed command line; `Ok` holds the process's exit code.
pub fn run(cli: Cli) -> Result<i32> {
    let done: Result<()> = match cli.command {
        Command::Check(a) => return check::run(&a),
        Command::Robot { file } => {
            let spec = RobotSpec::from_urdf_file(file)?;
            println!("{}", spec.to_json());
            Ok(())
        }
        Command::Obs { world, team } => {
            let w = World::load(&world)?;
            let env = Env::new(&w, w.spec.seed)?;
            let t = match team {
                None => 0,
                Some(name) => w.team_index(&name).ok_or_else(|| {
                    Error::flag(
                        "--team",
                        format!("unknown team {name:?} (teams: {})", w.teams.join(", ")),
                    )
                })?,
            };
            let list: Vec<serde_json::Value> = env
                .obs_layout(t)
                .slots
                .iter()
                .enumerate()
                .map(|(i, s)| serde_json::json!({"index": i, "name": s.name, "group": s.group}))
                .collect();
            println!("{}", serde_json::Value::Array(list));
            Ok(())
        }
        Command::Sim(a) => sim::run(&a),
        Command::Bench(a) => bench::run(&a),
        Command::Migrate(a) => migrate::run(&a),
        Command::Models(a) => models::run(&a),
        Command::Export(a) => export::run(&a),
        Command::Log(a) => log::run(&a),
        Command::Replay(a) => sysid::run_replay(&a),
        Command::Sysid(a) => sysid::run_sysid(&a),
        Command::Eval(a) => eval::run(&a),
        Command::Explain(a) => explain::run(&a),
        Command::Curve { log, out } => {
            crate::io::probe_file("--out", &out)?;
            crate::train::plot_log(&log, &out)
        }
        Command::Study(a) => study::run(&a),
        Command::TuneBaselines(a) => study::tune_baselines(&a),
        Command::Train(a) => train::run(&a),
        Command::Sweep(a) => sweep::run(&a),
        Command::Transfer(a) => transfer::run(&a),
        Command::Robustness(a) => robustness::run(&a),
    };
    done.map(|()| 0)
}
