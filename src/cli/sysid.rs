//! `swarmlens replay` (logged commands replayed open loop: the simulator's error at each horizon) and
//! `swarmlens sysid` (the actuator model fitted to logs).

use super::study::parse_list;
use crate::error::{Error, Result};
use crate::io::{create_dir, probe_dir, write_atomic, write_json};
use crate::log::{self, Format, LengthUnit, LoadOptions, Plane, Trajectory};
use crate::plot::figure::draw;
use crate::robot::RobotSpec;
use crate::sysid::{self, FitOptions, Params, Replay, ReplayOptions, ReplayReport};
use clap::Args;
use std::path::{Path, PathBuf};

/// How the logs are read and put on the replay grid (shared by `replay` and `sysid`).
#[derive(Debug, Args)]
pub struct LogReplayArgs {
    /// The robot the commands drive (a URDF with a velocity drive: unicycle_velocity for v, omega
    /// commands, holonomic_velocity for vx, vy, omega).
    #[arg(long)]
    pub robot: PathBuf,
    /// The log's format (auto: from the file; see `swarmlens log --help`).
    #[arg(long, default_value = "auto")]
    pub format: String,
    /// The positions' unit where the file does not state it: m or mm.
    #[arg(long)]
    pub units: Option<String>,
    /// How a motion-capture export's axes map to the plane: xz (Y up) or xy (Z up).
    #[arg(long, default_value = "xz")]
    pub plane: String,
    /// Replay only these robots of the log (comma-separated ids; default: all).
    #[arg(long)]
    pub robots: Option<String>,
    /// Horizons in s, comma-separated.
    #[arg(long, default_value = "1,5,30")]
    pub horizons: String,
    /// Seconds between window starts.
    #[arg(long, default_value_t = 1.0)]
    pub every: f64,
    /// The replay's step in s (default: the log's median sample period).
    #[arg(long)]
    pub dt: Option<f64>,
    /// The part of each robot's log used, as fractions of its duration: `0:0.5` is its first half.
    #[arg(long, default_value = "0:1")]
    pub slice: String,
    /// The longest gap of a log (seconds without a pose) a window may span; windows never start or
    /// end inside one.
    #[arg(long, default_value_t = 0.5)]
    pub max_gap: f64,
    /// Output directory (created if needed).
    #[arg(long)]
    pub out: PathBuf,
}

/// Arguments of `swarmlens replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// The log (canonical CSV, MRCLAM files or directory, OptiTrack export, ROS 2 bag).
    #[arg(long)]
    pub log: PathBuf,
    /// The actuator model to replay (`fit.json` from `swarmlens sysid`; default: the nominal model,
    /// commands as given).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// What both commands share.
    #[command(flatten)]
    pub common: LogReplayArgs,
}

/// Arguments of `swarmlens sysid`.
#[derive(Debug, Args)]
pub struct SysidArgs {
    /// The logs to fit on (repeatable; their robots are fitted together).
    #[arg(long, required = true)]
    pub log: Vec<PathBuf>,
    /// The last fraction of the slice that chooses among the candidate models.
    #[arg(long, default_value_t = 0.25)]
    pub validation: f64,
    /// The longest delay searched, s.
    #[arg(long, default_value_t = 0.5)]
    pub max_delay: f64,
    /// The step of the world the fitted entries are written for, s (default: the replay's step).
    #[arg(long)]
    pub world_dt: Option<f64>,
    /// What both commands share.
    #[command(flatten)]
    pub common: LogReplayArgs,
}

impl LogReplayArgs {
    fn load_options(&self) -> Result<LoadOptions> {
        let format: Format = self
            .format
            .parse()
            .map_err(|e| Error::flag("--format", e))?;
        let units = self
            .units
            .as_deref()
            .map(|u| {
                u.parse::<LengthUnit>()
                    .map_err(|e| Error::flag("--units", e))
            })
            .transpose()?;
        let plane: Plane = self.plane.parse().map_err(|e| Error::flag("--plane", e))?;
        Ok(LoadOptions {
            format,
            units,
            plane,
            ..LoadOptions::default()
        })
    }

    fn options(&self) -> Result<ReplayOptions> {
        let horizons = parse_list("horizons", &self.horizons)?;
        if horizons.is_empty() || horizons.iter().any(|&h| h <= 0.0) {
            return Err(Error::flag(
                "--horizons",
                "needs horizons > 0 s, e.g. 1,5,30",
            ));
        }
        if !(self.every.is_finite() && self.every > 0.0) {
            return Err(Error::flag("--every", "must be > 0 s"));
        }
        if let Some(dt) = self.dt {
            if !(dt.is_finite() && dt > 0.0) {
                return Err(Error::flag("--dt", "must be > 0 s"));
            }
        }
        Ok(ReplayOptions {
            horizons,
            every: self.every,
            h: self.dt,
            slice: parse_slice(&self.slice)?,
            max_gap: self.max_gap,
        })
    }

    /// Read one log and keep the robots asked for; its issues are printed on stderr.
    fn read(&self, path: &Path) -> Result<Trajectory> {
        let mut log = log::load(path, &self.load_options()?)?;
        for issue in &log.issues {
            eprintln!("{}: {issue}", path.display());
        }
        if let Some(ids) = &self.robots {
            let want: Vec<&str> = ids.split(',').map(str::trim).collect();
            if let Some(missing) = want.iter().find(|w| log.track(w).is_none()) {
                let have: Vec<&str> = log.tracks.iter().map(|t| t.id.as_str()).collect();
                return Err(Error::flag(
                    "--robots",
                    format!(
                        "{}: no robot {missing:?} (robots: {})",
                        path.display(),
                        have.join(", ")
                    ),
                ));
            }
            log.tracks.retain(|t| want.contains(&t.id.as_str()));
        }
        Ok(log)
    }

    fn replay(&self, logs: &[PathBuf]) -> Result<Replay> {
        let spec = RobotSpec::from_urdf_file(&self.robot)?;
        let robot = spec.resolve(&format!("--robot {}", self.robot.display()))?;
        let mut merged: Option<Trajectory> = None;
        for path in logs {
            let log = self.read(path)?;
            match &mut merged {
                None => merged = Some(log),
                Some(m) => {
                    if m.commands != log.commands {
                        return Err(Error::flag(
                            "--log",
                            format!(
                                "{} has {:?} commands, {} has {:?}",
                                m.source.display(),
                                m.commands,
                                path.display(),
                                log.commands
                            ),
                        ));
                    }
                    for mut t in log.tracks {
                        if m.track(&t.id).is_some() {
                            t.id = format!("{}:{}", path.display(), t.id);
                        }
                        m.tracks.push(t);
                    }
                }
            }
        }
        let log = merged.ok_or_else(|| Error::flag("--log", "no log given"))?;
        if !(self.max_gap.is_finite() && self.max_gap >= 0.0) {
            return Err(Error::flag("--max-gap", "must be >= 0 s"));
        }
        Replay::new(&log, &spec.name, robot, self.dt, self.max_gap)
    }
}

/// `A:B`, fractions with `0 <= A < B <= 1`.
fn parse_slice(text: &str) -> Result<(f64, f64)> {
    let bad = || {
        Error::flag(
            "--slice",
            format!("{text:?} is not FROM:TO with 0 <= FROM < TO <= 1 (fractions of each log)"),
        )
    };
    let (a, b) = text.split_once(':').ok_or_else(bad)?;
    let (a, b): (f64, f64) = (
        a.trim().parse().map_err(|_| bad())?,
        b.trim().parse().map_err(|_| bad())?,
    );
    if !((0.0..1.0).contains(&a) && a < b && b <= 1.0) {
        return Err(bad());
    }
    Ok((a, b))
}

/// The report as a table on stdout.
fn print_report(what: &str, r: &ReplayReport) {
    println!("{what} (step {:.4} s):", r.step_s);
    println!("  horizon  windows  median error  p90 error  median heading error");
    for h in &r.horizons {
        println!(
            "  {:>5} s  {:>7}  {:>10.4} m  {:>7.4} m  {:>14.4} rad",
            h.seconds,
            h.windows,
            h.median_position_error_m,
            h.p90_position_error_m,
            h.median_heading_error_rad
        );
    }
}

/// Write a report as JSON.
fn write_report(path: PathBuf, r: &ReplayReport) -> Result<()> {
    let v = serde_json::to_value(r).map_err(|e| Error::Invalid(e.to_string()))?;
    write_json(path, &v)
}

/// Run `swarmlens replay`.
pub fn run_replay(a: &ReplayArgs) -> Result<()> {
    probe_dir("--out", &a.common.out)?;
    let opts = a.common.options()?;
    let params = match &a.params {
        Some(p) => Params::load(p)?,
        None => Params::NOMINAL,
    };
    let replay = a.common.replay(std::slice::from_ref(&a.log))?;
    let report = replay.report(&params, &opts)?;
    create_dir(&a.common.out)?;
    write_report(a.common.out.join("replay.json"), &report)?;
    let longest = opts.horizons.iter().copied().fold(0.0, f64::max);
    let model = if a.params.is_some() {
        "fitted"
    } else {
        "nominal"
    };
    let paths = replay.paths(&params, longest, opts.slice, 4)?;
    draw(
        a.common.out.join("paths.png"),
        sysid::paths_figure(&paths, longest, model),
    )?;
    draw(
        a.common.out.join("errors.png"),
        sysid::error_figure(&[(model, &report)]),
    )?;
    print_report(
        &format!("replay of {} ({model} model)", a.log.display()),
        &report,
    );
    Ok(())
}

/// Run `swarmlens sysid`.
pub fn run_sysid(a: &SysidArgs) -> Result<()> {
    let out = &a.common.out;
    probe_dir("--out", out)?;
    let replay_opts = a.common.options()?;
    if !(a.validation > 0.0 && a.validation < 1.0) {
        return Err(Error::flag("--validation", "must be a fraction in (0, 1)"));
    }
    if !(a.max_delay.is_finite() && a.max_delay >= 0.0) {
        return Err(Error::flag("--max-delay", "must be >= 0 s"));
    }
    let replay = a.common.replay(&a.log)?;
    let world_dt = a.world_dt.unwrap_or(replay.h);
    if !(world_dt.is_finite() && world_dt > 0.0) {
        return Err(Error::flag("--world-dt", "must be > 0 s"));
    }
    let opts = FitOptions {
        replay: replay_opts.clone(),
        validation: a.validation,
        max_delay_s: a.max_delay,
        ..FitOptions::default()
    };
    let started = std::time::Instant::now();
    let fit = sysid::fit(&replay, &opts, |name| eprintln!("sysid: fitting {name}"))?;
    let nominal = replay.report(&Params::NOMINAL, &replay_opts)?;
    let fitted = replay.report(&fit.params, &replay_opts)?;
    let lines = fit.params.world_lines(&replay.robot, world_dt)?;
    let mut v = serde_json::to_value(&fit).map_err(|e| Error::Invalid(e.to_string()))?;
    if let Some(m) = v.as_object_mut() {
        m.insert(
            "logs".into(),
            a.log.iter().map(|p| p.display().to_string()).collect(),
        );
        m.insert("robot".into(), replay.robot_name.clone().into());
        m.insert("world_dt".into(), world_dt.into());
        m.insert("world_lines".into(), lines.clone().into());
        m.insert(
            "replay_nominal".into(),
            serde_json::to_value(&nominal).map_err(|e| Error::Invalid(e.to_string()))?,
        );
        m.insert(
            "replay_fitted".into(),
            serde_json::to_value(&fitted).map_err(|e| Error::Invalid(e.to_string()))?,
        );
        m.insert("seconds".into(), started.elapsed().as_secs_f64().into());
    }
    create_dir(out)?;
    write_json(out.join("fit.json"), &v)?;
    write_atomic(out.join("actuator.toml"), lines.as_bytes())?;
    let longest = replay_opts.horizons.iter().copied().fold(0.0, f64::max);
    let paths = replay.paths(&fit.params, longest, replay_opts.slice, 4)?;
    draw(
        out.join("paths.png"),
        sysid::paths_figure(&paths, longest, &fit.chosen),
    )?;
    draw(
        out.join("errors.png"),
        sysid::error_figure(&[("nominal", &nominal), ("fitted", &fitted)]),
    )?;
    println!("candidates (worst ratio of median error to nominal's on the validation part):");
    for c in &fit.candidates {
        let ratios: Vec<String> = c
            .validation
            .iter()
            .map(|v| format!("{} s {:.3}", v.seconds, v.ratio))
            .collect();
        println!(
            "  {:<22} worst {:.3}  ({})",
            c.name,
            c.worst_ratio,
            ratios.join(", ")
        );
    }
    let p = &fit.params;
    println!(
        "chosen: {}: delay {:.4} s, gains {:?}, bias {:?}, lag {:.4} s, noise {:?} per {:.4} s step",
        fit.chosen,
        p.delay_s,
        &p.gain[..replay.robot.drive.channels()],
        &p.bias[..replay.robot.drive.channels()],
        p.lag_tau_s,
        &p.noise_std[..replay.robot.drive.channels()],
        p.noise_step_s
    );
    print_report("nominal", &nominal);
    print_report("fitted", &fitted);
    println!(
        "world lines ({}):\n{lines}",
        out.join("actuator.toml").display()
    );
    Ok(())
}
