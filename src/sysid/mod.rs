//! How far the simulator is from real robots, and the actuator model that brings it closer: open-loop
//! replay of logged commands (`replay.rs`) and system identification by minimising the replay error
//! (`fit.rs`), with the noise estimated from the residuals (`noise.rs`) and the figures (`figure.rs`).
//!
//! A log ([`crate::log::Trajectory`]) holds each robot's poses and the velocity commands it was given.
//! Replay drives a simulated robot (a `unicycle_velocity` or `holonomic_velocity` drive, from a URDF)
//! with those commands on a fixed grid of steps `h` (the log's median sample period unless given), from
//! the logged pose at the start of each window, and measures where it ends against where the real robot
//! was. The commands pass through the same actuator models a world file's `[[dynamics.actuator]]` list
//! builds (`crate::dynamics::actuator`), so the model fitted here is the one a world runs:
//! [`Params::world_lines`] writes the entries for a world's step.
//!
//! The actuator model, in the order its entries act: a transport delay (whole steps of `h`), a gain per
//! channel, an offset per channel (the angular-rate bias), a first-order lag, and Gaussian noise (fitted
//! from the residuals, never used by the deterministic replay). Physical units throughout: m/s and rad/s.

mod figure;
mod fit;
mod noise;
mod replay;

pub use figure::{error_figure, paths_figure};
pub use fit::{fit, Candidate, FitOptions, FitReport, Term, CANDIDATES};
pub use noise::{estimate_noise, NoiseEstimate};
pub use replay::{HorizonError, Prepared, Replay, ReplayOptions, ReplayReport, WindowPath};

use crate::dynamics::{ActuatorSpec, BiasSpec, DelaySpec, GainSpec, LagSpec, NoiseSpec};
use crate::error::{Error, Result};
use crate::robot::Robot;
use crate::world::World;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A lag shorter than this (s) is no lag.
pub const MIN_LAG: f64 = 1e-4;

/// The actuator model's parameters in physical units (channels as the drive's: `[v, omega, -]` for a
/// unicycle, `[vx, vy, omega]` for a holonomic base).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// Transport delay in s (replayed as whole steps of the replay's `h`).
    pub delay_s: f64,
    /// Gain per channel (1: none).
    pub gain: [f64; 3],
    /// Offset per channel in m/s or rad/s (0: none).
    pub bias: [f64; 3],
    /// First-order lag time constant in s (0: none).
    pub lag_tau_s: f64,
    /// Gaussian noise per channel and step of `noise_step_s`, m/s or rad/s (0: none).
    pub noise_std: [f64; 3],
    /// The step the noise is given at, s (a world of another step gets `noise_std sqrt(noise_step_s /
    /// dt)`: the same variance per second).
    pub noise_step_s: f64,
}

impl Default for Params {
    fn default() -> Self {
        Self::NOMINAL
    }
}

impl Params {
    /// The nominal model: commands reach the drive as given.
    pub const NOMINAL: Params = Params {
        delay_s: 0.0,
        gain: [1.0; 3],
        bias: [0.0; 3],
        lag_tau_s: 0.0,
        noise_std: [0.0; 3],
        noise_step_s: 0.0,
    };

    /// Read the parameters of a `fit.json` (its `params` object) or of a file holding them alone.
    pub fn load(path: &Path) -> Result<Params> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
            path: path.display().to_string(),
            message: e.to_string(),
        })?;
        let v: serde_json::Value = serde_json::from_str(&text)
            .map_err(|e| Error::parse_at(path, e.line(), "fit", "json", e.to_string()))?;
        let p = v.get("params").cloned().unwrap_or(v);
        let params: Params = serde_path_to_error::deserialize(p).map_err(|e| {
            Error::input(path, "params", e.path().to_string(), e.inner().to_string())
        })?;
        params.check(path)?;
        Ok(params)
    }

    /// Every value finite; delay, lag and noise non-negative.
    pub fn check(&self, file: &Path) -> Result<()> {
        let bad = |key: &str, msg: &str| Err(Error::input(file, "params", key, msg));
        let all = [self.delay_s, self.lag_tau_s, self.noise_step_s]
            .into_iter()
            .chain(self.gain)
            .chain(self.bias)
            .chain(self.noise_std);
        if all.into_iter().any(|x| !x.is_finite()) {
            return bad("params", "every value must be finite");
        }
        if self.delay_s < 0.0 {
            return bad("delay_s", "must be >= 0");
        }
        if self.lag_tau_s < 0.0 {
            return bad("lag_tau_s", "must be >= 0");
        }
        if self.noise_std.iter().any(|&s| s < 0.0) || self.noise_step_s < 0.0 {
            return bad("noise_std", "must be >= 0");
        }
        Ok(())
    }

    /// The delay in whole steps of `h`.
    pub fn delay_steps(&self, h: f64) -> usize {
        (self.delay_s / h).round().max(0.0) as usize
    }

    /// The `[[dynamics.actuator]]` entries that run this model on `robot` at a step of `dt` s, in action
    /// units (the noise only when `with_noise`). Entries that would change nothing are left out.
    pub fn actuators(&self, robot: &Robot, dt: f64, with_noise: bool) -> Result<Vec<ActuatorSpec>> {
        let scale = robot.command_scale().ok_or_else(|| {
            Error::Invalid(format!(
                "the {} drive takes forces; replay and identification need a velocity drive \
                 (unicycle_velocity or holonomic_velocity)",
                robot.drive.name()
            ))
        })?;
        let n = robot.drive.channels();
        let per = |x: f64, s: f64| if s > 0.0 { x / s } else { 0.0 };
        let mut out = Vec::new();
        let steps = self.delay_steps(dt);
        if steps > 0 {
            out.push(ActuatorSpec::Delay(DelaySpec { steps, team: None }));
        }
        if self.gain[..n].iter().any(|&g| g != 1.0) {
            out.push(ActuatorSpec::Gain(GainSpec {
                gain: self.gain[..n].to_vec(),
                team: None,
            }));
        }
        if self.bias[..n].iter().any(|&b| b != 0.0) {
            out.push(ActuatorSpec::Bias(BiasSpec {
                offset: (0..n).map(|c| per(self.bias[c], scale[c])).collect(),
                team: None,
            }));
        }
        if self.lag_tau_s >= MIN_LAG {
            out.push(ActuatorSpec::Lag(LagSpec {
                tau: self.lag_tau_s,
                team: None,
            }));
        }
        if with_noise && self.noise_std[..n].iter().any(|&s| s > 0.0) {
            let k = if self.noise_step_s > 0.0 {
                (self.noise_step_s / dt).sqrt()
            } else {
                1.0
            };
            out.push(ActuatorSpec::Noise(NoiseSpec {
                std: (0..n)
                    .map(|c| per(self.noise_std[c] * k, scale[c]))
                    .collect(),
                team: None,
            }));
        }
        Ok(out)
    }

    /// The world-file lines (`[[dynamics.actuator]]` tables) that put this model, noise included, into a
    /// world of step `dt` whose robots are `robot`.
    pub fn world_lines(&self, robot: &Robot, dt: f64) -> Result<String> {
        #[derive(Serialize)]
        struct Dynamics<'a> {
            actuator: &'a [ActuatorSpec],
        }
        #[derive(Serialize)]
        struct Doc<'a> {
            dynamics: Dynamics<'a>,
        }
        let entries = self.actuators(robot, dt, true)?;
        let mut text = format!(
            "# the actuator model fitted by swarmlens sysid, for a world with dt = {dt} s\n"
        );
        if entries.is_empty() {
            text.push_str("# (the nominal model: no entries)\n");
            return Ok(text);
        }
        let body = toml::to_string(&Doc {
            dynamics: Dynamics { actuator: &entries },
        })
        .map_err(|e| Error::Invalid(format!("world lines: {e}")))?;
        text.push_str(&body);
        Ok(text)
    }
}

/// `world` with its actuator model replaced by `params` (noise included) at the world's step: every
/// actuator entry but the wheel saturation removed, the fitted ones added for every robot
/// ([`crate::dynamics::perturb::with_actuators`]). Its robots must share one velocity drive and its
/// limits (the entries are in their action units).
pub fn fitted_world(world: &World, params: &Params) -> Result<World> {
    let first = world.populations.first().ok_or_else(|| {
        Error::input(
            &world.file,
            "population",
            "robot",
            "the world has no robots",
        )
    })?;
    let robot = &first.robot;
    if let Some(p) = world
        .populations
        .iter()
        .find(|p| p.robot.drive != robot.drive || p.robot.command_scale() != robot.command_scale())
    {
        return Err(Error::input(
            &world.file,
            format!("population {:?}", p.spec.name),
            "robot",
            "a fitted actuator model needs every robot on one velocity drive with the same limits",
        ));
    }
    let dt = world.spec.physics.dt;
    crate::dynamics::perturb::with_actuators(world, &params.actuators(robot, dt, true)?)
}
