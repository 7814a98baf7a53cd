//! Cooperative shape assembly (paper section III-A; MARL-LLM): target shapes, occupancy, observation,
//! the three-condition reward and the metrics.
//!
//! Definitions (PAPER-SPEC): `r_avoid = round(sqrt(4 n_cell / (n_robots pi)) l_cell, 2)` unless the world
//! gives it; a robot is *inside* when the nearest cell centre is within `sqrt(2) l_cell / 2`; a cell is
//! *occupied* when some robot (the observer included) is within `occupancy_factor * r_avoid` (default
//! `r_avoid / 2`) of its centre.
//!
//! Observation (`8 + 4 n_neighbours + 2 n_cells`, 192 by default; 2 more, the Voronoi centroid, with
//! `centroid_obs`): own position and velocity; the `n_neighbours` nearest robots within `r_sense`
//! (relative position and relative velocity, world frame); the target cell (the nearest cell centre) as
//! relative position and relative velocity (`-v`), both zero when inside; the unoccupied cells within
//! `r_sense`, nearest first, evenly subsampled to `n_cells` when there are more (relative positions); zero
//! padding.
//!
//! Reward 1 iff (1) inside, (2) none of the `n_neighbours` nearest robots is closer than `r_avoid`, (3) the
//! mean-shift condition `|sum rho_k (g_k - p) / sum rho_k| <= delta` over the unoccupied cells `g_k` within
//! `r_sense`, `rho_k = (1 + cos(pi d_k / r_sense)) / 2`, which holds when no unoccupied cell is in range.
//! Optional terms (world settings, not the paper's): potential-based shaping, a spacing cost, a team share
//! of the reward, and a difference reward (the robot's own contribution to the coverage: the cells only
//! it occupies).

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
    /// Weight of a potential-based shaping term (Ng et al. 1999) added to the reward,
    /// `shaping_gamma * phi(s') - phi(s)` with `phi = -shaping * (distance outside the shape)`; 0 (the
    /// default) is the paper's reward. Potential-based shaping leaves the optimal policies unchanged.
    #[serde(default)]
    pub shaping: f64,
    /// Discount of the shaping term (the training discount).
    #[serde(default = "default_shaping_gamma")]
    pub shaping_gamma: f64,
    /// Weight of a second potential term, for the spacing of reward condition (2):
    /// `phi -= spacing_shaping * sum_j max(0, r_avoid - d_j)` over the `n_neighbours` nearest robots
    /// within `r_sense` (metres of intrusion). 0 (the default): none. Discounted by `shaping_gamma` as
    /// the first term; it too leaves the optimal policies unchanged.
    #[serde(default)]
    pub spacing_shaping: f64,
    /// A cost per step of `spacing_cost` times the robot's intrusion (see `spacing_shaping`), subtracted
    /// from the reward. Unlike the potential terms it changes the task: a robot pays for every step it
    /// spends closer than r_avoid to a neighbour, inside the shape or not. 0 (the default): none.
    #[serde(default)]
    pub spacing_cost: f64,
    /// Share `w` in [0, 1] of the paper's 0/1 reward replaced by its mean over the team:
    /// `r_i = (1 - w) r_i + w mean_j r_j`, before any shaping or cost is added. 0 (the default): the
    /// paper's individual reward; 1: every robot earns the fraction of robots that meet the three
    /// conditions, so a robot that crowds another loses its reward as much as the other does.
    #[serde(default)]
    pub team_reward: f64,
    /// Weight `w` of a difference reward for the team's coverage (Wolpert and Tumer's `G(z) - G(z_-i)`):
    /// `w` times the cells the robot occupies that no other robot occupies, per cell a lone robot can
    /// occupy (`pi (occupancy_factor r_avoid)^2 / l_cell^2`), added every step. Coverage is the sum of
    /// these over the robots plus the cells shared, so a robot earns it by covering cells no one else
    /// does: by entering the shape and by keeping its disc off the others'. 0 (the default): none.
    #[serde(default)]
    pub difference_reward: f64,
    /// Weight `w` of a difference reward for reward condition (2), the paper's crowding test
    /// (Wolpert and Tumer's `G(z) - G(z_-i)` of the team's 0/1 reward over condition (2), conditions (1)
    /// and (3) held as they are): every step a robot pays `w` for each robot it alone keeps from the
    /// reward, one that is inside, meets the mean-shift condition and has this robot as the only one of
    /// its `n_neighbours` nearest closer than `r_avoid` ([`Assembly::sole_intruder`]). Without the payer
    /// that robot would earn 1, so crowding it costs the team exactly what it costs the payer.
    /// 0 (the default): none.
    #[serde(default)]
    pub crowding_difference: f64,
    /// Gain of an avoidance reflex, part of the robot's dynamics rather than of its policy (as the
    /// low-level collision avoidance of real swarm robots, or a safety filter under a learned policy):
    /// before every step each robot's action gets `reflex_gain * sum_j (R - d_ij) / R * u_ji` added over
    /// the team's robots closer than `R = reflex_range * r_avoid`, `u_ji` the unit vector from `j` to `i`,
    /// in action units (1 is the full force), then clipped to the action box. A policy trained with it
    /// learns on top of it; observations and stored actions are the policy's own. 0 (the default): none.
    #[serde(default)]
    pub reflex_gain: f64,
    /// Range of the avoidance reflex as a multiple of `r_avoid`, in (0, 2]. Default 1.1.
    #[serde(default = "default_reflex_range")]
    pub reflex_range: f64,
    /// Range of a safety shield, a multiple of `r_avoid` in [0, 2]; 0 (the default): none. Like the reflex
    /// it is part of the robots' dynamics, not of their policy (a safety filter or barrier certificate of
    /// the kind real swarms run under a learned controller), but it changes an action only where needed:
    /// before every step each holonomic robot's next position is predicted from its action, and the
    /// predictions are moved, by alternating projections, the least they must so that every pair of the
    /// team ends the step at least `R = shield_range * r_avoid` apart (a pair already closer than `R` must
    /// close half its shortfall) plus the distance full force and drag need to stop the pair from the
    /// closing speed it is left with, each robot staying within what its force box and speed cap reach. The
    /// actions are then the forces that reach the moved predictions ([`Assembly::shield`]). It looks one
    /// step ahead: where the force box cannot stop a pair (a robot squeezed between neighbours or pinned
    /// at a wall), the pair ends a little inside the range. Observations and stored actions stay the
    /// policy's own.
    #[serde(default)]
    pub shield_range: f64,
    /// A cost per step of `shield_cost` times how far the shield moved the robot's action (the Euclidean
    /// norm of the change, in action units: pushing at full force straight into a neighbour the shield
    /// stops costs about `shield_cost`), subtracted from the reward: a shield with punishment (Alshiekh
    /// et al. 2018). Under a shield a robot that presses into its neighbours loses nothing by the 0/1
    /// reward, since the shield keeps it spaced; this cost tells the critic (and the actor) which actions
    /// the shield had to correct. 0 (the default): none. Needs `shield_range > 0`.
    #[serde(default)]
    pub shield_cost: f64,
    /// Append to the observation the position, relative to the observer, of the centroid of its Voronoi
    /// cell in the shape: the shape's cell centres within `r_sense`, occupied or not, that no robot of its
    /// team within `2 r_sense` is nearer to (group `centroid`, 2 values, zero when there is none). It is
    /// what the Lloyd term of the mean-shift rule steers by ([`Assembly::voronoi_centroid`]). False (the
    /// default): the paper's observation.
    #[serde(default)]
    pub centroid_obs: bool,
}

fn default_reflex_range() -> f64 {
    1.1
}

fn default_shaping_gamma() -> f64 {
    0.99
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
            ("spacing_shaping", spec.spacing_shaping),
            ("spacing_cost", spec.spacing_cost),
            ("shaping", spec.shaping),
            ("difference_reward", spec.difference_reward),
            ("crowding_difference", spec.crowding_difference),
            ("reflex_gain", spec.reflex_gain),
            ("shield_cost", spec.shield_cost),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(bad(f, format!("must be finite and >= 0, got {v}")));
            }
        }
        if !(spec.shaping_gamma.is_finite() && (0.0..=1.0).contains(&spec.shaping_gamma)) {
            return Err(bad(
                "shaping_gamma",
                format!("must be in [0, 1], got {}", spec.shaping_gamma),
            ));
        }
        if !(spec.shield_range.is_finite() && (0.0..=2.0).contains(&spec.shield_range)) {
            return Err(bad(
                "shield_range",
                format!("must be in [0, 2], got {}", spec.shield_range),
            ));
        }
        if spec.shield_cost != 0.0 && spec.shield_range == 0.0 {
            return Err(bad(
                "shield_cost",
                format!(
                    "is {} but there is no shield (shield_range = 0): the cost would never apply",
                    spec.shield_cost
                ),
            ));
        }
        if !(spec.reflex_range.is_finite() && spec.reflex_range > 0.0 && spec.reflex_range <= 2.0) {
            return Err(bad(
                "reflex_range",
                format!("must be in (0, 2], got {}", spec.reflex_range),
            ));
        }
        if spec.episode_steps == 0 {
            return Err(bad("episode_steps", "must be > 0".into()));
        }
        if !(spec.team_reward.is_finite() && (0.0..=1.0).contains(&spec.team_reward)) {
            return Err(bad(
                "team_reward",
                format!("must be in [0, 1], got {}", spec.team_reward),
            ));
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
        if self.spec.centroid_obs {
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
        if self.spec.centroid_obs {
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
            + 2 * usize::from(self.spec.centroid_obs)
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
        if self.spec.centroid_obs {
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

    /// Whether the reward is shaped (either potential term has a weight).
    pub fn shaped(&self) -> bool {
        self.spec.shaping != 0.0 || self.spec.spacing_shaping != 0.0
    }

    /// The shaping potential of observer `o`: `-shaping` times its distance outside the shape (0 inside),
    /// minus `spacing_shaping` times its [`Self::intrusion`].
    pub fn potential(&self, view: &View, o: &Observer, scratch: &mut Scratch) -> f64 {
        self.potential_with(
            self.spec.shaping,
            self.spec.spacing_shaping,
            view,
            o,
            scratch,
        )
    }

    /// [`Self::potential`] with the weights `shaping` and `spacing` given (e.g. those a critic was
    /// trained with).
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

    /// Add the avoidance reflex ([`AssemblySpec::reflex_gain`]) to `actions` (one per agent of `view`,
    /// in action units) and clip them to the action box.
    pub fn reflex(&self, view: &View, actions: &mut [[f64; 2]]) {
        let range = self.spec.reflex_range * self.r_avoid;
        for (i, act) in actions.iter_mut().enumerate() {
            let p = view.positions[i];
            let mut push = [0.0f64; 2];
            for (j, &q) in view.positions.iter().enumerate() {
                if j == i || view.teams[j] != view.teams[i] {
                    continue;
                }
                let d = view.arena.delta(q, p);
                let dist = d[0].hypot(d[1]);
                if dist > 1e-9 && dist < range {
                    let w = self.spec.reflex_gain * (range - dist) / (range * dist);
                    push[0] += w * d[0];
                    push[1] += w * d[1];
                }
            }
            for c in 0..2 {
                act[c] = (act[c] + push[c]).clamp(-1.0, 1.0);
            }
        }
    }

    /// Apply the safety shield ([`AssemblySpec::shield_range`]) to `actions` (one per agent of `sim`, in
    /// action units), whose team indices are `teams`. Robots that are not holonomic, and robots whose
    /// prediction no pair moves, keep their actions bit for bit. The prediction is exact for one substep
    /// (`v' = clip(v + (f - drag v) dt / m)`, `x' = x + v' dt`, a walled arena's walls stopping the body,
    /// other contacts aside); with more substeps it is that of one step of `dt`.
    pub fn shield(
        &self,
        sim: &crate::sim::Sim,
        teams: &[usize],
        actions: &mut [[f64; 2]],
        scratch: &mut ShieldScratch,
    ) {
        /// Gauss-Seidel sweeps over the pairs.
        const SWEEPS: usize = 10;
        let range = self.spec.shield_range * self.r_avoid;
        let dt = sim.physics().dt;
        let (pos, vel, agents, arena) =
            (sim.positions(), sim.velocities(), sim.agents(), sim.arena());
        let n = actions.len().min(agents.len());
        let ShieldScratch {
            step,
            lo,
            hi,
            pairs,
            moved,
            near,
        } = scratch;
        // per robot: its predicted displacement and the box of displacements it can reach
        for v in [&mut *step, &mut *lo, &mut *hi] {
            v.clear();
            v.resize(n, [0.0; 2]);
        }
        let shielded = |i: usize| agents[i].robot.drive == crate::robot::Drive::Holonomic;
        for i in (0..n).filter(|&i| shielded(i)) {
            let r = &agents[i].robot;
            for c in 0..2 {
                let next = |a: f64| r.next_velocity(vel[i][c], r.max_force * a, dt) * dt;
                let (mut a, mut b) = (next(-1.0), next(1.0));
                // a wall stops the robot where its body meets it
                if let crate::world::Arena::Walled { half_width } = arena {
                    let room = half_width - r.radius;
                    let (wa, wb) = (a.max(-room - pos[i][c]), b.min(room - pos[i][c]));
                    (a, b) = if wa <= wb {
                        (wa, wb)
                    } else if wb < a {
                        (a, a)
                    } else {
                        (b, b)
                    };
                }
                lo[i][c] = a;
                hi[i][c] = b;
                step[i][c] = next(actions[i][c].clamp(-1.0, 1.0)).clamp(a, b);
            }
        }
        // how far a robot moving at `v` along a line travels before full force and drag stop it (a robot
        // without force cannot be steered: its box is one point, and it adds no braking distance)
        let brake = |i: usize, v: f64| {
            let r = &agents[i].robot;
            if v <= 0.0 || r.max_force <= 0.0 {
                return 0.0;
            }
            if r.drag <= 0.0 {
                return v * v * r.mass / (2.0 * r.max_force);
            }
            let terminal = r.max_force / r.drag;
            (v - terminal * (v / terminal).ln_1p()) * r.mass / r.drag
        };
        // the furthest a robot can move this step, and then brake
        let span = |k: usize| {
            let step = (0..2)
                .map(|c| lo[k][c].abs().max(hi[k][c].abs()))
                .fold(0.0, f64::hypot);
            step + brake(k, step / dt)
        };
        let widest = (0..n)
            .filter(|&i| shielded(i))
            .map(span)
            .fold(0.0, f64::max);
        // candidates from a cell grid (a little wider than any pair's reach, so that rounding loses none),
        // in the order of the pair loop: by `i`, then by `j`
        near.build_at(
            arena,
            &pos[..n],
            (range + 2.0 * widest) * (1.0 + 1e-9) + 1e-12,
        );
        // the pairs that can end the step closer than the range or unable to stop before it, with their
        // required distance
        pairs.clear();
        for i in (0..n).filter(|&i| shielded(i)) {
            for j in near
                .of(i)
                .iter()
                .map(|nb| nb.j as usize)
                .filter(|&j| j > i && shielded(j) && teams[j] == teams[i])
            {
                let d = arena.delta(pos[j], pos[i]);
                let dist = d[0].hypot(d[1]);
                if dist < range + span(i) + span(j) {
                    let need = if dist >= range {
                        range
                    } else {
                        dist + 0.5 * (range - dist)
                    };
                    pairs.push((i, j, d, need));
                }
            }
        }
        moved.clear();
        moved.resize(n, false);
        for _ in 0..SWEEPS {
            let mut any = false;
            for &(i, j, d, need) in pairs.iter() {
                let rel = [
                    d[0] + step[i][0] - step[j][0],
                    d[1] + step[i][1] - step[j][1],
                ];
                let dist = rel[0].hypot(rel[1]);
                // the pair must also be able to stop by the next step's end: add both braking distances
                // at the closing speed the step leaves them with, shared equally
                let closing = if dist > 1e-12 {
                    -(rel[0] * (step[i][0] - step[j][0]) + rel[1] * (step[i][1] - step[j][1]))
                        / (dist * dt)
                } else {
                    0.0
                };
                let need = need + brake(i, 0.5 * closing) + brake(j, 0.5 * closing);
                if dist >= need {
                    continue;
                }
                let u = if dist > 1e-12 {
                    [rel[0] / dist, rel[1] / dist]
                } else {
                    let dd = d[0].hypot(d[1]).max(1e-12);
                    [d[0] / dd, d[1] / dd]
                };
                let half = 0.5 * (need - dist);
                for c in 0..2 {
                    step[i][c] = (step[i][c] + half * u[c]).clamp(lo[i][c], hi[i][c]);
                    step[j][c] = (step[j][c] - half * u[c]).clamp(lo[j][c], hi[j][c]);
                }
                moved[i] = true;
                moved[j] = true;
                any = true;
            }
            if !any {
                break;
            }
        }
        for i in (0..n).filter(|&i| moved[i]) {
            for c in 0..2 {
                actions[i][c] = agents[i]
                    .robot
                    .action_to_reach(vel[i][c], step[i][c] / dt, dt);
            }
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

/// Reusable buffers of [`Assembly::shield`].
#[derive(Debug, Default, Clone)]
pub struct ShieldScratch {
    step: Vec<[f64; 2]>,
    lo: Vec<[f64; 2]>,
    hi: Vec<[f64; 2]>,
    pairs: Vec<(usize, usize, [f64; 2], f64)>,
    moved: Vec<bool>,
    near: crate::spatial::Neighbours,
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
