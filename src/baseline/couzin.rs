//! Couzin, Krause, James, Ruxton & Franks (2002), "Collective memory and spatial sorting in animal groups",
//! J. theor. Biol. 218, 1-11, in two dimensions (the paper's model is three-dimensional).
//!
//! Three non-overlapping zones around each agent, seen through a field of perception of `perception_deg`
//! (the rest, behind it, is blind):
//! - repulsion, `d < r_r`: `d_r = -sum_j u_ij`. It has **priority**: when any neighbour is in it, the
//!   desired direction is `d_r` and the other zones are ignored;
//! - orientation, `r_r <= d < r_o = r_r + Δr_o`: `d_o = sum_j h_j` (the neighbours' headings);
//! - attraction, `r_o <= d < r_a = r_o + Δr_a`: `d_a = sum_j u_ij`;
//!
//! with `d = d_o` or `d = d_a` when only one zone has neighbours, `d = (unit(d_o) + unit(d_a)) / 2` when both
//! have, and the current heading when none has. `d` is then rotated by a Gaussian angle of s.d. `noise`
//! (the paper's circularly wrapped Gaussian), and the heading turns toward it by at most `θ τ` per step
//! (`turn_rate_deg`, the paper's θ). The paper's sums over the orientation zone are read as excluding the
//! focal individual.

use super::{check, check_range, rotate, unit_or, DriveParams, Flee, Frame, Rule, Walls};
use crate::error::Result;
use crate::spatial::Neighbours;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `[couzin]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CouzinParams {
    /// Radius `r_r` of the zone of repulsion (m). Default 0.1 m (about 1.4 prey diameters; the paper's
    /// r_r = 1 body length is its unit).
    pub zone_repulsion: f64,
    /// Width `Δr_o` of the zone of orientation (m). Default 0.15 m.
    pub zone_orientation: f64,
    /// Width `Δr_a` of the zone of attraction (m). Default 0.6 m.
    pub zone_attraction: f64,
    /// Field of perception α in degrees (0, 360]; the paper's 270 by default.
    pub perception_deg: f64,
    /// Turn-rate limit θ in degrees per second; absent: the robot's own maximum (in the kinematic mode:
    /// no limit).
    pub turn_rate_deg: Option<f64>,
    /// Standard deviation σ of the Gaussian rotation of the desired direction, rad; the paper's 0.05.
    pub noise: f64,
    /// How the robot is driven.
    pub drive: DriveParams,
    /// The predator-avoidance term.
    pub flee: Flee,
    /// The wall-avoidance term (walled arenas only).
    pub walls: Walls,
}

impl Default for CouzinParams {
    fn default() -> Self {
        CouzinParams {
            zone_repulsion: 0.1,
            zone_orientation: 0.15,
            zone_attraction: 0.6,
            perception_deg: 270.0,
            turn_rate_deg: None,
            noise: 0.05,
            drive: DriveParams::default(),
            flee: Flee::default(),
            walls: Walls::default(),
        }
    }
}

/// The 2002 paper's collective states.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Regime {
    /// Swarm: cohesive, neither polarised nor milling (Δr_o about 0).
    Swarm,
    /// Torus: milling around an empty core (small Δr_o, large Δr_a).
    Torus,
    /// (Highly) parallel: polarised group (large Δr_o).
    Parallel,
}

impl Regime {
    /// Every regime, in the paper's order.
    pub const ALL: [Regime; 3] = [Regime::Swarm, Regime::Torus, Regime::Parallel];

    /// Its name.
    pub fn name(self) -> &'static str {
        match self {
            Regime::Swarm => "swarm",
            Regime::Torus => "torus",
            Regime::Parallel => "parallel",
        }
    }
}

impl CouzinParams {
    /// Check every value; errors name `file`, `[couzin]` and the key.
    pub fn validate(&self, file: &Path) -> Result<()> {
        let t = "couzin";
        check(file, t, "zone_repulsion", self.zone_repulsion, 0.0, true)?;
        check(
            file,
            t,
            "zone_orientation",
            self.zone_orientation,
            0.0,
            true,
        )?;
        check(file, t, "zone_attraction", self.zone_attraction, 0.0, true)?;
        check_range(file, t, "perception_deg", self.perception_deg, 1e-9, 360.0)?;
        if let Some(w) = self.turn_rate_deg {
            check(file, t, "turn_rate_deg", w, 0.0, false)?;
        }
        check(file, t, "noise", self.noise, 0.0, true)?;
        check_range(file, t, "drive.speed", self.drive.speed, 1e-9, 1.0)?;
        self.flee.validate(file, t)?;
        self.walls.validate(file, t)
    }

    /// The 2002 paper's values in its units (body lengths, seconds) for a regime: r_r = 1, Δr_a = 14,
    /// α = 270°, θ = 40°/s, σ = 0.05, with Δr_o = 0 (swarm), 2 (torus) or 14 (parallel); speed 3 and
    /// τ = 0.1 s belong to the kinematic run ([`super::kinematic::couzin_regimes`]).
    pub fn paper_2002(regime: Regime) -> CouzinParams {
        CouzinParams {
            zone_repulsion: 1.0,
            zone_orientation: match regime {
                Regime::Swarm => 0.0,
                Regime::Torus => 2.0,
                Regime::Parallel => 14.0,
            },
            zone_attraction: 14.0,
            perception_deg: 270.0,
            turn_rate_deg: Some(40.0),
            noise: 0.05,
            drive: DriveParams::default(),
            flee: Flee {
                gain: 0.0,
                radius: 0.0,
            },
            walls: Walls::OFF,
        }
    }
}

/// Which zone, if any, sees a neighbour of the focal agent (the paper's zone test, exposed for tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Zone {
    /// The zone of repulsion.
    Repulsion,
    /// The zone of orientation.
    Orientation,
    /// The zone of attraction.
    Attraction,
}

/// The Couzin rule with its noise stream.
#[derive(Debug, Clone)]
pub struct Couzin {
    /// Its parameters.
    pub params: CouzinParams,
    rng: ChaCha8Rng,
    nb: Neighbours,
}

impl Couzin {
    /// The rule with noise from the ChaCha8 stream `stream` of `seed`.
    pub fn new(params: CouzinParams, seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Couzin {
            params,
            rng,
            nb: Neighbours::default(),
        }
    }

    /// The zone a neighbour at distance `dist` falls in.
    pub fn zone(&self, dist: f64) -> Option<Zone> {
        let p = &self.params;
        let r_o = p.zone_repulsion + p.zone_orientation;
        let r_a = r_o + p.zone_attraction;
        if dist < p.zone_repulsion {
            Some(Zone::Repulsion)
        } else if dist < r_o {
            Some(Zone::Orientation)
        } else if dist < r_a {
            Some(Zone::Attraction)
        } else {
            None
        }
    }
}

impl Rule for Couzin {
    fn name(&self) -> &'static str {
        "couzin"
    }

    fn turn_rate(&self) -> Option<f64> {
        self.params.turn_rate_deg.map(f64::to_radians)
    }

    fn desired(&mut self, frame: &Frame, out: &mut [[f64; 2]]) {
        let p = &self.params;
        let r_o = p.zone_repulsion + p.zone_orientation;
        let r_a = r_o + p.zone_attraction;
        self.nb.build_at(frame.arena, frame.pos, r_a);
        let cos_half = (0.5 * p.perception_deg.to_radians()).cos();
        let full = p.perception_deg >= 360.0;
        for (i, o) in out.iter_mut().enumerate() {
            let h = frame.dir[i];
            let (mut dr, mut d_o, mut da) = ([0.0; 2], [0.0; 2], [0.0; 2]);
            let (mut nr, mut no, mut na) = (0usize, 0usize, 0usize);
            for nb in self.nb.of(i) {
                if nb.dist <= 1e-12 {
                    continue;
                }
                let u = [nb.d[0] / nb.dist, nb.d[1] / nb.dist];
                if !full && u[0] * h[0] + u[1] * h[1] < cos_half {
                    continue;
                }
                if nb.dist < p.zone_repulsion {
                    dr[0] -= u[0];
                    dr[1] -= u[1];
                    nr += 1;
                } else if nr == 0 && nb.dist < r_o {
                    let hj = frame.dir[nb.j as usize];
                    d_o[0] += hj[0];
                    d_o[1] += hj[1];
                    no += 1;
                } else if nr == 0 {
                    da[0] += u[0];
                    da[1] += u[1];
                    na += 1;
                }
            }
            let d = if nr > 0 {
                dr
            } else {
                match (no > 0, na > 0) {
                    (true, false) => d_o,
                    (false, true) => da,
                    (true, true) => {
                        let (a, b) = (unit_or(d_o, [0.0; 2]), unit_or(da, [0.0; 2]));
                        [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])]
                    }
                    (false, false) => h,
                }
            };
            // a cancelling sum (e.g. two opposite repulsion neighbours) keeps the heading
            let mut d = unit_or(d, h);
            if p.noise > 0.0 {
                let g: f64 = self.rng.sample(rand_distr::StandardNormal);
                d = rotate(d, p.noise * g);
            }
            *o = d;
        }
    }
}
