//! Mean-shift shape assembly: the rule-based controller of G. Sun, R. Zhou, Z. Ma, Y. Li, R. Groß, Z.
//! Chen, S. Zhao, "Mean-shift exploration in shape assembly of robot swarms", Nature Communications 14, 3476
//! (2023), whose mean-shift condition the assembly reward reuses (PAPER-SPEC, reward condition 3).
//!
//! Each robot of an assembly world sets a desired velocity from three terms, all from what the task lets
//! it sense, and a fourth, off by default, that senses more:
//! - entering: `enter * (g* - p)` while outside the shape, `g*` the nearest cell centre (the observation's
//!   target cell);
//! - exploring: `explore * m`, `m = sum_k rho_k (g_k - p) / sum_k rho_k`, the mean-shift vector over the
//!   unoccupied cells `g_k` within `r_sense` (those of the observation and of the reward, kernel
//!   `rho_k = 0.5 (1 + cos(pi d_k / r_sense))`), which moves the robot to the centroid of the free space
//!   around it;
//! - interacting: `avoid * sum_j (R - d_ij) u_ji` over the team's robots closer than
//!   `R = min(spacing * r_avoid, r_sense)`, a linear spring pushing them apart (the reward's condition 2
//!   is `d_ij >= r_avoid`), with `u_ji` the unit vector from `j` to `i`. Every robot within `R` counts, not
//!   only the observation's 6 nearest (at the spacings that matter, 0.3 m, there are rarely more);
//! - centring (off by default, `lloyd > 0`): `lloyd * (c - p)`, `c` the centroid of the shape's cell centres
//!   within `r_sense` that lie nearer to this robot than to any other of the team: its Voronoi cell in the
//!   shape, cut at `r_sense`. This is Lloyd's step of the coverage control of J. Cortés, S. Martínez, T.
//!   Karataş, F. Bullo, "Coverage control for mobile sensing networks", IEEE Transactions on Robotics and
//!   Automation 20(2), 243-255 (2004), for a uniform density: it spreads the robots into centroidal
//!   Voronoi cells, which tend to hexagons. It senses more than the task's observation does: every cell
//!   within `r_sense`, occupied or not, and the robots within `2 r_sense`.
//!
//! The sum is capped at `speed` times the robot's top speed and reached in one step where the force box
//! allows (a holonomic drive: `f = drag v + m (v* - v) / dt`, each component clipped to the box;
//! [`crate::robot::Robot::action_to_reach`]), as the paper's velocity-controlled robots. Sun et al. add a
//! velocity-consensus term for their second-order robots; here the one-step velocity control damps instead.
//! The controller is deterministic: no noise.

use super::{check, check_range, holonomic_assembly_team, reach_velocity};
use crate::control::Controller;
use crate::error::Result;
use crate::task::Env;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `[meanshift]` table of a `--controller-config` file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MeanShiftParams {
    /// Gain (1/s) toward the nearest cell centre while outside the shape. Default 2.
    pub enter: f64,
    /// Gain (1/s) on the mean-shift vector. Default 2.
    pub explore: f64,
    /// Gain (1/s) of the spring between robots closer than `spacing * r_avoid`. Default 4.
    pub avoid: f64,
    /// Range of the spring as a multiple of the task's r_avoid, in (0, 2]. Default 1 (the reward's spacing).
    pub spacing: f64,
    /// Cap on the desired speed as a fraction of the robot's top speed, in (0, 1]. Default 0.5.
    pub speed: f64,
    /// Gain (1/s) toward the centroid of the robot's Voronoi cell in the shape (Cortés et al. 2004).
    /// Default 0: off, the rule of Sun et al.
    pub lloyd: f64,
}

impl Default for MeanShiftParams {
    fn default() -> Self {
        MeanShiftParams {
            enter: 2.0,
            explore: 2.0,
            avoid: 4.0,
            spacing: 1.0,
            speed: 0.5,
            lloyd: 0.0,
        }
    }
}

impl MeanShiftParams {
    /// Check every value; errors name `file`, `[meanshift]` and the key.
    pub fn validate(&self, file: &Path) -> Result<()> {
        let t = "meanshift";
        check(file, t, "enter", self.enter, 0.0, true)?;
        check(file, t, "explore", self.explore, 0.0, true)?;
        check(file, t, "avoid", self.avoid, 0.0, true)?;
        check(file, t, "spacing", self.spacing, 0.0, false)?;
        check_range(file, t, "spacing", self.spacing, 0.0, 2.0)?;
        check(file, t, "speed", self.speed, 0.0, false)?;
        check_range(file, t, "speed", self.speed, 0.0, 1.0)?;
        check(file, t, "lloyd", self.lloyd, 0.0, true)
    }
}

/// The mean-shift controller of one team of an assembly world of holonomic robots.
#[derive(Debug, Clone)]
pub struct MeanShift {
    params: MeanShiftParams,
    free: Vec<(f64, usize)>,
    team_pos: Vec<[f64; 2]>,
    near: Vec<[f64; 2]>,
}

impl MeanShift {
    /// A controller with `params`.
    pub fn new(params: MeanShiftParams) -> Self {
        MeanShift {
            params,
            free: Vec::new(),
            team_pos: Vec::new(),
            near: Vec::new(),
        }
    }

    /// The desired velocity (m/s, before the speed cap) of a robot at `p`, with the team's positions
    /// `team` (the robot itself among them, skipped by distance), in `task`'s current occupancy.
    pub fn desired(
        &mut self,
        task: &crate::task::assembly::Assembly,
        p: [f64; 2],
        team: &[[f64; 2]],
    ) -> [f64; 2] {
        let prm = self.params;
        let shape = task.shape();
        let mut v = [0.0; 2];
        if !shape.is_inside(p) {
            let (k, _) = shape.nearest_cell(p);
            if let Some(g) = shape.cells().get(k) {
                v[0] += prm.enter * (g[0] - p[0]);
                v[1] += prm.enter * (g[1] - p[1]);
            }
        }
        if prm.lloyd > 0.0 {
            if let Some(c) = self.voronoi_centroid(task, p, team) {
                v[0] += prm.lloyd * (c[0] - p[0]);
                v[1] += prm.lloyd * (c[1] - p[1]);
            }
        }
        if let Some(m) = task.mean_shift(p, task.occupied(), &mut self.free) {
            v[0] += prm.explore * m[0];
            v[1] += prm.explore * m[1];
        }
        // no further than the robot senses
        let range = (prm.spacing * task.r_avoid()).min(task.spec.r_sense);
        for q in team {
            let d = [p[0] - q[0], p[1] - q[1]];
            let dist = d[0].hypot(d[1]);
            if dist > 1e-9 && dist < range {
                let w = prm.avoid * (range - dist) / dist;
                v[0] += w * d[0];
                v[1] += w * d[1];
            }
        }
        v
    }

    /// The centroid of `p`'s Voronoi cell in the shape, cut at `r_sense`, among the robots `team` (the
    /// robot at `p` itself skipped by distance): [`crate::task::assembly::Assembly::voronoi_centroid`] over
    /// the robots within `2 r_sense`.
    pub fn voronoi_centroid(
        &mut self,
        task: &crate::task::assembly::Assembly,
        p: [f64; 2],
        team: &[[f64; 2]],
    ) -> Option<[f64; 2]> {
        let r = task.spec.r_sense;
        self.near.clear();
        self.near.extend(team.iter().copied().filter(|q| {
            let d = (q[0] - p[0]).hypot(q[1] - p[1]);
            d > 1e-9 && d < 2.0 * r
        }));
        task.voronoi_centroid(p, &self.near)
    }
}

impl Controller for MeanShift {
    fn act(&mut self, env: &mut Env, team: usize, out: &mut [f32]) -> Result<()> {
        let env: &Env = env;
        let (task, members) = holonomic_assembly_team("meanshift", env, team, out.len())?;
        let sim = env.sim();
        let dt = sim.physics().dt;
        let mut team_pos = std::mem::take(&mut self.team_pos);
        team_pos.clear();
        team_pos.extend(members.iter().map(|&i| sim.positions()[i]));
        for (k, &i) in members.iter().enumerate() {
            let v = self.desired(task, team_pos[k], &team_pos);
            reach_velocity(
                &sim.agents()[i].robot,
                sim.velocities()[i],
                v,
                self.params.speed,
                dt,
                &mut out[2 * k..2 * k + 2],
            );
        }
        self.team_pos = team_pos;
        Ok(())
    }
}
