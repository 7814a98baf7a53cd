//! Reynolds (1987), "Flocks, herds, and schools: a distributed behavioral model", Computer Graphics 21(4)
//! (SIGGRAPH '87), 25-34: boids.
//!
//! Three steering terms, each over the neighbours within its own radius, added to the current heading
//! `h_i` (Reynolds accumulates steering accelerations on the current velocity):
//! - separation: `s = sum_{d_ij < r_sep} -u_ij (r_sep / d_ij)` (away from crowding neighbours, stronger the
//!   closer they are; sees all around);
//! - alignment: `a = mean_{d_ij < r_ali, visible} h_j - h_i` (toward the neighbours' mean heading);
//! - cohesion: `c = (mean_{d_ij < r_coh, visible} p_j - p_i) / r_coh` (toward their centre);
//!
//! `d = h_i + w_sep s + w_ali a + w_coh c`, then rotated by Gaussian noise of s.d. `noise` rad. "Visible":
//! within `fov_deg / 2` of the heading (Reynolds's neighbourhood is a distance and an angle). Reynolds
//! arbitrates with prioritised acceleration allocation; the weighted sum here is the usual simplification.

use super::{check, check_range, rotate, DriveParams, Flee, Frame, Rule, Walls};
use crate::error::Result;
use crate::spatial::Neighbours;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `[reynolds]` table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReynoldsParams {
    /// Separation radius (m). Default 0.12 m (a prey diameter of clearance).
    pub separation_radius: f64,
    /// Alignment radius (m). Default 0.3 m.
    pub alignment_radius: f64,
    /// Cohesion radius (m). Default 0.5 m.
    pub cohesion_radius: f64,
    /// Separation weight. Default 1.5.
    pub separation_weight: f64,
    /// Alignment weight. Default 1.
    pub alignment_weight: f64,
    /// Cohesion weight. Default 1.
    pub cohesion_weight: f64,
    /// Field of view for alignment and cohesion, in degrees (0, 360]. Default 270.
    pub fov_deg: f64,
    /// Standard deviation of the Gaussian rotation of the desired direction, rad. Default 0.
    pub noise: f64,
    /// How the robot is driven.
    pub drive: DriveParams,
    /// The predator-avoidance term.
    pub flee: Flee,
    /// The wall-avoidance term (walled arenas only).
    pub walls: Walls,
}

impl Default for ReynoldsParams {
    fn default() -> Self {
        ReynoldsParams {
            separation_radius: 0.12,
            alignment_radius: 0.3,
            cohesion_radius: 0.5,
            separation_weight: 1.5,
            alignment_weight: 1.0,
            cohesion_weight: 1.0,
            fov_deg: 270.0,
            noise: 0.0,
            drive: DriveParams::default(),
            flee: Flee::default(),
            walls: Walls::default(),
        }
    }
}

impl ReynoldsParams {
    /// Check every value; errors name `file`, `[reynolds]` and the key.
    pub fn validate(&self, file: &Path) -> Result<()> {
        let t = "reynolds";
        check(
            file,
            t,
            "separation_radius",
            self.separation_radius,
            0.0,
            true,
        )?;
        check(
            file,
            t,
            "alignment_radius",
            self.alignment_radius,
            0.0,
            true,
        )?;
        check(file, t, "cohesion_radius", self.cohesion_radius, 0.0, true)?;
        check(
            file,
            t,
            "separation_weight",
            self.separation_weight,
            0.0,
            true,
        )?;
        check(
            file,
            t,
            "alignment_weight",
            self.alignment_weight,
            0.0,
            true,
        )?;
        check(file, t, "cohesion_weight", self.cohesion_weight, 0.0, true)?;
        check_range(file, t, "fov_deg", self.fov_deg, 1e-9, 360.0)?;
        check(file, t, "noise", self.noise, 0.0, true)?;
        check_range(file, t, "drive.speed", self.drive.speed, 1e-9, 1.0)?;
        self.flee.validate(file, t)?;
        self.walls.validate(file, t)
    }
}

/// The boids rule with its noise stream.
#[derive(Debug, Clone)]
pub struct Reynolds {
    /// Its parameters.
    pub params: ReynoldsParams,
    rng: ChaCha8Rng,
    nb: Neighbours,
}

impl Reynolds {
    /// The rule with noise from the ChaCha8 stream `stream` of `seed`.
    pub fn new(params: ReynoldsParams, seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(stream);
        Reynolds {
            params,
            rng,
            nb: Neighbours::default(),
        }
    }
}

impl Rule for Reynolds {
    fn name(&self) -> &'static str {
        "reynolds"
    }

    fn desired(&mut self, frame: &Frame, out: &mut [[f64; 2]]) {
        let p = &self.params;
        let reach = p
            .separation_radius
            .max(p.alignment_radius)
            .max(p.cohesion_radius);
        self.nb.build_at(frame.arena, frame.pos, reach);
        let cos_half = (0.5 * p.fov_deg.to_radians()).cos();
        let full = p.fov_deg >= 360.0;
        for (i, o) in out.iter_mut().enumerate() {
            let h = frame.dir[i];
            let (mut sep, mut ali, mut coh) = ([0.0; 2], [0.0; 2], [0.0; 2]);
            let (mut na, mut nc) = (0usize, 0usize);
            for nb in self.nb.of(i) {
                if nb.dist <= 1e-12 {
                    continue;
                }
                let u = [nb.d[0] / nb.dist, nb.d[1] / nb.dist];
                if nb.dist < p.separation_radius {
                    let w = p.separation_radius / nb.dist;
                    sep[0] -= w * u[0];
                    sep[1] -= w * u[1];
                }
                if !full && u[0] * h[0] + u[1] * h[1] < cos_half {
                    continue;
                }
                if nb.dist < p.alignment_radius {
                    let d = frame.dir[nb.j as usize];
                    ali[0] += d[0];
                    ali[1] += d[1];
                    na += 1;
                }
                if nb.dist < p.cohesion_radius {
                    coh[0] += nb.d[0];
                    coh[1] += nb.d[1];
                    nc += 1;
                }
            }
            let mut d = h;
            d[0] += p.separation_weight * sep[0];
            d[1] += p.separation_weight * sep[1];
            if na > 0 {
                d[0] += p.alignment_weight * (ali[0] / na as f64 - h[0]);
                d[1] += p.alignment_weight * (ali[1] / na as f64 - h[1]);
            }
            if nc > 0 && p.cohesion_radius > 0.0 {
                let k = p.cohesion_weight / (nc as f64 * p.cohesion_radius);
                d[0] += k * coh[0];
                d[1] += k * coh[1];
            }
            if p.noise > 0.0 {
                let g: f64 = self.rng.sample(rand_distr::StandardNormal);
                d = rotate(d, p.noise * g);
            }
            *o = d;
        }
    }
}
