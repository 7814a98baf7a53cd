//! From real robots' logs to the expected change of a policy's metrics: fit the simulator's actuator model
//! to the logs, check it on the part it was not fitted on, put it into a world, and evaluate a policy
//! there and in the nominal world on the same seeds.
//!
//! `cargo run --release --example sim_to_real -- --logs DIR_OR_FILE [--robot URDF] [--model DIR]
//! [--world FILE] [--episodes K] [--steps N] [--out DIR]`: every robot of the logs (a folder of MRCLAM
//! files, a canonical CSV, an OptiTrack export, a ROS 2 bag; `swarmlens log --help`) is fitted on the
//! first half of its log (`swarmlens sysid`) and replayed on the second half with the fitted and the
//! nominal model (`swarmlens replay`); all robots are then fitted together on their whole logs, and that
//! model, noise included, replaces the world's actuator entries. Defaults: the iRobot Create
//! (`robots/create.urdf`), the GRITSbot assembly policy (`models/gritsbot_assembly`) in the Robotarium
//! world with the Create swapped in ([`CREATE_SETS`]) and the world scaled to its size (`--scale-world`),
//! 10 episodes, output in `runs/sim_to_real/`.
use std::path::{Path, PathBuf};
use swarmlens::error::{Error, Result};
use swarmlens::eval::{run_episodes_in, EvalOptions};
use swarmlens::log::{self, LoadOptions, Trajectory};
use swarmlens::policy::deploy::{load_world_scaled, DeployCard};
use swarmlens::policy::model::Model;
use swarmlens::robot::RobotSpec;
use swarmlens::sysid::{self, FitOptions, Params, Replay, ReplayOptions};

/// The `--help` of the example.
const USAGE: &str = "Fit the actuator model to real robots' logs, check it on held-out data, and evaluate a policy in
the fitted world against the nominal one.

Usage: cargo run --release --example sim_to_real -- --logs PATH [OPTIONS]

Options:
  --logs PATH      a folder of MRCLAM files or one log file (canonical CSV, OptiTrack, MCAP)
  --robot URDF     the robot the logs are of (default: the repository's robots/create.urdf)
  --model DIR      the policy to evaluate (default: models/gritsbot_assembly)
  --world FILE     the world to evaluate it in (default: worlds/robotarium.toml with the Create swapped in,
                   scaled by the radius ratio)
  --set KEY=VALUE  a world setting (repeatable; given with --world, it replaces the Create swap)
  --episodes K     episodes per world (default: 10)
  --steps N        steps per episode (default: the task's)
  --out DIR        output folder (default: runs/sim_to_real)
  -h, --help       print this help
";

/// The default world's robots swapped for the Create: the URDF, and the `si_to_uni` map's force and
/// projection distance at the Create's size (1 m/s^2 at full action on its 2.5 kg, the GRITSbot's 0.05 m
/// times the radius ratio 3).
const CREATE_SETS: [&str; 6] = [
    "population.0.robot=../robots/create.urdf",
    "population.1.robot=../robots/create.urdf",
    "population.0.overrides.max_force=2.5",
    "population.1.overrides.max_force=2.5",
    "population.0.overrides.projection_distance=0.15",
    "population.1.overrides.projection_distance=0.15",
];

/// A path of the repository, wherever the example is run from.
fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(path)
}

struct Args {
    logs: PathBuf,
    robot: PathBuf,
    model: PathBuf,
    world: PathBuf,
    sets: Vec<String>,
    episodes: u64,
    steps: Option<u64>,
    out: PathBuf,
}

fn parse() -> std::result::Result<Option<Args>, String> {
    let mut a = Args {
        logs: PathBuf::new(),
        robot: repo("robots/create.urdf"),
        model: repo("models/gritsbot_assembly"),
        world: repo("worlds/robotarium.toml"),
        sets: Vec::new(),
        episodes: 10,
        steps: None,
        out: PathBuf::from("runs/sim_to_real"),
    };
    let mut it = std::env::args().skip(1);
    let mut world_given = false;
    while let Some(flag) = it.next() {
        if flag == "--help" || flag == "-h" {
            return Ok(None);
        }
        let value = it
            .next()
            .ok_or_else(|| format!("{flag}: needs a value (see --help)"))?;
        let number = |v: &str| {
            v.parse::<u64>()
                .ok()
                .filter(|n| *n > 0)
                .ok_or_else(|| format!("{flag}: {v:?} is not a count > 0"))
        };
        match flag.as_str() {
            "--logs" => a.logs = value.into(),
            "--robot" => a.robot = value.into(),
            "--model" => a.model = value.into(),
            "--world" => {
                a.world = value.into();
                world_given = true;
            }
            "--set" => a.sets.push(value),
            "--episodes" => a.episodes = number(&value)?,
            "--steps" => a.steps = Some(number(&value)?),
            "--out" => a.out = value.into(),
            _ => return Err(format!("{flag}: unknown argument (see --help)")),
        }
    }
    if !world_given && a.sets.is_empty() {
        a.sets = CREATE_SETS.iter().map(|s| s.to_string()).collect();
    }
    if a.logs.as_os_str().is_empty() {
        return Err("--logs: required (a folder of logs or a log file; see --help)".into());
    }
    Ok(Some(a))
}

/// The median position errors per horizon of `params` on `slice`.
fn errors(replay: &Replay, params: &Params, opts: &ReplayOptions) -> Result<Vec<f64>> {
    Ok(replay
        .report(params, opts)?
        .horizons
        .iter()
        .map(|h| h.median_position_error_m)
        .collect())
}

fn run(a: &Args) -> Result<()> {
    swarmlens::io::probe_dir("--out", &a.out)?;
    let all = log::load(&a.logs, &LoadOptions::default())?;
    let spec = RobotSpec::from_urdf_file(&a.robot)?;
    let robot = spec.resolve(&format!("--robot {}", a.robot.display()))?;
    let horizons = ReplayOptions::default().horizons;
    let mut report = serde_json::Map::new();
    // 1. each robot fitted on the first half of its log, replayed on the second
    println!(
        "1. each robot fitted on the first half of its log, replayed on the second (median position \
         error at the window's end, nominal -> fitted, ratio):"
    );
    let mut held_out = Vec::new();
    for track in &all.tracks {
        let one = Trajectory {
            tracks: vec![track.clone()],
            issues: Vec::new(),
            ..all.clone()
        };
        let replay = Replay::new(&one, &spec.name, robot, None, 0.5)?;
        let fit_opts = FitOptions {
            replay: ReplayOptions {
                slice: (0.0, 0.5),
                ..ReplayOptions::default()
            },
            ..FitOptions::default()
        };
        let fit = sysid::fit(&replay, &fit_opts, |_| ())?;
        let test = ReplayOptions {
            slice: (0.5, 1.0),
            ..ReplayOptions::default()
        };
        let nominal = errors(&replay, &Params::NOMINAL, &test)?;
        let fitted = errors(&replay, &fit.params, &test)?;
        let cells: Vec<String> = horizons
            .iter()
            .zip(nominal.iter().zip(&fitted))
            .map(|(h, (n, f))| format!("{h} s {n:.4} -> {f:.4} m ({:.3})", f / n))
            .collect();
        println!("   {} ({}): {}", track.id, fit.chosen, cells.join(", "));
        held_out.push(serde_json::json!({
            "robot": track.id,
            "chosen": fit.chosen,
            "params": fit.params,
            "horizons": horizons,
            "nominal_median_position_error_m": nominal,
            "fitted_median_position_error_m": fitted,
        }));
    }
    report.insert("held_out".into(), held_out.into());
    // 2. one model for every robot, fitted on the whole logs
    let replay = Replay::new(&all, &spec.name, robot, None, 0.5)?;
    let fit = sysid::fit(&replay, &FitOptions::default(), |_| ())?;
    let p = &fit.params;
    println!(
        "2. every robot together, on their whole logs: {} (delay {:.3} s, gains {:.3?}, angular-rate bias \
         {:.4} rad/s, lag {:.3} s, noise {:.3?} per {:.3} s)",
        fit.chosen,
        p.delay_s,
        &p.gain[..2],
        p.bias[1],
        p.lag_tau_s,
        &p.noise_std[..2],
        p.noise_step_s
    );
    report.insert(
        "fit".into(),
        serde_json::to_value(&fit).map_err(|e| Error::Invalid(e.to_string()))?,
    );
    // 3. the policy in the nominal world and in the fitted one, on the same seeds
    let model = Model::load(&a.model)?;
    let card = DeployCard::of(&model)?;
    let scale = !card.robots.is_empty();
    let deployed = load_world_scaled(Some(&card), Some(&a.world), &a.sets, false, scale)?;
    let nominal_world = deployed.world;
    let fitted_world = sysid::fitted_world(&nominal_world, p)?;
    let mut o = EvalOptions::new(&a.world);
    o.episodes = a.episodes;
    o.steps = a.steps;
    let nominal = run_episodes_in(&nominal_world, Some(&model), &o)?;
    let fitted = run_episodes_in(&fitted_world, Some(&model), &o)?;
    println!(
        "3. {} in {} ({} episodes, the same seeds), final metrics: nominal -> fitted world, the change \
         with its 95% interval:",
        a.model.display(),
        a.world.display(),
        a.episodes
    );
    let mut changes = serde_json::Map::new();
    for (m, name) in nominal.metrics.iter().enumerate() {
        let last =
            |r: &swarmlens::eval::Rollouts, e: usize| r.curves[e].last().map_or(f64::NAN, |s| s[m]);
        let n: Vec<f64> = (0..nominal.curves.len())
            .map(|e| last(&nominal, e))
            .collect();
        let f: Vec<f64> = (0..fitted.curves.len()).map(|e| last(&fitted, e)).collect();
        let d: Vec<f64> = n.iter().zip(&f).map(|(n, f)| f - n).collect();
        let (mean_n, _, _) = swarmlens::stats::mean_ci(&n);
        let (mean_f, _, _) = swarmlens::stats::mean_ci(&f);
        let (md, lo, hi) = swarmlens::stats::mean_ci(&d);
        println!(
            "   {name:<20} {mean_n:>9.4} -> {mean_f:>9.4}   change {md:+.4} [{lo:+.4}, {hi:+.4}]"
        );
        changes.insert(
            name.clone(),
            serde_json::json!({"nominal": mean_n, "fitted": mean_f, "change": md, "lo": lo, "hi": hi}),
        );
    }
    report.insert("metrics".into(), changes.into());
    report.insert(
        "world_lines".into(),
        p.world_lines(&robot, nominal_world.spec.physics.dt)?.into(),
    );
    swarmlens::io::create_dir(&a.out)?;
    swarmlens::io::write_json(a.out.join("sim_to_real.json"), &report.into())?;
    println!("wrote {}", a.out.join("sim_to_real.json").display());
    Ok(())
}

fn main() -> std::process::ExitCode {
    match parse() {
        Ok(None) => {
            print!("{USAGE}");
            std::process::ExitCode::SUCCESS
        }
        Ok(Some(a)) => match run(&a) {
            Ok(()) => std::process::ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("sim_to_real: {e}");
                std::process::ExitCode::from(2)
            }
        },
        Err(e) => {
            eprintln!("sim_to_real: {e}");
            std::process::ExitCode::from(2)
        }
    }
}
