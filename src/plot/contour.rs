//! Level sets of a gridded scalar field by marching squares, for the contour lines of heat maps (ARM and
//! critic maps).
//!
//! The grid follows [`super::HeatMap`]: `values[iy * nx + ix]` is the value at the centre of cell
//! `(ix, iy)` of an `nx x ny` tiling of the extent, `iy = 0` at `ymin`. Corners at or above the level count
//! as inside; crossings are placed by linear interpolation along cell edges; saddle cells are resolved by the
//! mean of their four corners. Cells with a non-finite corner produce no segment, so NaN holes open the lines
//! around them. Segments are chained into polylines through the grid edges they share, so a level set that
//! does not touch the grid boundary or a hole comes back as one closed line.

use super::Extent;
use crate::error::{Error, Result};
use std::collections::HashMap;

/// One connected piece of a level set.
#[derive(Debug, Clone, PartialEq)]
pub struct ContourLine {
    /// The level.
    pub level: f64,
    /// Points in world coordinates; for a closed line the last point equals the first.
    pub points: Vec<[f64; 2]>,
    /// Whether the line closes on itself.
    pub closed: bool,
}

/// A grid edge: horizontal (`(ix, iy)`-`(ix + 1, iy)`) or vertical (`(ix, iy)`-`(ix, iy + 1)`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
enum Edge {
    H(usize, usize),
    V(usize, usize),
}

/// The level set `value == level` of the grid, as polylines.
///
/// Errors when `values` does not hold `nx * ny` numbers or the level is not finite; a grid smaller than
/// 2 x 2 has no cells and gives no lines.
pub fn contour_lines(
    values: &[f64],
    nx: usize,
    ny: usize,
    extent: &Extent,
    level: f64,
) -> Result<Vec<ContourLine>> {
    if nx.checked_mul(ny) != Some(values.len()) {
        return Err(Error::Invalid(format!(
            "contour: {} values for a {nx} x {ny} grid",
            values.len()
        )));
    }
    if !level.is_finite() {
        return Err(Error::Invalid(format!(
            "contour: level {level} is not finite"
        )));
    }
    if nx < 2 || ny < 2 {
        return Ok(Vec::new());
    }
    let v = |ix: usize, iy: usize| values[iy * nx + ix];
    let (dx, dy) = (extent.width() / nx as f64, extent.height() / ny as f64);
    let centre = |ix: usize, iy: usize| {
        [
            extent.xmin + (ix as f64 + 0.5) * dx,
            extent.ymin + (iy as f64 + 0.5) * dy,
        ]
    };
    let crossing = |edge: Edge| {
        let (a, b) = match edge {
            Edge::H(i, j) => ((i, j), (i + 1, j)),
            Edge::V(i, j) => ((i, j), (i, j + 1)),
        };
        let (va, vb) = (v(a.0, a.1), v(b.0, b.1));
        let t = ((level - va) / (vb - va)).clamp(0.0, 1.0);
        let (pa, pb) = (centre(a.0, a.1), centre(b.0, b.1));
        [pa[0] + t * (pb[0] - pa[0]), pa[1] + t * (pb[1] - pa[1])]
    };

    let mut segments: Vec<[Edge; 2]> = Vec::new();
    for j in 0..ny - 1 {
        for i in 0..nx - 1 {
            let corners = [v(i, j), v(i + 1, j), v(i + 1, j + 1), v(i, j + 1)];
            if corners.iter().any(|c| !c.is_finite()) {
                continue;
            }
            let case = corners
                .iter()
                .enumerate()
                .fold(0u8, |acc, (k, &c)| acc | (u8::from(c >= level) << k));
            let (bottom, right, top, left) = (
                Edge::H(i, j),
                Edge::V(i + 1, j),
                Edge::H(i, j + 1),
                Edge::V(i, j),
            );
            let centre_inside = corners.iter().sum::<f64>() / 4.0 >= level;
            match case {
                1 | 14 => segments.push([left, bottom]),
                2 | 13 => segments.push([bottom, right]),
                3 | 12 => segments.push([left, right]),
                4 | 11 => segments.push([right, top]),
                6 | 9 => segments.push([bottom, top]),
                7 | 8 => segments.push([left, top]),
                5 if centre_inside => segments.extend([[bottom, right], [left, top]]),
                5 => segments.extend([[left, bottom], [right, top]]),
                10 if centre_inside => segments.extend([[left, bottom], [right, top]]),
                10 => segments.extend([[bottom, right], [left, top]]),
                _ => {}
            }
        }
    }
    Ok(chain(&segments)
        .into_iter()
        .map(|(edges, closed)| ContourLine {
            level,
            points: edges.into_iter().map(crossing).collect(),
            closed,
        })
        .collect())
}

/// Join segments that share an edge crossing into polylines: open ones first (walked from an end), then
/// the closed loops (which repeat their first edge at the end).
fn chain(segments: &[[Edge; 2]]) -> Vec<(Vec<Edge>, bool)> {
    let mut at: HashMap<Edge, Vec<usize>> = HashMap::new();
    for (k, seg) in segments.iter().enumerate() {
        for e in seg {
            at.entry(*e).or_default().push(k);
        }
    }
    let mut used = vec![false; segments.len()];
    let mut lines = Vec::new();
    let walk = |start: usize, from: Edge, used: &mut [bool]| {
        let mut edges = vec![from];
        let (mut seg, mut here) = (start, from);
        loop {
            used[seg] = true;
            let [a, b] = segments[seg];
            here = if a == here { b } else { a };
            edges.push(here);
            match at[&here].iter().find(|&&s| !used[s]) {
                Some(&next) => seg = next,
                None => break,
            }
        }
        let closed = edges.len() > 2 && edges.first() == edges.last();
        (edges, closed)
    };
    let ends: Vec<(usize, Edge)> = segments
        .iter()
        .enumerate()
        .flat_map(|(k, seg)| seg.iter().map(move |e| (k, *e)))
        .filter(|(_, e)| at[e].len() == 1)
        .collect();
    for (k, e) in ends {
        if !used[k] {
            lines.push(walk(k, e, &mut used));
        }
    }
    for k in 0..segments.len() {
        if !used[k] {
            lines.push(walk(k, segments[k][0], &mut used));
        }
    }
    lines
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `r = |(x, y)|` sampled on cell centres of [-1, 1]^2.
    fn radial(n: usize) -> (Vec<f64>, Extent) {
        let extent = Extent::new(-1.0, 1.0, -1.0, 1.0);
        let d = 2.0 / n as f64;
        let values = (0..n * n)
            .map(|k| {
                let (x, y) = (
                    -1.0 + ((k % n) as f64 + 0.5) * d,
                    -1.0 + ((k / n) as f64 + 0.5) * d,
                );
                x.hypot(y)
            })
            .collect();
        (values, extent)
    }

    #[test]
    fn radial_field_gives_one_closed_circle_at_the_level() {
        let n = 41;
        let (values, extent) = radial(n);
        let lines = contour_lines(&values, n, n, &extent, 0.5).unwrap();
        assert_eq!(lines.len(), 1);
        let line = &lines[0];
        assert!(line.closed);
        assert_eq!(line.points.first(), line.points.last());
        let cell = 2.0 / n as f64;
        for p in &line.points {
            assert!((p[0].hypot(p[1]) - 0.5).abs() < cell, "{p:?}");
        }
        // It goes all the way round.
        let mut angles: Vec<f64> = line.points.iter().map(|p| p[1].atan2(p[0])).collect();
        angles.sort_by(f64::total_cmp);
        let widest_gap = angles.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
        assert!(widest_gap < 0.2, "{widest_gap}");
    }

    #[test]
    fn level_set_through_the_boundary_is_open() {
        let n = 20;
        let (values, extent) = radial(n);
        let lines = contour_lines(&values, n, n, &extent, 1.2).unwrap();
        assert_eq!(lines.len(), 4);
        assert!(lines.iter().all(|l| !l.closed));
    }

    #[test]
    fn nan_cells_are_skipped_and_bad_shapes_rejected() {
        let n = 21;
        let (mut values, extent) = radial(n);
        values[10 * n + 5] = f64::NAN;
        let lines = contour_lines(&values, n, n, &extent, 0.5).unwrap();
        assert!(!lines.is_empty());
        assert!(lines
            .iter()
            .flat_map(|l| &l.points)
            .all(|p| p.iter().all(|v| v.is_finite())));
        assert!(contour_lines(&values, n, n + 1, &extent, 0.5).is_err());
        assert!(contour_lines(&values, n, n, &extent, f64::NAN).is_err());
        assert!(contour_lines(&[], 0, 0, &extent, 0.5).unwrap().is_empty());
    }
}
