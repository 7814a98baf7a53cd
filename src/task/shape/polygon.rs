//! Polygon shapes: a TOML file with an outer polygon and optional holes (the format is in the [module
//! documentation](super)), read key by key and checked polygon by polygon, then rasterised
//! ([`super::raster`]).

use super::raster::{centred_cells, polygon_lattice};
use super::{bounds, file_stem, Shape, DEFAULT_CELLS_TALL, DEFAULT_HEIGHT_M, MAX_GRID_CELLS};
use crate::error::{Error, Result};
use std::path::Path;

/// The contents of a polygon shape file (keys are checked, and each value converted, one by one so that
/// errors name the key).
#[derive(Debug, Clone)]
struct PolygonFile {
    name: Option<String>,
    height_m: Option<f64>,
    cells_tall: Option<i64>,
    outer: Vec<[f64; 2]>,
    holes: Vec<Vec<[f64; 2]>>,
}

/// The keys a polygon file may hold.
const POLYGON_KEYS: [&str; 5] = ["name", "height_m", "cells_tall", "outer", "holes"];

impl Shape {
    /// Rasterise a polygon shape file; see the module documentation for the format.
    pub fn from_polygon_file(path: impl AsRef<Path>) -> Result<Shape> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let table: toml::Table = toml::from_str(&text)
            .map_err(|e| Error::input(path, "toml", "syntax", toml_message(&e)))?;
        if let Some(key) = table.keys().find(|k| !POLYGON_KEYS.contains(&k.as_str())) {
            return Err(Error::input(
                path,
                "shape file",
                key.as_str(),
                format!("unknown key (expected one of {})", POLYGON_KEYS.join(", ")),
            ));
        }
        let file = PolygonFile {
            name: field_value(path, &table, "name")?,
            height_m: field_value(path, &table, "height_m")?,
            cells_tall: field_value(path, &table, "cells_tall")?,
            outer: field_value(path, &table, "outer")?
                .ok_or_else(|| Error::input(path, "shape file", "outer", "missing"))?,
            holes: field_value(path, &table, "holes")?.unwrap_or_default(),
        };
        let name = match file.name {
            Some(n) if n.trim().is_empty() => {
                return Err(Error::input(path, "shape file", "name", "empty"))
            }
            Some(n) => n,
            None => file_stem(path),
        };
        let height_m = file.height_m.unwrap_or(DEFAULT_HEIGHT_M);
        if !(height_m.is_finite() && height_m > 0.0) {
            return Err(Error::input(
                path,
                "shape file",
                "height_m",
                format!("must be finite and positive, got {height_m}"),
            ));
        }
        let cells_tall = file.cells_tall.unwrap_or(DEFAULT_CELLS_TALL as i64);
        if !(1..=100_000).contains(&cells_tall) {
            return Err(Error::input(
                path,
                "shape file",
                "cells_tall",
                format!("must be between 1 and 100000, got {cells_tall}"),
            ));
        }
        let outer = clean_polygon(path, "outer", &file.outer)?;
        let holes = file
            .holes
            .iter()
            .enumerate()
            .map(|(k, h)| clean_polygon(path, &format!("holes[{k}]"), h))
            .collect::<Result<Vec<_>>>()?;

        // Scale so that the outer polygon is height_m tall, bottom-left of its bounding box at the origin.
        let (lo, hi) = bounds(&outer);
        if hi[1] - lo[1] <= 0.0 || hi[0] - lo[0] <= 0.0 {
            return Err(Error::input(
                path,
                "outer",
                "outer",
                "degenerate: zero height or width",
            ));
        }
        let s = height_m / (hi[1] - lo[1]);
        let tf = |p: &[f64; 2]| [(p[0] - lo[0]) * s, (p[1] - lo[1]) * s];
        let outer: Vec<[f64; 2]> = outer.iter().map(tf).collect();
        let holes: Vec<Vec<[f64; 2]>> = holes.iter().map(|h| h.iter().map(tf).collect()).collect();
        let width = (hi[0] - lo[0]) * s;

        let l_cell = height_m / cells_tall as f64;
        let rows = cells_tall as usize;
        let cols = (width / l_cell + 1e-9).floor() as usize;
        if cols == 0 {
            return Err(Error::input(
                path,
                "outer",
                "outer",
                format!("the shape is narrower ({width:.4} m) than one cell ({l_cell:.4} m)"),
            ));
        }
        if rows.saturating_mul(cols) > MAX_GRID_CELLS {
            return Err(Error::input(
                path,
                "shape file",
                "cells_tall",
                format!("grid of {rows} x {cols} cells is too large"),
            ));
        }
        // Centre the grid horizontally in the bounding box so that symmetric shapes stay symmetric.
        let gx0 = (width - cols as f64 * l_cell) / 2.0;
        let lattice = polygon_lattice(&outer, &holes, gx0, l_cell, rows, cols);
        if lattice.is_empty() {
            return Err(Error::input(
                path,
                "outer",
                "outer",
                format!("no cell of {l_cell:.4} m fits inside the shape"),
            ));
        }
        Ok(Shape {
            name,
            cells: centred_cells(&lattice, l_cell),
            l_cell,
        })
    }
}

/// The value of top-level `key` of a shape file, converted to `T`; `None` when absent.
fn field_value<T: serde::de::DeserializeOwned>(
    path: &Path,
    table: &toml::Table,
    key: &str,
) -> Result<Option<T>> {
    match table.get(key) {
        None => Ok(None),
        Some(v) => v
            .clone()
            .try_into()
            .map(Some)
            .map_err(|e: toml::de::Error| Error::input(path, "shape file", key, toml_message(&e))),
    }
}

/// A TOML error as one line.
fn toml_message(e: &toml::de::Error) -> String {
    e.to_string()
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// Check a polygon from a shape file: finite vertices, a closing duplicate and repeated vertices dropped, at
/// least 3 vertices, non-zero area, no crossing edges.
fn clean_polygon(path: &Path, field: &str, raw: &[[f64; 2]]) -> Result<Vec<[f64; 2]>> {
    if let Some(i) = raw
        .iter()
        .position(|v| !(v[0].is_finite() && v[1].is_finite()))
    {
        return Err(Error::input(
            path,
            field,
            format!("{field}[{i}]"),
            format!("vertex [{}, {}] is not finite", raw[i][0], raw[i][1]),
        ));
    }
    let mut poly: Vec<[f64; 2]> = Vec::with_capacity(raw.len());
    for v in raw {
        if poly.last() != Some(v) {
            poly.push(*v);
        }
    }
    while poly.len() > 1 && poly.first() == poly.last() {
        poly.pop();
    }
    if poly.len() < 3 {
        return Err(Error::input(
            path,
            field,
            field,
            format!(
                "degenerate: {} distinct vertices, need at least 3",
                poly.len()
            ),
        ));
    }
    let (lo, hi) = bounds(&poly);
    let extent = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    let area = signed_area(&poly).abs();
    if area.is_nan() || area <= 1e-12 * extent * extent {
        return Err(Error::input(path, field, field, "degenerate: zero area"));
    }
    let n = poly.len();
    if n <= 2000 {
        for a in 0..n {
            for b in a + 1..n {
                // Skip neighbouring edges (which share a vertex).
                if b == a + 1 || (a == 0 && b == n - 1) {
                    continue;
                }
                if segments_cross(poly[a], poly[(a + 1) % n], poly[b], poly[(b + 1) % n]) {
                    return Err(Error::input(
                        path,
                        field,
                        field,
                        format!("degenerate: edges {a} and {b} cross"),
                    ));
                }
            }
        }
    }
    Ok(poly)
}

fn signed_area(poly: &[[f64; 2]]) -> f64 {
    let n = poly.len();
    (0..n)
        .map(|i| {
            let (p, q) = (poly[i], poly[(i + 1) % n]);
            p[0] * q[1] - q[0] * p[1]
        })
        .sum::<f64>()
        / 2.0
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Whether segments pq and rs intersect (touching included).
fn segments_cross(p: [f64; 2], q: [f64; 2], r: [f64; 2], s: [f64; 2]) -> bool {
    let d1 = cross(r, s, p);
    let d2 = cross(r, s, q);
    let d3 = cross(p, q, r);
    let d4 = cross(p, q, s);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    let on = |a: [f64; 2], b: [f64; 2], c: [f64; 2], d: f64| {
        d == 0.0
            && c[0] >= a[0].min(b[0])
            && c[0] <= a[0].max(b[0])
            && c[1] >= a[1].min(b[1])
            && c[1] <= a[1].max(b[1])
    };
    on(r, s, p, d1) || on(r, s, q, d2) || on(p, q, r, d3) || on(p, q, s, d4)
}
