//! A placed shape and its per-step queries (nearest cell, inside, cells within a radius), answered through
//! a [`BucketGrid`] without allocating.

use super::ShapePlacement;
use crate::spatial::BucketGrid;

/// A shape placed in the arena, with a uniform bucket grid over its cells for fast queries.
#[derive(Debug, Clone)]
pub struct PlacedShape {
    name: String,
    pub(super) cells: Vec<[f64; 2]>,
    /// Scaled, unrotated cell centres (for the outline's lattice).
    pub(super) local: Vec<[f64; 2]>,
    pub(super) l_cell: f64,
    pub(super) placement: ShapePlacement,
    grid: BucketGrid,
}

impl PlacedShape {
    /// A placed shape with its bucket grid.
    pub(super) fn build(
        name: String,
        cells: Vec<[f64; 2]>,
        local: Vec<[f64; 2]>,
        l_cell: f64,
        placement: ShapePlacement,
    ) -> PlacedShape {
        let grid = BucketGrid::new(&cells, l_cell);
        PlacedShape {
            name,
            cells,
            local,
            l_cell,
            placement,
            grid,
        }
    }

    /// The shape's name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Cell centres in arena coordinates (metres).
    pub fn cells(&self) -> &[[f64; 2]] {
        &self.cells
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.cells.len()
    }

    /// Whether the shape has no cells (never for shapes from the loaders).
    pub fn is_empty(&self) -> bool {
        self.cells.is_empty()
    }

    /// Side of a cell in metres (scaled).
    pub fn l_cell(&self) -> f64 {
        self.l_cell
    }

    /// The placement this shape was made with.
    pub fn placement(&self) -> &ShapePlacement {
        &self.placement
    }

    /// Distance from a cell centre within which a point counts as inside: sqrt(2) l_cell / 2.
    pub fn inside_radius(&self) -> f64 {
        self.l_cell * std::f64::consts::FRAC_1_SQRT_2
    }

    /// The index of the cell whose centre is nearest to `p`, and its distance. For an empty shape (never
    /// from the loaders): `(0, f64::INFINITY)`.
    pub fn nearest_cell(&self, p: [f64; 2]) -> (usize, f64) {
        let g = &self.grid;
        let (bx, by) = g.bucket_of(p);
        let (bx, by) = (bx as isize, by as isize);
        let (nx, ny) = (g.nx as isize, g.ny as isize);
        let mut best = (0usize, f64::INFINITY);
        let visit = |x: isize, y: isize, best: &mut (usize, f64)| {
            if x < 0 || y < 0 || x >= nx || y >= ny {
                return;
            }
            for &i in g.bucket(x as usize, y as usize) {
                let c = self.cells[i as usize];
                let d2 = (c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2);
                if d2 < best.1 || (d2 == best.1 && (i as usize) < best.0) {
                    *best = (i as usize, d2);
                }
            }
        };
        // p's squared distance to the grid's box: for a point outside it (most of an ARM's grid around a
        // small shape), every cell c satisfies |c - p|^2 >= |c - p'|^2 + |p - p'|^2, p' the projection
        // of p onto the box (a convex set holding every cell).
        let out2: f64 = (0..2)
            .map(|a| {
                let (lo, hi) = (g.origin[a], g.origin[a] + g.size * [g.nx, g.ny][a] as f64);
                let d = (lo - p[a]).max(p[a] - hi).max(0.0);
                d * d
            })
            .sum();
        let max_ring = nx.max(ny);
        for k in 0..=max_ring {
            // Every point of a bucket in ring k is at least (k - 1) bucket sizes from p' (p itself when it
            // is inside the box), which lies in p's clamped bucket.
            if k > 0 {
                let bound = (k - 1) as f64 * g.size;
                if bound * bound + out2 > best.1 {
                    break;
                }
            }
            if k == 0 {
                visit(bx, by, &mut best);
                continue;
            }
            for x in bx - k..=bx + k {
                visit(x, by - k, &mut best);
                visit(x, by + k, &mut best);
            }
            for y in by - k + 1..=by + k - 1 {
                visit(bx - k, y, &mut best);
                visit(bx + k, y, &mut best);
            }
        }
        (best.0, best.1.sqrt())
    }

    /// Whether `p` is inside the shape: the nearest cell centre is within sqrt(2) l_cell / 2.
    pub fn is_inside(&self, p: [f64; 2]) -> bool {
        self.nearest_cell(p).1 <= self.inside_radius()
    }

    /// Call `f(index, distance)` for every cell whose centre is within `radius` of `p`, in no particular
    /// order; allocates nothing.
    pub fn for_each_cell_within(&self, p: [f64; 2], radius: f64, mut f: impl FnMut(usize, f64)) {
        let g = &self.grid;
        if self.cells.is_empty()
            || radius.is_nan()
            || radius < 0.0
            || !p[0].is_finite()
            || !p[1].is_finite()
        {
            return;
        }
        let (x0, y0) = g.bucket_of([p[0] - radius, p[1] - radius]);
        let (x1, y1) = g.bucket_of([p[0] + radius, p[1] + radius]);
        let r2 = radius * radius;
        for y in y0..=y1 {
            for x in x0..=x1 {
                for &i in g.bucket(x, y) {
                    let c = self.cells[i as usize];
                    let d2 = (c[0] - p[0]).powi(2) + (c[1] - p[1]).powi(2);
                    if d2 <= r2 {
                        f(i as usize, d2.sqrt());
                    }
                }
            }
        }
    }
}
