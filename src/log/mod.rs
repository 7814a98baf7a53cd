//! Trajectory logs of real (or simulated) robots: poses over time and the velocity commands they were
//! given, in one canonical form, read from the formats real testbeds write.
//!
//! The canonical CSV (`csv.rs`, documented in `docs/logs.md`): a header line, then one row per pose sample,
//! `t, id, x, y, theta` (s, robot id, m, m, rad in the plane, counter-clockwise from +x), optionally followed
//! by the command in force at `t` (zero before the first): `v, omega` (m/s forward, rad/s) for a unicycle,
//! or `vx, vy, omega` (m/s in the world frame, as the `holonomic_velocity` drive takes them, rad/s).
//! Readers for other formats turn what they read into a [`Trajectory`]: the MRCLAM text files
//! (`mrclam.rs`), OptiTrack Motive rigid-body CSV exports (`optitrack.rs`), ROS 2 bags in MCAP (`mcap.rs`).
//!
//! What a log's clock does is reported, not guessed: a gap longer than [`GAP_FACTOR`] times a track's
//! median sample period and a repeated time stamp are [`LogIssue`]s of the loaded trajectory (a repeated
//! stamp's later sample is dropped, so every track's times strictly increase); time going backwards is an
//! error naming the file and line. Units come from the file (a header that states them) or from the
//! caller; a reader never assumes them silently.

use std::path::PathBuf;

mod record;

pub use crate::sim::wrap_angle;
pub use record::Recorder;

/// A gap is reported when two samples of a track are more than this many median sample periods apart.
pub const GAP_FACTOR: f64 = 5.0;

/// Which command columns a log carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Commands {
    /// Poses only.
    None,
    /// `v` (m/s, forward) and `omega` (rad/s): a unicycle (differential drive).
    Unicycle,
    /// `vx`, `vy` (m/s, world frame) and `omega` (rad/s): a holonomic base.
    Holonomic,
}

impl Commands {
    /// The command columns' names in the canonical CSV.
    pub fn columns(self) -> &'static [&'static str] {
        match self {
            Commands::None => &[],
            Commands::Unicycle => &["v", "omega"],
            Commands::Holonomic => &["vx", "vy", "omega"],
        }
    }
}

/// One pose sample with the command in force at its time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample {
    /// Time in s (any origin; a track's times strictly increase).
    pub t: f64,
    /// Position in m.
    pub x: f64,
    /// Position in m.
    pub y: f64,
    /// Heading in rad, wrapped to (-pi, pi].
    pub theta: f64,
    /// The command in force at `t`: `[v, omega, 0]` or `[vx, vy, omega]` (zeros without commands).
    pub cmd: [f64; 3],
}

/// One robot's samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    /// The robot's id as the log names it.
    pub id: String,
    /// Its samples, times strictly increasing.
    pub samples: Vec<Sample>,
}

impl Track {
    /// The median of the intervals between consecutive samples, in s (0 with fewer than two samples).
    pub fn median_period(&self) -> f64 {
        let mut d: Vec<f64> = self.samples.windows(2).map(|w| w[1].t - w[0].t).collect();
        if d.is_empty() {
            return 0.0;
        }
        d.sort_by(f64::total_cmp);
        d[d.len() / 2]
    }
}

/// What a log's clock or content did that a reader reports rather than mends.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum LogIssue {
    /// Two consecutive samples further apart than [`GAP_FACTOR`] median periods.
    Gap {
        /// The track.
        id: String,
        /// The time of the sample before the gap, s.
        from: f64,
        /// The time of the sample after it, s.
        to: f64,
        /// The line (or record) of the sample after the gap, where the format has lines.
        line: Option<usize>,
    },
    /// A time stamp repeated; the later sample was dropped.
    Duplicate {
        /// The track.
        id: String,
        /// The repeated time, s.
        t: f64,
        /// The line (or record) of the dropped sample, where the format has lines.
        line: Option<usize>,
    },
    /// Something about units or frames the reader was told or read (e.g. "positions in mm, scaled to m").
    Units {
        /// What was read and what was done with it.
        message: String,
    },
}

impl std::fmt::Display for LogIssue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let at = |line: &Option<usize>| line.map(|l| format!(" (line {l})")).unwrap_or_default();
        match self {
            LogIssue::Gap { id, from, to, line } => write!(
                f,
                "robot {id}: gap of {:.3} s from t = {from:.3} s to {to:.3} s{}",
                to - from,
                at(line)
            ),
            LogIssue::Duplicate { id, t, line } => write!(
                f,
                "robot {id}: time {t:.6} s repeated{}; the later sample dropped",
                at(line)
            ),
            LogIssue::Units { message } => f.write_str(message),
        }
    }
}

/// A loaded log: every robot's track, what the commands are, and what the reader reported.
#[derive(Debug, Clone, PartialEq)]
pub struct Trajectory {
    /// The file it was read from.
    pub source: PathBuf,
    /// Which command columns the samples hold.
    pub commands: Commands,
    /// One track per robot, in the order the log first names them.
    pub tracks: Vec<Track>,
    /// Gaps, repeated stamps and unit decisions, in file order.
    pub issues: Vec<LogIssue>,
}
