//! `swarmlens log`: read a trajectory log ([`crate::log`]), summarise it per robot, report its issues and
//! write it as canonical CSV.

use crate::error::Result;
use crate::log::{self, Format, LengthUnit, LoadOptions, Plane, Trajectory};
use clap::Args;
use std::path::PathBuf;

/// Arguments of `swarmlens log`.
#[derive(Debug, Args)]
pub struct LogArgs {
    /// The log: a canonical CSV, an MRCLAM `RobotN_Groundtruth.dat` or dataset directory, an OptiTrack
    /// Motive CSV export, or a ROS 2 bag (`.mcap`).
    #[arg(long = "in", value_name = "FILE")]
    pub input: PathBuf,
    /// The format: auto, csv, mrclam, optitrack or mcap (auto: from the extension and the first bytes).
    #[arg(long, default_value = "auto")]
    pub format: Format,
    /// How motion-capture axes map to the plane: xz (Y up, plane y = -Z) or xy (Z up).
    #[arg(long, default_value = "xz")]
    pub plane: Plane,
    /// The positions' unit, m or mm, overriding the file's (default: what the file or format states).
    #[arg(long)]
    pub units: Option<LengthUnit>,
    /// A ROS 2 bag's pose topic to read (repeatable; default: every PoseStamped and Odometry topic).
    #[arg(long = "pose-topic", value_name = "TOPIC")]
    pub pose_topics: Vec<String>,
    /// A ROS 2 bag's command topic to read (repeatable; default: every Twist and TwistStamped topic).
    #[arg(long = "cmd-topic", value_name = "TOPIC")]
    pub cmd_topics: Vec<String>,
    /// Write the trajectory as canonical CSV here.
    #[arg(long, value_name = "FILE.csv")]
    pub out: Option<PathBuf>,
}

/// One line per robot: samples, duration, median rate, and the log's command kind.
pub fn summary(traj: &Trajectory) -> Vec<String> {
    let kind = match traj.commands {
        log::Commands::None => "none",
        log::Commands::Unicycle => "unicycle (v, omega)",
        log::Commands::Holonomic => "holonomic (vx, vy, omega)",
    };
    traj.tracks
        .iter()
        .map(|t| {
            let period = t.median_period();
            let rate = if period > 0.0 {
                format!("{:.2} Hz", 1.0 / period)
            } else {
                "-".to_string()
            };
            format!(
                "{}: {} samples, {:.3} s, median rate {rate}, commands {kind}",
                t.id,
                t.samples.len(),
                t.duration()
            )
        })
        .collect()
}

/// Run `swarmlens log`.
pub fn run(a: &LogArgs) -> Result<()> {
    if let Some(out) = &a.out {
        crate::io::probe_file("--out", out)?;
    }
    let opts = LoadOptions {
        format: a.format,
        units: a.units,
        plane: a.plane,
        pose_topics: a.pose_topics.clone(),
        cmd_topics: a.cmd_topics.clone(),
    };
    let traj = log::load(&a.input, &opts)?;
    for line in summary(&traj) {
        println!("{line}");
    }
    for issue in &traj.issues {
        eprintln!("{issue}");
    }
    if let Some(out) = &a.out {
        crate::io::write_atomic_with(out, |w| log::write_csv(&traj, w))?;
    }
    Ok(())
}
