//! What the robots cover: the cells only one robot occupies, the covered area of the shape, and the
//! assembly metrics.

use super::{Assembly, AREA_SUBSAMPLES};
use crate::sim::Contacts;
use crate::spatial::View;

impl Assembly {
    /// The difference reward's unit for a robot at `p` (after [`Self::update_occupancy`], which counted
    /// it): the cells within the occupancy radius that no other robot occupies, per cell a lone robot can
    /// occupy. See [`AssemblySpec::difference_reward`].
    pub fn own_coverage(&self, p: [f64; 2]) -> f64 {
        let r = self.occupancy_radius();
        let mut own = 0usize;
        self.shape.for_each_cell_within(p, r, |c, _| {
            own += usize::from(self.occupants[c] == 1);
        });
        let l = self.shape.l_cell();
        own as f64 / (std::f64::consts::PI * r * r / (l * l))
    }

    /// The fraction of the area of the shape's cells (their union of squares) that lies within the
    /// occupancy radius of some robot at `positions`: the coverage with the cell grid taken out.
    ///
    /// The paper's coverage counts cell centres, so a robot's count depends on where it sits on the grid:
    /// a disc of radius 2.2 cells covers 13 centres when centred on one and 16 when centred on a corner.
    /// This measure counts area instead. A cell wholly within the radius of one robot counts whole, a cell
    /// that no disc reaches counts nothing, and a cell a disc's edge crosses counts the share of its
    /// [`AREA_SUBSAMPLES`]^2 sub-cell centres within the radius of a robot. The error per crossed cell is
    /// about one sub-cell.
    pub fn area_coverage(&self, positions: &[[f64; 2]]) -> f64 {
        let cells = self.shape.cells();
        if cells.is_empty() {
            return 0.0;
        }
        // per cell: wholly inside some disc, or one bit per sub-cell centre within reach of a robot
        let mut full = vec![false; cells.len()];
        let mut bits = vec![[0u8; AREA_SUBSAMPLES]; cells.len()];
        for q in positions {
            self.for_each_disc_cell(*q, |c, b| match b {
                None => full[c] = true,
                Some(b) => {
                    for (row, b) in bits[c].iter_mut().zip(b) {
                        *row |= b;
                    }
                }
            });
        }
        let area: f64 = full
            .iter()
            .zip(&bits)
            .map(|(&f, b)| if f { 1.0 } else { sub_cell_share(b) })
            .sum();
        area / cells.len() as f64
    }

    /// [`Self::area_coverage`] of a lone robot at `p`, without the per-cell buffers: the searches of
    /// [`super::packing`] call it for every candidate point.
    pub fn disc_area(&self, p: [f64; 2]) -> f64 {
        let n = self.shape.cells().len();
        if n == 0 {
            return 0.0;
        }
        let mut area = 0.0;
        self.for_each_disc_cell(p, |_, b| {
            area += b.map_or(1.0, |b| sub_cell_share(&b));
        });
        area / n as f64
    }

    /// Every cell the disc of the occupancy radius around `q` reaches, with `None` when it covers the whole
    /// cell, else the sub-cell centres it covers: a byte per row of [`AREA_SUBSAMPLES`] sub-cells, one bit
    /// per column.
    fn for_each_disc_cell(
        &self,
        q: [f64; 2],
        mut f: impl FnMut(usize, Option<[u8; AREA_SUBSAMPLES]>),
    ) {
        const M: usize = AREA_SUBSAMPLES;
        let cells = self.shape.cells();
        let r = self.occupancy_radius();
        let r2 = r * r;
        let l = self.shape.l_cell();
        let half_diag = l * std::f64::consts::FRAC_1_SQRT_2;
        // column of the sub-cell centre at x in a cell centred at gx: x_i = gx + ((i + 0.5) / M - 0.5) l
        let col = |x: f64, gx: f64| ((x - gx) / l + 0.5) * M as f64 - 0.5;
        self.shape.for_each_cell_within(q, r + half_diag, |c, d| {
            if d + half_diag <= r {
                f(c, None);
                return;
            }
            let g = cells[c];
            let mut bits = [0u8; M];
            for (j, row) in bits.iter_mut().enumerate() {
                let y = g[1] + ((j as f64 + 0.5) / M as f64 - 0.5) * l;
                let dy2 = (q[1] - y).powi(2);
                if dy2 > r2 {
                    continue;
                }
                let w = (r2 - dy2).sqrt();
                let lo = col(q[0] - w, g[0]).ceil().max(0.0);
                let hi = col(q[0] + w, g[0]).floor().min(M as f64 - 1.0);
                if lo <= hi {
                    let (lo, hi) = (lo as u32, hi as u32);
                    *row = ((u16::MAX >> (15 - hi)) & !((1u16 << lo) - 1)) as u8;
                }
            }
            f(c, Some(bits));
        });
    }

    /// The metrics of [`METRICS`](super::METRICS), into `out`.
    pub fn metrics(&self, view: &View, contacts: &Contacts, out: &mut Vec<f64>) {
        out.clear();
        let n = view.len();
        let cov =
            self.occupied.iter().filter(|&&o| o).count() as f64 / self.occupied.len().max(1) as f64;
        let inside = view
            .positions
            .iter()
            .filter(|p| self.shape.is_inside(**p))
            .count() as f64
            / n.max(1) as f64;
        let mut close = 0usize;
        for i in 0..n {
            for j in i + 1..n {
                if view.arena.distance(view.positions[i], view.positions[j]) < self.r_avoid {
                    close += 1;
                }
            }
        }
        // discrete Voronoi: every cell to its nearest robot; the variance of the areas over robots
        let mut area = vec![0.0f64; n];
        for c in self.shape.cells() {
            let mut best = (f64::INFINITY, 0usize);
            for (i, p) in view.positions.iter().enumerate() {
                let d = (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2);
                if d < best.0 {
                    best = (d, i);
                }
            }
            if n > 0 {
                area[best.1] += self.shape.l_cell() * self.shape.l_cell();
            }
        }
        let mean = area.iter().sum::<f64>() / n.max(1) as f64;
        let var = area.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / n.max(1) as f64;
        let area_cov = self.area_coverage(view.positions);
        out.extend_from_slice(&[
            cov,
            inside,
            close as f64,
            contacts.pairs.len() as f64,
            var,
            area_cov,
        ]);
    }
}

/// The share of a cell's sub-cell centres set in `bits` (a byte per row).
fn sub_cell_share(bits: &[u8; AREA_SUBSAMPLES]) -> f64 {
    let hit: u32 = bits.iter().map(|b| b.count_ones()).sum();
    hit as f64 / (AREA_SUBSAMPLES * AREA_SUBSAMPLES) as f64
}
