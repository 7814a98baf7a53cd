//! Stepping: the action filters, the physics step, the paper's reward and the world's reward terms in
//! list order; and the task's metrics.

use super::{live_view, Env};
use crate::dynamics::{ActuatorContext, FilterContext};
use crate::error::{Error, Result};
use crate::task::reward::FilterTrace;
use crate::task::{StepInfo, Task};

impl Env {
    /// Advance one step. `actions[t]` holds team `t`'s actions, one row of its layout's channels per
    /// member in member order (see [`Self::action_layout`]). A row with a NaN or infinite value (a
    /// policy's or a controller's fault inside a run) makes its robot rest for the step, counted in
    /// [`Self::nonfinite_actions`]; the run goes on. A caller's own input is checked before it comes here.
    pub fn step(&mut self, actions: &[&[f32]]) -> Result<StepInfo> {
        if actions.len() != self.members.len() {
            return Err(Error::Invalid(format!(
                "actions for {} teams, the world has {}",
                actions.len(),
                self.members.len()
            )));
        }
        for (t, a) in actions.iter().enumerate() {
            let w = self.action_layouts[t].len();
            if a.len() != w * self.members[t].len() {
                return Err(Error::Invalid(format!(
                    "team {}: {} action values for {} members ({w} each)",
                    self.world.teams[t],
                    a.len(),
                    self.members[t].len()
                )));
            }
            for k in 0..self.members[t].len() {
                let i = self.members[t][k];
                let row = &a[w * k..w * (k + 1)];
                if !row.iter().all(|x| x.is_finite()) {
                    // a controller's non-finite action: the robot rests this step, counted
                    self.rest(i);
                    continue;
                }
                self.actions[i] = [row[0] as f64, row[1] as f64];
                if w == 3 {
                    self.spin[i] = row[2] as f64;
                }
            }
        }
        self.traces.clear();
        // the length scale of this episode's shape (a randomised shape changes it at every reset)
        let spacing = match &self.task {
            Task::Assembly(a) => a.r_avoid(),
            Task::Pursuit(_) | Task::Free => 0.0,
        };
        let ctx = FilterContext {
            sim: &self.sim,
            teams: &self.teams,
            spacing,
        };
        for (f, &traced) in self.filters.iter_mut().zip(&self.traced) {
            let input = traced.then(|| self.actions.clone());
            f.apply(&ctx, &mut self.actions);
            if let Some(input) = input {
                self.traces.push(FilterTrace {
                    kind: f.kind(),
                    input,
                    output: self.actions.clone(),
                });
            }
        }
        // a filter's non-finite output (none known): the same rest, so the world never holds one
        for i in 0..self.actions.len() {
            if !self.actions[i].iter().all(|x| x.is_finite()) {
                self.rest(i);
            }
        }
        let contacts = if self.direct {
            self.sim.step(&self.actions)?.clone()
        } else {
            // the drives' commands: the actions through each robot's action map, then the actuators
            let dt = self.sim.physics().dt;
            let (agents, hs, vs) = (
                self.sim.agents(),
                self.sim.headings(),
                self.sim.velocities(),
            );
            for (i, c) in self.commands.iter_mut().enumerate() {
                let a = self.actions[i];
                *c = agents[i]
                    .robot
                    .command([a[0], a[1], self.spin[i]], hs[i], vs[i], dt);
            }
            self.requested.copy_from_slice(&self.commands);
            let ctx = ActuatorContext { dt, agents };
            for act in &mut self.actuators {
                act.apply(&ctx, &mut self.commands);
            }
            for c in &mut self.commands {
                if !c.iter().all(|x| x.is_finite()) {
                    *c = [0.0; 3];
                    self.nonfinite += 1;
                }
            }
            self.sim.step(&self.commands)?.clone()
        };
        for t in &mut self.terms {
            t.before_step();
        }
        self.refresh();
        // the paper's reward, then the world's terms in list order
        self.rewards.fill(0.0);
        let view = live_view(&self.sim, &self.teams);
        match &self.task {
            Task::Pursuit(p) => p.rewards(&self.teams, &self.actions, &contacts, &mut self.rewards),
            Task::Assembly(a) => {
                for (i, r) in self.rewards.iter_mut().enumerate() {
                    *r = a.reward(
                        &view,
                        &view.observer(i),
                        a.occupied(),
                        &mut self.scratch.asm,
                    );
                }
            }
            Task::Free => {}
        }
        self.each_term(|t, ctx, rewards| t.fold(ctx, rewards));
        let rewards = self
            .members
            .iter()
            .map(|m| m.iter().map(|&i| self.rewards[i] as f32).collect())
            .collect();
        Ok(StepInfo {
            rewards,
            contacts,
            done: self.done(),
        })
    }

    /// Agent `i` at rest for this step, its action not finite: no force and no turn (a force
    /// unicycle's thrust channel at -1), no third channel; the event counted in
    /// [`Self::nonfinite_actions`].
    fn rest(&mut self, i: usize) {
        let drive = self.sim.agents()[i].robot.policy_drive();
        self.actions[i] = match drive {
            crate::robot::Drive::Unicycle => [0.0, -1.0],
            _ => [0.0, 0.0],
        };
        self.spin[i] = 0.0;
        self.nonfinite += 1;
    }

    /// The task's metrics for the current state, in [`Task::metric_names`] order.
    pub fn metrics(&mut self) -> Vec<f64> {
        let mut out = Vec::new();
        let contacts = self.sim.contacts().clone();
        let view = self.view();
        match &self.task {
            Task::Assembly(a) => a.metrics(&view, &contacts, &mut out),
            Task::Pursuit(p) => p.metrics(&view, &contacts, &mut Vec::new(), &mut out),
            Task::Free => {
                out.extend_from_slice(&[contacts.pairs.len() as f64, contacts.walls.len() as f64])
            }
        }
        // a world of another length scale reports its lengths in the world file's units, as its
        // observations: distances divided by the scale, the Voronoi areas' variance (m^4) by its fourth
        // power; counts and fractions as they are
        let k = self.world.length_scale();
        if k != 1.0 {
            for (v, name) in out.iter_mut().zip(self.task.metric_names()) {
                *v /= k.powi(metric_length_power(name));
            }
        }
        out
    }
}

/// The power of length in the unit of metric `name`: 1 for distances (m), 4 for the assembly's
/// `uniformity` (m^4), 0 for counts, fractions and angles.
fn metric_length_power(name: &str) -> i32 {
    match name {
        "nearest_prey_distance" | "dispersion" => 1,
        "uniformity" => 4,
        _ => 0,
    }
}
