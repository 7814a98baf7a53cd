//! Cooperative shape assembly (paper section III-A; MARL-LLM): target shapes, occupancy, observation,
//! the three-condition reward and the metrics.
//!
//! Definitions (PAPER-SPEC): `r_avoid = round(sqrt(4 n_cell / (n_robots pi)) l_cell, 2)` unless the world
//! gives it; a robot is *inside* when the nearest cell centre is within `sqrt(2) l_cell / 2`; a cell is
//! *occupied* when some robot (the observer included) is within `occupancy_factor * r_avoid` (default
//! `r_avoid / 2`) of its centre.
//!
//! Observation (`8 + 4 n_neighbours + 2 n_cells`, 192 by default; 2 more, the Voronoi centroid, with
//! `observe_extra = ["voronoi_centroid"]`): own position and velocity; the `n_neighbours` nearest robots within `r_sense`
//! (relative position and relative velocity, world frame); the target cell (the nearest cell centre) as
//! relative position and relative velocity (`-v`), both zero when inside; the unoccupied cells within
//! `r_sense`, nearest first, evenly subsampled to `n_cells` when there are more (relative positions); zero
//! padding.
//!
//! Reward 1 iff (1) inside, (2) none of the `n_neighbours` nearest robots is closer than `r_avoid`, (3) the
//! mean-shift condition `|sum rho_k (g_k - p) / sum rho_k| <= delta` over the unoccupied cells `g_k` within
//! `r_sense`, `rho_k = (1 + cos(pi d_k / r_sense)) / 2`, which holds when no unoccupied cell is in range.
//! Terms beyond the paper's reward are the world's `[[task.reward]]` list ([`super::reward`]).

use super::layout::ObsLayout;
use super::shape::{PlacedShape, RandomPlacement, Shape, ShapePlacement};
use crate::spatial::{Neighbour, Observer, View};
use crate::error::{Error, Result};
use crate::sim::Contacts;
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A fixed placement as written in a world file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlacementSpec {
    /// Scale factor.
    pub scale: f64,
    /// Rotation in rad.
    pub rotation: f64,
    /// Offset in m.
    pub offset: [f64; 2],
}

impl Default for PlacementSpec {
    fn default() -> Self {
        PlacementSpec {
            scale: 1.0,
            rotation: 0.0,
            offset: [0.0, 0.0],
        }
    }
}

/// The `[task]` section of an assembly world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AssemblySpec {
    /// The target shape (PNG bitmap or polygon TOML), relative to the world file.
    pub shape: PathBuf,
    /// Shapes drawn from (uniformly) at every reset when `randomise` is set; empty: `shape` only.
    #[serde(default)]
    pub train_shapes: Vec<PathBuf>,
    /// Draw a random shape, rotation and offset at every reset (training).
    #[serde(default)]
    pub randomise: bool,
    /// Half-range of the random rotation in rad.
    #[serde(default = "default_max_rotation")]
    pub max_rotation: f64,
    /// Half-range of each random offset component in m (clipped to keep the shape inside the arena).
    #[serde(default = "default_max_offset")]
    pub max_offset: f64,
    /// The placement when not randomised.
    #[serde(default)]
    pub placement: PlacementSpec,
    /// Steps per episode.
    #[serde(default = "default_episode")]
    pub episode_steps: u64,
    /// Sensing radius in m.
    #[serde(default = "default_r_sense")]
    pub r_sense: f64,
    /// Neighbour slots.
    #[serde(default = "default_nn")]
    pub n_neighbours: usize,
    /// Unoccupied-cell slots.
    #[serde(default = "default_nc")]
    pub n_cells: usize,
    /// Mean-shift tolerance in m.
    #[serde(default = "default_delta")]
    pub delta: f64,
    /// Occupancy radius as a fraction of r_avoid (0.5: the reference code; 1.0: the paper's text).
    #[serde(default = "default_occ")]
    pub occupancy_factor: f64,
    /// Desired spacing in m (default: computed from the shape and the number of robots).
    #[serde(default)]
    pub r_avoid: Option<f64>,
    /// Terms added to the paper's reward, folded in list order ([`super::reward`]); empty: the paper's.
    #[serde(default)]
    pub reward: Vec<super::reward::TermSpec>,
    /// Values appended to the paper's observation, in list order (one name or a list); empty: the
    /// paper's observation.
    #[serde(default, deserialize_with = "one_or_many")]
    pub observe_extra: Vec<ObserveExtra>,
}

/// An extra observation of `[task] observe_extra`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ObserveExtra {
    /// The position, relative to the observer, of the centroid of its Voronoi cell in the shape: the
    /// shape's cell centres within `r_sense`, occupied or not, that no robot of its team within
    /// `2 r_sense` is nearer to (group `centroid`, 2 values, zero when there is none). It is what the
    /// Lloyd term of the mean-shift rule steers by ([`Assembly::voronoi_centroid`]).
    VoronoiCentroid,
}

/// A list, or one entry written bare (`--set task.observe_extra=voronoi_centroid`).
fn one_or_many<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Vec<ObserveExtra>, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum OneOrMany {
        One(ObserveExtra),
        Many(Vec<ObserveExtra>),
    }
    Ok(match OneOrMany::deserialize(d)? {
        OneOrMany::One(x) => vec![x],
        OneOrMany::Many(v) => v,
    })
}

impl ObserveExtra {
    /// How many values it appends.
    pub fn width(self) -> usize {
        match self {
            ObserveExtra::VoronoiCentroid => 2,
        }
    }
}

fn default_max_rotation() -> f64 {
    std::f64::consts::PI
}
fn default_max_offset() -> f64 {
    1.4
}
fn default_episode() -> u64 {
    200
}
fn default_r_sense() -> f64 {
    0.4
}
fn default_nn() -> usize {
    6
}
fn default_nc() -> usize {
    80
}
fn default_delta() -> f64 {
    0.05
}
fn default_occ() -> f64 {
    0.5
}

/// Names of the assembly metrics, in column order: the fraction of the shape's cells occupied (the
/// paper's coverage), the fraction of robots inside, the pairs closer than r_avoid, Rapier's contact pairs,
/// the variance over robots of their discrete Voronoi areas (m^4), and the fraction of the cells' area
/// within the occupancy radius of a robot ([`Assembly::area_coverage`]).
pub const METRICS: [&str; 6] = [
    "coverage",
    "inside",
    "reward_collisions",
    "contacts",
    "uniformity",
    "area_coverage",
];

/// Sub-samples per side of a cell that [`Assembly::area_coverage`] tests where a disc's edge crosses it
/// (one bit per sub-cell in a byte per row, so 8).
pub const AREA_SUBSAMPLES: usize = 8;

/// The share of a cell's sub-cell centres set in `bits` (a byte per row).
fn sub_cell_share(bits: &[u8; AREA_SUBSAMPLES]) -> f64 {
    let hit: u32 = bits.iter().map(|b| b.count_ones()).sum();
    hit as f64 / (AREA_SUBSAMPLES * AREA_SUBSAMPLES) as f64
}

/// The assembly task of one environment: its shapes, the current placement and occupancy.
#[derive(Debug, Clone)]
pub struct Assembly {
    /// Its settings.
    pub spec: AssemblySpec,
    shapes: Vec<Shape>,
    eval_shape: usize,
    shape: PlacedShape,
    r_avoid: f64,
    n_robots: usize,
    half_width: f64,
    occupied: Vec<bool>,
    /// How many real robots occupy each cell (after [`Self::update_occupancy`]).
    occupants: Vec<u32>,
}

impl Assembly {
    /// Load the shapes (paths relative to `world_file`) for `n_robots` robots in an arena of `half_width`.
    pub fn new(
        spec: AssemblySpec,
        world_file: &Path,
        n_robots: usize,
        half_width: f64,
    ) -> Result<Self> {
        let base = world_file.parent().unwrap_or(Path::new("."));
        let bad = |field: &str, msg: String| Error::input(world_file, "task", field, msg);
        for (f, v) in [
            ("r_sense", spec.r_sense),
            ("delta", spec.delta),
            ("occupancy_factor", spec.occupancy_factor),
            ("max_offset", spec.max_offset),
            ("max_rotation", spec.max_rotation),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(f, format!("must be finite and >= 0, got {v}")));
            }
        }
        if spec.episode_steps == 0 {
            return Err(bad("episode_steps", "must be > 0".into()));
        }
        for (k, t) in spec.reward.iter().enumerate() {
            t.check(k, &spec.reward, world_file)?;
        }
        for (k, x) in spec.observe_extra.iter().enumerate() {
            if spec.observe_extra[..k].contains(x) {
                return Err(bad("observe_extra", format!("{x:?} listed twice")));
            }
        }
        if let Some(r) = spec.r_avoid {
            if !(r.is_finite() && r > 0.0) {
                return Err(bad("r_avoid", format!("must be finite and > 0, got {r}")));
            }
        }
        // a shape file that is not there is the world's error (its `shape` or `train_shapes` entry)
        let load = |field: &str, p: &PathBuf| {
            let full = if p.is_absolute() {
                p.clone()
            } else {
                base.join(p)
            };
            if !full.is_file() {
                return Err(bad(
                    field,
                    format!("shape file {} not found", full.display()),
                ));
            }
            Shape::load(full)
        };
        let mut shapes = vec![load("shape", &spec.shape)?];
        for p in &spec.train_shapes {
            shapes.push(load("train_shapes", p)?);
        }
        let pl = spec.placement;
        let placement = ShapePlacement {
            scale: pl.scale,
            rotation: pl.rotation,
            offset: pl.offset,
        };
        let mut placement = placement;
        placement.offset = shapes[0]
            .clip_offset(&placement, half_width)
            .map_err(|e| bad("placement", e.to_string()))?;
        let shape = shapes[0].placed(&placement);
        let mut a = Assembly {
            r_avoid: 0.0,
            occupied: vec![false; shape.len()],
            occupants: vec![0; shape.len()],
            shape,
            shapes,
            eval_shape: 0,
            spec,
            n_robots,
            half_width,
        };
        a.r_avoid = a
            .spec
            .r_avoid
            .unwrap_or_else(|| a.shapes[a.eval_shape].r_avoid(n_robots));
        Ok(a)
    }

    /// Start an episode: with `randomise`, draw a shape and its placement from `rng`.
    pub fn reset(&mut self, rng: &mut impl Rng) -> Result<()> {
        if !self.spec.randomise {
            return Ok(());
        }
        let pool: Vec<usize> = if self.shapes.len() > 1 {
            (1..self.shapes.len()).collect()
        } else {
            vec![0]
        };
        let k = pool[rng.random_range(0..pool.len())];
        let rp = RandomPlacement {
            max_rotation: self.spec.max_rotation,
            max_offset: self.spec.max_offset,
            scale: self.spec.placement.scale,
        };
        let placement = rp.sample(&self.shapes[k], rng, self.half_width)?;
        self.set_shape(k, placement);
        Ok(())
    }

    /// Place shape `k` (0: the evaluation shape, then the training shapes) at `placement`.
    pub fn set_shape(&mut self, k: usize, placement: ShapePlacement) {
        self.shape = self.shapes[k].placed(&placement);
        self.occupied = vec![false; self.shape.len()];
        self.occupants = vec![0; self.shape.len()];
        self.r_avoid = self
            .spec
            .r_avoid
            .unwrap_or_else(|| self.shapes[k].r_avoid(self.n_robots));
    }

    /// The placed target shape.
    pub fn shape(&self) -> &PlacedShape {
        &self.shape
    }
    /// The desired spacing in m.
    pub fn r_avoid(&self) -> f64 {
        self.r_avoid
    }
    /// The occupancy radius in m.
    pub fn occupancy_radius(&self) -> f64 {
        self.spec.occupancy_factor * self.r_avoid
    }
    /// Which cells are occupied by the real robots (after [`Self::update_occupancy`]).
    pub fn occupied(&self) -> &[bool] {
        &self.occupied
    }

    /// Recompute occupancy from the real robots' positions.
    pub fn update_occupancy(&mut self, positions: &[[f64; 2]]) {
        self.occupants.fill(0);
        let r = self.occupancy_radius();
        let n = &mut self.occupants;
        for p in positions {
            self.shape.for_each_cell_within(*p, r, |c, _| n[c] += 1);
        }
        for (o, &n) in self.occupied.iter_mut().zip(&self.occupants) {
            *o = n > 0;
        }
    }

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

    /// The observation layout.
    pub fn layout(&self, team: &str) -> ObsLayout {
        let mut l = ObsLayout::new("assembly", team);
        l.push("self", &["x", "y"], "own position");
        l.push("self", &["vx", "vy"], "own velocity");
        for k in 0..self.spec.n_neighbours {
            l.push(&format!("nb{k}"), &["dx", "dy"], "neighbour positions");
            l.push(&format!("nb{k}"), &["dvx", "dvy"], "neighbour velocities");
        }
        l.push("target", &["dx", "dy"], "target cell position");
        l.push("target", &["dvx", "dvy"], "target cell velocity");
        for k in 0..self.spec.n_cells {
            l.push(
                &format!("cell{k}"),
                &["dx", "dy"],
                "unoccupied cell positions",
            );
        }
        if self.spec.observe_extra.contains(&ObserveExtra::VoronoiCentroid) {
            l.push("centroid", &["dx", "dy"], "Voronoi centroid position");
        }
        l.encode("relative_position", "world frame");
        l.encode(
            "relative_velocity",
            "world frame, v_j - v_i; target: -v_i, zero when inside",
        );
        l.encode(
            "neighbours",
            format!(
                "nearest {} robots within {} m, by distance",
                self.spec.n_neighbours, self.spec.r_sense
            )
            .as_str(),
        );
        l.encode("cells", format!("unoccupied cells within {} m, nearest first, evenly subsampled to {}; occupancy within {} r_avoid", self.spec.r_sense, self.spec.n_cells, self.spec.occupancy_factor).as_str());
        if self.spec.observe_extra.contains(&ObserveExtra::VoronoiCentroid) {
            l.encode(
                "centroid",
                format!(
                    "centroid of the shape's cells within {} m that no robot of the team within {} m is nearer to; zero when none",
                    self.spec.r_sense,
                    2.0 * self.spec.r_sense
                )
                .as_str(),
            );
        }
        l.encode("padding", "zeros");
        l
    }

    /// Observation length.
    pub fn obs_len(&self) -> usize {
        8 + 4 * self.spec.n_neighbours
            + 2 * self.spec.n_cells
            + self.spec.observe_extra.iter().map(|x| x.width()).sum::<usize>()
    }

    /// The centroid of the shape's cell centres within `r_sense` of `p` that none of the robots at `others`
    /// (positions, the robot at `p` left out) is nearer to: `p`'s Voronoi cell in the shape, cut at
    /// `r_sense`. Only robots within `2 r_sense` of `p` can take such a cell, so `others` may be just those.
    /// `None` when no cell is left.
    pub fn voronoi_centroid(&self, p: [f64; 2], others: &[[f64; 2]]) -> Option<[f64; 2]> {
        let (mut c, mut n) = ([0.0; 2], 0usize);
        let cells = self.shape.cells();
        self.shape
            .for_each_cell_within(p, self.spec.r_sense, |k, d| {
                let g = cells[k];
                let d2 = d * d;
                if others
                    .iter()
                    .all(|q| (q[0] - g[0]) * (q[0] - g[0]) + (q[1] - g[1]) * (q[1] - g[1]) >= d2)
                {
                    c[0] += g[0];
                    c[1] += g[1];
                    n += 1;
                }
            });
        (n > 0).then(|| [c[0] / n as f64, c[1] / n as f64])
    }

    /// Unoccupied cells within `r_sense` of `o` (the observer occupies cells as a real robot there would),
    /// nearest first (ties by index), as `(distance, index)` into `cells`.
    fn free_cells(&self, p: [f64; 2], occupied: &[bool], cells: &mut Vec<(f64, usize)>) {
        cells.clear();
        let r_occ = self.occupancy_radius();
        self.shape
            .for_each_cell_within(p, self.spec.r_sense, |c, d| {
                if !occupied[c] && d > r_occ {
                    cells.push((d, c));
                }
            });
        cells.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    }

    /// The mean-shift vector at `p` (the reward's condition 3, Sun et al. 2023):
    /// `sum_k rho_k (g_k - p) / sum_k rho_k` over the unoccupied cells `g_k` within `r_sense` that lie beyond
    /// the occupancy radius, `rho_k = 0.5 (1 + cos(pi d_k / r_sense))`; `None` when there is no such cell
    /// (or their weights sum to 0). `cells` is scratch space.
    pub fn mean_shift(
        &self,
        p: [f64; 2],
        occupied: &[bool],
        cells: &mut Vec<(f64, usize)>,
    ) -> Option<[f64; 2]> {
        self.free_cells(p, occupied, cells);
        let (mut sx, mut sy, mut sw) = (0.0, 0.0, 0.0);
        for &(d, c) in cells.iter() {
            let rho = 0.5 * (1.0 + (std::f64::consts::PI * d / self.spec.r_sense).cos());
            let g = self.shape.cells()[c];
            sx += rho * (g[0] - p[0]);
            sy += rho * (g[1] - p[1]);
            sw += rho;
        }
        (sw > 0.0).then(|| [sx / sw, sy / sw])
    }

    /// The one observation function: what `o` sees of `view` given the real robots' `occupied` cells.
    pub fn observe(
        &self,
        view: &View,
        o: &Observer,
        occupied: &[bool],
        scratch: &mut Scratch,
        out: &mut [f32],
    ) {
        out.fill(0.0);
        out[..4].copy_from_slice(&[
            o.pos[0] as f32,
            o.pos[1] as f32,
            o.vel[0] as f32,
            o.vel[1] as f32,
        ]);
        let nn = self.spec.n_neighbours;
        view.nearest(
            o.pos,
            Some(o.team),
            o.exclude,
            nn,
            self.spec.r_sense,
            &mut scratch.neighbours,
        );
        for (k, nb) in scratch.neighbours.iter().enumerate() {
            let v = view.velocities[nb.index];
            out[4 + 4 * k..8 + 4 * k].copy_from_slice(&[
                nb.delta[0] as f32,
                nb.delta[1] as f32,
                (v[0] - o.vel[0]) as f32,
                (v[1] - o.vel[1]) as f32,
            ]);
        }
        let t = 4 + 4 * nn;
        let (c, d) = self.shape.nearest_cell(o.pos);
        if d > self.shape.inside_radius() {
            let g = self.shape.cells()[c];
            out[t..t + 4].copy_from_slice(&[
                (g[0] - o.pos[0]) as f32,
                (g[1] - o.pos[1]) as f32,
                -o.vel[0] as f32,
                -o.vel[1] as f32,
            ]);
        }
        self.free_cells(o.pos, occupied, &mut scratch.cells);
        let m = scratch.cells.len();
        let n = self.spec.n_cells;
        let at = t + 4;
        for k in 0..m.min(n) {
            let idx = if m > n { k * m / n } else { k };
            let g = self.shape.cells()[scratch.cells[idx].1];
            out[at + 2 * k] = (g[0] - o.pos[0]) as f32;
            out[at + 2 * k + 1] = (g[1] - o.pos[1]) as f32;
        }
        if self.spec.observe_extra.contains(&ObserveExtra::VoronoiCentroid) {
            view.nearest(
                o.pos,
                Some(o.team),
                o.exclude,
                usize::MAX,
                2.0 * self.spec.r_sense,
                &mut scratch.neighbours,
            );
            scratch.others.clear();
            scratch.others.extend(
                scratch
                    .neighbours
                    .iter()
                    .map(|nb| [o.pos[0] + nb.delta[0], o.pos[1] + nb.delta[1]]),
            );
            if let Some(c) = self.voronoi_centroid(o.pos, &scratch.others) {
                let at = at + 2 * n;
                out[at] = (c[0] - o.pos[0]) as f32;
                out[at + 1] = (c[1] - o.pos[1]) as f32;
            }
        }
    }

    /// The shaping potential of observer `o` ([`super::reward`]'s `potential` term): `-shaping` times
    /// its distance outside the shape (0 inside), minus `spacing` times its [`Self::intrusion`].
    pub fn potential_with(
        &self,
        shaping: f64,
        spacing: f64,
        view: &View,
        o: &Observer,
        scratch: &mut Scratch,
    ) -> f64 {
        let mut phi = 0.0;
        if shaping != 0.0 {
            phi -= shaping * self.distance_outside(o.pos);
        }
        if spacing != 0.0 {
            phi -= spacing * self.intrusion(view, o, scratch);
        }
        phi
    }

    /// The neighbours of reward condition (2), into `scratch.neighbours`: the `n_neighbours` nearest
    /// robots of `o`'s team within `r_sense`.
    fn reward_neighbours(&self, view: &View, o: &Observer, scratch: &mut Scratch) {
        view.nearest(
            o.pos,
            Some(o.team),
            o.exclude,
            self.spec.n_neighbours,
            self.spec.r_sense,
            &mut scratch.neighbours,
        );
    }

    /// Reward condition (3) at `p`: the mean-shift vector no longer than `delta` (or none at all).
    fn mean_shift_holds(&self, p: [f64; 2], occupied: &[bool], scratch: &mut Scratch) -> bool {
        !matches!(self.mean_shift(p, occupied, &mut scratch.cells),
            Some(m) if (m[0].powi(2) + m[1].powi(2)).sqrt() > self.spec.delta)
    }

    /// How far the `n_neighbours` nearest robots of `o`'s team within `r_sense` reach inside `r_avoid`:
    /// `sum_j max(0, r_avoid - d_j)` in m (0 when reward condition (2) holds).
    pub fn intrusion(&self, view: &View, o: &Observer, scratch: &mut Scratch) -> f64 {
        self.reward_neighbours(view, o, scratch);
        scratch
            .neighbours
            .iter()
            .map(|n| (self.r_avoid - n.dist).max(0.0))
            .sum()
    }

    /// How far `p` lies outside the shape: its distance to the nearest cell centre beyond the inside
    /// radius (0 inside).
    pub fn distance_outside(&self, p: [f64; 2]) -> f64 {
        let (_, d) = self.shape.nearest_cell(p);
        (d - self.shape.inside_radius()).max(0.0)
    }

    /// The reward of observer `o` (0 or 1).
    pub fn reward(
        &self,
        view: &View,
        o: &Observer,
        occupied: &[bool],
        scratch: &mut Scratch,
    ) -> f64 {
        self.judge(view, o, occupied, scratch, false).0
    }

    /// The one robot that alone keeps observer `o` from the reward, if there is one: `o` is inside and
    /// meets the mean-shift condition (3), and exactly one of its `n_neighbours` nearest robots within
    /// `r_sense` is closer than `r_avoid`. Without that robot `o` would earn 1: the next nearest robot
    /// is no closer than the others, all at least `r_avoid` away. See
    /// [`AssemblySpec::crowding_difference`].
    pub fn sole_intruder(
        &self,
        view: &View,
        o: &Observer,
        occupied: &[bool],
        scratch: &mut Scratch,
    ) -> Option<usize> {
        self.judge(view, o, occupied, scratch, true).1
    }

    /// [`Self::reward`] and [`Self::sole_intruder`] of `o` from one neighbour query.
    pub fn reward_and_sole_intruder(
        &self,
        view: &View,
        o: &Observer,
        occupied: &[bool],
        scratch: &mut Scratch,
    ) -> (f64, Option<usize>) {
        self.judge(view, o, occupied, scratch, true)
    }

    /// The three reward conditions of `o`: its 0/1 reward and, where `sole` asks for it, its sole
    /// intruder. The mean-shift condition is evaluated only where it decides something.
    fn judge(
        &self,
        view: &View,
        o: &Observer,
        occupied: &[bool],
        scratch: &mut Scratch,
        sole: bool,
    ) -> (f64, Option<usize>) {
        if !self.shape.is_inside(o.pos) {
            return (0.0, None);
        }
        self.reward_neighbours(view, o, scratch);
        let mut close = scratch.neighbours.iter().filter(|n| n.dist < self.r_avoid);
        match (close.next().map(|n| n.index), close.next()) {
            (None, _) => {
                let r = if self.mean_shift_holds(o.pos, occupied, scratch) {
                    1.0
                } else {
                    0.0
                };
                (r, None)
            }
            (Some(i), None) if sole => (
                0.0,
                self.mean_shift_holds(o.pos, occupied, scratch).then_some(i),
            ),
            _ => (0.0, None),
        }
    }

    /// The metrics of [`METRICS`], into `out`.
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

/// Reusable buffers of the assembly observation.
#[derive(Debug, Default, Clone)]
pub struct Scratch {
    /// Neighbour query results.
    pub neighbours: Vec<Neighbour>,
    /// Free cells in range.
    pub cells: Vec<(f64, usize)>,
    /// Positions of the robots that may share the observer's Voronoi cell.
    pub others: Vec<[f64; 2]>,
}
