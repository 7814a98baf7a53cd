//! OptiTrack Motive rigid-body CSV exports.
//!
//! The layout Motive writes (format versions 1.2x): a first line of key/value pairs (`Format Version`,
//! `Take Name`, `Capture Frame Rate`, `Export Frame Rate`, `Rotation Type`, `Length Units`, `Coordinate
//! Space`, ...), a blank line, then rows labelled `Type` (`Rigid Body`, `Rigid Body Marker`, `Marker`,
//! ...), `Name`, `ID` (and `Parent` in newer versions), a row naming each column's quantity (`Rotation`,
//! `Position`, `Mean Marker Error`, ...) and the axis row `Frame, Time (Seconds), X, Y, Z, W, X, Y, Z, ...`;
//! then one row per frame. Only `Rigid Body` columns are read, one track per rigid body (its `Name` is
//! the track's id); an occluded body's frames have empty cells, which end its samples and are reported as
//! a gap.
//!
//! Rotations must be exported as quaternions (`Rotation Type, Quaternion`). Lengths are scaled to metres
//! from the header's `Length Units` (or the caller's unit, which overrides it); both are reported. The
//! plane ([`Plane`]): with Y up (Motive's default, [`Plane::XZ`]) plane x = X, plane y = -Z and the heading
//! is the rotation of the body's +X axis about +Y, counter-clockwise seen from above; with Z up
//! ([`Plane::XY`]) plane x = X, plane y = Y and the heading is about +Z. The heading is that of the body's
//! +X axis projected on the plane, so a tilted body still has one. The format has no commands.

use super::clock::Tracks;
use super::{heading, number, Commands, LoadOptions, Plane, Sample, Trajectory};
use crate::error::{Error, Result};
use std::collections::HashMap;
use std::path::Path;

/// Read a Motive CSV export; `opts.plane` maps its axes to the plane, `opts.units` overrides its length
/// unit.
pub fn read_optitrack(path: impl AsRef<Path>, opts: &LoadOptions) -> Result<Trajectory> {
    let path = path.as_ref();
    let text = crate::io::read_text(path)?;
    parse_optitrack(path, &text, opts)
}

/// The columns of one rigid body: rotation X, Y, Z, W then position X, Y, Z.
struct Body {
    name: String,
    cols: [Option<usize>; 7],
}

fn cells(line: &str) -> Vec<&str> {
    line.split(',')
        .map(|c| c.trim().trim_matches('"').trim())
        .collect()
}

/// Parse Motive CSV text read from `file`.
pub fn parse_optitrack(file: &Path, text: &str, opts: &LoadOptions) -> Result<Trajectory> {
    let lines: Vec<&str> = text.lines().collect();
    let first = lines
        .first()
        .copied()
        .unwrap_or("")
        .trim_start_matches('\u{feff}');
    let meta_cells = cells(first);
    if meta_cells.first() != Some(&"Format Version") {
        return Err(Error::parse_at(
            file,
            1,
            "header",
            "Format Version",
            "not an OptiTrack Motive CSV export (its first line starts with \"Format Version\")",
        ));
    }
    let meta: HashMap<&str, &str> = meta_cells
        .chunks(2)
        .filter_map(|kv| match kv {
            [k, v] => Some((*k, *v)),
            _ => None,
        })
        .collect();
    let mut tracks = Tracks::default();

    let rotation = meta.get("Rotation Type").copied().unwrap_or("");
    if !rotation.is_empty() && rotation != "Quaternion" {
        return Err(Error::parse_at(
            file,
            1,
            "header",
            "Rotation Type",
            format!("{rotation:?} is not supported: export with Rotation Type Quaternion"),
        ));
    }
    let stated = meta.get("Length Units").copied().unwrap_or("");
    let file_scale = match stated {
        "Meters" => Some(1.0),
        "Centimeters" => Some(0.01),
        "Millimeters" => Some(0.001),
        "" => None,
        other => {
            return Err(Error::parse_at(
                file,
                1,
                "header",
                "Length Units",
                format!("unknown unit {other:?} (Meters, Centimeters, Millimeters)"),
            ))
        }
    };
    let scale = match (opts.units, file_scale) {
        (Some(u), _) => {
            let said = if stated.is_empty() { "none" } else { stated };
            tracks.note(format!(
                "OptiTrack: positions taken as {} as the caller stated (Length Units in the file: {said}), \
                 scaled to m",
                u.symbol()
            ));
            u.to_meters()
        }
        (None, Some(s)) => {
            tracks.note(format!(
                "OptiTrack: positions in {stated} (Length Units in the file){}",
                if s == 1.0 { "" } else { ", scaled to m" }
            ));
            s
        }
        (None, None) => {
            return Err(Error::parse_at(
                file,
                1,
                "header",
                "Length Units",
                "the export states no length unit: give it (m or mm)",
            ))
        }
    };
    tracks.note(match opts.plane {
        Plane::XZ => {
            "OptiTrack: Y up; plane x = X, plane y = -Z, heading = rotation of the body's +X \
                      about +Y"
                .to_string()
        }
        Plane::XY => {
            "OptiTrack: Z up; plane x = X, plane y = Y, heading = rotation of the body's +X \
                      about +Z"
                .to_string()
        }
    });
    if let Some(space) = meta.get("Coordinate Space").filter(|s| **s != "Global") {
        tracks.note(format!(
            "OptiTrack: Coordinate Space is {space}, not Global: poses are relative to it"
        ));
    }

    // the header rows
    let axis_at = lines
        .iter()
        .position(|l| {
            let c = cells(l);
            c.first() == Some(&"Frame") && c.get(1).is_some_and(|t| t.starts_with("Time"))
        })
        .ok_or_else(|| {
            Error::input(
                file,
                "header",
                "Frame",
                "no column header row (Frame, Time (Seconds), X, Y, Z, ...)",
            )
        })?;
    if axis_at < 2 {
        return Err(Error::parse_at(
            file,
            axis_at + 1,
            "header",
            "Frame",
            "no Type, Name and quantity rows above the column header",
        ));
    }
    let labelled = |label: &str| {
        lines[1..axis_at]
            .iter()
            .map(|l| cells(l))
            .find(|c| c.first() == Some(&label) || c.get(1) == Some(&label))
            .ok_or_else(|| Error::input(file, "header", label, format!("no {label:?} row")))
    };
    let types = labelled("Type")?;
    let names = labelled("Name")?;
    let quantity = cells(lines[axis_at - 1]);
    let axes = cells(lines[axis_at]);
    let time_key = axes[1].to_string();

    let mut bodies: Vec<Body> = Vec::new();
    for (c, &axis) in axes.iter().enumerate().skip(2) {
        if types.get(c) != Some(&"Rigid Body") {
            continue;
        }
        let name = names.get(c).copied().unwrap_or("");
        let slot = match (quantity.get(c).copied(), axis) {
            (Some("Rotation"), "X") => 0,
            (Some("Rotation"), "Y") => 1,
            (Some("Rotation"), "Z") => 2,
            (Some("Rotation"), "W") => 3,
            (Some("Position"), "X") => 4,
            (Some("Position"), "Y") => 5,
            (Some("Position"), "Z") => 6,
            _ => continue,
        };
        if name.is_empty() {
            return Err(Error::parse_at(
                file,
                axis_at + 1,
                "header",
                "Name",
                format!("rigid body column {} has no name", c + 1),
            ));
        }
        let b = match bodies.iter().position(|b| b.name == name) {
            Some(i) => &mut bodies[i],
            None => {
                bodies.push(Body {
                    name: name.to_string(),
                    cols: [None; 7],
                });
                let last = bodies.len() - 1;
                &mut bodies[last]
            }
        };
        b.cols[slot] = Some(c);
    }
    const COLS: [&str; 7] = [
        "Rotation X",
        "Rotation Y",
        "Rotation Z",
        "Rotation W",
        "Position X",
        "Position Y",
        "Position Z",
    ];
    let mut columns = Vec::with_capacity(bodies.len());
    for b in &bodies {
        let mut cols = [0; 7];
        for (k, (slot, c)) in cols.iter_mut().zip(b.cols).enumerate() {
            *slot = c.ok_or_else(|| {
                Error::parse_at(
                    file,
                    axis_at + 1,
                    format!("rigid body {}", b.name),
                    COLS[k],
                    "missing column (rotations must be quaternions)",
                )
            })?;
        }
        columns.push(cols);
        tracks.declare(&b.name);
    }
    if bodies.is_empty() {
        return Err(Error::parse_at(
            file,
            axis_at + 1,
            "header",
            "Type",
            "no Rigid Body columns",
        ));
    }

    for (i, l) in lines.iter().enumerate().skip(axis_at + 1) {
        let line = i + 1;
        if l.trim().is_empty() {
            continue;
        }
        let row = cells(l);
        let t = number(
            file,
            line,
            "frame",
            &time_key,
            row.get(1).copied().unwrap_or(""),
        )?;
        for (b, cols) in bodies.iter().zip(&columns) {
            let raw: Vec<&str> = cols
                .iter()
                .map(|&c| row.get(c).copied().unwrap_or(""))
                .collect();
            if raw.iter().any(|c| c.is_empty()) {
                tracks.missing(&b.name);
                continue;
            }
            let context = format!("rigid body {}", b.name);
            let mut v = [0.0; 7];
            for (k, (slot, cell)) in v.iter_mut().zip(&raw).enumerate() {
                *slot = number(file, line, &context, COLS[k], cell)?;
            }
            let s = pose(&v, scale, opts.plane).ok_or_else(|| {
                Error::parse_at(file, line, &context, "Rotation", "zero quaternion")
            })?;
            tracks.push(&b.name, line, Sample { t, ..s }).map_err(|e| {
                Error::parse_at(
                    file,
                    line,
                    &context,
                    &time_key,
                    format!(
                        "time goes backwards: {t} s after {} s (line {})",
                        e.prev_t, e.prev_at
                    ),
                )
            })?;
        }
    }
    Ok(tracks.finish(file.to_path_buf(), Commands::None))
}

/// The planar pose of a rigid body from quaternion `(qx, qy, qz, qw)` and position `(X, Y, Z)` (in the
/// file's unit, multiplied by `scale`); `None` for a zero quaternion. The time is left 0.
fn pose(v: &[f64; 7], scale: f64, plane: Plane) -> Option<Sample> {
    let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2] + v[3] * v[3]).sqrt();
    if n == 0.0 {
        return None;
    }
    let (qx, qy, qz, qw) = (v[0] / n, v[1] / n, v[2] / n, v[3] / n);
    // the body's +X axis in the capture frame
    let fx = 1.0 - 2.0 * (qy * qy + qz * qz);
    let fy = 2.0 * (qx * qy + qw * qz);
    let fz = 2.0 * (qx * qz - qw * qy);
    let (x, y, theta) = match plane {
        Plane::XZ => (v[4] * scale, -v[6] * scale, (-fz).atan2(fx)),
        Plane::XY => (v[4] * scale, v[5] * scale, fy.atan2(fx)),
    };
    // `+ 0.0` turns a negative zero (from -Z = -0) into 0
    Some(Sample {
        t: 0.0,
        x: x + 0.0,
        y: y + 0.0,
        theta: heading(theta) + 0.0,
        cmd: [0.0; 3],
    })
}
