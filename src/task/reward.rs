//! Reward terms: what a world file adds to the paper's reward, as a list folded in order.
//!
//! ```toml
//! [[task.reward]]
//! term = "difference"   # the cells only this robot occupies
//! weight = 1.0
//! ```
//! After every step the environment computes the paper's reward of every robot, then each term of
//! `[[task.reward]]` in list order changes it ([`RewardTerm::fold`]). With no entries the reward is the
//! paper's. The terms (none of them the paper's):
//! - `team` (`weight` in [0, 1]): a share `w` of the reward so far replaced by its mean over the team,
//!   `r_i = (1 - w) r_i + w mean_j r_j`. Listed first, it shares the paper's 0/1 reward only.
//! - `potential` (`weight`, `spacing`, `gamma`): potential-based shaping (Ng et al. 1999),
//!   `gamma phi(s') - phi(s)` with `phi = -weight * (distance outside the shape) - spacing * (intrusion)`,
//!   the intrusion being `sum_j max(0, r_avoid - d_j)` over the `n_neighbours` nearest robots within
//!   `r_sense`. It leaves the optimal policies unchanged.
//! - `difference` (`weight`): Wolpert and Tumer's difference reward for the team's coverage, `w` times the
//!   cells the robot occupies that no other robot occupies, per cell a lone robot can occupy.
//! - `spacing_cost` (`weight`): `w` times the robot's intrusion subtracted every step (it changes the task:
//!   a robot pays for every step it spends closer than r_avoid to a neighbour).
//! - `crowding_difference` (`weight`): a difference reward for reward condition (2): every step a robot
//!   pays `w` for each robot it alone keeps from the reward ([`Assembly::sole_intruder`]).
//! - `shield_cost` (`weight`): `w` times how far the shield moved the robot's action (the Euclidean norm of
//!   the change in action units), a shield with punishment (Alshiekh et al. 2018); needs a
//!   `[[dynamics.filter]] kind = "shield"` entry.
//!
//! Every term but `team` needs the assembly task. Each entry is a typed table that refuses unknown keys;
//! [`RewardTerm`] is the hook each implements (no-op defaults), so new terms join the same list.

use super::assembly::{Assembly, Scratch};
use super::Task;
use crate::error::{Error, Result};
use crate::spatial::View;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One `[[task.reward]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "term", rename_all = "snake_case")]
pub enum TermSpec {
    /// A share of the reward replaced by its team mean.
    Team(Weight),
    /// Potential-based shaping.
    Potential(PotentialSpec),
    /// The difference reward for the coverage.
    Difference(Weight),
    /// A cost per metre of intrusion inside r_avoid.
    SpacingCost(Weight),
    /// The difference reward for the crowding condition.
    CrowdingDifference(Weight),
    /// A cost per unit of shield correction.
    ShieldCost(Weight),
}

/// A term with one weight.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Weight {
    /// The term's weight, finite and >= 0 (`team`: in [0, 1]).
    pub weight: f64,
}

/// `term = "potential"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PotentialSpec {
    /// Weight of the distance outside the shape (per m).
    #[serde(default)]
    pub weight: f64,
    /// Weight of the neighbours' intrusion inside r_avoid (per m).
    #[serde(default)]
    pub spacing: f64,
    /// The discount of the shaping term (the training discount), in [0, 1]; default 0.99.
    #[serde(default = "default_gamma")]
    pub gamma: f64,
}

fn default_gamma() -> f64 {
    0.99
}

impl TermSpec {
    /// The entry's `term`.
    pub fn term(&self) -> &'static str {
        match self {
            TermSpec::Team(_) => "team",
            TermSpec::Potential(_) => "potential",
            TermSpec::Difference(_) => "difference",
            TermSpec::SpacingCost(_) => "spacing_cost",
            TermSpec::CrowdingDifference(_) => "crowding_difference",
            TermSpec::ShieldCost(_) => "shield_cost",
        }
    }

    /// Refuse values no run can use, naming `file` and the entry (`k`-th of `task.reward`).
    pub fn check(&self, k: usize, all: &[TermSpec], file: &Path) -> Result<()> {
        let at = format!("task.reward[{k}] ({})", self.term());
        let bad = |key: &str, msg: String| Error::input(file, &at, key, msg);
        if all[..k].iter().any(|t| t.term() == self.term()) {
            return Err(bad("term", format!("a second {:?} entry", self.term())));
        }
        let non_negative = |key: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(bad(key, format!("must be finite and >= 0, got {v}")))
            }
        };
        match self {
            TermSpec::Team(w) => {
                if !(w.weight.is_finite() && (0.0..=1.0).contains(&w.weight)) {
                    return Err(bad(
                        "weight",
                        format!("must be in [0, 1], got {}", w.weight),
                    ));
                }
            }
            TermSpec::Potential(p) => {
                non_negative("weight", p.weight)?;
                non_negative("spacing", p.spacing)?;
                if !(p.gamma.is_finite() && (0.0..=1.0).contains(&p.gamma)) {
                    return Err(bad("gamma", format!("must be in [0, 1], got {}", p.gamma)));
                }
                if p.weight == 0.0 && p.spacing == 0.0 {
                    return Err(bad(
                        "weight",
                        "both weight and spacing are 0: the term would add nothing".into(),
                    ));
                }
            }
            TermSpec::Difference(w)
            | TermSpec::SpacingCost(w)
            | TermSpec::CrowdingDifference(w)
            | TermSpec::ShieldCost(w) => non_negative("weight", w.weight)?,
        }
        Ok(())
    }

    /// The term bound to an environment of `n` agents.
    pub fn build(&self, n: usize) -> Box<dyn RewardTerm> {
        match *self {
            TermSpec::Team(w) => Box::new(TeamShare { weight: w.weight }),
            TermSpec::Potential(p) => Box::new(Potential {
                spec: p,
                now: vec![0.0; n],
                before: vec![0.0; n],
            }),
            TermSpec::Difference(w) => Box::new(Difference { weight: w.weight }),
            TermSpec::SpacingCost(w) => Box::new(SpacingCost { weight: w.weight }),
            TermSpec::CrowdingDifference(w) => Box::new(CrowdingDifference {
                weight: w.weight,
                paid: Vec::new(),
            }),
            TermSpec::ShieldCost(w) => Box::new(ShieldCost { weight: w.weight }),
        }
    }
}

/// The actions that went into one filter of the step and came out of it (kept for the terms that ask).
#[derive(Debug, Clone, Default)]
pub struct FilterTrace {
    /// The filter's `kind`.
    pub kind: &'static str,
    /// The actions it was given, one per agent.
    pub input: Vec<[f64; 2]>,
    /// The actions it left, one per agent.
    pub output: Vec<[f64; 2]>,
}

/// What a term sees.
pub struct TermContext<'a, 'v> {
    /// The task.
    pub task: &'a Task,
    /// The agents after the step.
    pub view: &'a View<'v>,
    /// Agent indices of every team.
    pub members: &'a [Vec<usize>],
    /// The traced filters of the step.
    pub traces: &'a [FilterTrace],
    /// Buffers of the assembly queries.
    pub scratch: &'a mut Scratch,
}

/// The assembly task of an assembly term (`check_task` refuses these terms in other tasks).
fn assembly(task: &Task) -> &Assembly {
    match task {
        Task::Assembly(a) => a,
        _ => unreachable!("an assembly reward term in a {} task", task.name()),
    }
}

/// A term folded into the reward after every step.
pub trait RewardTerm: Send + Sync + std::fmt::Debug {
    /// The entry's `term` in the world file.
    fn term(&self) -> &'static str;

    /// The `kind` of the filter whose input and output this term reads (default: none).
    fn traces(&self) -> Option<&'static str> {
        None
    }

    /// The world is in a new state (after a reset, a replaced state or a step). Default: nothing.
    fn on_state(&mut self, ctx: &mut TermContext) {
        let _ = ctx;
    }

    /// A step is about to be taken. Default: nothing.
    fn before_step(&mut self) {}

    /// Change `rewards` (one per agent) after a step.
    fn fold(&mut self, ctx: &mut TermContext, rewards: &mut [f64]);
}

/// Refuse `terms` a task cannot use: every term but `team` needs the assembly task, `shield_cost` a shield.
pub fn check_task(terms: &[TermSpec], task: &str, has_shield: bool, file: &Path) -> Result<()> {
    for (k, t) in terms.iter().enumerate() {
        let at = format!("task.reward[{k}] ({})", t.term());
        if task != "assembly" && !matches!(t, TermSpec::Team(_)) {
            return Err(Error::input(
                file,
                at,
                "term",
                format!("needs the assembly task (this world's is {task})"),
            ));
        }
        if let TermSpec::ShieldCost(w) = t {
            if !has_shield {
                return Err(Error::input(
                    file,
                    at,
                    "term",
                    format!(
                        "weight {} but there is no shield ([[dynamics.filter]] kind = \"shield\"): \
                         the cost would never apply",
                        w.weight
                    ),
                ));
            }
        }
    }
    Ok(())
}

#[derive(Debug)]
struct TeamShare {
    weight: f64,
}

impl RewardTerm for TeamShare {
    fn term(&self) -> &'static str {
        "team"
    }
    fn fold(&mut self, ctx: &mut TermContext, rewards: &mut [f64]) {
        let w = self.weight;
        for m in ctx.members.iter().filter(|m| !m.is_empty()) {
            let mean = m.iter().map(|&i| rewards[i]).sum::<f64>() / m.len() as f64;
            for &i in m {
                rewards[i] = (1.0 - w) * rewards[i] + w * mean;
            }
        }
    }
}

#[derive(Debug)]
struct Potential {
    spec: PotentialSpec,
    now: Vec<f64>,
    before: Vec<f64>,
}

impl RewardTerm for Potential {
    fn term(&self) -> &'static str {
        "potential"
    }
    fn on_state(&mut self, ctx: &mut TermContext) {
        let a = assembly(ctx.task);
        for (i, phi) in self.now.iter_mut().enumerate() {
            *phi = a.potential_with(
                self.spec.weight,
                self.spec.spacing,
                ctx.view,
                &ctx.view.observer(i),
                ctx.scratch,
            );
        }
    }
    fn before_step(&mut self) {
        std::mem::swap(&mut self.now, &mut self.before);
    }
    fn fold(&mut self, _ctx: &mut TermContext, rewards: &mut [f64]) {
        for (r, (phi, old)) in rewards.iter_mut().zip(self.now.iter().zip(&self.before)) {
            *r += self.spec.gamma * phi - old;
        }
    }
}

#[derive(Debug)]
struct Difference {
    weight: f64,
}

impl RewardTerm for Difference {
    fn term(&self) -> &'static str {
        "difference"
    }
    fn fold(&mut self, ctx: &mut TermContext, rewards: &mut [f64]) {
        let a = assembly(ctx.task);
        for (i, r) in rewards.iter_mut().enumerate() {
            *r += self.weight * a.own_coverage(ctx.view.positions[i]);
        }
    }
}

#[derive(Debug)]
struct SpacingCost {
    weight: f64,
}

impl RewardTerm for SpacingCost {
    fn term(&self) -> &'static str {
        "spacing_cost"
    }
    fn fold(&mut self, ctx: &mut TermContext, rewards: &mut [f64]) {
        let a = assembly(ctx.task);
        for (i, r) in rewards.iter_mut().enumerate() {
            *r -= self.weight * a.intrusion(ctx.view, &ctx.view.observer(i), ctx.scratch);
        }
    }
}

#[derive(Debug)]
struct CrowdingDifference {
    weight: f64,
    paid: Vec<f64>,
}

impl RewardTerm for CrowdingDifference {
    fn term(&self) -> &'static str {
        "crowding_difference"
    }
    fn fold(&mut self, ctx: &mut TermContext, rewards: &mut [f64]) {
        let a = assembly(ctx.task);
        self.paid.clear();
        self.paid.resize(rewards.len(), 0.0);
        // who alone keeps whom from the 0/1 reward
        for i in 0..rewards.len() {
            let o = ctx.view.observer(i);
            if let Some(k) = a.sole_intruder(ctx.view, &o, a.occupied(), ctx.scratch) {
                self.paid[k] += self.weight;
            }
        }
        for (r, p) in rewards.iter_mut().zip(&self.paid) {
            *r -= p;
        }
    }
}

#[derive(Debug)]
struct ShieldCost {
    weight: f64,
}

impl RewardTerm for ShieldCost {
    fn term(&self) -> &'static str {
        "shield_cost"
    }
    fn traces(&self) -> Option<&'static str> {
        Some("shield")
    }
    fn fold(&mut self, ctx: &mut TermContext, rewards: &mut [f64]) {
        let Some(t) = ctx.traces.iter().find(|t| t.kind == "shield") else {
            return;
        };
        for (r, (g, d)) in rewards.iter_mut().zip(t.input.iter().zip(&t.output)) {
            *r -= self.weight * (d[0] - g[0]).hypot(d[1] - g[1]);
        }
    }
}
