//! Actuator models: what stands between a drive's command and the motion, as a real base's motor
//! controller does (transport delay, gain error, first-order lag, wheel saturation, noise).
//!
//! The entries of `[[dynamics.actuator]]`, applied in list order to every agent's drive command (after the
//! action filters and the robot's action map, in the drive's action units, before the drive clips them to
//! [-1, 1]) once per step:
//! - `delay` (`steps = k`): the command of step `s` reaches the drive at step `s + k`; until then the
//!   drive gets its rest command (no force or velocity; a unicycle force drive no turn and no thrust,
//!   `a_F = -1`);
//! - `gain` (`gain = [g_0, g_1, ...]`, one per channel): `u_c <- g_c u_c`;
//! - `lag` (`tau` in s): a first-order lag, exact for a command held over the step:
//!   `y <- u + (y - u) e^(-dt / tau)`, from the rest command, so a step input reaches `1 - e^(-t / tau)`;
//! - `saturation` (`unicycle_velocity` only): the command `(v, omega)` turned into the wheels' angular
//!   speeds `w_l, w_r = (2 v -+ L omega) / (2 r)` (the Robotarium's `_uni_to_diff`; `r` the wheel radius,
//!   `L` the axle length), limited to `max_wheel_speed` (default `max_speed / r`, the Robotarium's
//!   `MAX_WHEEL_VELOCITY`), and back (`v = r (w_l + w_r) / 2`, `omega = r (w_r - w_l) / L`); `mode = "clip"`
//!   clips each wheel on its own (the Robotarium's `_threshold`), `mode = "scale"` divides both by one
//!   factor, keeping the curvature `omega / v`;
//! - `noise` (`std = [s_0, s_1, ...]`, one per channel): `u_c <- u_c + s_c N(0, 1)`, drawn from a
//!   generator seeded by the episode's seed (the world's seed unless a run gives another), so runs repeat
//!   bit for bit.
//!
//! Every entry takes `team = "..."` to act on that team's robots only (default: every robot). Delay,
//! gain, bias, lag and noise act on every drive, force drives included; saturation needs differential-drive
//! geometry. With no entries the commands reach the drives untouched.

use super::{ActuatorSpec, SaturationMode};
use crate::robot::Drive;
use crate::sim::AgentInfo;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// What an actuator sees when it changes the commands of a step.
#[derive(Clone, Copy)]
pub struct ActuatorContext<'a> {
    /// The step in s.
    pub dt: f64,
    /// Every agent's team, population and robot.
    pub agents: &'a [AgentInfo],
}

/// A model between a drive's command and the motion (after rapier's `PhysicsHooks`: every method a
/// no-op by default).
pub trait Actuator: Send + Sync + std::fmt::Debug {
    /// The entry's `kind` in the world file.
    fn kind(&self) -> &'static str;

    /// Start an episode: `agents` as the simulation has them, `seed` the episode's seed, `index` the
    /// entry's place in the list (for a generator of its own). The default keeps nothing.
    fn reset(&mut self, agents: &[AgentInfo], seed: u64, index: usize) {
        let _ = (agents, seed, index);
    }

    /// Change `commands` (one per agent, in its drive's action units, unused channels 0) before the
    /// step. The default changes nothing.
    fn apply(&mut self, ctx: &ActuatorContext, commands: &mut [[f64; 3]]) {
        let _ = (ctx, commands);
    }
}

/// The wheels' angular speeds `[w_l, w_r]` in rad/s of a differential drive with wheel radius `r` and
/// axle length `axle` (m) commanded `(v, omega)`: the Robotarium's `_uni_to_diff`.
#[inline]
pub fn uni_to_diff(v: f64, omega: f64, r: f64, axle: f64) -> [f64; 2] {
    [
        (2.0 * v - axle * omega) / (2.0 * r),
        (2.0 * v + axle * omega) / (2.0 * r),
    ]
}

/// `(v, omega)` of wheel speeds `[w_l, w_r]`: the Robotarium's `_diff_to_uni`.
#[inline]
pub fn diff_to_uni(w: [f64; 2], r: f64, axle: f64) -> [f64; 2] {
    [r / 2.0 * (w[0] + w[1]), r / axle * (w[1] - w[0])]
}

/// `(v, omega)` after limiting the wheels to `limit` rad/s by `mode` (see the module documentation).
pub fn saturate(
    v: f64,
    omega: f64,
    r: f64,
    axle: f64,
    limit: f64,
    mode: SaturationMode,
) -> [f64; 2] {
    let mut w = uni_to_diff(v, omega, r, axle);
    match mode {
        SaturationMode::Clip => {
            for x in &mut w {
                *x = x.clamp(-limit, limit);
            }
        }
        SaturationMode::Scale => {
            let m = w[0].abs().max(w[1].abs());
            if m > limit {
                let f = limit / m;
                w = [w[0] * f, w[1] * f];
            }
        }
    }
    diff_to_uni(w, r, axle)
}

/// The agents an entry acts on (its `team`, or all).
fn selection(agents: &[AgentInfo], team: Option<usize>) -> Vec<usize> {
    (0..agents.len())
        .filter(|&i| team.is_none_or(|t| agents[i].team == t))
        .collect()
}

/// `kind = "delay"`.
#[derive(Debug, Clone)]
pub struct Delay {
    steps: usize,
    team: Option<usize>,
    who: Vec<usize>,
    /// `steps` rows of every agent's commands, the oldest at `head`.
    ring: Vec<Vec<[f64; 3]>>,
    head: usize,
}

/// `kind = "gain"`.
#[derive(Debug, Clone)]
pub struct Gain {
    gain: Vec<f64>,
    team: Option<usize>,
}

/// `kind = "lag"`.
#[derive(Debug, Clone)]
pub struct Lag {
    tau: f64,
    team: Option<usize>,
    who: Vec<usize>,
    state: Vec<[f64; 3]>,
}

/// `kind = "saturation"`.
#[derive(Debug, Clone)]
pub struct Saturation {
    mode: SaturationMode,
    max_wheel_speed: Option<f64>,
    team: Option<usize>,
}

/// `kind = "noise"`.
#[derive(Debug, Clone)]
pub struct Noise {
    std: Vec<f64>,
    team: Option<usize>,
    rng: ChaCha8Rng,
}

/// `kind = "bias"`.
#[derive(Debug, Clone)]
pub struct Bias {
    offset: Vec<f64>,
    team: Option<usize>,
}

/// The actuator of an entry already checked against the world (`team` its team's index; see
/// [`super::DynamicsSpec::build_actuators`], which checks them).
pub fn build(spec: &ActuatorSpec, team: Option<usize>) -> Box<dyn Actuator> {
    match spec {
        ActuatorSpec::Delay(d) => Box::new(Delay {
            steps: d.steps,
            team,
            who: Vec::new(),
            ring: Vec::new(),
            head: 0,
        }),
        ActuatorSpec::Gain(g) => Box::new(Gain {
            gain: g.gain.clone(),
            team,
        }),
        ActuatorSpec::Lag(l) => Box::new(Lag {
            tau: l.tau,
            team,
            who: Vec::new(),
            state: Vec::new(),
        }),
        ActuatorSpec::Saturation(s) => Box::new(Saturation {
            mode: s.mode,
            max_wheel_speed: s.max_wheel_speed,
            team,
        }),
        ActuatorSpec::Noise(n) => Box::new(Noise {
            std: n.std.clone(),
            team,
            rng: ChaCha8Rng::seed_from_u64(0),
        }),
        ActuatorSpec::Bias(b) => Box::new(Bias {
            offset: b.offset.clone(),
            team,
        }),
    }
}

impl Actuator for Delay {
    fn kind(&self) -> &'static str {
        "delay"
    }
    fn reset(&mut self, agents: &[AgentInfo], _seed: u64, _index: usize) {
        self.who = selection(agents, self.team);
        let rest: Vec<[f64; 3]> = agents.iter().map(|a| a.robot.rest_command()).collect();
        self.ring = vec![rest; self.steps];
        self.head = 0;
    }
    fn apply(&mut self, _ctx: &ActuatorContext, commands: &mut [[f64; 3]]) {
        let row = &mut self.ring[self.head];
        for &i in &self.who {
            std::mem::swap(&mut row[i], &mut commands[i]);
        }
        self.head = (self.head + 1) % self.steps;
    }
}

impl Actuator for Gain {
    fn kind(&self) -> &'static str {
        "gain"
    }
    fn apply(&mut self, ctx: &ActuatorContext, commands: &mut [[f64; 3]]) {
        for (i, c) in commands.iter_mut().enumerate() {
            if self.team.is_none_or(|t| ctx.agents[i].team == t) {
                for (x, g) in c.iter_mut().zip(&self.gain) {
                    *x *= g;
                }
            }
        }
    }
}

impl Actuator for Lag {
    fn kind(&self) -> &'static str {
        "lag"
    }
    fn reset(&mut self, agents: &[AgentInfo], _seed: u64, _index: usize) {
        self.who = selection(agents, self.team);
        self.state = agents.iter().map(|a| a.robot.rest_command()).collect();
    }
    fn apply(&mut self, ctx: &ActuatorContext, commands: &mut [[f64; 3]]) {
        let keep = (-ctx.dt / self.tau).exp();
        for &i in &self.who {
            let n = ctx.agents[i].robot.drive.channels();
            let (y, u) = (&mut self.state[i], &mut commands[i]);
            for c in 0..n {
                y[c] = u[c] + (y[c] - u[c]) * keep;
                u[c] = y[c];
            }
        }
    }
}

impl Actuator for Saturation {
    fn kind(&self) -> &'static str {
        "saturation"
    }
    fn apply(&mut self, ctx: &ActuatorContext, commands: &mut [[f64; 3]]) {
        for (i, c) in commands.iter_mut().enumerate() {
            let a = &ctx.agents[i];
            if self.team.is_some_and(|t| a.team != t) || a.robot.drive != Drive::UnicycleVelocity {
                continue;
            }
            let r = &a.robot;
            let (Some(radius), Some(axle)) = (r.wheel_radius, r.axle_length) else {
                continue;
            };
            let limit = self.max_wheel_speed.unwrap_or(r.max_speed / radius);
            let v = r.max_speed * c[0].clamp(-1.0, 1.0);
            let w = r.max_turn_rate * c[1].clamp(-1.0, 1.0);
            let [v, w] = saturate(v, w, radius, axle, limit, self.mode);
            c[0] = v / r.max_speed;
            c[1] = if r.max_turn_rate > 0.0 {
                w / r.max_turn_rate
            } else {
                0.0
            };
        }
    }
}

impl Actuator for Noise {
    fn kind(&self) -> &'static str {
        "noise"
    }
    fn reset(&mut self, _agents: &[AgentInfo], seed: u64, index: usize) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
        // streams 2 and 3 are the environment's observation noise and shapes
        self.rng.set_stream(16 + index as u64);
    }
    fn apply(&mut self, ctx: &ActuatorContext, commands: &mut [[f64; 3]]) {
        for (i, c) in commands.iter_mut().enumerate() {
            if self.team.is_some_and(|t| ctx.agents[i].team != t) {
                continue;
            }
            for (x, s) in c.iter_mut().zip(&self.std) {
                let g: f64 = self.rng.sample(rand_distr::StandardNormal);
                *x += s * g;
            }
        }
    }
}

impl Actuator for Bias {
    fn kind(&self) -> &'static str {
        "bias"
    }
    fn apply(&mut self, ctx: &ActuatorContext, commands: &mut [[f64; 3]]) {
        for (i, c) in commands.iter_mut().enumerate() {
            if self.team.is_none_or(|t| ctx.agents[i].team == t) {
                for (x, b) in c.iter_mut().zip(&self.offset) {
                    *x += b;
                }
            }
        }
    }
}
