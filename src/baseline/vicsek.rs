//! Vicsek et al. (1995), "Novel type of phase transition in a system of self-driven particles", Phys. Rev.
//! Lett. 75, 1226.
//!
//! Every agent takes the mean direction of the agents within `radius` (itself included),
//! `theta_i <- atan2(sum sin theta_j, sum cos theta_j) + xi`, with `xi` uniform in `[-eta/2, eta/2]`,
//! drawn afresh for every agent and step. In the paper's setting ([`super::kinematic`]) the heading is set to
//! it and the particle moves `v dt` along it; in the Rapier world the robot turns toward it.

use super::{check, check_range, DriveParams, Flee, Frame, Rule, Walls};
use crate::error::Result;
use crate::spatial::Neighbours;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `[vicsek]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct VicsekParams {
    /// Interaction radius `r` (m in the Rapier world). Default 0.25 m (about 3.5 prey diameters; the paper's
    /// r = 1 is its unit of length).
    pub radius: f64,
    /// Noise amplitude `eta` in rad, in [0, 2 pi]: angular noise uniform in `[-eta/2, eta/2]`. Default 0.3.
    pub eta: f64,
    /// How the robot is driven.
    pub drive: DriveParams,
    /// The predator-avoidance term.
    pub flee: Flee,
    /// The wall-avoidance term (walled arenas only).
    pub walls: Walls,
}

impl Default for VicsekParams {
    fn default() -> Self {
        VicsekParams {
            radius: 0.25,
            eta: 0.3,
            drive: DriveParams::default(),
            flee: Flee::default(),
            walls: Walls::default(),
        }
    }
}

impl VicsekParams {
    /// Check every value; errors name `file`, `[vicsek]` and the key.
    pub fn validate(&self, file: &Path) -> Result<()> {
        check(file, "vicsek", "radius", self.radius, 0.0, false)?;
        check_range(file, "vicsek", "eta", self.eta, 0.0, std::f64::consts::TAU)?;
        check_range(file, "vicsek", "drive.speed", self.drive.speed, 1e-9, 1.0)?;
        self.flee.validate(file, "vicsek")?;
        self.walls.validate(file, "vicsek")
    }
}

/// The Vicsek rule with its noise stream.
#[derive(Debug, Clone)]
pub struct Vicsek {
    /// Its parameters.
    pub params: VicsekParams,
    rng: ChaCha8Rng,
    nb: Neighbours,
}

impl Vicsek {
    /// The rule with noise from the ChaCha8 stream `stream` of `seed`.
    pub fn new(params: VicsekParams, seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Vicsek {
            params,
            rng,
            nb: Neighbours::default(),
        }
    }
}

impl Rule for Vicsek {
    fn name(&self) -> &'static str {
        "vicsek"
    }

    fn desired(&mut self, frame: &Frame, out: &mut [[f64; 2]]) {
        self.nb.build_at(frame.arena, frame.pos, self.params.radius);
        let half = 0.5 * self.params.eta;
        for (i, o) in out.iter_mut().enumerate() {
            let mut s = frame.dir[i];
            for nb in self.nb.of(i) {
                let d = frame.dir[nb.j as usize];
                s[0] += d[0];
                s[1] += d[1];
            }
            // an exactly cancelling neighbourhood keeps the agent's own heading
            let th = if s[0] == 0.0 && s[1] == 0.0 {
                frame.dir[i][1].atan2(frame.dir[i][0])
            } else {
                s[1].atan2(s[0])
            };
            let xi = if half > 0.0 {
                self.rng.random_range(-half..=half)
            } else {
                0.0
            };
            let (sn, cs) = (th + xi).sin_cos();
            *o = [cs, sn];
        }
    }
}
