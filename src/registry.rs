//! Controllers by name: the names a `--controller` value may use, and the controllers they make.
//!
//! Every implementation of [`Controller`] that a user can pick by name is listed in [`CONTROLLERS`] with a
//! one-line description (for `--help` and for the error that an unknown name gets): the task-independent
//! ones of [`crate::control`], a trained [`policy`](crate::policy) and the rule-based
//! [`baseline`](crate::baseline)s. A `--controller` value ([`ControllerSpec`]) names one controller for
//! every team (`random`) or one per team (`prey=random,predator=zero`); [`build`] turns it into one
//! controller per team of an environment, [`builtin`] makes one controller that needs no model.
//!
//! The registry sits above the modules whose controllers it names, so that they need not know each other;
//! the command line and other front ends share it.

use crate::baseline::capt::Capt;
use crate::baseline::meanshift::MeanShift;
use crate::baseline::{Baseline, BaselineConfig};
use crate::control::{Controller, Random, Zero};
use crate::error::{Error, Result};
use crate::policy::model::{Model, PolicyController};
use crate::task::Env;

/// A controller name with what it does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ControllerName {
    /// The name, as written in a `--controller` value.
    pub name: &'static str,
    /// What the controller does, in one line.
    pub description: &'static str,
}

/// The name that takes a team's network from a model directory (see [`build`]).
pub const POLICY: &str = "policy";

/// Every controller name, in the order `--help` lists them.
pub const CONTROLLERS: &[ControllerName] = &[
    ControllerName {
        name: "zero",
        description:
            "every action zero (holonomic robots push nothing; unicycles keep their heading)",
    },
    ControllerName {
        name: "random",
        description: "uniform random actions in [-1, 1] from a seeded stream",
    },
    ControllerName {
        name: POLICY,
        description: "the team's trained actor from the model directory given by --model",
    },
    ControllerName {
        name: "vicsek",
        description: "Vicsek et al. (1995): align with the neighbours' mean heading, with noise",
    },
    ControllerName {
        name: "reynolds",
        description: "Reynolds (1987) boids: separation, alignment and cohesion",
    },
    ControllerName {
        name: "couzin",
        description: "Couzin et al. (2002): zones of repulsion, orientation and attraction",
    },
    ControllerName {
        name: "meanshift",
        description:
            "shape assembly: the mean-shift rule of Sun et al. (2023), on what each robot senses",
    },
    ControllerName {
        name: "capt",
        description: "shape assembly: the centralised CAPT planner of Turpin et al. (2014)",
    },
];

/// Every controller name, comma-separated (`zero, random, policy, ...`).
pub fn known_names() -> String {
    CONTROLLERS
        .iter()
        .map(|c| c.name)
        .collect::<Vec<_>>()
        .join(", ")
}

/// The controllers for `--help`: one line per name, `name: description`.
pub fn help() -> String {
    let width = CONTROLLERS.iter().map(|c| c.name.len()).max().unwrap_or(0);
    CONTROLLERS
        .iter()
        .map(|c| format!("  {:width$}  {}", c.name, c.description))
        .collect::<Vec<_>>()
        .join("\n")
}

/// The message for a name that is no controller's: the name and every known one.
pub fn unknown_message(name: &str) -> String {
    format!("unknown controller {name:?} (known: {})", known_names())
}

/// A `--controller` value: one controller name for every team, or `team=name` pairs.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ControllerSpec {
    /// The name for teams not listed.
    pub default: Option<String>,
    /// `(team, name)` pairs.
    pub per_team: Vec<(String, String)>,
}

impl ControllerSpec {
    /// Parse `random` or `prey=policy,predator=zero`; an error names the `--controller` flag.
    pub fn parse(s: &str) -> Result<Self> {
        let mut spec = ControllerSpec {
            default: None,
            per_team: Vec::new(),
        };
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            match part.split_once('=') {
                Some((t, n)) => spec
                    .per_team
                    .push((t.trim().to_string(), n.trim().to_string())),
                None if spec.default.is_none() => spec.default = Some(part.to_string()),
                None => {
                    return Err(Error::flag(
                        "--controller",
                        format!("two default controllers in {s:?}"),
                    ))
                }
            }
        }
        if spec.default.is_none() && spec.per_team.is_empty() {
            return Err(Error::flag("--controller", "empty"));
        }
        Ok(spec)
    }

    /// The controller name of each team of `env`; an error names a team the world does not have, or a
    /// team left without a controller.
    pub fn names(&self, env: &Env) -> Result<Vec<String>> {
        let teams = env.team_names();
        for (t, _) in &self.per_team {
            if !teams.contains(t) {
                return Err(Error::flag(
                    "--controller",
                    format!("unknown team {t:?} (teams: {})", teams.join(", ")),
                ));
            }
        }
        teams
            .iter()
            .map(|t| {
                self.per_team
                    .iter()
                    .find(|(n, _)| n == t)
                    .map(|(_, c)| c.clone())
                    .or_else(|| self.default.clone())
                    .ok_or_else(|| {
                        Error::flag("--controller", format!("no controller for team {t:?}"))
                    })
            })
            .collect()
    }
}

/// A controller that needs no model, by name, for team `team` with `seed`: the task-independent ones
/// (`zero`, `random`) and the rule-based baselines (`vicsek`, `reynolds`, `couzin`; `meanshift` and `capt`
/// for assembly; see [`crate::baseline`]), whose parameters come from `baselines` (a `--controller-config`
/// file, [`BaselineConfig::load`]; defaults when `None`). Any other name is an error that lists the known
/// ones ([`unknown_message`]).
pub fn builtin(
    name: &str,
    team: usize,
    seed: u64,
    baselines: Option<&BaselineConfig>,
) -> Result<Box<dyn Controller>> {
    let defaults = BaselineConfig::default();
    let cfg = baselines.unwrap_or(&defaults);
    match name {
        "zero" => Ok(Box::new(Zero)),
        "random" => Ok(Box::new(Random::new(seed, team as u64))),
        "meanshift" => Ok(Box::new(MeanShift::new(cfg.meanshift.clone()))),
        "capt" => Ok(Box::new(Capt::new(cfg.capt))),
        other => match Baseline::from_name(other) {
            Some(b) => Ok(Box::new(cfg.controller(b, team, seed))),
            None => Err(Error::Invalid(unknown_message(other))),
        },
    }
}

/// One controller per team of `env` from a `--controller` value: [`POLICY`] takes the team's network from
/// `model` (its layouts checked against the world), every other name is a [`builtin`] controller (the
/// rule-based ones with `baselines`' parameters, defaults when `None`). Errors name the flag at fault
/// (`--controller`, or `--model` when a policy has no model).
pub fn build(
    spec: &ControllerSpec,
    env: &Env,
    seed: u64,
    model: Option<&Model>,
    baselines: Option<&BaselineConfig>,
) -> Result<Vec<Box<dyn Controller>>> {
    spec.names(env)?
        .iter()
        .enumerate()
        .map(|(t, n)| -> Result<Box<dyn Controller>> {
            if n == POLICY {
                let m = model.ok_or_else(|| {
                    Error::flag("--model", "the policy controller needs --model DIR")
                })?;
                Ok(Box::new(PolicyController::new(m.for_team(env, t)?)))
            } else if CONTROLLERS.iter().any(|c| c.name == n) {
                builtin(n, t, seed, baselines)
            } else {
                Err(Error::flag("--controller", unknown_message(n)))
            }
        })
        .collect()
}
