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
//!
//! [`load`] picks the reader from [`LoadOptions::format`] or from the file (its extension, the first bytes).

mod clock;
pub mod csv;
pub mod mcap;
pub mod mrclam;
pub mod optitrack;

pub use self::csv::{read_csv, to_csv, write_csv};
pub use self::mcap::read_mcap;
pub use self::mrclam::{read_mrclam, read_mrclam_dir, read_mrclam_files};
pub use self::optitrack::read_optitrack;

use crate::error::{Context, Error, Result};
use std::io::Read;
use std::path::{Path, PathBuf};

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

    /// The time from the first sample to the last, in s (0 with fewer than two samples).
    pub fn duration(&self) -> f64 {
        match (self.samples.first(), self.samples.last()) {
            (Some(a), Some(b)) => b.t - a.t,
            _ => 0.0,
        }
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

impl Trajectory {
    /// The track of robot `id`.
    pub fn track(&self, id: &str) -> Option<&Track> {
        self.tracks.iter().find(|t| t.id == id)
    }

    /// Multiply every length by `factor`: positions and the linear command components (`v`, or `vx` and
    /// `vy`); times, headings and `omega` are unchanged.
    pub fn scale_lengths(&mut self, factor: f64) {
        let linear = match self.commands {
            Commands::None => 0,
            Commands::Unicycle => 1,
            Commands::Holonomic => 2,
        };
        for s in self.tracks.iter_mut().flat_map(|t| t.samples.iter_mut()) {
            s.x *= factor;
            s.y *= factor;
            for c in &mut s.cmd[..linear] {
                *c *= factor;
            }
        }
    }
}

/// The formats [`load`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Format {
    /// Chosen from the file: a directory is an MRCLAM dataset, `.mcap` (or the MCAP magic bytes) a ROS 2
    /// bag, `.dat` an MRCLAM file, a first line starting `Format Version` an OptiTrack Motive export, any
    /// other file the canonical CSV.
    #[default]
    Auto,
    /// The canonical CSV ([`read_csv`]).
    Csv,
    /// UTIAS MRCLAM text files or a dataset directory ([`read_mrclam`], [`read_mrclam_dir`]).
    Mrclam,
    /// An OptiTrack Motive rigid-body CSV export ([`read_optitrack`]).
    Optitrack,
    /// A ROS 2 bag in MCAP ([`read_mcap`]).
    Mcap,
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "auto" => Ok(Format::Auto),
            "csv" => Ok(Format::Csv),
            "mrclam" => Ok(Format::Mrclam),
            "optitrack" => Ok(Format::Optitrack),
            "mcap" => Ok(Format::Mcap),
            _ => Err(format!(
                "unknown format {s:?} (formats: auto, csv, mrclam, optitrack, mcap)"
            )),
        }
    }
}

/// How a motion-capture frame's 3D axes map to the plane of the trajectory (OptiTrack exports).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Plane {
    /// Y up (Motive's default): plane x = X, plane y = -Z, heading = the rotation of the body's +X axis
    /// about +Y (counter-clockwise seen from above).
    #[default]
    XZ,
    /// Z up: plane x = X, plane y = Y, heading = the rotation of the body's +X axis about +Z.
    XY,
}

impl std::str::FromStr for Plane {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "xz" => Ok(Plane::XZ),
            "xy" => Ok(Plane::XY),
            _ => Err(format!(
                "unknown plane {s:?} (planes: xz for Y up, xy for Z up)"
            )),
        }
    }
}

/// A length unit a caller can state for a log's positions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LengthUnit {
    /// Metres.
    Meters,
    /// Millimetres.
    Millimeters,
}

impl LengthUnit {
    /// Metres per unit.
    pub fn to_meters(self) -> f64 {
        match self {
            LengthUnit::Meters => 1.0,
            LengthUnit::Millimeters => 0.001,
        }
    }

    /// The unit's symbol (`m`, `mm`).
    pub fn symbol(self) -> &'static str {
        match self {
            LengthUnit::Meters => "m",
            LengthUnit::Millimeters => "mm",
        }
    }
}

impl std::str::FromStr for LengthUnit {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "m" => Ok(LengthUnit::Meters),
            "mm" => Ok(LengthUnit::Millimeters),
            _ => Err(format!("unknown length unit {s:?} (units: m, mm)")),
        }
    }
}

/// How [`load`] reads a log.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LoadOptions {
    /// The format ([`Format::Auto`]: from the file).
    pub format: Format,
    /// The positions' unit, overriding what the file or format states (reported as a
    /// [`LogIssue::Units`]); `None`: the file's or the format's own.
    pub units: Option<LengthUnit>,
    /// The motion-capture axes' mapping to the plane (OptiTrack).
    pub plane: Plane,
    /// The pose topics of a ROS 2 bag to read (empty: every `PoseStamped` and `Odometry` topic).
    pub pose_topics: Vec<String>,
    /// The command topics of a ROS 2 bag to read (empty: every `Twist` and `TwistStamped` topic).
    pub cmd_topics: Vec<String>,
}

/// Read the log at `path` (a file, or an MRCLAM dataset directory) with the reader `opts.format` names or
/// the file suggests ([`Format::Auto`]).
pub fn load(path: impl AsRef<Path>, opts: &LoadOptions) -> Result<Trajectory> {
    let path = path.as_ref();
    let format = match opts.format {
        Format::Auto => detect(path)?,
        f => f,
    };
    let mut traj = match format {
        Format::Optitrack => return read_optitrack(path, opts),
        Format::Mcap => read_mcap(path, opts)?,
        Format::Mrclam if path.is_dir() => read_mrclam_dir(path)?,
        Format::Mrclam => read_mrclam(path)?,
        Format::Csv | Format::Auto => read_csv(path)?,
    };
    if let Some(unit) = opts.units.filter(|u| *u != LengthUnit::Meters) {
        traj.scale_lengths(unit.to_meters());
        traj.issues.push(LogIssue::Units {
            message: format!(
                "lengths taken as {} as the caller stated (the format's own unit is m), scaled to m",
                unit.symbol()
            ),
        });
    }
    Ok(traj)
}

/// The format of the log at `path`, from its kind, extension and first bytes.
pub fn detect(path: &Path) -> Result<Format> {
    if path.is_dir() {
        return Ok(Format::Mrclam);
    }
    let mut head = Vec::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(64).read_to_end(&mut head))
        .at(path)?;
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    let text = String::from_utf8_lossy(&head);
    let text = text.trim_start_matches('\u{feff}');
    Ok(
        if head.starts_with(b"\x89MCAP") || ext.as_deref() == Some("mcap") {
            Format::Mcap
        } else if ext.as_deref() == Some("dat") {
            Format::Mrclam
        } else if text.starts_with("Format Version") {
            Format::Optitrack
        } else {
            Format::Csv
        },
    )
}

/// A file's name for messages (its last component, or the whole path).
fn file_name(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

/// Check a number read from a file: finite, or an error naming the file, line, context and column.
fn finite(file: &Path, line: usize, context: &str, key: &str, v: f64) -> Result<f64> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(Error::parse_at(
            file,
            line,
            context,
            key,
            format!("{v} is not a finite number"),
        ))
    }
}

/// Parse one numeric cell: a finite number, or an error naming the file, line, context and column.
fn number(file: &Path, line: usize, context: &str, key: &str, cell: &str) -> Result<f64> {
    match cell.trim().parse::<f64>() {
        Ok(v) => finite(file, line, context, key, v),
        Err(_) => Err(Error::parse_at(
            file,
            line,
            context,
            key,
            format!("{:?} is not a number", cell.trim()),
        )),
    }
}

/// A heading as the samples hold it: wrapped to (-pi, pi], a value already there kept bit for bit.
fn heading(theta: f64) -> f64 {
    use std::f64::consts::PI;
    if theta > -PI && theta <= PI {
        theta
    } else {
        wrap_angle(theta)
    }
}
