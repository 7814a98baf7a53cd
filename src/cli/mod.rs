//! The command-line interface: thin wrappers that parse arguments and call the library.
//!
//! Every command returns a [`Result`]; `main` prints an error as one line on stderr and exits with code 2.

pub mod bench;
pub mod eval;
pub mod explain;
pub mod migrate;
pub mod sim;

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
            Command::Train { .. } => true,
            Command::Bench(a) => a.what == "train",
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
    Train {
        /// The training config (`models/NAME/train.toml`).
        #[arg(long)]
        config: PathBuf,
        /// Output directory: log.csv, checkpoint/, model/.
        #[arg(long)]
        out: PathBuf,
        /// Continue from `OUT/checkpoint`.
        #[arg(long)]
        resume: bool,
        /// Do not train: write the latest checkpoint of `OUT` as a model directory here.
        #[arg(long)]
        export: Option<PathBuf>,
    },
    /// Evaluate a model (or controllers) over episodes: metrics with 95% intervals.
    Eval(eval::EvalArgs),
    /// The explanation figures: ARM, SGM, Voronoi boundary distances, critic statistics.
    Explain(Box<explain::ExplainArgs>),
    /// Tune the baselines' predator-avoidance gain and radius (the same grid for each) for the fewest catches
    /// per prey-step against a model's predators on fixed validation seeds; writes the tuned parameters.
    TuneBaselines {
        /// The model whose predators the prey must escape.
        #[arg(long)]
        model: PathBuf,
        /// The pursuit world.
        #[arg(long)]
        world: PathBuf,
        /// Parameters to start from (default: the documented defaults).
        #[arg(long)]
        controller_config: Option<PathBuf>,
        /// The TOML file to write (usable as `--controller-config`).
        #[arg(long)]
        out: PathBuf,
        /// The starting grid's gains, comma-separated (default: `FleeGrid::default()`).
        #[arg(long)]
        gains: Option<String>,
        /// The starting grid's radii in m, comma-separated (default: `FleeGrid::default()`).
        #[arg(long)]
        radii: Option<String>,
        /// Validation seeds: a list and/or inclusive ranges, e.g. `10001-10005` (the default).
        #[arg(long)]
        seeds: Option<String>,
        /// Steps per episode (default 500).
        #[arg(long)]
        steps: Option<u64>,
        /// At most this many grid extensions toward a best point on the grid's edge (default 4).
        #[arg(long)]
        extend: Option<usize>,
        /// Worker threads (default: rayon's, one per core).
        #[arg(long)]
        threads: Option<usize>,
    },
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
    /// Rewrite files of an older spelling (training configs) into the current one, in place.
    Migrate(migrate::MigrateArgs),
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

/// `Err` naming the flag `--name` unless `values` can be that axis of `tune-baselines`' starting grid
/// ([`crate::baseline::tune::FleeGrid::check_list`]).
fn grid_list(name: &str, values: &[f64]) -> Result<()> {
    crate::baseline::tune::FleeGrid::check_list(name, values)
        .map_err(|m| Error::input(format!("--{name}"), "command line", name, m))
}

/// Run a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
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
                    Error::input(
                        &world,
                        "command line",
                        "team",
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
        Command::Eval(a) => eval::run(&a),
        Command::Explain(a) => explain::run(&a),
        Command::Curve { log, out } => crate::train::plot_log(&log, &out),
        Command::TuneBaselines {
            model,
            world,
            controller_config,
            out,
            gains,
            radii,
            seeds,
            steps,
            extend,
            threads,
        } => {
            use crate::baseline::tune;
            let w = World::load(&world)?;
            let m = crate::policy::model::Model::load(&model)?;
            let base = controller_config
                .as_deref()
                .map(crate::baseline::BaselineConfig::load)
                .transpose()?
                .unwrap_or_default();
            let mut s = tune::TuneSettings::default();
            if let Some(g) = gains {
                s.grid.gains = tune::parse_list("gains", &g)?;
                grid_list("gains", &s.grid.gains)?;
            }
            if let Some(r) = radii {
                s.grid.radii = tune::parse_list("radii", &r)?;
                grid_list("radii", &s.grid.radii)?;
            }
            if steps == Some(0) {
                return Err(Error::input(
                    "--steps",
                    "command line",
                    "steps",
                    "must be > 0",
                ));
            }
            if let Some(x) = seeds {
                s.seeds = tune::parse_seeds(&x)?;
            }
            s.steps = steps.unwrap_or(s.steps);
            s.extend = extend.unwrap_or(s.extend);
            let factory =
                |env: &Env, t: usize, _seed: u64| -> Result<Box<dyn crate::control::Controller>> {
                    Ok(Box::new(crate::policy::model::PolicyController::new(
                        m.for_team(env, t)?,
                    )))
                };
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads.unwrap_or(0))
                .build()
                .map_err(|e| Error::Invalid(e.to_string()))?;
            let (cfg, report) = pool.install(|| tune::tune_all(&w, &base, &factory, &s))?;
            let text = toml::to_string(&cfg).map_err(|e| Error::Invalid(e.to_string()))?;
            let head = tune::header(
                &report,
                &model.display().to_string(),
                &world.display().to_string(),
            );
            crate::io::write_atomic(&out, format!("{head}{text}").as_bytes())?;
            println!(
                "{}",
                serde_json::to_string(&report).map_err(|e| Error::Invalid(e.to_string()))?
            );
            Ok(())
        }
        Command::Train {
            config,
            out,
            resume,
            export: None,
        } => crate::train::run(&config, &out, resume),
        Command::Train {
            config,
            out,
            export: Some(dir),
            ..
        } => crate::train::export(&config, &out, &dir),
    }
}
