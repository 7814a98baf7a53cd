//! The Agent Response Map (paper section IV): at a frozen step, a ghost probe at every cell of a grid over
//! the arena; its observation fed in one batch to the actor (any action channel) or to the critic
//! (`Q(o, pi(o))`). Also the spatial gradient magnitude (SGM) of a map.

use super::probe::{state_source, GhostWorld, ProbeState};
use crate::error::Result;
use crate::policy::model::TeamPolicy;
use crate::task::{Env, Scratch, Snapshot};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

/// What a map shows.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmOutput {
    /// Action channel `k` of the actor.
    Channel(usize),
    /// The critic's value of the actor's action, `Q(o, pi(o))`.
    Critic,
}

/// A map over a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Map {
    /// Row-major values, `values[iy * nx + ix]`, `iy = 0` at `ymin`.
    pub values: Vec<f64>,
    /// Cells along x.
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// `[xmin, xmax, ymin, ymax]`.
    pub extent: [f64; 4],
}

impl Map {
    /// Centre of cell `(ix, iy)`.
    pub fn center(&self, ix: usize, iy: usize) -> [f64; 2] {
        let [x0, x1, y0, y1] = self.extent;
        [
            x0 + (ix as f64 + 0.5) * (x1 - x0) / self.nx as f64,
            y0 + (iy as f64 + 0.5) * (y1 - y0) / self.ny as f64,
        ]
    }
    /// Cell centres in row-major order.
    pub fn centers(&self) -> Vec<[f64; 2]> {
        (0..self.ny)
            .flat_map(|iy| (0..self.nx).map(move |ix| (ix, iy)))
            .map(|(ix, iy)| self.center(ix, iy))
            .collect()
    }
    /// The grid as CSV: `x,y,value`.
    pub fn to_csv(&self) -> String {
        use std::fmt::Write;
        let mut s = String::from("x,y,value\n");
        for (c, v) in self.centers().iter().zip(&self.values) {
            let _ = writeln!(s, "{:.5},{:.5},{v:.6}", c[0], c[1]);
        }
        s
    }
}

/// Settings of a map.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmSpec {
    /// Cells along x and y.
    pub grid: (usize, usize),
    /// `[xmin, xmax, ymin, ymax]` (default: the arena).
    pub extent: Option<[f64; 4]>,
    /// The probe's team.
    pub team: usize,
    /// Actor channel or critic.
    pub output: ArmOutput,
    /// The probe's own heading and velocity.
    pub state: ProbeState,
    /// Seed of the observation noise (when the environment adds noise).
    pub seed: u64,
}

/// The probes' observations over the grid, row-major, built in parallel (deterministic: each chunk of rows
/// draws its noise from its own stream).
pub fn probe_observations(env: &Env, ghost: &GhostWorld, map: &Map, spec: &ArmSpec) -> Vec<f32> {
    let d = env.obs_len();
    let centers = map.centers();
    let mut obs = vec![0.0f32; centers.len() * d];
    const CHUNK: usize = 256;
    obs.par_chunks_mut(CHUNK * d)
        .zip(centers.par_chunks(CHUNK))
        .enumerate()
        .for_each(|(k, (out, cs))| {
            let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
            rng.set_stream(1000 + k as u64);
            let mut scratch = Scratch::default();
            for (row, c) in out.chunks_mut(d).zip(cs) {
                let o = ghost.observer(*c, spec.team, spec.state);
                ghost.observe(env, &o, &mut rng, &mut scratch, row);
            }
        });
    obs
}

/// The ARM of `policy` over `snapshot` of `env`.
pub fn arm(env: &Env, snapshot: &Snapshot, policy: &TeamPolicy, spec: &ArmSpec) -> Result<Map> {
    let hw = env.sim().arena().half_width();
    let extent = spec.extent.unwrap_or([-hw, hw, -hw, hw]);
    let mut map = Map {
        values: Vec::new(),
        nx: spec.grid.0,
        ny: spec.grid.1,
        extent,
    };
    let ghost = GhostWorld::new(env, snapshot, spec.team)?;
    let obs = probe_observations(env, &ghost, &map, spec);
    let rows = map.nx * map.ny;
    let out = match spec.output {
        ArmOutput::Channel(k) => {
            let a = policy.act(&obs, rows)?;
            let w = policy.actor.spec.output;
            (0..rows).map(|r| a[r * w + k] as f64).collect()
        }
        ArmOutput::Critic => {
            let v = policy.value(&obs, rows)?;
            match (&snapshot.task, policy.shaping) {
                // a critic trained with potential-based shaping estimates Q - phi: add phi back
                // (in parallel: a cell far outside the shape makes its nearest-cell search a long one)
                (crate::task::Task::Assembly(a), Some(w)) => {
                    let view = snapshot.view(env.sim().arena());
                    map.centers()
                        .par_iter()
                        .zip(v)
                        .map_init(
                            crate::task::assembly::Scratch::default,
                            |scratch, (c, q)| {
                                let o = crate::spatial::Observer {
                                    pos: *c,
                                    vel: [0.0; 2],
                                    heading: 0.0,
                                    team: spec.team,
                                    exclude: None,
                                };
                                q as f64
                                    + a.potential_with(
                                        w.weight,
                                        w.spacing_weight,
                                        &view,
                                        &o,
                                        scratch,
                                    )
                            },
                        )
                        .collect()
                }
                _ => v.into_iter().map(|q| q as f64).collect(),
            }
        }
    };
    map.values = out;
    Ok(map)
}

/// Spatial gradient magnitude of `map`: central differences per metre (one-sided at the edges).
pub fn sgm(map: &Map) -> Map {
    gradient_magnitude(map, |_, _| true)
}

/// Which real robot's state the probe of each cell of `map` carries (row-major, see
/// [`state_source`]): with [`ProbeState::Nearest`] the nearest robot of `spec.team` in `snapshot`, so the
/// map is made of regions, one per robot, with a seam wherever the copied robot changes; `None` at every
/// cell for the other settings.
pub fn state_sources(
    env: &Env,
    snapshot: &Snapshot,
    map: &Map,
    spec: &ArmSpec,
) -> Vec<Option<usize>> {
    let view = snapshot.view(env.sim().arena());
    map.centers()
        .iter()
        .map(|c| state_source(&view, *c, spec.team, spec.state))
        .collect()
}

/// The SGM with the probe's own state held: a difference is taken only between cells whose probes carry
/// the same state (`sources`, from [`state_sources`]), one-sided where one neighbour's differs, and a
/// component is 0 where both do. The seams where the copied robot changes are then left out, and what is
/// left is the response to the probe's position alone. Equal to [`sgm`] when every cell has the same source.
pub fn sgm_state_held(map: &Map, sources: &[Option<usize>]) -> Map {
    gradient_magnitude(map, |a, b| sources[a] == sources[b])
}

/// Central differences per metre between cells `same` pairs (cell indices, row-major), one-sided where only
/// one neighbour pairs with the cell (as at the edges), 0 where neither does.
fn gradient_magnitude(map: &Map, same: impl Fn(usize, usize) -> bool) -> Map {
    let (nx, ny) = (map.nx, map.ny);
    let hx = (map.extent[1] - map.extent[0]) / nx as f64;
    let hy = (map.extent[3] - map.extent[2]) / ny as f64;
    // the derivative at cell `c` from its neighbours `a` (before) and `b` (after), `h` apart
    let diff = |c: usize, a: Option<usize>, b: Option<usize>, h: f64| {
        let a = a.filter(|&a| same(c, a));
        let b = b.filter(|&b| same(c, b));
        match (a, b) {
            (Some(a), Some(b)) => (map.values[b] - map.values[a]) / (2.0 * h),
            (Some(a), None) => (map.values[c] - map.values[a]) / h,
            (None, Some(b)) => (map.values[b] - map.values[c]) / h,
            (None, None) => 0.0,
        }
    };
    let mut out = vec![0.0; nx * ny];
    for iy in 0..ny {
        for ix in 0..nx {
            let c = iy * nx + ix;
            let gx = diff(c, (ix > 0).then(|| c - 1), (ix + 1 < nx).then(|| c + 1), hx);
            let gy = diff(
                c,
                (iy > 0).then(|| c - nx),
                (iy + 1 < ny).then(|| c + nx),
                hy,
            );
            out[c] = (gx * gx + gy * gy).sqrt();
        }
    }
    Map {
        values: out,
        nx,
        ny,
        extent: map.extent,
    }
}
