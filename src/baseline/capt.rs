//! A centralised planner for shape assembly: concurrent assignment and planning of trajectories (CAPT) of
//! M. Turpin, N. Michael, V. Kumar, "CAPT: Concurrent assignment and planning of trajectories for multiple
//! robots", The International Journal of Robotics Research 33(1), 98-112 (2014), with goals from the
//! packing search of [`crate::task::packing`].
//!
//! It is the reference the learned and rule-based assembly controllers are measured against: it knows the
//! whole shape and every robot's position, which no robot of the task senses. At the first step of an
//! episode (and whenever the shape or the swarm's size changes) it
//! - places one goal per robot on the shape with no two goals closer than `spacing * r_avoid`
//!   ([`packing::spaced_cover_for`]: the best hexagonal lattice, then `iters` coverage-keeping random moves,
//!   for the paper's coverage or, with `objective = "area"`, for the area coverage), so that a swarm at its
//!   goals covers what the packing covers;
//! - assigns the robots to the goals by the minimum sum of squared distances (the Hungarian algorithm on
//!   squared distances in whole square micrometres), the assignment under which CAPT's straight paths keep
//!   robots apart;
//! - times every path to end together at `t_f = max_i |g_i - s_i| / (speed * v_top)`.
//!
//! Each step a robot tracks its reference point `x_i(t) = s_i + min(t / t_f, 1) (g_i - s_i)` with the
//! feed-forward velocity `(g_i - s_i) / t_f` (zero after `t_f`) plus `gain * (x_i(t) - p_i)`, capped at
//! `speed` times its top speed and reached in one step where the force box allows, as
//! [`super::meanshift`] does. Where goals outnumber robots (never for the shipped shapes) the nearest goals
//! are used; where robots outnumber the goals the packing found, the robots left over hold still.
//! Deterministic: the packing's random moves come from `seed` of the `[capt]` table.
//!
//! With `swap_range > 0` it runs decentralised, after the paper's D-CAPT, in which robots in communication
//! range exchange goals when that lowers their summed squared distance to them. The goals are the same
//! packing (a function of the placed shape, the swarm's size and `seed`, which every robot can compute
//! alike), but no one assigns them. Goal `j` of the packing starts with member `j` (an arbitrary
//! assignment; where goals outnumber robots, the first ones), and each step every pair of members within
//! `swap_range` of each other exchanges goals when that lowers their summed squared distance to their
//! goals, pass after pass until no such pair is left; a member without a goal takes a neighbour's goal when
//! it is nearer to it. Each robot heads straight for its current goal at the cruise speed, slowing as `gain`
//! times its distance within reach of it. There is no common arrival time and no reference point: each
//! robot's path is the straight line from where it is to its current goal. What it needs beyond a robot's
//! own senses is the shape (for the goals) and its neighbours' goals within `swap_range`, the message
//! D-CAPT's robots exchange.

use super::{check, check_range, holonomic_assembly_team, reach_velocity, top_speed};
use crate::control::Controller;
use crate::error::Result;
use crate::task::assembly::Assembly;
use crate::task::{packing, Env};
use pathfinding::kuhn_munkres::kuhn_munkres_min;
use pathfinding::matrix::Matrix;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `[capt]` table of a `--controller-config` file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CaptParams {
    /// The goals' smallest spacing as a multiple of the task's r_avoid, in [1, 2]. Default 1.02: a little
    /// wider than the safety shield's 1.01, so that robots at their goals never wake the shield.
    pub spacing: f64,
    /// Cruise speed as a fraction of the robot's top speed, in (0, 1]. Default 0.8.
    pub speed: f64,
    /// Gain (1/s) pulling a robot back to its reference point; in the decentralised planner, toward its
    /// goal, and then it must be above 0. Default 2.
    pub gain: f64,
    /// Random moves of the packing search after the lattice. Default 20000.
    pub iters: usize,
    /// Seed of the packing search's random moves. Default 1.
    pub seed: u64,
    /// What the goals' packing search maximises: `"cells"` (default, the paper's coverage) or `"area"`
    /// ([`packing::Objective`]; the cell grid taken out).
    pub objective: packing::Objective,
    /// Range (m) within which two robots exchange goals in the decentralised planner (D-CAPT); 0 (default):
    /// the centralised planner, goals assigned once by the Hungarian algorithm.
    pub swap_range: f64,
}

impl Default for CaptParams {
    fn default() -> Self {
        CaptParams {
            spacing: 1.02,
            speed: 0.8,
            gain: 2.0,
            iters: 20_000,
            seed: 1,
            objective: packing::Objective::Cells,
            swap_range: 0.0,
        }
    }
}

impl CaptParams {
    /// Check every value; errors name `file`, `[capt]` and the key.
    pub fn validate(&self, file: &Path) -> Result<()> {
        let t = "capt";
        check(file, t, "spacing", self.spacing, 0.0, false)?;
        check_range(file, t, "spacing", self.spacing, 1.0, 2.0)?;
        check(file, t, "speed", self.speed, 0.0, false)?;
        check_range(file, t, "speed", self.speed, 0.0, 1.0)?;
        check(file, t, "gain", self.gain, 0.0, true)?;
        check(file, t, "swap_range", self.swap_range, 0.0, true)?;
        if self.decentralised() {
            // the decentralised robots move by the gain alone: at 0 they would never leave
            check(file, t, "gain", self.gain, 0.0, false)?;
        }
        Ok(())
    }

    /// Whether the planner runs decentralised (D-CAPT): `swap_range > 0`.
    pub fn decentralised(&self) -> bool {
        self.swap_range > 0.0
    }
}

/// One episode's plan: start, goal and the common arrival time.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Where each member started (m).
    pub start: Vec<[f64; 2]>,
    /// Each member's goal (m); `None` for a member left without one.
    pub goal: Vec<Option<[f64; 2]>>,
    /// Arrival time of every path (s); 0 when no member has to move, and always 0 for the decentralised
    /// planner, whose robots keep no common time.
    pub t_f: f64,
    /// The step the plan was made at.
    pub step0: u64,
    /// What the goals cover by the packing's objective: the fraction of the shape's cells (`cells`) or of
    /// their area (`area`).
    pub goal_coverage: f64,
    /// The shape it was made for (its number of cells and first cell).
    key: (usize, [f64; 2]),
}

impl Plan {
    /// D-CAPT's goal exchange: every pair of members closer than `range` to each other (at `pos`, in
    /// member order) swaps goals when that lowers their summed squared distance to their goals by more
    /// than 1e-12 m², pass after pass over the pairs in a fixed order until no pair does. A member without a
    /// goal counts 0, so a goal passes to a closer member without one. Returns the number of swaps. It
    /// ends: every swap lowers the summed squared distance of a finite set of assignments.
    pub fn swap_within(&mut self, pos: &[[f64; 2]], range: f64) -> usize {
        let sq = |p: [f64; 2], g: Option<[f64; 2]>| {
            g.map_or(0.0, |g| (p[0] - g[0]).powi(2) + (p[1] - g[1]).powi(2))
        };
        let n = pos.len().min(self.goal.len());
        let r2 = range * range;
        let mut swaps = 0;
        loop {
            let mut changed = false;
            for i in 0..n {
                for j in i + 1..n {
                    let (gi, gj) = (self.goal[i], self.goal[j]);
                    if gi.is_none() && gj.is_none() {
                        continue;
                    }
                    let d2 = (pos[i][0] - pos[j][0]).powi(2) + (pos[i][1] - pos[j][1]).powi(2);
                    if d2 >= r2 {
                        continue;
                    }
                    let now = sq(pos[i], gi) + sq(pos[j], gj);
                    let swapped = sq(pos[i], gj) + sq(pos[j], gi);
                    if swapped < now - 1e-12 {
                        self.goal.swap(i, j);
                        swaps += 1;
                        changed = true;
                    }
                }
            }
            if !changed {
                return swaps;
            }
        }
    }
}

/// The CAPT controller of one team of an assembly world of holonomic robots.
#[derive(Debug, Clone)]
pub struct Capt {
    params: CaptParams,
    plan: Option<Plan>,
    /// The step of the last call: a step count that does not grow means a new episode.
    last_step: Option<u64>,
}

impl Capt {
    /// A controller with `params`.
    pub fn new(params: CaptParams) -> Self {
        Capt {
            params,
            plan: None,
            last_step: None,
        }
    }

    /// The current plan, once the controller has acted.
    pub fn plan(&self) -> Option<&Plan> {
        self.plan.as_ref()
    }

    /// The plan for robots at `start` on `task`'s shape, moving at `v` m/s, made at step `step0`.
    pub fn make_plan(&self, task: &Assembly, start: &[[f64; 2]], v: f64, step0: u64) -> Plan {
        let n = start.len();
        let p = packing::spaced_cover_for(
            task,
            n,
            self.params.spacing * task.r_avoid(),
            self.params.iters,
            self.params.seed,
            self.params.objective,
        );
        let goals = p.positions;
        let mut goal = vec![None; n];
        if self.params.decentralised() {
            // D-CAPT: an arbitrary assignment, goal j to member j, which the swaps then improve
            for (g, &q) in goal.iter_mut().zip(&goals) {
                *g = Some(q);
            }
        } else if !goals.is_empty() && n > 0 {
            // squared distances in whole square micrometres: exact integer costs for the Hungarian
            // algorithm (a 10 m path is 1e14, far from i64's limit)
            let cost = |s: [f64; 2], g: [f64; 2]| -> i64 {
                let d = (s[0] - g[0]).powi(2) + (s[1] - g[1]).powi(2);
                (d * 1e12).round() as i64
            };
            if n <= goals.len() {
                let m = Matrix::from_fn(n, goals.len(), |(i, j)| cost(start[i], goals[j]));
                let (_, col) = kuhn_munkres_min(&m);
                for (i, &j) in col.iter().enumerate() {
                    goal[i] = Some(goals[j]);
                }
            } else {
                let m = Matrix::from_fn(goals.len(), n, |(j, i)| cost(start[i], goals[j]));
                let (_, col) = kuhn_munkres_min(&m);
                for (j, &i) in col.iter().enumerate() {
                    goal[i] = Some(goals[j]);
                }
            }
        }
        let longest = start
            .iter()
            .zip(&goal)
            .filter_map(|(s, g)| g.map(|g| (g[0] - s[0]).hypot(g[1] - s[1])))
            .fold(0.0, f64::max);
        let t_f = if v > 0.0 && !self.params.decentralised() {
            longest / v
        } else {
            0.0
        };
        Plan {
            start: start.to_vec(),
            goal,
            t_f,
            step0,
            goal_coverage: p.coverage,
            key: shape_key(task),
        }
    }

    /// The desired velocity (m/s, before the speed cap) of member `k` at `p`, `t` seconds into the plan.
    pub fn desired(&self, plan: &Plan, k: usize, p: [f64; 2], t: f64) -> [f64; 2] {
        let Some(g) = plan.goal[k] else {
            return [0.0; 2];
        };
        if self.params.decentralised() {
            // straight for the goal; the speed cap is applied by the caller
            return [
                self.params.gain * (g[0] - p[0]),
                self.params.gain * (g[1] - p[1]),
            ];
        }
        let s = plan.start[k];
        let (beta, ff) = if plan.t_f > 0.0 && t < plan.t_f {
            (t / plan.t_f, 1.0 / plan.t_f)
        } else {
            (1.0, 0.0)
        };
        let x = [s[0] + beta * (g[0] - s[0]), s[1] + beta * (g[1] - s[1])];
        let gain = self.params.gain;
        [
            ff * (g[0] - s[0]) + gain * (x[0] - p[0]),
            ff * (g[1] - s[1]) + gain * (x[1] - p[1]),
        ]
    }
}

fn shape_key(task: &Assembly) -> (usize, [f64; 2]) {
    let cells = task.shape().cells();
    (cells.len(), cells.first().copied().unwrap_or([0.0; 2]))
}

impl Controller for Capt {
    fn act(&mut self, env: &mut Env, team: usize, out: &mut [f32]) -> Result<()> {
        let env: &Env = env;
        let (task, members) = holonomic_assembly_team("capt", env, team, out.len())?;
        let sim = env.sim();
        let dt = sim.physics().dt;
        let step = sim.step_count();
        let reset = self.last_step.is_some_and(|l| step <= l);
        self.last_step = Some(step);
        let stale = match &self.plan {
            None => true,
            Some(p) => reset || p.start.len() != members.len() || p.key != shape_key(task),
        };
        let pos: Vec<[f64; 2]> = members.iter().map(|&i| sim.positions()[i]).collect();
        if stale {
            // the slowest member's cruise speed sets the common arrival time
            let v_plan = members
                .iter()
                .map(|&i| self.params.speed * top_speed(&sim.agents()[i].robot))
                .fold(f64::INFINITY, f64::min);
            let v = if v_plan.is_finite() { v_plan } else { 0.0 };
            self.plan = Some(self.make_plan(task, &pos, v, step));
        }
        if self.params.decentralised() {
            if let Some(plan) = self.plan.as_mut() {
                plan.swap_within(&pos, self.params.swap_range);
            }
        }
        let Some(plan) = self.plan.as_ref() else {
            return Ok(());
        };
        let t = (step - plan.step0) as f64 * dt;
        for (k, &i) in members.iter().enumerate() {
            let v = self.desired(plan, k, pos[k], t);
            reach_velocity(
                &sim.agents()[i].robot,
                sim.velocities()[i],
                v,
                self.params.speed,
                dt,
                &mut out[2 * k..2 * k + 2],
            );
        }
        Ok(())
    }
}
