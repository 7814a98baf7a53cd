//! Mean-shift shape assembly: the rule-based controller of G. Sun, R. Zhou, Z. Ma, Y. Li, R. Groß, Z.
//! Chen, S. Zhao, "Mean-shift exploration in shape assembly of robot swarms", Nature Communications 14, 3476
//! (2023), whose mean-shift condition the assembly reward reuses (PAPER-SPEC, reward condition 3).
//!
//! Each robot of an assembly world sets a desired velocity from three terms, all from what the task lets
//! it sense, and two more, off by default, that sense more:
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
//! - centring (a `[[meanshift.term]] kind = "lloyd"` entry with its `gain`): `gain * (c - p)`, `c` the centroid of the shape's cell centres
//!   within `r_sense` that lie nearer to this robot than to any other of the team: its Voronoi cell in the
//!   shape, cut at `r_sense`. This is Lloyd's step of the coverage control of J. Cortés, S. Martínez, T.
//!   Karataş, F. Bullo, "Coverage control for mobile sensing networks", IEEE Transactions on Robotics and
//!   Automation 20(2), 243-255 (2004), for a uniform density: it spreads the robots into centroidal
//!   Voronoi cells, which tend to hexagons. It senses more than the task's observation does: every cell
//!   within `r_sense`, occupied or not, and the robots within `2 r_sense`;
//! - settling (a `kind = "site"` entry with its `gain` and `spacing`): `gain * (s* - p)`, `s*` the best
//!   lattice site ([`MeanShift::best_site`]): of the points `spacing * r_avoid` from two neighbours (the third
//!   corner of their triangle) that no other robot is nearer to than that, the one where the robot's disc
//!   would cover the most of the shape, if more than where it is. It is meant to build the triangles of a
//!   packing one at a time and to move robots whose discs overhang the shape's edge in where there is
//!   room (it raises the covered area a little). It senses more than the task's observation does: the
//!   robots within `r_sense + spacing * r_avoid` and the shape under a disc at each site.
//!
//! The two extra terms are a list, added in list order after the entering term (none: the rule of Sun et
//! al.):
//! ```toml
//! [[meanshift.term]]
//! kind = "lloyd"
//! gain = 2.0
//! [[meanshift.term]]
//! kind = "site"
//! gain = 16.0
//! spacing = 1.04
//! ```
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
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    /// Terms beyond the rule of Sun et al., added in list order (default: none).
    pub term: Vec<MeanShiftTerm>,
}

/// One `[[meanshift.term]]` entry.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum MeanShiftTerm {
    /// Toward the centroid of the robot's Voronoi cell in the shape (Cortés et al. 2004).
    Lloyd(LloydTerm),
    /// Toward the best lattice site ([`MeanShift::best_site`]).
    Site(SiteTerm),
}

/// `kind = "lloyd"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LloydTerm {
    /// Gain (1/s), >= 0.
    pub gain: f64,
}

/// `kind = "site"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SiteTerm {
    /// Gain (1/s), >= 0.
    pub gain: f64,
    /// Spacing of the lattice sites as a multiple of the task's r_avoid, in [1, 2]. Default 1.02.
    #[serde(default = "default_site_spacing")]
    pub spacing: f64,
}

fn default_site_spacing() -> f64 {
    1.02
}

impl MeanShiftTerm {
    /// The entry's `kind`.
    pub fn kind(&self) -> &'static str {
        match self {
            MeanShiftTerm::Lloyd(_) => "lloyd",
            MeanShiftTerm::Site(_) => "site",
        }
    }
}

impl Default for MeanShiftParams {
    fn default() -> Self {
        MeanShiftParams {
            enter: 2.0,
            explore: 2.0,
            avoid: 4.0,
            spacing: 1.0,
            speed: 0.5,
            term: Vec::new(),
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
        for (k, term) in self.term.iter().enumerate() {
            let at = format!("meanshift.term[{k}] ({})", term.kind());
            if self.term[..k].iter().any(|o| o.kind() == term.kind()) {
                return Err(crate::error::Error::input(
                    file,
                    &at,
                    "kind",
                    format!("a second {:?} entry", term.kind()),
                ));
            }
            match *term {
                MeanShiftTerm::Lloyd(l) => check(file, &at, "gain", l.gain, 0.0, true)?,
                MeanShiftTerm::Site(st) => {
                    check(file, &at, "gain", st.gain, 0.0, true)?;
                    check_range(file, &at, "spacing", st.spacing, 1.0, 2.0)?;
                }
            }
        }
        Ok(())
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
        let prm = &self.params;
        let shape = task.shape();
        let mut v = [0.0; 2];
        if !shape.is_inside(p) {
            let (k, _) = shape.nearest_cell(p);
            if let Some(g) = shape.cells().get(k) {
                v[0] += prm.enter * (g[0] - p[0]);
                v[1] += prm.enter * (g[1] - p[1]);
            }
        }
        let (explore, avoid, spacing) = (prm.explore, prm.avoid, prm.spacing);
        for k in 0..self.params.term.len() {
            let (gain, c) = match self.params.term[k] {
                MeanShiftTerm::Lloyd(l) => (l.gain, self.voronoi_centroid(task, p, team)),
                MeanShiftTerm::Site(st) => (st.gain, self.best_site(task, p, team, st.spacing)),
            };
            if gain > 0.0 {
                if let Some(c) = c {
                    v[0] += gain * (c[0] - p[0]);
                    v[1] += gain * (c[1] - p[1]);
                }
            }
        }
        if let Some(m) = task.mean_shift(p, task.occupied(), &mut self.free) {
            v[0] += explore * m[0];
            v[1] += explore * m[1];
        }
        // no further than the robot senses
        let range = (spacing * task.r_avoid()).min(task.spec.r_sense);
        for q in team {
            let d = [p[0] - q[0], p[1] - q[1]];
            let dist = d[0].hypot(d[1]);
            if dist > 1e-9 && dist < range {
                let w = avoid * (range - dist) / dist;
                v[0] += w * d[0];
                v[1] += w * d[1];
            }
        }
        v
    }

    /// The lattice site for a robot at `p` among the team's robots `team` (the robot itself skipped by
    /// distance), or `None`: of the points `s = spacing * r_avoid` from two robots within `r_sense`
    /// (the third corner of a triangle of side `s`, on either side of the pair), those within `r_sense` of
    /// `p` and at least `s` from every other robot, the one whose disc of the occupancy radius covers the
    /// most of the shape ([`crate::task::assembly::Assembly::disc_area`]), if that is more than the disc
    /// at `p` covers. Discs at least `s` apart do not overlap, so the move raises the team's covered
    /// area by the difference. It senses the robots within `r_sense + s` and the shape under the disc at
    /// each site.
    pub fn best_site(
        &mut self,
        task: &crate::task::assembly::Assembly,
        p: [f64; 2],
        team: &[[f64; 2]],
        spacing: f64,
    ) -> Option<[f64; 2]> {
        let r = task.spec.r_sense;
        let sp = spacing * task.r_avoid();
        self.gather_near(p, team, r + sp);
        let mut best: Option<([f64; 2], f64)> = None;
        let mut here = None;
        let n = self.near.len();
        for a in 0..n {
            let qa = self.near[a];
            if dist(qa, p) >= r {
                continue;
            }
            for b in a + 1..n {
                let qb = self.near[b];
                let l = dist(qa, qb);
                if dist(qb, p) >= r || l < 1e-9 || l >= 2.0 * sp {
                    continue;
                }
                // the two points s from both: the pair's midpoint plus h along its normal
                let h = (sp * sp - l * l / 4.0).sqrt();
                let m = [(qa[0] + qb[0]) / 2.0, (qa[1] + qb[1]) / 2.0];
                let nrm = [(qa[1] - qb[1]) / l, (qb[0] - qa[0]) / l];
                for sgn in [-1.0, 1.0] {
                    let c = [m[0] + sgn * h * nrm[0], m[1] + sgn * h * nrm[1]];
                    // a little slack: a and b themselves sit at s, up to rounding
                    if dist(c, p) > r || self.near.iter().any(|&q| dist(q, c) < sp * 0.999) {
                        continue;
                    }
                    let gain = task.disc_area(c) - *here.get_or_insert_with(|| task.disc_area(p));
                    if gain > 0.0 && best.is_none_or(|(_, g)| gain > g) {
                        best = Some((c, gain));
                    }
                }
            }
        }
        best.map(|(c, _)| c)
    }

    /// The robots of `team` closer to `p` than `range`, the robot at `p` itself skipped, into `self.near`.
    fn gather_near(&mut self, p: [f64; 2], team: &[[f64; 2]], range: f64) {
        self.near.clear();
        self.near.extend(team.iter().copied().filter(|&q| {
            let d = dist(q, p);
            d > 1e-9 && d < range
        }));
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
        self.gather_near(p, team, 2.0 * task.spec.r_sense);
        task.voronoi_centroid(p, &self.near)
    }
}

/// The distance between two points.
fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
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
