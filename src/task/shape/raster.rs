//! Rasterisation: which cells of a grid a polygon with holes covers, and cell centres from lattice
//! indices.

/// Cell centres in metres for lattice cells `(column, row)`, centred on the centre of their bounding box.
pub(super) fn centred_cells(lattice: &[(i64, i64)], l_cell: f64) -> Vec<[f64; 2]> {
    let (mut c0, mut c1, mut r0, mut r1) = (i64::MAX, i64::MIN, i64::MAX, i64::MIN);
    for &(c, r) in lattice {
        c0 = c0.min(c);
        c1 = c1.max(c);
        r0 = r0.min(r);
        r1 = r1.max(r);
    }
    let cc = (c0 + c1) as f64 / 2.0;
    let cr = (r0 + r1) as f64 / 2.0;
    lattice
        .iter()
        .map(|&(c, r)| [(c as f64 - cc) * l_cell, (r as f64 - cr) * l_cell])
        .collect()
}

/// The lattice cells `(column, row)` of a grid of `rows` x `cols` cells of side `l_cell`, its first
/// column's left edge at `x0` and its bottom at 0, whose squares lie inside `outer` and outside every hole
/// ([`square_inside`]), row by row.
pub(super) fn polygon_lattice(
    outer: &[[f64; 2]],
    holes: &[Vec<[f64; 2]>],
    x0: f64,
    l_cell: f64,
    rows: usize,
    cols: usize,
) -> Vec<(i64, i64)> {
    let half = l_cell / 2.0;
    let mut lattice = Vec::new();
    for i in 0..rows {
        for j in 0..cols {
            let c = [x0 + (j as f64 + 0.5) * l_cell, (i as f64 + 0.5) * l_cell];
            if square_inside(c, half, outer, holes) {
                lattice.push((j as i64, i as i64));
            }
        }
    }
    lattice
}

/// Even-odd point-in-polygon test.
fn point_in_polygon(p: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let n = poly.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a[1] > p[1]) != (b[1] > p[1]) {
            let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
            if p[0] < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Whether segment ab meets the closed axis-aligned square of centre c and half-side h (Liang-Barsky).
fn segment_meets_square(a: [f64; 2], b: [f64; 2], c: [f64; 2], h: f64) -> bool {
    let d = [b[0] - a[0], b[1] - a[1]];
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for k in 0..2 {
        let lo = c[k] - h - a[k];
        let hi = c[k] + h - a[k];
        if d[k] == 0.0 {
            if lo > 0.0 || hi < 0.0 {
                return false;
            }
        } else {
            let (mut ta, mut tb) = (lo / d[k], hi / d[k]);
            if ta > tb {
                std::mem::swap(&mut ta, &mut tb);
            }
            t0 = t0.max(ta);
            t1 = t1.min(tb);
            if t0 > t1 {
                return false;
            }
        }
    }
    true
}

/// Whether the square of centre c and half-side `half` lies inside `outer` and outside every hole: its
/// centre and corners are, and no polygon edge meets it. The square is shrunk by a hair so that edges lying
/// exactly on grid lines do not exclude the cells they bound.
pub(super) fn square_inside(
    c: [f64; 2],
    half: f64,
    outer: &[[f64; 2]],
    holes: &[Vec<[f64; 2]>],
) -> bool {
    let h = half * (1.0 - 1e-7);
    let inside = |p: [f64; 2]| {
        point_in_polygon(p, outer) && !holes.iter().any(|hole| point_in_polygon(p, hole))
    };
    let points = [
        c,
        [c[0] - h, c[1] - h],
        [c[0] + h, c[1] - h],
        [c[0] + h, c[1] + h],
        [c[0] - h, c[1] + h],
    ];
    if !points.iter().all(|&p| inside(p)) {
        return false;
    }
    let edges_clear = |poly: &[[f64; 2]]| {
        let n = poly.len();
        (0..n).all(|i| !segment_meets_square(poly[i], poly[(i + 1) % n], c, h))
    };
    edges_clear(outer) && holes.iter().all(|hole| edges_clear(hole))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_on_grid_lines_is_inside() {
        let outer = [[0.0, 0.0], [2.0, 0.0], [2.0, 2.0], [0.0, 2.0]];
        assert!(square_inside([0.5, 0.5], 0.5, &outer, &[]));
        assert!(!square_inside([2.5, 0.5], 0.5, &outer, &[]));
    }
}
