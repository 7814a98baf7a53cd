//! The experimental learning options of a training config, one `[[learn.extension]]` table each, told
//! apart by `kind`:
//!
//! ```toml
//! [[learn.extension]]
//! kind = "init"            # start a team's networks from a trained model
//! team = "robot"
//! model = "../stage4"
//! [[learn.extension]]
//! kind = "imitate"         # one team acts with a rule and learns from it
//! team = "robot"
//! controller = "meanshift"
//! actor = "q"              # "clone" (the default) or "q" (TD3+BC, with a `bc` entry)
//! [[learn.extension]]
//! kind = "n_step"          # n-step returns
//! steps = 10
//! [[learn.extension]]
//! kind = "actor_delay"     # critic-only updates first
//! updates = 2000
//! [[learn.extension]]
//! kind = "store_applied"   # store the actions as the dynamics' filters applied them
//! [[learn.extension]]
//! kind = "bc"              # a behaviour-cloning term in the actor loss
//! weight = 10.0
//! ```
//!
//! With no entries a config is the paper's MADDPG. Each kind appears at most once, except `init`, once per
//! team. The order of the entries does not matter. Errors name the entry as `learn.extension[i] (kind)`,
//! `i` counted from 0 in the order of the file.

use super::config::{LearnConfig, Range};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One `[[learn.extension]]` entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Extension {
    /// n-step critic targets.
    NStep(NStepTarget),
    /// Critic-only updates at the start of the run.
    ActorDelay(ActorDelay),
    /// Store the applied actions instead of the chosen ones.
    StoreApplied(StoreApplied),
    /// A behaviour-cloning term in the actor loss.
    Bc(Bc),
    /// One team acts with a rule-based controller and learns from it.
    Imitate(Imitate),
    /// A team's networks start from a trained model's.
    Init(Init),
}

/// `kind = "n_step"`: the critic's target over `steps` steps, `y = r_t + gamma r_{t+1} + … + gamma^(m-1)
/// r_{t+m-1} + gamma^m Q'(o_{t+m}, pi'(o_{t+m}))` with `m = steps`, or fewer where the episode ends sooner
/// (Sutton and Barto ch. 7; D4PG, Barth-Maron et al. 2018, uses 5). The rewards are those of the actions
/// taken, so beyond the first step the target follows the behaviour policy, not the current one. Without
/// the entry (or with `steps = 1`): one-step TD, the reference's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NStepTarget {
    /// Steps `n`, in `[1, 10000]`.
    pub steps: usize,
}

/// `kind = "actor_delay"`: updates of the run during which only the critic learns, the actor kept as it
/// starts: a critic warm-up for a fine-tuning (`init`), so that a fresh critic target and a critic trained
/// under another reward or policy do not steer the actor before they have seen the run's own transitions.
/// Without the entry the actor learns from the first update.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActorDelay {
    /// Critic-only updates (counted over the run, resumed runs included).
    pub updates: u64,
}

/// `kind = "store_applied"`: store the actions the robots executed, after an assembly task's reflex or
/// shield changed them, instead of the actions the team chose: the critic then learns the value of what
/// was done, and a `bc` term pulls the actor toward the corrected actions (a shield whose corrections are
/// used in the update, as Alshiekh et al. 2018's post-posed shield). Without the entry: the chosen
/// actions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StoreApplied {}

/// `kind = "bc"`: a behaviour-cloning term of weight `w` in the actor loss of every update that maximises
/// the critic, `-mean Q(o, pi(o)) + w mean (pi(o) - a)^2` with `a` the batch's actions (TD3+BC, Fujimoto
/// and Gu 2021): it keeps the actor near what the team did lately, so that fine-tuning a cloned policy
/// (`imitate`, then `init`) does not leave it at once for where a young critic points, and it is the BC
/// half of an `imitate` entry's `actor = "q"`. Updates that clone (`actor = "clone"`) have no such term.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Bc {
    /// The weight `w`, >= 0.
    pub weight: f64,
}

/// `kind = "imitate"`: one learning team acts with a rule-based controller instead of its actor (plus the
/// exploration's Gaussian noise, no random actions) and its critic learns by TD. Its actor is fitted to the
/// actions it took ([`super::maddpg::Learner::update_imitation`], `actor = "clone"`), so that the run's
/// model is the controller distilled into the team's networks with a critic that evaluates it (a starting
/// point for `init`), or trained on them by TD3+BC (`actor = "q"`, see [`ImitateActor`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Imitate {
    /// The learning team that imitates.
    pub team: String,
    /// The controller, by its `--controller` name (`meanshift`, `vicsek`, `reynolds`, `couzin`, ...).
    pub controller: String,
    /// Its parameters: a `--controller-config` file, relative to the training config; absent: defaults.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub controller_config: Option<PathBuf>,
    /// What the team's actor learns from the rule's transitions (default `clone`).
    #[serde(default)]
    pub actor: ImitateActor,
    /// DAgger (Ross, Gordon and Bagnell 2011): the chance, per robot and step, that a robot of the team
    /// takes its own actor's action (plus the exploration's Gaussian noise) instead of the rule's. The
    /// action stored is the rule's in every case, so the actor learns what the rule would do in the states
    /// its own actions lead to. The stored actions are then not the ones taken, so the critic does not learn
    /// (train it afterwards on the actor's own transitions with `actor_delay`). 0 (the default): the rule
    /// always acts, as without this key. In `[0, 1]`; above 0 it needs `actor = "clone"` and no
    /// `store_applied` entry.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub student: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

/// The actor's objective in an `imitate` run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ImitateActor {
    /// Behaviour cloning: fit the rule's actions ([`super::maddpg::Learner::update_imitation`]).
    #[default]
    Clone,
    /// Maximise the critic's `Q(o, pi(o))`, plus a `bc` entry's weight times the squared distance to the
    /// rule's actions ([`super::maddpg::Learner::update`]): TD3+BC on the rule's transitions. The data keep
    /// coming from the rule, so the actor can improve on it where the critic says so without its own drift
    /// feeding back into what it learns from.
    Q,
}

/// `kind = "init"`: a learning team's networks start from a trained model's instead of at random, for
/// fine-tuning: actor, critic and both targets are copied; the optimiser moments, the replay buffer and
/// the counters start fresh. The model must fit the world's layouts and the config's network shapes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Init {
    /// The learning team.
    pub team: String,
    /// The model directory, relative to the config.
    pub model: PathBuf,
}

impl Extension {
    /// The entry's `kind` as the file writes it.
    pub fn kind(&self) -> &'static str {
        match self {
            Extension::NStep(_) => "n_step",
            Extension::ActorDelay(_) => "actor_delay",
            Extension::StoreApplied(_) => "store_applied",
            Extension::Bc(_) => "bc",
            Extension::Imitate(_) => "imitate",
            Extension::Init(_) => "init",
        }
    }
}

/// Where entry `i` of kind `kind` stands, as errors name it: `learn.extension[i] (kind)`.
pub fn entry_name(i: usize, kind: &str) -> String {
    format!("learn.extension[{i}] ({kind})")
}

impl LearnConfig {
    /// Steps of the critic's target (an `n_step` entry; 1 without one).
    pub fn n_step(&self) -> usize {
        self.extension
            .iter()
            .find_map(|e| match e {
                Extension::NStep(n) => Some(n.steps),
                _ => None,
            })
            .unwrap_or(1)
    }

    /// Critic-only updates at the start (an `actor_delay` entry; 0 without one).
    pub fn actor_delay(&self) -> u64 {
        self.extension
            .iter()
            .find_map(|e| match e {
                Extension::ActorDelay(d) => Some(d.updates),
                _ => None,
            })
            .unwrap_or(0)
    }

    /// Whether the applied actions are stored (a `store_applied` entry).
    pub fn store_applied(&self) -> bool {
        self.extension
            .iter()
            .any(|e| matches!(e, Extension::StoreApplied(_)))
    }

    /// The behaviour-cloning weight of the actor loss (a `bc` entry; 0 without one).
    pub fn bc_weight(&self) -> f64 {
        self.extension
            .iter()
            .find_map(|e| match e {
                Extension::Bc(b) => Some(b.weight),
                _ => None,
            })
            .unwrap_or(0.0)
    }

    /// The `imitate` entry with its index, if any.
    pub fn imitate(&self) -> Option<(usize, &Imitate)> {
        self.extension
            .iter()
            .enumerate()
            .find_map(|(i, e)| match e {
                Extension::Imitate(im) => Some((i, im)),
                _ => None,
            })
    }

    /// The `init` entries with their indices, in the order of the file.
    pub fn inits(&self) -> impl Iterator<Item = (usize, &Init)> {
        self.extension
            .iter()
            .enumerate()
            .filter_map(|(i, e)| match e {
                Extension::Init(init) => Some((i, init)),
                _ => None,
            })
    }

    /// The checks of the entries alone (the world's teams are checked by [`super::Trainer::new`]): the
    /// ranges of their values, one entry per kind (per team for `init`), and the combinations no run can
    /// learn from.
    pub(super) fn check_extensions(&self, path: &Path) -> Result<()> {
        for (i, e) in self.extension.iter().enumerate() {
            let at = entry_name(i, e.kind());
            let duplicate = self.extension[..i].iter().position(|f| match (e, f) {
                (Extension::Init(a), Extension::Init(b)) => a.team == b.team,
                (Extension::Init(_), _) => false,
                _ => e.kind() == f.kind(),
            });
            if let Some(j) = duplicate {
                let key = if matches!(e, Extension::Init(_)) {
                    "team"
                } else {
                    "kind"
                };
                return Err(Error::input(
                    path,
                    at,
                    key,
                    format!(
                        "repeats {}: write each option once",
                        entry_name(j, e.kind())
                    ),
                ));
            }
            let (key, v, range) = match e {
                Extension::NStep(n) => ("steps", n.steps as f64, Range::within(1.0, 10_000.0)),
                Extension::Bc(b) => ("weight", b.weight, Range::at_least(0.0)),
                Extension::Imitate(im) => ("student", im.student, Range::within(0.0, 1.0)),
                Extension::ActorDelay(_) | Extension::StoreApplied(_) | Extension::Init(_) => {
                    continue
                }
            };
            range
                .check(v)
                .map_err(|m| Error::input(path, &at, key, m))?;
        }
        let Some((i, im)) = self.imitate().filter(|(_, im)| im.student > 0.0) else {
            return Ok(());
        };
        let at = entry_name(i, "imitate");
        if im.actor != ImitateActor::Clone {
            return Err(Error::input(
                path,
                at,
                "student",
                format!(
                    "is {} but actor = \"q\": the stored actions are the rule's, not the ones taken, \
                     which only behaviour cloning (actor = \"clone\") can learn from",
                    im.student
                ),
            ));
        }
        if let Some(j) = self
            .extension
            .iter()
            .position(|e| matches!(e, Extension::StoreApplied(_)))
        {
            return Err(Error::input(
                path,
                at,
                "student",
                format!(
                    "is {} with {}: the stored actions are the rule's labels, not the applied \
                     actions",
                    im.student,
                    entry_name(j, "store_applied")
                ),
            ));
        }
        Ok(())
    }
}
