//! The UTIAS Multi-Robot Cooperative Localization and Mapping (MRCLAM) dataset's text files.
//!
//! Each robot `RobotN` has `RobotN_Groundtruth.dat` (`time x y orientation`: s, m, m, rad, from the motion
//! capture system) and `RobotN_Odometry.dat` (`time v omega`: s, m/s, rad/s, the velocity commands, each
//! in force until the next line). Columns are separated by whitespace; lines starting with `#` are
//! comments. A track is the groundtruth poses, each with the latest odometry line whose time is at or
//! before it (zero before the first); of odometry lines with the same time the later is in force. The
//! dataset's other files (measurements, landmarks, barcodes) are not read.

use super::clock::Tracks;
use super::{heading, number, Commands, Sample, Trajectory};
use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

const GROUNDTRUTH: &str = "_Groundtruth.dat";
const ODOMETRY: &str = "_Odometry.dat";

/// Read one robot: `path` is its `RobotN_Groundtruth.dat` (or its `RobotN_Odometry.dat`); the other file
/// is found beside it by name. The track's id is the name's prefix (`RobotN`).
pub fn read_mrclam(path: impl AsRef<Path>) -> Result<Trajectory> {
    let path = path.as_ref();
    let name = super::file_name(path);
    let (gt, odo) = if let Some(stem) = name.strip_suffix(ODOMETRY) {
        (
            path.with_file_name(format!("{stem}{GROUNDTRUTH}")),
            path.to_path_buf(),
        )
    } else if let Some(stem) = name.strip_suffix(GROUNDTRUTH) {
        (
            path.to_path_buf(),
            path.with_file_name(format!("{stem}{ODOMETRY}")),
        )
    } else {
        return Err(Error::input(
            path,
            "MRCLAM file",
            "name",
            "expected RobotN_Groundtruth.dat or RobotN_Odometry.dat (give both with read_mrclam_files)",
        ));
    };
    read_mrclam_files(gt, odo)
}

/// Read one robot from its groundtruth and odometry files. The track's id is the groundtruth file's name
/// without `_Groundtruth.dat` (or without its extension).
pub fn read_mrclam_files(
    groundtruth: impl AsRef<Path>,
    odometry: impl AsRef<Path>,
) -> Result<Trajectory> {
    let (gt, odo) = (groundtruth.as_ref(), odometry.as_ref());
    let mut tracks = Tracks::default();
    tracks.note(units_note());
    read_robot(gt, odo, &mut tracks)?;
    Ok(tracks.finish(gt.to_path_buf(), Commands::Unicycle))
}

/// Read every robot of an MRCLAM dataset directory (its `RobotN_Groundtruth.dat` files and the odometry
/// beside each), in the order of their numbers, into one trajectory.
pub fn read_mrclam_dir(dir: impl AsRef<Path>) -> Result<Trajectory> {
    let dir = dir.as_ref();
    let mut found: Vec<(u64, String, PathBuf)> = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))? {
        let path = entry.map_err(|e| Error::io(dir, e))?.path();
        let name = super::file_name(&path);
        if let Some(robot) = name
            .strip_suffix(GROUNDTRUTH)
            .filter(|r| r.starts_with("Robot"))
        {
            let n = robot
                .trim_start_matches("Robot")
                .parse::<u64>()
                .unwrap_or(u64::MAX);
            found.push((n, name.clone(), path));
        }
    }
    if found.is_empty() {
        return Err(Error::input(
            dir,
            "MRCLAM dataset",
            "files",
            "no RobotN_Groundtruth.dat files",
        ));
    }
    found.sort();
    let mut tracks = Tracks::default();
    tracks.note(units_note());
    let mut all = Vec::new();
    let mut issues = Vec::new();
    for (_, name, gt) in found {
        let stem = name.trim_end_matches(GROUNDTRUTH);
        let odo = gt.with_file_name(format!("{stem}{ODOMETRY}"));
        let mut one = Tracks::default();
        read_robot(&gt, &odo, &mut one)?;
        let t = one.finish(gt.clone(), Commands::Unicycle);
        all.extend(t.tracks);
        issues.extend(t.issues);
    }
    let mut traj = tracks.finish(dir.to_path_buf(), Commands::Unicycle);
    traj.tracks = all;
    traj.issues.extend(issues);
    Ok(traj)
}

fn units_note() -> String {
    "MRCLAM: times in s, positions in m, headings in rad, commands (odometry) in m/s and rad/s, as the \
     dataset states"
        .to_string()
}

/// The robot id a groundtruth file names.
fn robot_id(gt: &Path) -> String {
    let name = super::file_name(gt);
    match name.strip_suffix(GROUNDTRUTH) {
        Some(id) => id.to_string(),
        None => gt
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or(name),
    }
}

/// The rows of a whitespace-separated file with `names.len()` numeric columns: (line, values).
fn rows(file: &Path, names: &[&str]) -> Result<Vec<(usize, Vec<f64>)>> {
    let text = crate::io::read_text(file)?;
    let mut out = Vec::new();
    for (i, l) in text.lines().enumerate() {
        let line = i + 1;
        let l = l.trim();
        if l.is_empty() || l.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = l.split_whitespace().collect();
        if cells.len() != names.len() {
            return Err(Error::parse_at(
                file,
                line,
                "row",
                "columns",
                format!(
                    "{} fields, expected {} ({})",
                    cells.len(),
                    names.len(),
                    names.join(" ")
                ),
            ));
        }
        let mut v = Vec::with_capacity(names.len());
        for (c, n) in cells.iter().zip(names) {
            v.push(number(file, line, "row", n, c)?);
        }
        out.push((line, v));
    }
    Ok(out)
}

fn read_robot(gt: &Path, odo: &Path, tracks: &mut Tracks) -> Result<()> {
    let id = robot_id(gt);
    let poses = rows(gt, &["time", "x", "y", "orientation"])?;
    let cmds = rows(odo, &["time", "v", "omega"])?;
    for w in cmds.windows(2) {
        if w[1].1[0] < w[0].1[0] {
            return Err(Error::parse_at(
                odo,
                w[1].0,
                "row",
                "time",
                format!(
                    "time goes backwards: {} s after {} s (line {})",
                    w[1].1[0], w[0].1[0], w[0].0
                ),
            ));
        }
    }
    tracks.declare(&id);
    for (line, p) in poses {
        let t = p[0];
        let k = cmds.partition_point(|(_, c)| c[0] <= t);
        let cmd = match k.checked_sub(1).and_then(|k| cmds.get(k)) {
            Some((_, c)) => [c[1], c[2], 0.0],
            None => [0.0; 3],
        };
        let s = Sample {
            t,
            x: p[1],
            y: p[2],
            theta: heading(p[3]),
            cmd,
        };
        tracks.push(&id, line, s).map_err(|b| {
            Error::parse_at(
                gt,
                line,
                "row",
                "time",
                format!(
                    "time goes backwards: {t} s after {} s (line {})",
                    b.prev_t, b.prev_at
                ),
            )
        })?;
    }
    Ok(())
}
