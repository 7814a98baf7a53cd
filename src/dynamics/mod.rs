//! Action filters: what stands between the actions a controller gives and the forces the robots apply.
//!
//! A world file lists them in its `[dynamics]` table, applied in list order before every physics step:
//! ```toml
//! [[dynamics.filter]]
//! kind = "reflex"      # push away from close teammates (reflex.rs)
//! gain = 0.5
//! range = 1.1          # times the task's spacing (r_avoid)
//!
//! [[dynamics.filter]]
//! kind = "shield"      # a one-step-ahead safety shield (shield.rs)
//! range = 1.01         # times the task's spacing (r_avoid)
//! ```
//! With no entries the robots apply their controllers' actions as given (the paper's dynamics). A filter
//! is part of the robots, not of their policy: observations stay the policy's own, and what training
//! stores is the policy's action unless it asks for the applied one. Each entry is a typed table that
//! refuses unknown keys; [`ActionFilter`] is the hook every kind implements (after rapier's
//! `PhysicsHooks`: one method, a no-op by default), so actuator models (delay, gain, lag, saturation) and
//! perturbations join the same list.
//!
//! The module sits above `world`, `sim` and `spatial`, below `task`: a filter sees the simulation and the
//! team of every agent, and a length scale, the task's spacing, that the environment hands it.
//!
//! A second list, `[[dynamics.actuator]]`, models the motor controllers between a drive's command and the
//! motion (delay, gain, lag, wheel saturation, noise, bias: [`actuator`]); it acts after the filters and the
//! robots' action maps, on the commands in each drive's action units. [`Actuator`] is its hook trait.
//! ```toml
//! [[dynamics.actuator]]
//! kind = "delay"       # transport delay
//! steps = 2
//!
//! [[dynamics.actuator]]
//! kind = "saturation"  # per-wheel limit of a differential drive
//! mode = "clip"        # or "scale"
//! ```
//!
//! A third, `[[dynamics.sensor]]`, models the robots' sensing between the scene and the observations
//! their controllers get (noise, bias, neighbour dropout: [`sensor`]); [`Sensor`] is its hook trait.
//! [`perturb`] maps the perturbation keys of `swarmlens robustness` and of domain randomisation in
//! training onto edits of a world, these lists included.
//! ```toml
//! [[dynamics.sensor]]
//! kind = "dropout"     # each neighbour unseen with probability p per step
//! p = 0.1
//! ```

pub mod actuator;
pub mod perturb;
mod reflex;
pub mod sensor;
mod shield;

pub use actuator::{Actuator, ActuatorContext};
pub use reflex::Reflex;
pub use sensor::{Sensor, SensorContext};
pub use shield::Shield;

use crate::error::{Error, Result};
use crate::sim::Sim;
use crate::world::World;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The `[dynamics]` table of a world file.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DynamicsSpec {
    /// The action filters, applied in this order before every step.
    #[serde(default)]
    pub filter: Vec<FilterSpec>,
    /// The actuator models, applied in this order to the drives' commands before every step.
    #[serde(default)]
    pub actuator: Vec<ActuatorSpec>,
    /// The sensor models, applied in this order to every observation a controller gets.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub sensor: Vec<SensorSpec>,
}

/// One `[[dynamics.sensor]]` entry (see [`sensor`] for what each does).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum SensorSpec {
    /// Gaussian noise on every slot, drawn at every observation.
    Noise(SensorNoiseSpec),
    /// A constant offset per robot and slot, drawn at every episode reset.
    Bias(SensorNoiseSpec),
    /// Each neighbour unseen with a probability at every observation.
    Dropout(DropoutSpec),
}

/// `kind = "noise"` and `kind = "bias"` of `[[dynamics.sensor]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorNoiseSpec {
    /// The standard deviation in the observation's units (m, m/s, unit vectors), finite and >= 0.
    pub std: f64,
    /// The team it acts on (default: every robot).
    #[serde(default)]
    pub team: Option<String>,
}

/// `kind = "dropout"` of `[[dynamics.sensor]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DropoutSpec {
    /// The probability that a neighbour goes unseen at an observation, in [0, 1].
    pub p: f64,
    /// The team it acts on (default: every robot).
    #[serde(default)]
    pub team: Option<String>,
}

impl SensorSpec {
    /// The entry's `kind`.
    pub fn kind(&self) -> &'static str {
        match self {
            SensorSpec::Noise(_) => "noise",
            SensorSpec::Bias(_) => "bias",
            SensorSpec::Dropout(_) => "dropout",
        }
    }
    /// The team the entry names, if any.
    pub fn team(&self) -> Option<&str> {
        match self {
            SensorSpec::Noise(n) | SensorSpec::Bias(n) => n.team.as_deref(),
            SensorSpec::Dropout(d) => d.team.as_deref(),
        }
    }
}

/// One `[[dynamics.actuator]]` entry (see [`actuator`] for what each does).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum ActuatorSpec {
    /// A transport delay.
    Delay(DelaySpec),
    /// A gain per channel.
    Gain(GainSpec),
    /// A first-order lag.
    Lag(LagSpec),
    /// A per-wheel limit of a differential drive.
    Saturation(SaturationSpec),
    /// Gaussian noise per channel.
    Noise(NoiseSpec),
    /// A constant offset per channel.
    Bias(BiasSpec),
}

/// `kind = "delay"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DelaySpec {
    /// The delay in steps, in 1..=1000.
    pub steps: usize,
    /// The team it acts on (default: every robot).
    #[serde(default)]
    pub team: Option<String>,
}

/// `kind = "gain"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GainSpec {
    /// One factor per action channel of the robots it acts on, finite.
    pub gain: Vec<f64>,
    /// The team it acts on (default: every robot).
    #[serde(default)]
    pub team: Option<String>,
}

/// `kind = "lag"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LagSpec {
    /// The time constant in s, > 0.
    pub tau: f64,
    /// The team it acts on (default: every robot).
    #[serde(default)]
    pub team: Option<String>,
}

/// How the saturation limits the wheels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SaturationMode {
    /// Each wheel clipped on its own (the Robotarium's `_threshold`).
    #[default]
    Clip,
    /// Both wheels scaled by one factor, keeping the curvature.
    Scale,
}

/// `mode` by name, its error naming the key (an internally tagged entry's errors carry no key path).
fn saturation_mode<'de, D: serde::Deserializer<'de>>(
    d: D,
) -> std::result::Result<SaturationMode, D::Error> {
    let name = String::deserialize(d)?;
    match name.as_str() {
        "clip" => Ok(SaturationMode::Clip),
        "scale" => Ok(SaturationMode::Scale),
        other => Err(serde::de::Error::custom(format!(
            "mode: {other:?} is neither \"clip\" nor \"scale\""
        ))),
    }
}

/// `kind = "saturation"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SaturationSpec {
    /// `clip` (default) or `scale`.
    #[serde(default, deserialize_with = "saturation_mode")]
    pub mode: SaturationMode,
    /// The wheels' limit in rad/s, > 0 (default: the robot's `max_speed / wheel_radius`).
    #[serde(default)]
    pub max_wheel_speed: Option<f64>,
    /// The team it acts on (default: every robot).
    #[serde(default)]
    pub team: Option<String>,
}

/// `kind = "noise"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NoiseSpec {
    /// The standard deviation per action channel, in action units, finite and >= 0.
    pub std: Vec<f64>,
    /// The team it acts on (default: every robot).
    #[serde(default)]
    pub team: Option<String>,
}

/// `kind = "bias"`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BiasSpec {
    /// The offset per action channel, in action units, finite.
    pub offset: Vec<f64>,
    /// The team it acts on (default: every robot).
    #[serde(default)]
    pub team: Option<String>,
}

impl ActuatorSpec {
    /// The entry's `kind`.
    pub fn kind(&self) -> &'static str {
        match self {
            ActuatorSpec::Delay(_) => "delay",
            ActuatorSpec::Gain(_) => "gain",
            ActuatorSpec::Lag(_) => "lag",
            ActuatorSpec::Saturation(_) => "saturation",
            ActuatorSpec::Noise(_) => "noise",
            ActuatorSpec::Bias(_) => "bias",
        }
    }
    /// The team the entry names, if any.
    pub fn team(&self) -> Option<&str> {
        match self {
            ActuatorSpec::Delay(d) => d.team.as_deref(),
            ActuatorSpec::Gain(g) => g.team.as_deref(),
            ActuatorSpec::Lag(l) => l.team.as_deref(),
            ActuatorSpec::Saturation(s) => s.team.as_deref(),
            ActuatorSpec::Noise(n) => n.team.as_deref(),
            ActuatorSpec::Bias(b) => b.team.as_deref(),
        }
    }
}

/// One `[[dynamics.filter]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum FilterSpec {
    /// The avoidance reflex ([`Reflex`]).
    Reflex(ReflexSpec),
    /// The safety shield ([`Shield`]).
    Shield(ShieldSpec),
}

/// `kind = "reflex"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReflexSpec {
    /// Gain of the push in action units (1 is the full force), > 0.
    pub gain: f64,
    /// Range as a multiple of the task's spacing, in (0, 2]; default 1.1.
    #[serde(default = "default_reflex_range")]
    pub range: f64,
}

fn default_reflex_range() -> f64 {
    1.1
}

/// `kind = "shield"`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShieldSpec {
    /// The distance every pair of a team keeps, as a multiple of the task's spacing, in (0, 2].
    pub range: f64,
}

impl FilterSpec {
    /// The entry's `kind`.
    pub fn kind(&self) -> &'static str {
        match self {
            FilterSpec::Reflex(_) => "reflex",
            FilterSpec::Shield(_) => "shield",
        }
    }
}

/// What a filter sees when it changes the actions of a step.
#[derive(Clone, Copy)]
pub struct FilterContext<'a> {
    /// The simulation before the step.
    pub sim: &'a Sim,
    /// Team index of every agent.
    pub teams: &'a [usize],
    /// The task's length scale in m (the assembly's `r_avoid` of the episode's shape), which filter ranges
    /// multiply.
    pub spacing: f64,
}

/// A filter between the controllers' actions and the physics step.
pub trait ActionFilter: Send + Sync + std::fmt::Debug {
    /// The entry's `kind` in the world file.
    fn kind(&self) -> &'static str;

    /// Change `actions` (one per agent, in action units) before the step. The default changes nothing.
    fn apply(&mut self, ctx: &FilterContext, actions: &mut [[f64; 2]]) {
        let _ = (ctx, actions);
    }
}

impl DynamicsSpec {
    /// The `[dynamics]` table of `world`, parsed and checked (none: the paper's dynamics, no filter);
    /// errors name the world file, the entry and the key, with the line where the table is as the file
    /// has it.
    pub fn of(world: &World) -> Result<DynamicsSpec> {
        let Some(t) = &world.spec.dynamics else {
            return Ok(DynamicsSpec::default());
        };
        let file = &world.file;
        let spec: DynamicsSpec =
            toml::Value::Table(t.clone())
                .try_into()
                .map_err(|e: toml::de::Error| {
                    /// The file's `[dynamics]` table read from its text, whose errors have lines.
                    #[derive(Deserialize)]
                    struct Section {
                        #[serde(default)]
                        #[allow(dead_code)]
                        dynamics: Option<DynamicsSpec>,
                    }
                    match toml::from_str::<Section>(&world.text) {
                        Err(located) => crate::io::toml_error(file, &world.text, &located),
                        Ok(_) => Error::input(file, "dynamics", "filter", e.message().trim()),
                    }
                })?;
        for (k, f) in spec.filter.iter().enumerate() {
            spec.check(k, f, file)?;
        }
        for (k, a) in spec.actuator.iter().enumerate() {
            spec.check_actuator(k, a, file)?;
        }
        for (k, s) in spec.sensor.iter().enumerate() {
            spec.check_sensor(k, s, file)?;
        }
        Ok(spec)
    }

    fn check_sensor(&self, k: usize, s: &SensorSpec, file: &Path) -> Result<()> {
        let at = format!("dynamics.sensor[{k}] ({})", s.kind());
        let bad = |key: &str, msg: String| Error::input(file, &at, key, msg);
        let overlaps = |b: &SensorSpec| {
            b.kind() == s.kind()
                && (s.team().is_none() || b.team().is_none() || s.team() == b.team())
        };
        if self.sensor[..k].iter().any(overlaps) {
            return Err(bad(
                "kind",
                format!(
                    "a second {:?} entry for the same robots (give each a different team)",
                    s.kind()
                ),
            ));
        }
        match s {
            SensorSpec::Noise(n) | SensorSpec::Bias(n) => {
                if !(n.std.is_finite() && n.std >= 0.0) {
                    return Err(bad(
                        "std",
                        format!("must be finite and >= 0, got {}", n.std),
                    ));
                }
            }
            SensorSpec::Dropout(d) => {
                if !(0.0..=1.0).contains(&d.p) {
                    return Err(bad("p", format!("must be in [0, 1], got {}", d.p)));
                }
            }
        }
        Ok(())
    }

    /// The sensors, in list order, checked against `world`'s teams (a named team must exist); errors
    /// name the world file, the entry and the key.
    pub fn build_sensors(&self, world: &World) -> Result<Vec<Box<dyn Sensor>>> {
        self.sensor
            .iter()
            .enumerate()
            .map(|(k, s)| {
                let team = match s.team() {
                    None => None,
                    Some(name) => Some(world.team_index(name).ok_or_else(|| {
                        Error::input(
                            &world.file,
                            format!("dynamics.sensor[{k}] ({})", s.kind()),
                            "team",
                            format!(
                                "no team {name:?} in the world (teams: {})",
                                world.teams.join(", ")
                            ),
                        )
                    })?),
                };
                Ok(sensor::build(s, team))
            })
            .collect()
    }

    fn check_actuator(&self, k: usize, a: &ActuatorSpec, file: &Path) -> Result<()> {
        let at = format!("dynamics.actuator[{k}] ({})", a.kind());
        let bad = |key: &str, msg: String| Error::input(file, &at, key, msg);
        let overlaps = |b: &ActuatorSpec| {
            b.kind() == a.kind()
                && (a.team().is_none() || b.team().is_none() || a.team() == b.team())
        };
        if self.actuator[..k].iter().any(overlaps) {
            return Err(bad(
                "kind",
                format!(
                    "a second {:?} entry for the same robots (give each a different team)",
                    a.kind()
                ),
            ));
        }
        let channels = |key: &str, v: &[f64], nonneg: bool| -> Result<()> {
            if v.is_empty() || v.len() > 3 {
                return Err(bad(
                    key,
                    format!(
                        "needs one value per action channel (2 or 3), got {}",
                        v.len()
                    ),
                ));
            }
            if let Some(x) = v
                .iter()
                .find(|x| !(x.is_finite() && (!nonneg || **x >= 0.0)))
            {
                return Err(bad(
                    key,
                    format!(
                        "every value must be finite{}, got {x}",
                        if nonneg { " and >= 0" } else { "" }
                    ),
                ));
            }
            Ok(())
        };
        match a {
            ActuatorSpec::Delay(d) => {
                if !(1..=1000).contains(&d.steps) {
                    return Err(bad(
                        "steps",
                        format!(
                            "must be in 1..=1000, got {} (to run without the delay, remove the \
                             entry: --set dynamics.actuator.delay=off)",
                            d.steps
                        ),
                    ));
                }
            }
            ActuatorSpec::Gain(g) => channels("gain", &g.gain, false)?,
            ActuatorSpec::Lag(l) => {
                if !(l.tau.is_finite() && l.tau > 0.0) {
                    return Err(bad(
                        "tau",
                        format!("must be finite and > 0 s, got {}", l.tau),
                    ));
                }
            }
            ActuatorSpec::Saturation(s) => {
                if let Some(m) = s.max_wheel_speed {
                    if !(m.is_finite() && m > 0.0) {
                        return Err(bad(
                            "max_wheel_speed",
                            format!("must be finite and > 0 rad/s, got {m}"),
                        ));
                    }
                }
            }
            ActuatorSpec::Noise(n) => channels("std", &n.std, true)?,
            ActuatorSpec::Bias(b) => channels("offset", &b.offset, false)?,
        }
        Ok(())
    }

    /// The actuators, in list order, checked against `world`'s teams and robots: a named team must
    /// exist; `gain` and `noise` need one value per action channel of the robots they act on;
    /// `saturation` acts on `unicycle_velocity` robots with a wheel radius and an axle length. Errors
    /// name the world file, the entry and the key.
    pub fn build_actuators(&self, world: &World) -> Result<Vec<Box<dyn Actuator>>> {
        let file = &world.file;
        let mut out = Vec::with_capacity(self.actuator.len());
        for (k, a) in self.actuator.iter().enumerate() {
            let at = format!("dynamics.actuator[{k}] ({})", a.kind());
            let bad = |key: &str, msg: String| Error::input(file, &at, key, msg);
            let team = match a.team() {
                None => None,
                Some(name) => Some(world.team_index(name).ok_or_else(|| {
                    bad(
                        "team",
                        format!(
                            "no team {name:?} in the world (teams: {})",
                            world.teams.join(", ")
                        ),
                    )
                })?),
            };
            let pops: Vec<_> = world
                .populations
                .iter()
                .filter(|p| team.is_none_or(|t| p.team == t))
                .collect();
            let per_channel = match a {
                ActuatorSpec::Gain(g) => Some(("gain", g.gain.len())),
                ActuatorSpec::Noise(n) => Some(("std", n.std.len())),
                ActuatorSpec::Bias(b) => Some(("offset", b.offset.len())),
                _ => None,
            };
            if let Some((key, len)) = per_channel {
                if let Some(p) = pops.iter().find(|p| p.robot.drive.channels() != len) {
                    return Err(bad(
                        key,
                        format!(
                            "{len} values, but population {:?} ({} drive) has {} action channels{}",
                            p.spec.name,
                            p.robot.drive.name(),
                            p.robot.drive.channels(),
                            if team.is_none() {
                                " (give the entry a team)"
                            } else {
                                ""
                            }
                        ),
                    ));
                }
            }
            if let ActuatorSpec::Saturation(_) = a {
                for p in &pops {
                    if p.robot.drive != crate::robot::Drive::UnicycleVelocity {
                        return Err(bad(
                            "kind",
                            format!(
                                "wheel saturation needs unicycle_velocity robots; population {:?} \
                                 has the {} drive{}",
                                p.spec.name,
                                p.robot.drive.name(),
                                if team.is_none() {
                                    " (give the entry a team)"
                                } else {
                                    ""
                                }
                            ),
                        ));
                    }
                    for (key, v) in [
                        ("wheel_radius", p.robot.wheel_radius),
                        ("axle_length", p.robot.axle_length),
                    ] {
                        if v.is_none() {
                            return Err(bad(
                                key,
                                format!(
                                    "population {:?}'s robot ({}) has no {key}: its URDF has no \
                                     pair of wheel joints; give overrides.{key}",
                                    p.spec.name,
                                    p.robot_spec.file.display()
                                ),
                            ));
                        }
                    }
                }
            }
            out.push(actuator::build(a, team));
        }
        Ok(out)
    }

    fn check(&self, k: usize, f: &FilterSpec, file: &Path) -> Result<()> {
        let at = format!("dynamics.filter[{k}] ({})", f.kind());
        let bad = |key: &str, msg: String| Error::input(file, &at, key, msg);
        if self.filter[..k].iter().any(|g| g.kind() == f.kind()) {
            return Err(bad("kind", format!("a second {:?} entry", f.kind())));
        }
        match f {
            FilterSpec::Reflex(r) => {
                if !(r.gain.is_finite() && r.gain > 0.0) {
                    return Err(bad(
                        "gain",
                        format!("must be finite and > 0, got {}", r.gain),
                    ));
                }
                if !(r.range.is_finite() && r.range > 0.0 && r.range <= 2.0) {
                    return Err(bad("range", format!("must be in (0, 2], got {}", r.range)));
                }
            }
            FilterSpec::Shield(s) => {
                if !(s.range.is_finite() && s.range > 0.0 && s.range <= 2.0) {
                    return Err(bad(
                        "range",
                        format!(
                            "must be in (0, 2], got {} (to run without the shield, remove the entry: \
                             --set dynamics.filter.shield=off)",
                            s.range
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Whether an entry of `kind` is listed.
    pub fn has(&self, kind: &str) -> bool {
        self.filter.iter().any(|f| f.kind() == kind)
    }

    /// The filters, in list order. `has_spacing`: whether the task has a length scale (without one, a
    /// filter that needs it is refused, naming `file`).
    pub fn build(&self, has_spacing: bool, file: &Path) -> Result<Vec<Box<dyn ActionFilter>>> {
        self.filter
            .iter()
            .enumerate()
            .map(|(k, f)| {
                if !has_spacing {
                    return Err(Error::input(
                        file,
                        format!("dynamics.filter[{k}] ({})", f.kind()),
                        "kind",
                        "its range is a multiple of the assembly task's r_avoid: only assembly \
                         worlds have one",
                    ));
                }
                Ok(match *f {
                    FilterSpec::Reflex(r) => Box::new(Reflex {
                        gain: r.gain,
                        range: r.range,
                    }) as Box<dyn ActionFilter>,
                    FilterSpec::Shield(s) => Box::new(Shield::new(s.range)),
                })
            })
            .collect()
    }
}
