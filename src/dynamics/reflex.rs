//! The avoidance reflex: a push away from close teammates added to every robot's action.
//!
//! Part of the robot's dynamics rather than of its policy (as the low-level collision avoidance of real
//! swarm robots, or a safety filter under a learned policy): before every step each robot's action gets
//! `gain * sum_j (R - d_ij) / R * u_ji` added over the team's robots closer than `R = range * spacing`,
//! `u_ji` the unit vector from `j` to `i`, in action units (1 is the full force), then clipped to the
//! action box. A policy trained with it learns on top of it; observations and stored actions are the
//! policy's own.

use super::{ActionFilter, FilterContext};

/// The reflex of a `[[dynamics.filter]] kind = "reflex"` entry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reflex {
    /// The push's gain in action units.
    pub gain: f64,
    /// Its range as a multiple of the task's spacing (`r_avoid`).
    pub range: f64,
}

impl ActionFilter for Reflex {
    fn kind(&self) -> &'static str {
        "reflex"
    }

    fn apply(&mut self, ctx: &FilterContext, actions: &mut [[f64; 2]]) {
        let range = self.range * ctx.spacing;
        let (positions, teams, arena) = (ctx.sim.positions(), ctx.teams, ctx.sim.arena());
        for (i, act) in actions.iter_mut().enumerate() {
            let p = positions[i];
            let mut push = [0.0f64; 2];
            for (j, &q) in positions.iter().enumerate() {
                if j == i || teams[j] != teams[i] {
                    continue;
                }
                let d = arena.delta(q, p);
                let dist = d[0].hypot(d[1]);
                if dist > 1e-9 && dist < range {
                    let w = self.gain * (range - dist) / (range * dist);
                    push[0] += w * d[0];
                    push[1] += w * d[1];
                }
            }
            for c in 0..2 {
                act[c] = (act[c] + push[c]).clamp(-1.0, 1.0);
            }
        }
    }
}
