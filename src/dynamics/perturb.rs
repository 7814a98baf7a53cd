//! Perturbation keys: a simulated world made a little more like reality, or a little less like itself.
//!
//! Each key names one quantity a real robot differs in from its simulation, and how a value of it edits a
//! world (the resolved robots, the physics, or an entry of the `[dynamics]` lists):
//!
//! | key | unit | nominal | what a value `v` changes |
//! |---|---|---|---|
//! | `obs_noise` | observation units | the world's value, else 0 | `[[dynamics.sensor]] kind = "noise"`, `std = v` |
//! | `obs_bias` | observation units | the world's value, else 0 | `[[dynamics.sensor]] kind = "bias"`, `std = v` (redrawn every episode) |
//! | `neighbour_dropout` | probability | the world's value, else 0 | `[[dynamics.sensor]] kind = "dropout"`, `p = v` |
//! | `mass` | factor | 1 | every robot's mass times `v` |
//! | `drag` | factor | 1 | every robot's linear drag times `v` |
//! | `dt` | factor | 1 | the physics step `physics.dt` times `v` (an episode keeps its steps, so lasts `v` times as long) |
//! | `action_delay` | steps (rounded) | the world's value, else 0 | `[[dynamics.actuator]] kind = "delay"`, `steps = round(v)` |
//! | `actuator_gain` | factor | 1 | every channel of every robot's command times `v` (`[[dynamics.actuator]] kind = "gain"`) |
//! | `actuator_lag` | s | the world's value, else 0 | `[[dynamics.actuator]] kind = "lag"`, `tau = v` |
//!
//! A value at its nominal leaves the world as it is, bit for bit: a factor of 1 multiplies nothing, and
//! 0 for a list key removes its entries (no delay, no lag, no noise), adding none. The list keys act on
//! every entry of their kind there is (a world's delay per team gets the same `steps` for every team);
//! with none, one entry for every robot is added (`actuator_gain`: per team where teams' drives have
//! different channel counts, and multiplying the `gain` entries a world has). Mass changes only force
//! drives' motion (velocity drives track their commands exactly; contacts still feel it).
//!
//! [`apply`] edits a resolved [`World`] directly, the same edits a `--set` line would make to its file;
//! `swarmlens robustness` draws values uniformly in `[LO, HI]` per key ([`draw`]), and a training
//! config's `[[randomise]]` list draws them afresh at every episode from the episode's seed
//! ([`draw_seeded`]).

use super::DynamicsSpec;
use crate::error::{Error, Result};
use crate::world::World;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// One perturbation key (see the module documentation for what each changes).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Key {
    /// Sensor noise's standard deviation.
    ObsNoise,
    /// Sensor bias's standard deviation.
    ObsBias,
    /// Neighbour dropout's probability.
    NeighbourDropout,
    /// Every robot's mass, as a factor.
    Mass,
    /// Every robot's drag, as a factor.
    Drag,
    /// The physics step, as a factor.
    Dt,
    /// The actuators' transport delay in steps.
    ActionDelay,
    /// The actuators' gain on every channel, as a factor.
    ActuatorGain,
    /// The actuators' first-order lag's time constant in s.
    ActuatorLag,
}

/// Drawn values, one per key, in the order of their ranges.
pub type Values = Vec<(Key, f64)>;

/// Every key, in the order of the module documentation.
pub const KEYS: [Key; 9] = [
    Key::ObsNoise,
    Key::ObsBias,
    Key::NeighbourDropout,
    Key::Mass,
    Key::Drag,
    Key::Dt,
    Key::ActionDelay,
    Key::ActuatorGain,
    Key::ActuatorLag,
];

impl Key {
    /// The key's name (`obs_noise`, ...).
    pub fn name(self) -> &'static str {
        match self {
            Key::ObsNoise => "obs_noise",
            Key::ObsBias => "obs_bias",
            Key::NeighbourDropout => "neighbour_dropout",
            Key::Mass => "mass",
            Key::Drag => "drag",
            Key::Dt => "dt",
            Key::ActionDelay => "action_delay",
            Key::ActuatorGain => "actuator_gain",
            Key::ActuatorLag => "actuator_lag",
        }
    }

    /// The unit of its values.
    pub fn unit(self) -> &'static str {
        match self {
            Key::ObsNoise | Key::ObsBias => "observation units",
            Key::NeighbourDropout => "probability",
            Key::Mass | Key::Drag | Key::Dt | Key::ActuatorGain => "factor",
            Key::ActionDelay => "steps",
            Key::ActuatorLag => "s",
        }
    }

    /// The key called `name`, or an error message listing the known keys.
    pub fn parse(name: &str) -> std::result::Result<Key, String> {
        KEYS.iter()
            .copied()
            .find(|k| k.name() == name)
            .ok_or_else(|| {
                format!(
                    "unknown perturbation key {name:?} (known: {})",
                    KEYS.map(|k| k.name()).join(", ")
                )
            })
    }

    /// Whether `v` is a value the key can take (an error message saying which values can).
    pub fn check(self, v: f64) -> std::result::Result<(), String> {
        let ok = v.is_finite()
            && match self {
                Key::ObsNoise | Key::ObsBias | Key::Drag | Key::ActuatorLag => v >= 0.0,
                Key::NeighbourDropout => (0.0..=1.0).contains(&v),
                Key::Mass | Key::Dt => v > 0.0,
                Key::ActionDelay => (0.0..=1000.0).contains(&v),
                Key::ActuatorGain => true,
            };
        if ok {
            return Ok(());
        }
        let range = match self {
            Key::ObsNoise | Key::ObsBias | Key::Drag | Key::ActuatorLag => "finite and >= 0",
            Key::NeighbourDropout => "in [0, 1]",
            Key::Mass | Key::Dt => "finite and > 0",
            Key::ActionDelay => "in [0, 1000]",
            Key::ActuatorGain => "finite",
        };
        Err(format!("{} must be {range}, got {v}", self.name()))
    }

    /// `v` as [`apply`] applies it: `action_delay` rounded to whole steps, the others as they are.
    pub fn quantise(self, v: f64) -> f64 {
        match self {
            Key::ActionDelay => v.round(),
            _ => v,
        }
    }

    /// The key's value in `world` as it is: 1 for a factor, the first entry's value for a list key
    /// (0 without one).
    pub fn nominal(self, world: &World) -> f64 {
        let entries = |list: &str, kind: &str, field: &str| -> f64 {
            entries_of(world, list)
                .iter()
                .find(|e| e.get("kind").and_then(|k| k.as_str()) == Some(kind))
                .and_then(|e| e.get(field))
                .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)))
                .unwrap_or(0.0)
        };
        match self {
            Key::ObsNoise => entries("sensor", "noise", "std"),
            Key::ObsBias => entries("sensor", "bias", "std"),
            Key::NeighbourDropout => entries("sensor", "dropout", "p"),
            Key::ActionDelay => entries("actuator", "delay", "steps"),
            Key::ActuatorLag => entries("actuator", "lag", "tau"),
            Key::Mass | Key::Drag | Key::Dt | Key::ActuatorGain => 1.0,
        }
    }
}

/// A key with the range its values are drawn from: `--perturb KEY=LO:HI`, or a training config's
/// `[[randomise]]` entry (`key = "mass"`, `range = [0.8, 1.2]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerturbRange {
    /// The key.
    pub key: Key,
    /// `[LO, HI]`, LO <= HI, both values the key can take.
    pub range: [f64; 2],
}

impl PerturbRange {
    /// `KEY=LO:HI` (or `KEY=V` for `LO = HI = V`) as `--perturb` takes it; errors are `--perturb`'s.
    pub fn parse(s: &str) -> Result<PerturbRange> {
        let bad = |m: String| Error::flag("--perturb", format!("{s:?}: {m}"));
        let (key, range) = s
            .split_once('=')
            .ok_or_else(|| bad("expected KEY=LO:HI, e.g. mass=0.8:1.2".into()))?;
        let key = Key::parse(key.trim()).map_err(bad)?;
        let num = |x: &str| {
            x.trim()
                .parse::<f64>()
                .map_err(|_| bad(format!("{x:?} is not a number (expected KEY=LO:HI)")))
        };
        let (lo, hi) = match range.split_once(':') {
            Some((lo, hi)) => (num(lo)?, num(hi)?),
            None => {
                let v = num(range)?;
                (v, v)
            }
        };
        let r = PerturbRange {
            key,
            range: [lo, hi],
        };
        r.check().map_err(bad)?;
        Ok(r)
    }

    /// Whether both ends are values of the key and LO <= HI (an error message saying what is wrong).
    pub fn check(&self) -> std::result::Result<(), String> {
        let [lo, hi] = self.range;
        self.key.check(lo)?;
        self.key.check(hi)?;
        if lo > hi {
            return Err(format!(
                "{}: the range's low end {lo} is above its high end {hi}",
                self.key.name()
            ));
        }
        Ok(())
    }

    /// `KEY=LO:HI`.
    pub fn label(&self) -> String {
        format!("{}={}:{}", self.key.name(), self.range[0], self.range[1])
    }
}

/// One value per range, each uniform in its `[LO, HI]` (exactly LO where LO == HI), from `rng`;
/// `action_delay` rounded to whole steps.
pub fn draw(ranges: &[PerturbRange], rng: &mut impl Rng) -> Values {
    ranges
        .iter()
        .map(|r| {
            let [lo, hi] = r.range;
            let u: f64 = rng.random();
            let v = if lo == hi { lo } else { lo + (hi - lo) * u };
            (r.key, r.key.quantise(v))
        })
        .collect()
}

/// [`draw`] from a generator of its own seeded by `seed` (an episode's seed: domain randomisation).
pub fn draw_seeded(ranges: &[PerturbRange], seed: u64) -> Values {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(5);
    draw(ranges, &mut rng)
}

/// The `[[dynamics.LIST]]` entries of `world` as tables.
fn entries_of(world: &World, list: &str) -> Vec<toml::Table> {
    world
        .spec
        .dynamics
        .as_ref()
        .and_then(|d| d.get(list))
        .and_then(|l| l.as_array())
        .map(|a| a.iter().filter_map(|e| e.as_table().cloned()).collect())
        .unwrap_or_default()
}

/// The `[[dynamics.LIST]]` array of `world`, made when missing.
fn list_mut<'a>(world: &'a mut World, list: &str) -> &'a mut Vec<toml::Value> {
    let d = world.spec.dynamics.get_or_insert_with(toml::Table::new);
    let v = d
        .entry(list.to_string())
        .or_insert_with(|| toml::Value::Array(Vec::new()));
    if !v.is_array() {
        *v = toml::Value::Array(Vec::new());
    }
    match v {
        toml::Value::Array(a) => a,
        _ => unreachable!("made an array above"),
    }
}

fn is_kind(e: &toml::Value, kind: &str) -> bool {
    e.get("kind").and_then(|k| k.as_str()) == Some(kind)
}

/// Set `field = value` on every `kind` entry of `[[dynamics.LIST]]`, adding one for every robot when
/// there is none; `off`: remove them instead.
fn set_entries(
    world: &mut World,
    list: &str,
    kind: &str,
    field: &str,
    value: toml::Value,
    off: bool,
) {
    let has = entries_of(world, list)
        .iter()
        .any(|e| e.get("kind").and_then(|k| k.as_str()) == Some(kind));
    if off {
        if has {
            list_mut(world, list).retain(|e| !is_kind(e, kind));
        }
        return;
    }
    let entries = list_mut(world, list);
    if has {
        for e in entries.iter_mut().filter(|e| is_kind(e, kind)) {
            if let Some(t) = e.as_table_mut() {
                t.insert(field.into(), value.clone());
            }
        }
    } else {
        let mut t = toml::Table::new();
        t.insert("kind".into(), kind.into());
        t.insert(field.into(), value);
        entries.push(toml::Value::Table(t));
    }
}

/// `world` with `values` applied in order (see the module documentation), checked as a world file
/// with those entries would be; errors name the world file and the key.
pub fn apply(world: &World, values: &[(Key, f64)]) -> Result<World> {
    let mut w = world.clone();
    for &(key, v) in values {
        key.check(v)
            .map_err(|m| Error::input(&world.file, "perturbation", key.name(), m))?;
        match key {
            Key::ObsNoise => set_entries(&mut w, "sensor", "noise", "std", v.into(), v == 0.0),
            Key::ObsBias => set_entries(&mut w, "sensor", "bias", "std", v.into(), v == 0.0),
            Key::NeighbourDropout => {
                set_entries(&mut w, "sensor", "dropout", "p", v.into(), v == 0.0)
            }
            Key::Mass => {
                if v != 1.0 {
                    for p in &mut w.populations {
                        p.robot.mass *= v;
                    }
                }
            }
            Key::Drag => {
                if v != 1.0 {
                    for p in &mut w.populations {
                        p.robot.drag *= v;
                    }
                }
            }
            Key::Dt => {
                if v != 1.0 {
                    let dt = w.spec.physics.dt * v;
                    if dt > 1.0 {
                        return Err(Error::input(
                            &world.file,
                            "perturbation",
                            key.name(),
                            format!(
                                "physics.dt {} times {v} is {dt} s, above the 1 s a world allows",
                                w.spec.physics.dt
                            ),
                        ));
                    }
                    w.spec.physics.dt = dt;
                }
            }
            Key::ActionDelay => {
                let steps = v.round();
                set_entries(
                    &mut w,
                    "actuator",
                    "delay",
                    "steps",
                    toml::Value::Integer(steps as i64),
                    steps == 0.0,
                )
            }
            Key::ActuatorLag => set_entries(&mut w, "actuator", "lag", "tau", v.into(), v == 0.0),
            Key::ActuatorGain => {
                if v != 1.0 {
                    scale_gain(&mut w, v);
                }
            }
        }
    }
    let dynamics = DynamicsSpec::of(&w)?;
    dynamics.build_actuators(&w)?;
    dynamics.build_sensors(&w)?;
    Ok(w)
}

/// `world` with its actuator model replaced by `entries`: every `[[dynamics.actuator]]` entry but the
/// wheel `saturation` (a limit of the robot, not of its motor controller) removed, then `entries`
/// appended in order; the result checked as a world file's would be.
pub fn with_actuators(world: &World, entries: &[super::ActuatorSpec]) -> Result<World> {
    let mut w = world.clone();
    let list = list_mut(&mut w, "actuator");
    list.retain(|e| is_kind(e, "saturation"));
    for e in entries {
        list.push(toml::Value::try_from(e).map_err(|e| {
            Error::Invalid(format!("{}: an actuator entry: {e}", world.file.display()))
        })?);
    }
    let dynamics = DynamicsSpec::of(&w)?;
    dynamics.build_actuators(&w)?;
    Ok(w)
}

/// Every `gain` entry's values times `v`; every team no entry covers gets one of `v` per channel of its
/// drive (one entry for every robot when no team is covered and the drives agree on their channels).
fn scale_gain(w: &mut World, v: f64) {
    let entries = entries_of(w, "actuator");
    let gains: Vec<&toml::Table> = entries
        .iter()
        .filter(|e| e.get("kind").and_then(|k| k.as_str()) == Some("gain"))
        .collect();
    let covered_all = gains.iter().any(|e| e.get("team").is_none());
    let covered: Vec<String> = gains
        .iter()
        .filter_map(|e| e.get("team").and_then(|t| t.as_str()).map(String::from))
        .collect();
    for e in list_mut(w, "actuator")
        .iter_mut()
        .filter(|e| is_kind(e, "gain"))
    {
        if let Some(toml::Value::Array(g)) = e.as_table_mut().and_then(|t| t.get_mut("gain")) {
            for x in g.iter_mut() {
                let old = x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
                if let Some(old) = old {
                    *x = toml::Value::Float(old * v);
                }
            }
        }
    }
    if covered_all {
        return;
    }
    let channels = |team: &str| {
        w.populations
            .iter()
            .find(|p| p.spec.team == team)
            .map_or(2, |p| p.robot.drive.channels())
    };
    let uncovered: Vec<(String, usize)> = w
        .teams
        .iter()
        .filter(|t| !covered.contains(t))
        .map(|t| (t.clone(), channels(t)))
        .collect();
    let one = covered.is_empty() && uncovered.windows(2).all(|p| p[0].1 == p[1].1);
    let entry = |team: Option<&str>, n: usize| {
        let mut t = toml::Table::new();
        t.insert("kind".into(), "gain".into());
        t.insert(
            "gain".into(),
            toml::Value::Array(vec![toml::Value::Float(v); n]),
        );
        if let Some(team) = team {
            t.insert("team".into(), team.into());
        }
        toml::Value::Table(t)
    };
    let new: Vec<toml::Value> = if one {
        vec![entry(None, uncovered.first().map_or(2, |u| u.1))]
    } else {
        uncovered.iter().map(|(t, n)| entry(Some(t), *n)).collect()
    };
    list_mut(w, "actuator").extend(new);
}
