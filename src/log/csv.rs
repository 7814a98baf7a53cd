//! The canonical trajectory CSV (`docs/logs.md`): a header naming the columns, then one row per pose
//! sample.
//!
//! Columns are found by name, in any order: `t, id, x, y, theta` always, then no command columns, `v,
//! omega` (a unicycle) or `vx, vy, omega` (a holonomic base). Any other column is an error, so that a
//! misspelt name is not read as a log without commands. Lines starting with `#` are comments and blank lines
//! are skipped. Cells are split at commas and trimmed; there is no quoting, so an id holds no comma.
//! Numbers are written in Rust's shortest round-trip form, so reading a written file gives back every
//! value bit for bit.

use super::clock::Tracks;
use super::{heading, number, Commands, Sample, Trajectory};
use crate::error::{Error, Result};
use std::io::Write;
use std::path::Path;

/// The pose columns every canonical CSV has, in the order [`write_csv`] writes them.
pub const POSE_COLUMNS: [&str; 5] = ["t", "id", "x", "y", "theta"];

/// Read a canonical CSV file.
pub fn read_csv(path: impl AsRef<Path>) -> Result<Trajectory> {
    let path = path.as_ref();
    let text = crate::io::read_text(path)?;
    parse_csv(path, &text)
}

/// Where each column is in a row.
struct Layout {
    width: usize,
    pose: [usize; 5],
    cmd: Vec<usize>,
    commands: Commands,
}

fn layout(file: &Path, line: usize, header: &str) -> Result<Layout> {
    let names: Vec<&str> = header.split(',').map(str::trim).collect();
    let err = |key: &str, message: String| Error::parse_at(file, line, "header", key, message);
    let known = ["t", "id", "x", "y", "theta", "v", "omega", "vx", "vy"];
    for (i, n) in names.iter().enumerate() {
        if !known.contains(n) {
            return Err(err(
                n,
                format!(
                    "unknown column {n:?} (columns: t, id, x, y, theta, then v, omega or vx, vy, omega)"
                ),
            ));
        }
        if names[..i].contains(n) {
            return Err(err(n, "column named twice".into()));
        }
    }
    let find = |n: &str| names.iter().position(|m| *m == n);
    let mut pose = [0; 5];
    for (slot, n) in pose.iter_mut().zip(POSE_COLUMNS) {
        *slot = find(n).ok_or_else(|| err(n, "missing column".into()))?;
    }
    let has = |n: &str| find(n).is_some();
    let commands = match (has("v"), has("vx") || has("vy"), has("omega")) {
        (false, false, false) => Commands::None,
        (true, false, true) => Commands::Unicycle,
        (false, true, true) if has("vx") && has("vy") => Commands::Holonomic,
        _ => {
            return Err(err(
                "commands",
                "command columns must be v, omega or vx, vy, omega".into(),
            ))
        }
    };
    let cmd = commands.columns().iter().filter_map(|n| find(n)).collect();
    Ok(Layout {
        width: names.len(),
        pose,
        cmd,
        commands,
    })
}

/// Parse canonical CSV text read from `file` (named in errors and kept as the trajectory's source).
pub fn parse_csv(file: &Path, text: &str) -> Result<Trajectory> {
    let mut rows = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));
    let (hline, header) = rows
        .next()
        .ok_or_else(|| Error::input(file, "header", "columns", "no header line"))?;
    let lay = layout(file, hline, header.trim_start_matches('\u{feff}'))?;
    let mut tracks = Tracks::default();
    for (line, row) in rows {
        let cells: Vec<&str> = row.split(',').map(str::trim).collect();
        if cells.len() != lay.width {
            return Err(Error::parse_at(
                file,
                line,
                "row",
                "columns",
                format!("{} cells, the header names {}", cells.len(), lay.width),
            ));
        }
        let id = cells[lay.pose[1]];
        if id.is_empty() {
            return Err(Error::parse_at(file, line, "row", "id", "empty robot id"));
        }
        let context = format!("robot {id}");
        let num = |col: usize| {
            number(
                file,
                line,
                &context,
                POSE_COLUMNS[col],
                cells[lay.pose[col]],
            )
        };
        let (t, x, y, theta) = (num(0)?, num(2)?, num(3)?, num(4)?);
        let mut cmd = [0.0; 3];
        for ((slot, &col), name) in cmd.iter_mut().zip(&lay.cmd).zip(lay.commands.columns()) {
            *slot = number(file, line, &context, name, cells[col])?;
        }
        let s = Sample {
            t,
            x,
            y,
            theta: heading(theta),
            cmd,
        };
        tracks.push(id, line, s).map_err(|b| {
            Error::parse_at(
                file,
                line,
                &context,
                "t",
                format!(
                    "time goes backwards: {t} s after {} s (line {})",
                    b.prev_t, b.prev_at
                ),
            )
        })?;
    }
    Ok(tracks.finish(file.to_path_buf(), lay.commands))
}

/// Whether `id` can be written as a cell and read back unchanged.
fn writable_id(id: &str) -> bool {
    !id.is_empty() && id.trim() == id && !id.contains([',', '\n', '\r'])
}

/// Write `traj` as canonical CSV: a comment naming the format, the source's file name and one comment per
/// reported issue, the header, then every track's samples in order. Fails (`InvalidData`) on a robot id that a cell cannot hold (empty, with
/// a comma, a line break or surrounding spaces).
pub fn write_csv(traj: &Trajectory, w: &mut dyn Write) -> std::io::Result<()> {
    if let Some(t) = traj.tracks.iter().find(|t| !writable_id(&t.id)) {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("robot id {:?} cannot be written as a CSV cell", t.id),
        ));
    }
    writeln!(
        w,
        "# swarmlens trajectory log: t s, x y m, theta rad; the command in force at t"
    )?;
    if !traj.issues.is_empty() {
        let from = super::file_name(&traj.source).replace(['\n', '\r'], " ");
        writeln!(
            w,
            "# read from {from}, which reported (lines of that file):"
        )?;
    }
    for issue in &traj.issues {
        writeln!(w, "# {}", issue.to_string().replace(['\n', '\r'], " "))?;
    }
    let cols = traj.commands.columns();
    let mut header = POSE_COLUMNS.join(",");
    for c in cols {
        header.push(',');
        header.push_str(c);
    }
    writeln!(w, "{header}")?;
    for track in &traj.tracks {
        for s in &track.samples {
            write!(w, "{},{},{},{},{}", s.t, track.id, s.x, s.y, s.theta)?;
            for c in &s.cmd[..cols.len()] {
                write!(w, ",{c}")?;
            }
            writeln!(w)?;
        }
    }
    Ok(())
}

/// [`write_csv`] into a string.
pub fn to_csv(traj: &Trajectory) -> Result<String> {
    let mut out = Vec::new();
    write_csv(traj, &mut out).map_err(|e| Error::Invalid(e.to_string()))?;
    String::from_utf8(out).map_err(|e| Error::Invalid(e.to_string()))
}
