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

mod reflex;
mod shield;

pub use reflex::Reflex;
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
        Ok(spec)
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
