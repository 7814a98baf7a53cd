//! Neighbour lists of every agent of a [`Frame`] at once.
//!
//! One pass builds, for every agent, the list of the other agents within a radius, with their minimum-image
//! displacement and distance, sorted by agent index (so sums over neighbours do not depend on how they were
//! found). Periodic arenas with at least three cells of the radius per side use a cell grid (`O(N)` per
//! build at fixed density, what the 400-particle Vicsek runs need); everything else is checked pair by pair
//! (`O(N^2)`, cheaper for the 50 prey of the pursuit worlds).

use super::Frame;
use crate::world::Arena;

/// One neighbour of an agent.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nb {
    /// Its index in the frame.
    pub j: u32,
    /// Its position relative to the agent (minimum image on the torus).
    pub d: [f64; 2],
    /// Its distance.
    pub dist: f64,
}

/// The period of the arena's metric (`None`: plain differences).
#[inline]
fn period(arena: Arena) -> Option<f64> {
    match arena {
        Arena::Torus { size } => Some(size),
        Arena::Walled { .. } => None,
    }
}

/// `q - p`, the minimum image on a torus of side `period`: the same as [`Arena::delta`] for points within
/// the arena (or up to half a period outside it), without the rounding calls that dominate the grid build.
#[inline]
fn delta(period: Option<f64>, p: [f64; 2], q: [f64; 2]) -> [f64; 2] {
    let mut d = [q[0] - p[0], q[1] - p[1]];
    if let Some(l) = period {
        let h = 0.5 * l;
        for c in &mut d {
            if *c >= h {
                *c -= l;
                if *c >= h {
                    *c -= l * (*c / l).round();
                }
            } else if *c < -h {
                *c += l;
                if *c < -h {
                    *c -= l * (*c / l).round();
                }
            }
        }
    }
    d
}

/// Neighbour lists of every agent of a frame (compressed rows), rebuilt by [`Neighbours::build`].
#[derive(Debug, Default, Clone)]
pub struct Neighbours {
    start: Vec<usize>,
    items: Vec<Nb>,
    cell_start: Vec<usize>,
    cell_items: Vec<u32>,
    cell_of: Vec<usize>,
}

impl Neighbours {
    /// Rebuild the lists: every pair of agents strictly closer than `radius`.
    pub fn build(&mut self, frame: &Frame, radius: f64) {
        let n = frame.pos.len();
        self.start.clear();
        self.items.clear();
        self.start.reserve(n + 1);
        let cells = match frame.arena {
            Arena::Torus { size } if radius > 0.0 => (size / radius).floor() as usize,
            _ => 0,
        };
        if cells >= 3 && n > 64 {
            self.build_grid(frame, radius, cells);
        } else {
            self.build_pairs(frame, radius);
        }
    }

    fn build_pairs(&mut self, frame: &Frame, radius: f64) {
        let r2 = radius * radius;
        let period = period(frame.arena);
        for (i, &p) in frame.pos.iter().enumerate() {
            self.start.push(self.items.len());
            for (j, &q) in frame.pos.iter().enumerate() {
                if i == j {
                    continue;
                }
                let d = delta(period, p, q);
                let d2 = d[0] * d[0] + d[1] * d[1];
                if d2 < r2 {
                    self.items.push(Nb {
                        j: j as u32,
                        d,
                        dist: d2.sqrt(),
                    });
                }
            }
        }
        self.start.push(self.items.len());
    }

    fn build_grid(&mut self, frame: &Frame, radius: f64, cells: usize) {
        let size = match frame.arena {
            Arena::Torus { size } => size,
            Arena::Walled { .. } => unreachable!("grid only on the torus"),
        };
        let n = frame.pos.len();
        let h = size / 2.0;
        let cell = |x: f64| {
            (((x + h) / size * cells as f64).floor() as isize).rem_euclid(cells as isize) as usize
        };
        // counting sort of the agents into cells
        self.cell_of.clear();
        self.cell_start.clear();
        self.cell_start.resize(cells * cells + 1, 0);
        for p in frame.pos {
            let c = cell(p[1]) * cells + cell(p[0]);
            self.cell_of.push(c);
            self.cell_start[c + 1] += 1;
        }
        for c in 0..cells * cells {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        self.cell_items.clear();
        self.cell_items.resize(n, 0);
        let mut fill = self.cell_start.clone();
        for (i, &c) in self.cell_of.iter().enumerate() {
            self.cell_items[fill[c]] = i as u32;
            fill[c] += 1;
        }
        let r2 = radius * radius;
        for (i, &p) in frame.pos.iter().enumerate() {
            let first = self.items.len();
            self.start.push(first);
            let c = self.cell_of[i];
            let (cx, cy) = ((c % cells) as isize, (c / cells) as isize);
            for dy in -1..=1 {
                let y = (cy + dy).rem_euclid(cells as isize) as usize;
                for dx in -1..=1 {
                    let x = (cx + dx).rem_euclid(cells as isize) as usize;
                    let cc = y * cells + x;
                    for &j in &self.cell_items[self.cell_start[cc]..self.cell_start[cc + 1]] {
                        if j as usize == i {
                            continue;
                        }
                        let d = delta(Some(size), p, frame.pos[j as usize]);
                        let d2 = d[0] * d[0] + d[1] * d[1];
                        if d2 < r2 {
                            self.items.push(Nb {
                                j,
                                d,
                                dist: d2.sqrt(),
                            });
                        }
                    }
                }
            }
            self.items[first..].sort_unstable_by_key(|nb| nb.j);
        }
        self.start.push(self.items.len());
    }

    /// The neighbours of agent `i`, by increasing index.
    #[inline]
    pub fn of(&self, i: usize) -> &[Nb] {
        &self.items[self.start[i]..self.start[i + 1]]
    }

    /// Number of agents the lists were built for.
    pub fn len(&self) -> usize {
        self.start.len().saturating_sub(1)
    }

    /// Whether the lists are empty.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}
