//! The training config (`models/NAME/train.toml`): the run's size, the networks (`[net]`), the paper's
//! MADDPG hyper-parameters (`[learn]`), the exploration (`[explore]`), and the checks that refuse values no
//! run can use. The experimental learning options are entries of `[[learn.extension]]`
//! ([`super::extension`]); with none the config is the paper's MADDPG.

use super::extension::Extension;
use crate::error::{Error, Result};
use crate::io::read_text;
use crate::policy::Activation;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Network shapes of a team.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NetConfig {
    /// Hidden layer widths (actor and critic).
    pub hidden: Vec<usize>,
    /// Hidden activation.
    pub activation: Activation,
}

/// Learning hyper-parameters of one team (`[learn]`): the reference MADDPG's, plus the experimental
/// options as a list of entries.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LearnConfig {
    /// Actor learning rate.
    pub lr_actor: f64,
    /// Critic learning rate.
    pub lr_critic: f64,
    /// Discount.
    pub gamma: f64,
    /// Soft-update rate of the target networks.
    pub tau: f64,
    /// Global gradient-norm bound.
    pub grad_clip: f64,
    /// Adam weight decay (L2).
    #[serde(default)]
    pub weight_decay: f64,
    /// Penalty on the squared actor output in the actor loss (the reference MADDPG's 1e-3).
    #[serde(default)]
    pub action_reg: f64,
    /// The experimental options, `[[learn.extension]]` tables in the file (none: the paper's MADDPG).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub extension: Vec<Extension>,
}

/// Exploration schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExploreConfig {
    /// Standard deviation of the Gaussian action noise.
    pub noise: f64,
    /// Probability of a uniformly random action at the first episode.
    pub random_start: f64,
    /// ... at and after episode `decay_episodes`.
    pub random_end: f64,
    /// Episodes of the linear decay.
    pub decay_episodes: u64,
}

/// How the trained model is meant to be run (`[deploy]`), written into its card
/// ([`crate::policy::deploy`]): world paths are relative to the config file, and the named worlds are
/// copied with their shapes and robots into every model directory the run writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeployConfig {
    /// What the model is for, one sentence.
    #[serde(default)]
    pub purpose: Option<String>,
    /// The default world (default: the first of `worlds`).
    #[serde(default)]
    pub world: Option<PathBuf>,
    /// The worlds the model is meant for.
    #[serde(default)]
    pub worlds: Vec<PathBuf>,
    /// The action filters it is deployed under: entries of `[[dynamics.filter]]`
    /// (`filters = [{ kind = "shield", range = 1.01 }]`).
    #[serde(default)]
    pub filters: Vec<toml::Table>,
    /// Headline metrics for `swarmlens models`: `{ eval = "eval/FILE.json", metric = "coverage" }`, the
    /// evaluation file relative to the model directory.
    #[serde(default)]
    pub headline: Vec<HeadlineConfig>,
}

/// One headline metric of `[deploy]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeadlineConfig {
    /// The evaluation summary, relative to the model directory.
    pub eval: String,
    /// The metric (a key of its `final` or `derived` table).
    pub metric: String,
}

impl DeployConfig {
    /// The worlds to copy, the default first, resolved against the config file's directory `base`.
    pub fn world_files(&self, base: &Path) -> Vec<PathBuf> {
        let mut out: Vec<PathBuf> = self.world.iter().map(|w| base.join(w)).collect();
        for w in &self.worlds {
            let p = base.join(w);
            if !out.contains(&p) {
                out.push(p);
            }
        }
        out
    }

    /// Refuse a deploy table no model can use: a world that is not there or does not load under the
    /// filters, a filter without a kind, a headline without a file.
    fn check(&self, path: &Path) -> Result<()> {
        let base = path.parent().unwrap_or(Path::new("."));
        let bad = |key: String, msg: String| Error::input(path, "[deploy]", key, msg);
        for (i, f) in self.filters.iter().enumerate() {
            if !f.get("kind").is_some_and(|k| k.is_str()) {
                return Err(bad(
                    format!("filters[{i}].kind"),
                    "missing (a filter kind)".into(),
                ));
            }
        }
        if self.world.is_none() && self.worlds.is_empty() {
            return Err(bad("world".into(), "missing (give world or worlds)".into()));
        }
        let card = serde_json::json!({
            "task": "",
            "deploy": { "filters": self.filters },
        });
        let sets = crate::policy::deploy::DeployCard::from_card(&card, base)?.filter_sets()?;
        for w in self.world_files(base) {
            if !w.is_file() {
                return Err(bad(
                    "worlds".into(),
                    format!(
                        "{} is not a file (paths are relative to the config)",
                        w.display()
                    ),
                ));
            }
            crate::world::World::load_with(&w, &sets)?;
            crate::policy::deploy::copy_plan(&w)?;
        }
        Ok(())
    }
}

/// A training config (`models/NAME/train.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// World file, relative to the config.
    pub world: PathBuf,
    /// Overrides of the world file, `KEY=VALUE` as `--set` writes them (`task.episode_steps=200`;
    /// [`crate::world::World::load_with`]); none: the file as it is. `swarmlens sweep` writes its world
    /// settings here.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub world_set: Vec<String>,
    /// Master seed.
    pub seed: u64,
    /// Episodes.
    pub episodes: u64,
    /// Steps per episode (default: the task's).
    #[serde(default)]
    pub episode_steps: Option<u64>,
    /// Environments stepped together.
    pub n_envs: usize,
    /// Threads (environments and tensor kernels).
    pub threads: usize,
    /// Batch size of an update.
    pub batch_size: usize,
    /// Replay capacity in per-agent transitions (per team).
    pub buffer_size: usize,
    /// Transitions in a team's buffer before updates start.
    pub warmup: usize,
    /// Updates per team after each episode.
    pub updates_per_episode: usize,
    /// Checkpoint every this many episodes.
    pub checkpoint_every: u64,
    /// Networks.
    pub net: NetConfig,
    /// Learning hyper-parameters and extensions.
    pub learn: LearnConfig,
    /// Exploration.
    pub explore: ExploreConfig,
    /// Teams that learn (default: all).
    #[serde(default)]
    pub teams: Vec<String>,
    /// Observation slots masked (zeroed in training and evaluation) per team, by layout pattern.
    #[serde(default)]
    pub mask: BTreeMap<String, Vec<String>>,
    /// Teams that do not learn but act with a trained model's policy (team name -> model directory,
    /// relative to the config), deterministically (no exploration). A team neither learning nor frozen acts
    /// with a zero action.
    #[serde(default)]
    pub frozen: BTreeMap<String, PathBuf>,
    /// Also write the model directory every this many episodes into `DIR/snapshots/epNNNNN/` (for choosing
    /// a snapshot on validation seeds afterwards); 0 or absent: none.
    #[serde(default)]
    pub snapshot_every: u64,
    /// How the trained model is meant to be run (`[deploy]`; absent: the card names the training world).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub deploy: Option<DeployConfig>,
    /// Domain randomisation: `[[randomise]]` entries (`key = "mass"`, `range = [0.8, 1.2]`), each key
    /// drawn afresh at every episode of every environment from the episode's seed
    /// ([`crate::dynamics::perturb`]); none: the training world as it is.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub randomise: Vec<crate::dynamics::perturb::PerturbRange>,
}

impl TrainConfig {
    /// Load a config file. A file that still spells an extension the old way (`[learn] n_step`,
    /// `actor_delay`, `store_applied`, `bc_weight`, `[imitate]`, `init`) is refused with an error that
    /// names the new form to write ([`super::migrate_train_config`] rewrites it).
    pub fn load(path: &Path) -> Result<Self> {
        let text = read_text(path)?;
        super::migrate::refuse_old_keys(path, &text)?;
        let cfg: Self =
            toml::from_str(&text).map_err(|e| crate::io::toml_error(path, &text, &e))?;
        cfg.check(path)?;
        Ok(cfg)
    }

    /// Refuse values no run can use (NaN, negative rates, a discount above 1, an empty layer, an
    /// inconsistent extension); an error names `path`, the table or entry and the key.
    pub(crate) fn check(&self, path: &Path) -> Result<()> {
        let bad = |table: &str, field: &str, msg: String| Error::input(path, table, field, msg);
        if self.episodes == 0 {
            return Err(bad("train", "episodes", "must be > 0".into()));
        }
        if self.episode_steps == Some(0) {
            return Err(bad("train", "episode_steps", "must be > 0".into()));
        }
        if self.buffer_size == 0 {
            return Err(bad("train", "buffer_size", "must be > 0".into()));
        }
        if self.net.hidden.contains(&0) {
            return Err(bad(
                "[net]",
                "hidden",
                format!("layer widths must be > 0, got {:?}", self.net.hidden),
            ));
        }
        let (l, x) = (&self.learn, &self.explore);
        let ranges = [
            ("[learn]", "lr_actor", l.lr_actor, Range::at_least(0.0)),
            ("[learn]", "lr_critic", l.lr_critic, Range::at_least(0.0)),
            ("[learn]", "gamma", l.gamma, Range::within(0.0, 1.0)),
            ("[learn]", "tau", l.tau, Range::within(0.0, 1.0)),
            ("[learn]", "grad_clip", l.grad_clip, Range::above(0.0)),
            (
                "[learn]",
                "weight_decay",
                l.weight_decay,
                Range::at_least(0.0),
            ),
            ("[learn]", "action_reg", l.action_reg, Range::at_least(0.0)),
            ("[explore]", "noise", x.noise, Range::at_least(0.0)),
            (
                "[explore]",
                "random_start",
                x.random_start,
                Range::within(0.0, 1.0),
            ),
            (
                "[explore]",
                "random_end",
                x.random_end,
                Range::within(0.0, 1.0),
            ),
        ];
        for (table, key, v, range) in ranges {
            range.check(v).map_err(|m| bad(table, key, m))?;
        }
        if let Some(d) = &self.deploy {
            d.check(path)?;
        }
        for (i, r) in self.randomise.iter().enumerate() {
            let at = format!("randomise[{i}] ({})", r.key.name());
            r.check().map_err(|m| bad(&at, "range", m))?;
            if self.randomise[..i].iter().any(|q| q.key == r.key) {
                return Err(bad(&at, "key", "a second entry for the same key".into()));
            }
        }
        self.learn.check_extensions(path)
    }
}

/// The values a number may take: at least `lo` (or above it, when `open`), at most `hi`.
#[derive(Debug, Clone, Copy)]
pub(super) struct Range {
    lo: f64,
    hi: f64,
    open: bool,
}

impl Range {
    /// `[lo, inf)`.
    pub(super) fn at_least(lo: f64) -> Self {
        Range {
            lo,
            hi: f64::MAX,
            open: false,
        }
    }

    /// `(lo, inf)`.
    pub(super) fn above(lo: f64) -> Self {
        Range {
            lo,
            hi: f64::MAX,
            open: true,
        }
    }

    /// `[lo, hi]`.
    pub(super) fn within(lo: f64, hi: f64) -> Self {
        Range {
            lo,
            hi,
            open: false,
        }
    }

    /// `Err` with the message "must be finite and ..., got v" unless `v` lies in the range.
    pub(super) fn check(self, v: f64) -> std::result::Result<(), String> {
        let Range { lo, hi, open } = self;
        if v.is_finite() && v <= hi && (v > lo || (v == lo && !open)) {
            return Ok(());
        }
        let range = match (open, hi == f64::MAX) {
            (true, true) => format!("> {lo}"),
            (false, true) => format!(">= {lo}"),
            (true, false) => format!("in ({lo}, {hi}]"),
            (false, false) => format!("in [{lo}, {hi}]"),
        };
        Err(format!("must be finite and {range}, got {v}"))
    }
}
