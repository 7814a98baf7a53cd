//! Robots: the physical description of one robot, derived from a URDF file.
//!
//! A [`RobotSpec`] holds every value the simulation needs (disc radius, mass, drive kind, force, speed and
//! turn-rate limits, linear drag), each with the source it came from. Precedence for every value: the world
//! file's overrides, then the `swarmlens` extension element in the URDF, then what standard URDF gives
//! (see [`urdf`] for the derivation rules). A value none of them gives stays `None` with the source
//! `"missing"`; [`RobotSpec::resolve`] then fails with an error naming it, for the drives that need it.
//!
//! Two kinds of drive: force drives ([`Drive::Holonomic`], [`Drive::Unicycle`]), whose actions are forces
//! integrated through mass and drag, and velocity drives ([`Drive::UnicycleVelocity`],
//! [`Drive::HolonomicVelocity`]), whose actions are velocity commands tracked exactly (a real base's motor
//! controller; see `crate::sim`). An [`ActionMap`] lets a policy trained on a force drive command a
//! velocity robot ([`Robot::command`]).

pub mod compare;
mod missing;
mod overrides;
mod sourced;
pub mod urdf;

pub use compare::RobotChange;
pub use missing::Suggestion;
pub use overrides::RobotOverrides;
pub use sourced::Sourced;

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// How a robot is driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Drive {
    /// A 2-D force whose components are each bounded by `max_force` (the assembly robots).
    Holonomic,
    /// A heading turned at up to `max_turn_rate`, thrust in `[0, max_force]` along it (predators, prey).
    Unicycle,
    /// A differential-drive base taking velocity commands `(v, omega)`: forward speed up to `max_speed`
    /// (either sign), turn rate up to `max_turn_rate`, tracked exactly (the Robotarium's unicycle step).
    UnicycleVelocity,
    /// An omnidirectional base taking velocity commands `(vx, vy, omega)`: each velocity component up to
    /// `max_speed`, the heading turned at up to `max_turn_rate`, tracked exactly.
    HolonomicVelocity,
}

/// The drive names a URDF extension or a world file may give.
pub const DRIVE_NAMES: &str =
    "\"holonomic\", \"unicycle\", \"unicycle_velocity\" or \"holonomic_velocity\"";

impl Drive {
    /// The drive's name in files.
    pub fn name(self) -> &'static str {
        match self {
            Drive::Holonomic => "holonomic",
            Drive::Unicycle => "unicycle",
            Drive::UnicycleVelocity => "unicycle_velocity",
            Drive::HolonomicVelocity => "holonomic_velocity",
        }
    }
    /// Number of action channels (2, or 3 for `holonomic_velocity`).
    pub fn channels(self) -> usize {
        match self {
            Drive::HolonomicVelocity => 3,
            _ => 2,
        }
    }
    /// Whether its actions are velocity commands (not forces).
    pub fn is_velocity(self) -> bool {
        matches!(self, Drive::UnicycleVelocity | Drive::HolonomicVelocity)
    }
    /// Whether it keeps a heading it turns (all but the holonomic force drive).
    pub fn has_heading(self) -> bool {
        !matches!(self, Drive::Holonomic)
    }
}

impl std::str::FromStr for Drive {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "holonomic" => Ok(Drive::Holonomic),
            "unicycle" => Ok(Drive::Unicycle),
            "unicycle_velocity" => Ok(Drive::UnicycleVelocity),
            "holonomic_velocity" => Ok(Drive::HolonomicVelocity),
            other => Err(format!("unknown drive {other:?} (expected {DRIVE_NAMES})")),
        }
    }
}

/// How a population's actions become its drive's commands (`overrides.action_map`): a policy trained on a
/// force drive commanding a velocity robot. The policy sees the force drive's action layout; each step
/// its action is turned into a velocity command by [`Robot::command`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ActionMap {
    /// The actions are the drive's own commands.
    #[default]
    None,
    /// A holonomic force action `(f_x, f_y)` on a `unicycle_velocity` robot: the velocity the holonomic
    /// force drive would reach in one step ([`Robot::next_velocity`]), turned into `(v, omega)` by the
    /// Robotarium's single-integrator-to-unicycle mapping ([`si_to_uni`]) with the robot's
    /// `projection_distance`.
    SiToUni,
    /// A unicycle force action `(a_R, a_F)` on a `unicycle_velocity` robot: `omega = max_turn_rate a_R`
    /// (the force drive's turn) and `v` the forward speed the thrust `max_force (a_F + 1) / 2` would
    /// reach in one step from the current one ([`Robot::next_velocity`] from the robot's speed, negative
    /// when it moves against its heading).
    UnicycleForce,
    /// A holonomic force action `(f_x, f_y)` on a `holonomic_velocity` robot: `(vx, vy)` the velocity the
    /// holonomic force drive would reach in one step, `omega = 0`.
    HolonomicForce,
}

impl ActionMap {
    /// The map's name in files.
    pub fn name(self) -> &'static str {
        match self {
            ActionMap::None => "none",
            ActionMap::SiToUni => "si_to_uni",
            ActionMap::UnicycleForce => "unicycle_force",
            ActionMap::HolonomicForce => "holonomic_force",
        }
    }
    /// The velocity drive the map commands, and the force drive whose actions it takes (`None` for
    /// [`ActionMap::None`]).
    pub fn drives(self) -> Option<(Drive, Drive)> {
        match self {
            ActionMap::None => None,
            ActionMap::SiToUni => Some((Drive::UnicycleVelocity, Drive::Holonomic)),
            ActionMap::UnicycleForce => Some((Drive::UnicycleVelocity, Drive::Unicycle)),
            ActionMap::HolonomicForce => Some((Drive::HolonomicVelocity, Drive::Holonomic)),
        }
    }
}

/// The Robotarium's projection distance of [`si_to_uni`] in m (`create_si_to_uni_mapping`'s default).
pub const DEFAULT_PROJECTION_DISTANCE: f64 = 0.05;

/// The Robotarium's single-integrator-to-unicycle mapping (`rps/utilities/transformations.py`,
/// `create_si_to_uni_mapping`): the velocity `dxi` of a point `d` m ahead of a unicycle with heading
/// `heading` turned into `(v, omega)`, `v = cos(h) dxi_x + sin(h) dxi_y`,
/// `omega = (-sin(h) dxi_x + cos(h) dxi_y) / d`.
#[inline]
pub fn si_to_uni(dxi: [f64; 2], heading: f64, d: f64) -> [f64; 2] {
    let (s, c) = heading.sin_cos();
    [c * dxi[0] + s * dxi[1], (-s * dxi[0] + c * dxi[1]) / d]
}

/// A robot as described by its URDF file (and possibly a world file's overrides).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RobotSpec {
    /// The robot's name (the URDF `<robot name>`).
    pub name: String,
    /// The file it was read from.
    pub file: PathBuf,
    /// The root link of the URDF tree (the one link that is no joint's child).
    pub root_link: String,
    /// The link whose frame is the robot's body frame.
    pub base_link: String,
    /// Disc radius in m.
    pub radius: Sourced<f64>,
    /// Mass in kg.
    pub mass: Sourced<f64>,
    /// Drive kind.
    pub drive: Sourced<Drive>,
    /// Maximum force (holonomic: per component) or thrust (unicycle) in N.
    pub max_force: Sourced<f64>,
    /// Maximum speed in m/s (per velocity component, as in the reference code).
    pub max_speed: Sourced<f64>,
    /// Maximum turn rate in rad/s.
    pub max_turn_rate: Sourced<f64>,
    /// Linear drag coefficient c in N s/m: a force -c v.
    pub drag: Sourced<f64>,
    /// Wheel radius in m of a differential drive (the wheel saturation actuator).
    pub wheel_radius: Sourced<f64>,
    /// Axle length (distance between the wheels) in m of a differential drive.
    pub axle_length: Sourced<f64>,
    /// How actions become the drive's commands (world file only).
    pub action_map: Sourced<ActionMap>,
    /// Projection distance of the `si_to_uni` action map in m (world file only).
    pub projection_distance: Sourced<f64>,
    /// Whether the action map keeps its command inside the wheels' limit (world file only).
    pub limit_wheels: Sourced<bool>,
}

/// A robot with every value the simulation needs (a model card records one per team, `robots`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Robot {
    /// Disc radius in m.
    pub radius: f64,
    /// Mass in kg.
    pub mass: f64,
    /// Drive kind.
    pub drive: Drive,
    /// Maximum force (holonomic: per component) or thrust (unicycle) in N.
    pub max_force: f64,
    /// Maximum speed per velocity component in m/s.
    pub max_speed: f64,
    /// Maximum turn rate in rad/s (0 for holonomic robots, which have no heading to turn).
    pub max_turn_rate: f64,
    /// Linear drag coefficient in N s/m.
    pub drag: f64,
    /// Wheel radius in m, where known (a differential drive's wheel limits need it).
    pub wheel_radius: Option<f64>,
    /// Axle length in m, where known.
    pub axle_length: Option<f64>,
    /// How actions become the drive's commands (cards written before action maps: none).
    #[serde(default)]
    pub action_map: ActionMap,
    /// Projection distance of the `si_to_uni` map in m.
    #[serde(default = "default_projection_distance")]
    pub projection_distance: f64,
    /// Whether a `unicycle_velocity` action map scales its `(v, omega)` command by one factor so that
    /// neither wheel turns faster than `max_speed / wheel_radius` (the curvature kept): the controller
    /// side of a differential drive's wheel limit, as a testbed script that never exceeds it.
    #[serde(default)]
    pub limit_wheels: bool,
}

/// [`DEFAULT_PROJECTION_DISTANCE`], for cards that do not record one.
fn default_projection_distance() -> f64 {
    DEFAULT_PROJECTION_DISTANCE
}

impl Robot {
    /// The drive whose action layout the robot's controller sees: the force drive an [`ActionMap`] takes
    /// actions of, else the robot's own.
    pub fn policy_drive(&self) -> Drive {
        self.action_map
            .drives()
            .map_or(self.drive, |(_, from)| from)
    }

    /// How far ahead of its centre (m) the point lies whose velocity the robot's actions command: the
    /// `si_to_uni` map's `projection_distance`, else 0 (the centre).
    pub fn steered_offset(&self) -> f64 {
        if self.action_map == ActionMap::SiToUni {
            self.projection_distance
        } else {
            0.0
        }
    }

    /// The command that means rest, in the drive's action units: no force, no velocity, and for the
    /// unicycle force drive no turn and no thrust (`a_F = -1`). Delays and lags start from it.
    pub fn rest_command(&self) -> [f64; 3] {
        match self.drive {
            Drive::Unicycle => [0.0, -1.0, 0.0],
            _ => [0.0; 3],
        }
    }

    /// What one action unit of each channel of a velocity drive is in physical units: `[max_speed,
    /// max_turn_rate, 0]` (m/s, rad/s) for `unicycle_velocity`, `[max_speed, max_speed,
    /// max_turn_rate]` for `holonomic_velocity`; `None` for the force drives, whose commands are forces.
    pub fn command_scale(&self) -> Option<[f64; 3]> {
        match self.drive {
            Drive::UnicycleVelocity => Some([self.max_speed, self.max_turn_rate, 0.0]),
            Drive::HolonomicVelocity => Some([self.max_speed, self.max_speed, self.max_turn_rate]),
            Drive::Holonomic | Drive::Unicycle => None,
        }
    }

    /// The drive's command (its action units, one value per channel, the rest 0) for the controller's
    /// `action` (the layout of [`Self::policy_drive`]) of a robot with `heading` moving at `velocity`,
    /// for a step of `dt` s: the action itself, or its [`ActionMap`].
    pub fn command(&self, action: [f64; 3], heading: f64, velocity: [f64; 2], dt: f64) -> [f64; 3] {
        let a = |c: usize| action[c].clamp(-1.0, 1.0);
        let per = |x: f64, cap: f64| if cap > 0.0 { x / cap } else { 0.0 };
        match self.action_map {
            ActionMap::None => action,
            ActionMap::SiToUni => {
                let dxi = [
                    self.next_velocity(velocity[0], self.max_force * a(0), dt),
                    self.next_velocity(velocity[1], self.max_force * a(1), dt),
                ];
                let [v, w] = self.within_wheels(si_to_uni(dxi, heading, self.projection_distance));
                [per(v, self.max_speed), per(w, self.max_turn_rate), 0.0]
            }
            ActionMap::UnicycleForce => {
                // the speed it moves at, signed by its heading: a velocity robot moves along the heading
                // it had before the last step's turn, so the projection on the turned heading would
                // lose speed at every turn
                let (s, c) = heading.sin_cos();
                let speed = velocity[0].hypot(velocity[1]);
                let forward = if velocity[0] * c + velocity[1] * s < 0.0 {
                    -speed
                } else {
                    speed
                };
                let thrust = self.max_force * (a(1) + 1.0) * 0.5;
                let v = self.next_velocity(forward, thrust, dt);
                if self.limit_wheels {
                    let [v, w] = self.within_wheels([v, self.max_turn_rate * a(0)]);
                    [per(v, self.max_speed), per(w, self.max_turn_rate), 0.0]
                } else {
                    [per(v, self.max_speed), a(0), 0.0]
                }
            }
            ActionMap::HolonomicForce => [
                per(
                    self.next_velocity(velocity[0], self.max_force * a(0), dt),
                    self.max_speed,
                ),
                per(
                    self.next_velocity(velocity[1], self.max_force * a(1), dt),
                    self.max_speed,
                ),
                0.0,
            ],
        }
    }

    /// `(v, omega)` (m/s, rad/s) scaled by one factor so that neither wheel's speed
    /// `(2 v -+ L omega) / (2 r)` is over `max_speed / r`, when [`Self::limit_wheels`] is set and the wheel
    /// radius `r` and axle length `L` are known; else unchanged.
    pub fn within_wheels(&self, [v, w]: [f64; 2]) -> [f64; 2] {
        let (Some(r), Some(l), true) = (self.wheel_radius, self.axle_length, self.limit_wheels)
        else {
            return [v, w];
        };
        let fastest = (v.abs() + 0.5 * l * w.abs()) / r;
        let limit = self.max_speed / r;
        if fastest > limit {
            // a hair inside the limit, so that the wheel speeds computed back from the scaled command
            // are not over it by rounding
            let k = limit / fastest * (1.0 - 1e-9);
            [v * k, w * k]
        } else {
            [v, w]
        }
    }

    /// One velocity component after a step of `h` s under the force component `f` (N): the simulation's
    /// integrator, `clip(v + (f - drag v) h / mass)` at the speed cap.
    #[inline]
    pub fn next_velocity(&self, v: f64, f: f64, h: f64) -> f64 {
        (v + (f - self.drag * v) * h / self.mass).clamp(-self.max_speed, self.max_speed)
    }

    /// The holonomic action component (force / `max_force`, clipped to [-1, 1]) that takes the velocity
    /// component from `v` to `v_next` in one step of `h` s: [`Self::next_velocity`] solved for the force,
    /// `f = drag v + mass (v_next - v) / h`. 0 for a robot without force.
    #[inline]
    pub fn action_to_reach(&self, v: f64, v_next: f64, h: f64) -> f64 {
        let f = self.drag * v + self.mass * (v_next - v) / h;
        if self.max_force > 0.0 {
            (f / self.max_force).clamp(-1.0, 1.0)
        } else {
            0.0
        }
    }
}

impl RobotSpec {
    /// Load a robot from a URDF file (see [`urdf`] for the rules).
    pub fn from_urdf_file(path: impl Into<PathBuf>) -> Result<Self> {
        urdf::load(path.into())
    }

    /// The spec as one JSON object (values, with `*_source` keys naming where each came from).
    pub fn to_json(&self) -> serde_json::Value {
        let mut m = serde_json::Map::new();
        m.insert("name".into(), self.name.clone().into());
        m.insert("file".into(), self.file.display().to_string().into());
        m.insert("root_link".into(), self.root_link.clone().into());
        m.insert("base_link".into(), self.base_link.clone().into());
        fn put<T: Serialize>(
            m: &mut serde_json::Map<String, serde_json::Value>,
            k: &str,
            s: &Sourced<T>,
        ) {
            m.insert(
                k.into(),
                serde_json::to_value(&s.value).unwrap_or(serde_json::Value::Null),
            );
            m.insert(format!("{k}_source"), s.source.clone().into());
        }
        put(&mut m, "radius", &self.radius);
        put(&mut m, "mass", &self.mass);
        put(&mut m, "drive", &self.drive);
        put(&mut m, "max_force", &self.max_force);
        put(&mut m, "max_speed", &self.max_speed);
        put(&mut m, "max_turn_rate", &self.max_turn_rate);
        put(&mut m, "drag", &self.drag);
        put(&mut m, "wheel_radius", &self.wheel_radius);
        put(&mut m, "axle_length", &self.axle_length);
        put(&mut m, "action_map", &self.action_map);
        put(&mut m, "projection_distance", &self.projection_distance);
        put(&mut m, "limit_wheels", &self.limit_wheels);
        serde_json::Value::Object(m)
    }

    /// Every value the simulation needs, or an error naming the first one missing or invalid.
    ///
    /// `context` names where the robot is used (e.g. the world file and population) for the error.
    pub fn resolve(&self, context: &str) -> Result<Robot> {
        let file = self.file.clone();
        let need = |name: &str, s: &Sourced<f64>, positive: bool| -> Result<f64> {
            let v = s.value.ok_or_else(|| {
                Error::input(
                    &file,
                    context,
                    name,
                    "not given by the world file, the swarmlens extension or standard URDF",
                )
            })?;
            let ok = v.is_finite() && if positive { v > 0.0 } else { v >= 0.0 };
            if !ok {
                return Err(Error::input(
                    &file,
                    context,
                    name,
                    format!(
                        "must be finite and {} (source {}), got {v}",
                        if positive { "> 0" } else { ">= 0" },
                        s.source
                    ),
                ));
            }
            Ok(v)
        };
        let drive = self.drive.value.ok_or_else(|| {
            Error::input(
                &file,
                context,
                "drive",
                format!("not given by the world file or the swarmlens extension ({DRIVE_NAMES})"),
            )
        })?;
        let action_map = self.action_map.value.unwrap_or_default();
        if let Some((to, from)) = action_map.drives() {
            if to != drive {
                return Err(Error::input(
                    &file,
                    context,
                    "action_map",
                    format!(
                        "{:?} turns {} actions into {} commands; this robot's drive is {}",
                        action_map.name(),
                        from.name(),
                        to.name(),
                        drive.name()
                    ),
                ));
            }
        }
        let optional = |name: &str, s: &Sourced<f64>| -> Result<Option<f64>> {
            match s.value {
                None => Ok(None),
                Some(_) => need(name, s, true).map(Some),
            }
        };
        let projection_distance = match self.projection_distance.value {
            None => DEFAULT_PROJECTION_DISTANCE,
            Some(_) => need("projection_distance", &self.projection_distance, true)?,
        };
        let limit_wheels = self.limit_wheels.value.unwrap_or(false);
        if limit_wheels && (self.wheel_radius.value.is_none() || self.axle_length.value.is_none()) {
            return Err(Error::input(
                &file,
                context,
                "limit_wheels",
                "needs the wheel geometry (wheel_radius and axle_length, from the URDF's wheel joints \
                 or the overrides)",
            ));
        }
        Ok(Robot {
            radius: need("radius", &self.radius, true)?,
            mass: need("mass", &self.mass, true)?,
            drive,
            max_force: need("max_force", &self.max_force, false)?,
            max_speed: need("max_speed", &self.max_speed, true)?,
            max_turn_rate: match drive {
                Drive::Holonomic => self.max_turn_rate.value.unwrap_or(0.0),
                _ => need("max_turn_rate", &self.max_turn_rate, false)?,
            },
            drag: need("drag", &self.drag, false)?,
            wheel_radius: optional("wheel_radius", &self.wheel_radius)?,
            axle_length: optional("axle_length", &self.axle_length)?,
            action_map,
            projection_distance,
            limit_wheels,
        })
    }
}
