//! The study file ([`AblationConfig`], TOML) and its checks against the base training config and the
//! test world ([`Study::load`]).

use crate::error::{Error, Result};
use crate::task::Env;
use crate::train::TrainConfig;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The metrics compared by default: polarisation, nearest-prey distance, dispersion.
pub const DEFAULT_METRICS: [&str; 3] = ["polarisation", "nearest_prey_distance", "dispersion"];

/// An ablation study (the `--config` file of `swarmlens study ablation`). Paths are relative to the file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AblationConfig {
    /// The training config every variant starts from (e.g. only the prey learn, the predators frozen).
    pub base: PathBuf,
    /// The world of the test episodes (default: the base config's world).
    #[serde(default)]
    pub world: Option<PathBuf>,
    /// Training seeds: every variant is trained once per seed (at least 3, so that training luck is not
    /// read as a mask effect).
    pub train_seeds: Vec<u64>,
    /// Test episodes per model (the paper: 20 random seeds).
    #[serde(default = "default_test_episodes")]
    pub test_episodes: u64,
    /// Seed of the first test episode (episode `k` uses `test_seed + k`, as `swarmlens eval`).
    #[serde(default = "default_test_seed")]
    pub test_seed: u64,
    /// Steps per test episode (default: the task's episode length).
    #[serde(default)]
    pub test_steps: Option<u64>,
    /// Training episodes, replacing the base config's (for short trial runs).
    #[serde(default)]
    pub episodes: Option<u64>,
    /// Training runs at once (default: the cores divided by the base config's threads, at least 1).
    #[serde(default)]
    pub parallel: Option<usize>,
    /// The task metrics compared (default: [`DEFAULT_METRICS`]).
    #[serde(default = "default_metrics")]
    pub metrics: Vec<String>,
    /// Choose every run's model among its snapshots on validation seeds (absent: the final model).
    #[serde(default)]
    pub select: Option<Select>,
    /// The variants trained.
    #[serde(default, rename = "variant")]
    pub variants: Vec<Variant>,
    /// Models evaluated as they are (not trained).
    #[serde(default, rename = "reference")]
    pub references: Vec<Reference>,
}

fn default_test_episodes() -> u64 {
    20
}
fn default_test_seed() -> u64 {
    100_000
}
fn default_metrics() -> Vec<String> {
    DEFAULT_METRICS.iter().map(|s| s.to_string()).collect()
}

/// How every trained run's model is chosen: each snapshot the run wrote (`snapshot_every` in the base
/// config, `RUN/snapshots/epNNNNN/`) and its final model play `episodes` validation episodes from `seed`
/// (seeds that must not overlap the test seeds), and the one with the best `statistic` of `metric` is
/// tested; ties go to the earlier snapshot. The same rule for every variant, so that no variant is judged
/// by the luck of where its training happened to stop. The default scores the prey's own objective (the
/// catches per step, fewer is better), not one of the compared collective metrics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Select {
    /// The task metric scored (default `catches`).
    #[serde(default = "default_select_metric")]
    pub metric: String,
    /// `min` (default) or `max`: which end is best.
    #[serde(default)]
    pub goal: Goal,
    /// `mean_over_steps` (default) or `final`.
    #[serde(default)]
    pub statistic: Statistic,
    /// Validation episodes per candidate (default 10).
    #[serde(default = "default_select_episodes")]
    pub episodes: u64,
    /// Seed of the first validation episode (default 2000). Validation episodes have the test episodes'
    /// length (`test_steps`).
    #[serde(default = "default_select_seed")]
    pub seed: u64,
}

fn default_select_metric() -> String {
    "catches".into()
}
fn default_select_episodes() -> u64 {
    10
}
fn default_select_seed() -> u64 {
    2000
}

/// Which end of a score is best.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Goal {
    /// The smallest.
    #[default]
    Min,
    /// The largest.
    Max,
}

/// Which value of an episode is scored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Statistic {
    /// The mean over the steps after the start.
    #[default]
    MeanOverSteps,
    /// The value at the final step.
    Final,
}

/// A variant: the base config with observation slots masked (zeroed in training and evaluation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    /// A name (letters, digits, `_`, `-`): its runs go to `DIR/runs/NAME/`.
    pub name: String,
    /// Masked slots per team, by layout pattern (slot names with `*` wildcards, or group names); replaces
    /// the base config's `mask`. Empty: the full observation.
    #[serde(default)]
    pub mask: BTreeMap<String, Vec<String>>,
}

/// A model evaluated as it is, optionally with action channels fixed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Reference {
    /// A name.
    pub name: String,
    /// The model directory.
    pub model: PathBuf,
    /// Action channels fixed per team (`fix = { prey = { a_F = 1.0 } }`: the prey's thrust at its
    /// maximum, whatever the policy outputs).
    #[serde(default)]
    pub fix: BTreeMap<String, BTreeMap<String, f32>>,
}

/// `p` relative to `base` unless absolute.
pub(crate) fn resolve(base: &Path, p: &Path) -> PathBuf {
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    }
}

/// An absolute form of `p` (relative to the current directory), without requiring it to exist.
fn absolute(p: &Path) -> Result<PathBuf> {
    std::path::absolute(p).map_err(|e| Error::io(p, e))
}

/// A study loaded and checked: the config, its file, the base training config and the test world.
pub struct Study {
    /// The config.
    pub cfg: AblationConfig,
    /// Where it was read from.
    pub path: PathBuf,
    /// The base training config (its paths absolute).
    pub base: TrainConfig,
    /// The test world file (absolute).
    pub world: PathBuf,
}

impl Study {
    /// Load `path` and check it: the base config, the names, the masks against the world's layouts, the
    /// references' models and fixed channels, the metrics. Errors name the file and the field.
    pub fn load(path: &Path) -> Result<Self> {
        let text = crate::io::read_text(path)?;
        let cfg: AblationConfig =
            toml::from_str(&text).map_err(|e| crate::io::toml_error(path, &text, &e))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let bad = |field: &str, msg: String| Error::input(path, "ablation", field, msg);
        let base_path = resolve(dir, &cfg.base);
        let mut base = TrainConfig::load(&base_path)?;
        let base_dir = base_path.parent().unwrap_or(Path::new("."));
        base.world = absolute(&resolve(base_dir, &base.world))?;
        for (t, d) in base.frozen.iter_mut() {
            *d = absolute(&resolve(base_dir, d))?;
            if !d.join("model.json").exists() {
                return Err(Error::input(
                    &base_path,
                    "train",
                    format!("frozen.{t}"),
                    format!("{} has no model.json", d.display()),
                ));
            }
        }
        let world = match &cfg.world {
            Some(w) => absolute(&resolve(dir, w))?,
            None => base.world.clone(),
        };
        if cfg.train_seeds.is_empty() {
            return Err(bad("train_seeds", "no training seeds".into()));
        }
        let mut seeds = cfg.train_seeds.clone();
        seeds.sort_unstable();
        seeds.dedup();
        if seeds.len() != cfg.train_seeds.len() {
            return Err(bad("train_seeds", "a seed is listed twice".into()));
        }
        if cfg.test_episodes == 0 {
            return Err(bad("test_episodes", "must be > 0".into()));
        }
        if cfg.parallel == Some(0) {
            return Err(bad("parallel", "must be > 0".into()));
        }
        if cfg.episodes == Some(0) {
            return Err(bad("episodes", "must be > 0".into()));
        }
        if cfg.variants.is_empty() && cfg.references.is_empty() {
            return Err(bad("variant", "no variants and no references".into()));
        }
        let mut names = std::collections::BTreeSet::new();
        for n in cfg
            .variants
            .iter()
            .map(|v| &v.name)
            .chain(cfg.references.iter().map(|r| &r.name))
        {
            if n.is_empty()
                || !n
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
            {
                return Err(bad(
                    "name",
                    format!("{n:?}: names are letters, digits, '_' and '-'"),
                ));
            }
            if !names.insert(n.clone()) {
                return Err(bad("name", format!("{n:?} is used twice")));
            }
        }
        // masks, fixed channels and metrics against the test world's layouts
        let w = crate::world::World::load(&world)?;
        let env = Env::new(&w, w.spec.seed)?;
        let metric_names = env.task().metric_names();
        for m in &cfg.metrics {
            if !metric_names.contains(&m.as_str()) {
                return Err(bad(
                    "metrics",
                    format!(
                        "unknown metric {m:?} (the task's: {})",
                        metric_names.join(", ")
                    ),
                ));
            }
        }
        if let Some(sel) = &cfg.select {
            if !metric_names.contains(&sel.metric.as_str()) {
                return Err(bad(
                    "select.metric",
                    format!(
                        "unknown metric {:?} (the task's: {})",
                        sel.metric,
                        metric_names.join(", ")
                    ),
                ));
            }
            if sel.episodes == 0 {
                return Err(bad("select.episodes", "must be > 0".into()));
            }
            let (a, b) = (sel.seed, sel.seed.saturating_add(sel.episodes));
            let (c, d) = (
                cfg.test_seed,
                cfg.test_seed.saturating_add(cfg.test_episodes),
            );
            if a < d && c < b {
                return Err(bad(
                    "select.seed",
                    format!(
                        "validation seeds {a}..{b} overlap the test seeds {c}..{d}: a model would be chosen on the episodes it is tested on"
                    ),
                ));
            }
            if base.snapshot_every == 0 && !cfg.variants.is_empty() {
                return Err(Error::input(
                    &base_path,
                    "train",
                    "snapshot_every",
                    format!(
                        "{} chooses among snapshots (select), but the base config writes none: set snapshot_every",
                        path.display()
                    ),
                ));
            }
        }
        let team = |t: &str, field: &str| {
            w.team_index(t).ok_or_else(|| {
                bad(
                    field,
                    format!("unknown team {t:?} (teams: {})", w.teams.join(", ")),
                )
            })
        };
        for v in &cfg.variants {
            for (t, pats) in &v.mask {
                let field = format!("variant {}: mask.{t}", v.name);
                let ti = team(t, &field)?;
                for p in pats {
                    env.obs_layout(ti).select(p).map_err(|_| {
                        bad(
                            &field,
                            format!("{p:?} matches no slot or group of the {t} observation"),
                        )
                    })?;
                }
            }
        }
        for r in &cfg.references {
            let m = resolve(dir, &r.model);
            if !m.join("model.json").exists() {
                return Err(bad(
                    &format!("reference {}: model", r.name),
                    format!("{} has no model.json", m.display()),
                ));
            }
            for (t, chans) in &r.fix {
                let field = format!("reference {}: fix.{t}", r.name);
                let ti = team(t, &field)?;
                for (c, v) in chans {
                    env.action_layout(ti)
                        .index(c)
                        .map_err(|e| bad(&field, e.to_string()))?;
                    if !v.is_finite() {
                        return Err(bad(&field, format!("{c} = {v} is not finite")));
                    }
                }
            }
        }
        Ok(Study {
            cfg,
            path: path.to_path_buf(),
            base,
            world,
        })
    }

    /// The training config of `variant` with `seed`.
    pub fn train_config(&self, variant: &Variant, seed: u64) -> TrainConfig {
        let mut c = self.base.clone();
        c.seed = seed;
        c.mask = variant.mask.clone();
        if let Some(e) = self.cfg.episodes {
            c.episodes = e;
        }
        c
    }

    /// Training runs at once.
    pub fn parallel(&self) -> usize {
        self.cfg.parallel.unwrap_or_else(|| {
            let cores = std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1);
            (cores / self.base.threads.max(1)).max(1)
        })
    }
}
