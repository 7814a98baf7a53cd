//! Controllers: whatever decides a team's actions, drop-in wherever a policy acts.
//!
//! A controller fills one team's action rows (two values per member, in member order, see the team's
//! [`ActionLayout`](crate::task::layout::ActionLayout)) from the environment's current state. This module
//! holds the task-independent ones (`zero`, `random`) and the parsing of `--controller` values: one name for
//! every team (`random`) or one per team (`prey=random,predator=zero`). Trained policies and the rule-based
//! baselines add theirs behind the same trait.

use crate::error::{Error, Result};
use crate::task::Env;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Decides the actions of one team.
pub trait Controller: Send {
    /// Fill `out` (two values per member of `team`) for the current state of `env`.
    fn act(&mut self, env: &mut Env, team: usize, out: &mut [f32]) -> Result<()>;
}

/// Every action zero: holonomic robots push nothing; unicycles keep their heading at half thrust.
#[derive(Debug, Default, Clone)]
pub struct Zero;

impl Controller for Zero {
    fn act(&mut self, _env: &mut Env, _team: usize, out: &mut [f32]) -> Result<()> {
        out.fill(0.0);
        Ok(())
    }
}

/// Uniform random actions in [-1, 1], from its own seeded stream.
#[derive(Debug, Clone)]
pub struct Random {
    rng: ChaCha8Rng,
}

impl Random {
    /// A random controller whose stream is fixed by `seed` and `stream` (independent of the spawn stream).
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(16 + stream);
        Random { rng }
    }
    /// Fill `out` with uniform values in [-1, 1].
    pub fn fill(&mut self, out: &mut [f32]) {
        for a in out {
            *a = self.rng.random_range(-1.0..=1.0);
        }
    }
}

impl Controller for Random {
    fn act(&mut self, _env: &mut Env, _team: usize, out: &mut [f32]) -> Result<()> {
        self.fill(out);
        Ok(())
    }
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
    /// Parse `random` or `prey=policy,predator=zero`.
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
                    return Err(Error::input(
                        "--controller",
                        "command line",
                        "controller",
                        format!("two default controllers in {s:?}"),
                    ))
                }
            }
        }
        if spec.default.is_none() && spec.per_team.is_empty() {
            return Err(Error::input(
                "--controller",
                "command line",
                "controller",
                "empty",
            ));
        }
        Ok(spec)
    }

    /// The controller name of each team of `env`; an error names a team the world does not have, or a
    /// team left without a controller.
    pub fn names(&self, env: &Env) -> Result<Vec<String>> {
        let teams = env.team_names();
        for (t, _) in &self.per_team {
            if !teams.contains(t) {
                return Err(Error::input(
                    "--controller",
                    "command line",
                    "controller",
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
                        Error::input(
                            "--controller",
                            "command line",
                            "controller",
                            format!("no controller for team {t:?}"),
                        )
                    })
            })
            .collect()
    }
}

/// A controller by name for team `team` with `seed`: the task-independent ones (`zero`, `random`) and the
/// rule-based baselines (`vicsek`, `reynolds`, `couzin`; `meanshift` and `capt` for assembly; see [`crate::baseline`]),
/// whose parameters come from
/// `baselines` (a `--controller-config` file, [`crate::baseline::BaselineConfig::load`]; defaults when `None`).
pub fn builtin(
    name: &str,
    team: usize,
    seed: u64,
    baselines: Option<&crate::baseline::BaselineConfig>,
) -> Result<Box<dyn Controller>> {
    match name {
        "zero" => Ok(Box::new(Zero)),
        "random" => Ok(Box::new(Random::new(seed, team as u64))),
        other => {
            crate::baseline::controller_by_name(other, team, seed, baselines).ok_or_else(|| {
                Error::input(
                    "--controller",
                    "command line",
                    "controller",
                    format!(
                    "unknown controller {other:?} (known: zero, random, vicsek, reynolds, couzin, meanshift, capt)"
                ),
                )
            })
        }
    }
}

/// One controller per team of `env` from a `--controller` value: `policy` takes the team's network from
/// `model` (its layouts checked against the world), everything else is a [`builtin`] controller (the
/// rule-based ones with `baselines`' parameters, defaults when `None`).
pub fn build(
    spec: &ControllerSpec,
    env: &Env,
    seed: u64,
    model: Option<&crate::policy::model::Model>,
    baselines: Option<&crate::baseline::BaselineConfig>,
) -> Result<Vec<Box<dyn Controller>>> {
    spec.names(env)?
        .iter()
        .enumerate()
        .map(|(t, n)| -> Result<Box<dyn Controller>> {
            if n == "policy" {
                let m = model.ok_or_else(|| {
                    Error::input(
                        "--model",
                        "command line",
                        "model",
                        "the policy controller needs --model DIR",
                    )
                })?;
                Ok(Box::new(crate::policy::model::PolicyController::new(
                    m.for_team(env, t)?,
                )))
            } else {
                builtin(n, t, seed, baselines)
            }
        })
        .collect()
}

/// Ask every team's controller for its actions into `actions[t]` (resized to two per member).
pub fn act_all(
    ctls: &mut [Box<dyn Controller>],
    env: &mut Env,
    actions: &mut [Vec<f32>],
) -> Result<()> {
    for (t, c) in ctls.iter_mut().enumerate() {
        actions[t].resize(2 * env.members(t).len(), 0.0);
        c.act(env, t, &mut actions[t])?;
    }
    Ok(())
}
