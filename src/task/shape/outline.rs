//! The outline of a placed shape: the boundary of the union of its cell squares, traced on the cell
//! lattice.

use super::PlacedShape;
use std::collections::{BTreeMap, HashSet};

impl PlacedShape {
    /// The boundary of the union of the cell squares, as segments in arena coordinates (collinear
    /// neighbouring edges merged). The cells are assumed to lie on a lattice of spacing `l_cell`, as the
    /// loaders' cells do.
    pub fn outline(&self) -> Vec<[[f64; 2]; 2]> {
        let Some(&base) = self.local.first() else {
            return Vec::new();
        };
        let l = self.l_cell;
        let keys: Vec<(i64, i64)> = self
            .local
            .iter()
            .map(|c| {
                (
                    ((c[0] - base[0]) / l).round() as i64,
                    ((c[1] - base[1]) / l).round() as i64,
                )
            })
            .collect();
        let set: HashSet<(i64, i64)> = keys.iter().copied().collect();
        // Corner lattice: cell (i, j) spans corners i..i+1 by j..j+1.
        let mut vertical: BTreeMap<i64, Vec<i64>> = BTreeMap::new();
        let mut horizontal: BTreeMap<i64, Vec<i64>> = BTreeMap::new();
        for &(i, j) in &set {
            if !set.contains(&(i - 1, j)) {
                vertical.entry(i).or_default().push(j);
            }
            if !set.contains(&(i + 1, j)) {
                vertical.entry(i + 1).or_default().push(j);
            }
            if !set.contains(&(i, j - 1)) {
                horizontal.entry(j).or_default().push(i);
            }
            if !set.contains(&(i, j + 1)) {
                horizontal.entry(j + 1).or_default().push(i);
            }
        }
        let (sin, cos) = self.placement.rotation.sin_cos();
        let off = self.placement.offset;
        let world = |ci: f64, cj: f64| {
            let x = base[0] + (ci - 0.5) * l;
            let y = base[1] + (cj - 0.5) * l;
            [cos * x - sin * y + off[0], sin * x + cos * y + off[1]]
        };
        let mut out = Vec::new();
        let mut runs = |lines: BTreeMap<i64, Vec<i64>>, vertical: bool| {
            for (line, mut starts) in lines {
                starts.sort_unstable();
                starts.dedup();
                let mut k = 0;
                while k < starts.len() {
                    let a = starts[k];
                    let mut b = a + 1;
                    k += 1;
                    while k < starts.len() && starts[k] == b {
                        b += 1;
                        k += 1;
                    }
                    let (p, q) = if vertical {
                        (world(line as f64, a as f64), world(line as f64, b as f64))
                    } else {
                        (world(a as f64, line as f64), world(b as f64, line as f64))
                    };
                    out.push([p, q]);
                }
            }
        };
        runs(vertical, true);
        runs(horizontal, false);
        out
    }
}

#[cfg(test)]
mod tests {
    use crate::task::shape::{Shape, ShapePlacement};

    #[test]
    fn outline_of_two_cells() {
        let shape = Shape::new("two", vec![[0.0, 0.0], [1.0, 0.0]], 1.0).unwrap();
        let placed = shape.placed(&ShapePlacement::default());
        let segs = placed.outline();
        // Two vertical ends, two merged horizontal sides.
        assert_eq!(segs.len(), 4);
        let perimeter: f64 = segs
            .iter()
            .map(|s| (s[1][0] - s[0][0]).hypot(s[1][1] - s[0][1]))
            .sum();
        assert!((perimeter - 6.0).abs() < 1e-12);
    }
}
