//! The ceiling of the assembly coverage for a swarm that never has a reward collision: how much of a
//! target shape `n` robots cover (occupancy at the task's occupancy radius) while no two of them are closer
//! than r_avoid. [`spaced_cover`] finds such a placement: the best hexagonal lattice of spacing r_avoid
//! (rotations every degree, 16 x 16 offsets per lattice cell, robots put greedily on the lattice points
//! that add the most uncovered cells), then seeded random moves of one robot that keep every pair at least
//! r_avoid apart and never lower the coverage. The placement exists, so its coverage is a lower bound on
//! the ceiling. `cargo run --release --example packing_bound` prints it for the shipped shapes.
//!
//! The paper's coverage counts cell centres, so part of what such a search finds is where the discs sit on
//! the grid: a disc covers more centres on a cell corner than on a centre. [`spaced_cover_for`] with
//! [`Objective::Area`] maximises the covered area instead ([`Assembly::area_coverage`]): a lower bound on
//! the ceiling of the coverage with the grid taken out.
//!
//! [`random_sequential`] is the disordered counterpart: robots dropped one by one at uniform random points
//! of the shape, each at least r_avoid from those already there (random sequential adsorption), until all
//! are placed or no free point is found. It shows how much of the ceiling a swarm reaches that spaces itself
//! correctly but without the order of a lattice.
use crate::task::assembly::Assembly;
use rand::{Rng, SeedableRng};
use serde::{Deserialize, Serialize};

/// What a placement search maximises.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Objective {
    /// The fraction of cells whose centre lies within the occupancy radius of a robot (the paper's
    /// coverage).
    #[default]
    Cells,
    /// The fraction of the cells' area within the occupancy radius of a robot
    /// ([`Assembly::area_coverage`]).
    Area,
}

/// A placement of robots with no pair closer than r_avoid.
#[derive(Debug, Clone, PartialEq)]
pub struct Packing {
    /// The robots' positions.
    pub positions: Vec<[f64; 2]>,
    /// The fraction of the shape's cells covered by the best lattice placement.
    pub lattice_coverage: f64,
    /// The fraction covered after the random moves (at least `lattice_coverage`).
    pub coverage: f64,
    /// The search's objective: what `lattice_coverage` and `coverage` measure.
    pub objective: Objective,
    /// The area coverage of `positions` ([`Assembly::area_coverage`]), whatever the objective.
    pub area_coverage: f64,
}

/// A disordered placement with no pair closer than r_avoid ([`random_sequential`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Sequential {
    /// The robots placed, in the order they were dropped (at most `n`).
    pub positions: Vec<[f64; 2]>,
    /// The fraction of the shape's cells they cover.
    pub coverage: f64,
}

/// Drop up to `n` robots at uniform random points of `a`'s shape (a random cell, a uniform point in its
/// square), each kept only if it is at least `a.r_avoid()` from every robot already placed; stop after
/// `tries` failed drops in a row (the shape is jammed) or at `n` robots.
pub fn random_sequential(a: &Assembly, n: usize, tries: usize, seed: u64) -> Sequential {
    let r = a.r_avoid();
    let cells = a.shape().cells();
    let half = a.shape().l_cell() / 2.0;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut positions: Vec<[f64; 2]> = Vec::with_capacity(n);
    let mut failed = 0;
    while positions.len() < n && failed < tries && !cells.is_empty() {
        let c = cells[rng.random_range(0..cells.len())];
        let q = [
            c[0] + rng.random_range(-half..half),
            c[1] + rng.random_range(-half..half),
        ];
        if positions
            .iter()
            .all(|p| (p[0] - q[0]).hypot(p[1] - q[1]) >= r)
        {
            positions.push(q);
            failed = 0;
        } else {
            failed += 1;
        }
    }
    let count = counts(a, &positions);
    let coverage = count.iter().filter(|&&c| c > 0).count() as f64 / count.len().max(1) as f64;
    Sequential {
        positions,
        coverage,
    }
}

/// Place `n` robots on `a`'s shape with no pair closer than `a.r_avoid()`, covering as many cells as the
/// search finds (`iters` random moves after the lattice, from `seed`).
pub fn spaced_cover(a: &Assembly, n: usize, iters: usize, seed: u64) -> Packing {
    spaced_cover_at(a, n, a.r_avoid(), iters, seed)
}

/// [`spaced_cover`] with the smallest spacing `r` (m) in place of r_avoid: a placement for robots that
/// must stay wider apart, such as a swarm under the safety shield.
pub fn spaced_cover_at(a: &Assembly, n: usize, r: f64, iters: usize, seed: u64) -> Packing {
    spaced_cover_for(a, n, r, iters, seed, Objective::Cells)
}

/// [`spaced_cover_at`] maximising `objective`. With [`Objective::Area`] the lattice points are ranked by
/// the area of their disc inside the shape and a random move is kept when the area coverage does not drop.
pub fn spaced_cover_for(
    a: &Assembly,
    n: usize,
    r: f64,
    iters: usize,
    seed: u64,
    objective: Objective,
) -> Packing {
    let (lattice_coverage, mut positions) = best_lattice(a, n, r, objective);
    let coverage = match objective {
        Objective::Cells => improve(a, &mut positions, r, iters, seed),
        Objective::Area => improve_area(a, &mut positions, r, iters, seed),
    };
    let area_coverage = a.area_coverage(&positions);
    Packing {
        positions,
        lattice_coverage,
        coverage,
        objective,
        area_coverage,
    }
}

/// Cells covered `count[c]` times by the robots at `pos`.
fn counts(a: &Assembly, pos: &[[f64; 2]]) -> Vec<u32> {
    let mut count = vec![0u32; a.shape().len()];
    for p in pos {
        a.shape()
            .for_each_cell_within(*p, a.occupancy_radius(), |c, _| count[c] += 1);
    }
    count
}

/// The cells a robot at `p` covers.
fn covered(a: &Assembly, p: [f64; 2]) -> Vec<usize> {
    let mut v = Vec::new();
    a.shape()
        .for_each_cell_within(p, a.occupancy_radius(), |c, _| v.push(c));
    v
}

/// The best greedy placement of `n` robots on hexagonal lattices of spacing `r`.
fn best_lattice(a: &Assembly, n: usize, r: f64, objective: Objective) -> (f64, Vec<[f64; 2]>) {
    let cells = a.shape().cells();
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for c in cells {
        for k in 0..2 {
            lo[k] = lo[k].min(c[k]);
            hi[k] = hi[k].max(c[k]);
        }
    }
    let centre = [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0];
    let reach = ((hi[0] - lo[0]).hypot(hi[1] - lo[1])) / 2.0 + r;
    let m = (reach / r).ceil() as i64 + 1;
    let mut best = (0.0, Vec::new());
    for deg in 0..60 {
        // a hair wider than r, so that rounding never puts two lattice points closer than r
        let s = r * (1.0 + 1e-9);
        let th = (deg as f64).to_radians();
        let a1 = [s * th.cos(), s * th.sin()];
        let th2 = th + std::f64::consts::FRAC_PI_3;
        let a2 = [s * th2.cos(), s * th2.sin()];
        for ou in 0..16 {
            for ov in 0..16 {
                let (u, v) = (ou as f64 / 16.0, ov as f64 / 16.0);
                let mut points: Vec<Vec<usize>> = Vec::new();
                let mut where_: Vec<[f64; 2]> = Vec::new();
                for i in -m..=m {
                    for j in -m..=m {
                        let (fi, fj) = (i as f64 + u, j as f64 + v);
                        let p = [
                            centre[0] + fi * a1[0] + fj * a2[0],
                            centre[1] + fi * a1[1] + fj * a2[1],
                        ];
                        let c = covered(a, p);
                        if !c.is_empty() {
                            points.push(c);
                            where_.push(p);
                        }
                    }
                }
                if objective == Objective::Area {
                    // each point's disc area inside the shape; the best n of them
                    let mut w: Vec<(f64, usize)> = where_
                        .iter()
                        .enumerate()
                        .map(|(k, p)| (a.disc_area(*p), k))
                        .collect();
                    w.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
                    let pos: Vec<[f64; 2]> = w.iter().take(n).map(|&(_, k)| where_[k]).collect();
                    let cov = a.area_coverage(&pos);
                    if cov > best.0 {
                        best = (cov, pos);
                    }
                    continue;
                }
                let mut taken = vec![false; cells.len()];
                let mut used = vec![false; points.len()];
                let (mut total, mut pos) = (0usize, Vec::new());
                for _ in 0..n.min(points.len()) {
                    let gain = |k: usize| points[k].iter().filter(|&&c| !taken[c]).count();
                    let Some(k) = (0..points.len())
                        .filter(|&k| !used[k])
                        .max_by_key(|&k| gain(k))
                    else {
                        break;
                    };
                    total += gain(k);
                    used[k] = true;
                    for &c in &points[k] {
                        taken[c] = true;
                    }
                    pos.push(where_[k]);
                }
                let cov = total as f64 / cells.len() as f64;
                if cov > best.0 {
                    best = (cov, pos);
                }
            }
        }
    }
    best
}

/// Move `it` of `iters` of the searches: a random robot `k` and a point `q` up to a shrinking step away,
/// `None` when `q` is closer than `r` to another robot or there is no robot.
fn random_move(
    rng: &mut rand_chacha::ChaCha8Rng,
    pos: &[[f64; 2]],
    r: f64,
    it: usize,
    iters: usize,
) -> Option<(usize, [f64; 2])> {
    if pos.is_empty() {
        return None;
    }
    let k = rng.random_range(0..pos.len());
    let step = 0.03 * (1.0 - it as f64 / iters as f64) + 0.002;
    let q = [
        pos[k][0] + rng.random_range(-step..=step),
        pos[k][1] + rng.random_range(-step..=step),
    ];
    pos.iter()
        .enumerate()
        .all(|(j, p)| j == k || (p[0] - q[0]).hypot(p[1] - q[1]) >= r)
        .then_some((k, q))
}

/// Random single-robot moves that keep every pair at least `r` apart and never lower the coverage.
fn improve(a: &Assembly, pos: &mut [[f64; 2]], r: f64, iters: usize, seed: u64) -> f64 {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut count = counts(a, pos);
    let n_cells = count.len() as f64;
    let mut cov = count.iter().filter(|&&c| c > 0).count();
    for it in 0..iters {
        let Some((k, q)) = random_move(&mut rng, pos, r, it, iters) else {
            continue;
        };
        // the coverage after the move, from the cells whose count crosses zero
        let (old, new) = (covered(a, pos[k]), covered(a, q));
        let mut now = cov;
        for &c in &old {
            count[c] -= 1;
            if count[c] == 0 {
                now -= 1;
            }
        }
        for &c in &new {
            if count[c] == 0 {
                now += 1;
            }
            count[c] += 1;
        }
        if now >= cov {
            cov = now;
            pos[k] = q;
        } else {
            for &c in &new {
                count[c] -= 1;
            }
            for &c in &old {
                count[c] += 1;
            }
        }
    }
    cov as f64 / n_cells
}

/// [`improve`] for the area coverage. Discs at least twice the occupancy radius apart cannot overlap, so
/// then a move changes only the moved robot's share; closer spacings recompute the whole coverage.
fn improve_area(a: &Assembly, pos: &mut [[f64; 2]], r: f64, iters: usize, seed: u64) -> f64 {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let apart_discs = r >= 2.0 * a.occupancy_radius();
    let mut own: Vec<f64> = pos.iter().map(|p| a.disc_area(*p)).collect();
    let mut cov = a.area_coverage(pos);
    for it in 0..iters {
        let Some((k, q)) = random_move(&mut rng, pos, r, it, iters) else {
            continue;
        };
        if apart_discs {
            let w = a.disc_area(q);
            if w >= own[k] {
                cov += w - own[k];
                own[k] = w;
                pos[k] = q;
            }
        } else {
            let old = pos[k];
            pos[k] = q;
            let now = a.area_coverage(pos);
            if now >= cov {
                cov = now;
            } else {
                pos[k] = old;
            }
        }
    }
    // the sum of shares drifts by rounding; report the coverage itself
    a.area_coverage(pos)
}
