//! Causal ablations (paper section V-A, Fig. 3c-d): retrain a team with observation features masked, test
//! every retrained model and the unablated ones on the same random seeds, and compare the collective
//! metrics with 95% intervals.
//!
//! `swarmlens explain ablation --config FILE --out DIR` reads an [`AblationConfig`] (TOML), writes one
//! training config per variant and training seed (the base config with that seed and that mask; paths made
//! absolute) to `DIR/runs/VARIANT/seedS/train.toml`, trains the runs whose model does not exist yet (a run
//! with a checkpoint but no model is resumed), as child processes, [`AblationConfig::parallel`] at a
//! time; with a [`Select`] rule it chooses each run's model among the snapshots the run wrote, on
//! validation seeds ([`select`], `RUN/selection.json`); then it evaluates every trained model and every [`Reference`] (a model as it is, optionally with
//! action channels fixed, e.g. the prey's `a_F` at its maximum) on the test seeds with the evaluation code
//! of `swarmlens eval` ([`crate::cli::eval::run_episodes_with`]). It writes
//!
//! - `DIR/ablation.json`: every condition's metrics (the value at the final step and the mean over the
//!   steps, each a mean with its 95% t-interval over the test episodes), per training seed and over the
//!   training seeds (the interval of the per-seed means), and pooled over all test episodes;
//! - `DIR/ablation.csv`: the same intervals, one line each; `DIR/episodes.csv`: every test episode's values;
//! - `DIR/ablation_METRIC.png`: bars with 95% intervals per condition and training seed (Fig. 3c-d);
//!   `DIR/ablation_METRIC_over_time.png`: the metric over the episode, mean and 95% band over all test
//!   episodes of each condition;
//! - `DIR/selection.png`: with a [`Select`] rule, every run's validation score per snapshot.

use crate::control::Controller;
use crate::error::{Error, Result};
use crate::stats::mean_ci;
use crate::task::Env;
use crate::train::TrainConfig;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The metrics compared by default: polarisation, nearest-prey distance, dispersion.
pub const DEFAULT_METRICS: [&str; 3] = ["polarisation", "nearest_prey_distance", "dispersion"];

/// An ablation study (the `--config` file of `swarmlens explain ablation`). Paths are relative to the file.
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

/// A controller with some action channels overwritten by constants.
pub struct FixedChannels {
    inner: Box<dyn Controller>,
    channels: usize,
    fixed: Vec<(usize, f32)>,
}

impl FixedChannels {
    /// `inner`'s actions, with channel `c` set to `v` for every `(c, v)` in `fixed`, for a team with
    /// `channels` action channels per member.
    pub fn new(inner: Box<dyn Controller>, channels: usize, fixed: Vec<(usize, f32)>) -> Self {
        FixedChannels {
            inner,
            channels: channels.max(1),
            fixed,
        }
    }
}

impl Controller for FixedChannels {
    fn act(&mut self, env: &mut Env, team: usize, out: &mut [f32]) -> Result<()> {
        self.inner.act(env, team, out)?;
        for row in out.chunks_mut(self.channels) {
            for &(c, v) in &self.fixed {
                row[c] = v;
            }
        }
        Ok(())
    }
}

/// `p` relative to `base` unless absolute.
fn resolve(base: &Path, p: &Path) -> PathBuf {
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

/// One training run of the study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Run {
    /// The variant.
    pub variant: String,
    /// The training seed.
    pub seed: u64,
    /// `DIR/runs/VARIANT/seedS`.
    pub dir: PathBuf,
    /// `existing` (its model was there), `trained` or `resumed`.
    pub status: String,
    /// Wall-clock seconds of the training done now.
    pub seconds: f64,
}

/// Write every run's config and train those without a model with `exe train` (the swarmlens binary),
/// `parallel` at a time; returns the runs.
pub fn train_all(study: &Study, out: &Path, exe: &Path) -> Result<Vec<Run>> {
    let mut runs = Vec::new();
    let mut todo = Vec::new();
    for v in &study.cfg.variants {
        for &seed in &study.cfg.train_seeds {
            let dir = out.join("runs").join(&v.name).join(format!("seed{seed}"));
            crate::io::create_dir(&dir)?;
            let cfg = study.train_config(v, seed);
            let text = format!(
                "# written by `swarmlens explain ablation --config {}`: variant {}, training seed {seed}\n{}",
                study.path.display(),
                v.name,
                toml::to_string(&cfg).map_err(|e| Error::Invalid(e.to_string()))?
            );
            let path = dir.join("train.toml");
            let has_model = dir.join("model").join("model.json").exists();
            if let Ok(old) = std::fs::read_to_string(&path) {
                // a run's config written before the training extensions were a list, in today's spelling
                let old = crate::train::migrate_train_config(&path, &old)?.unwrap_or(old);
                if body(&old) != body(&text) && (has_model || dir.join("checkpoint").exists()) {
                    return Err(Error::input(
                        &path,
                        "ablation",
                        "train.toml",
                        format!(
                            "this run was made from another config than {} now asks for (variant {}, seed {seed}); remove {} or use another --out",
                            study.path.display(),
                            v.name,
                            dir.display()
                        ),
                    ));
                }
            }
            crate::io::write_atomic(&path, text.as_bytes())?;
            let run = Run {
                variant: v.name.clone(),
                seed,
                dir: dir.clone(),
                status: "existing".into(),
                seconds: 0.0,
            };
            if !has_model {
                todo.push(runs.len());
            }
            runs.push(run);
        }
    }
    // `parallel` workers take the next run as soon as theirs ends
    let parallel = study.parallel().min(todo.len()).max(1);
    let next = std::sync::atomic::AtomicUsize::new(0);
    let results: Vec<Vec<(usize, Trained)>> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..parallel)
            .map(|_| {
                s.spawn(|| {
                    let mut done = Vec::new();
                    loop {
                        let k = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                        let Some(&i) = todo.get(k) else { break };
                        let r = train_one(exe, &runs[i].dir);
                        let failed = r.is_err();
                        done.push((i, r));
                        if failed {
                            break;
                        }
                    }
                    done
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join().unwrap_or_else(|_| {
                    vec![(
                        usize::MAX,
                        Err(Error::Invalid("training thread panicked".into())),
                    )]
                })
            })
            .collect()
    });
    for (i, r) in results.into_iter().flatten() {
        let (status, seconds) = r?;
        runs[i].status = status;
        runs[i].seconds = seconds;
    }
    Ok(runs)
}

/// A training run's outcome: its status (`trained` or `resumed`) and wall-clock seconds.
type Trained = Result<(String, f64)>;

/// A config's text without its comment lines.
fn body(text: &str) -> String {
    text.lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .collect::<Vec<_>>()
        .join("\n")
}

/// Train (or resume) the run in `dir`; its output goes to `dir/train.log`.
fn train_one(exe: &Path, dir: &Path) -> Result<(String, f64)> {
    let resume = dir.join("checkpoint").join("counters.json").exists();
    let log_path = dir.join("train.log");
    let log = std::fs::File::create(&log_path).map_err(|e| Error::io(&log_path, e))?;
    let err = log.try_clone().map_err(|e| Error::io(&log_path, e))?;
    let mut cmd = std::process::Command::new(exe);
    cmd.arg("train")
        .arg("--config")
        .arg(dir.join("train.toml"))
        .arg("--out")
        .arg(dir)
        .stdout(log)
        .stderr(err);
    if resume {
        cmd.arg("--resume");
    }
    let start = std::time::Instant::now();
    let status = cmd.status().map_err(|e| Error::io(exe, e))?;
    if !status.success() {
        let tail: String = std::fs::read_to_string(&log_path)
            .unwrap_or_default()
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("")
            .to_string();
        return Err(Error::Invalid(format!(
            "training {} failed ({status}): {tail} (log: {})",
            dir.display(),
            log_path.display()
        )));
    }
    let status = if resume { "resumed" } else { "trained" };
    Ok((status.into(), start.elapsed().as_secs_f64()))
}

/// The test episodes of one model: per episode and metric, the value at the final step and the mean
/// over the steps after the start; the curves of the metrics over the steps.
pub struct Episodes {
    /// `[episode][metric]`.
    pub final_values: Vec<Vec<f64>>,
    /// `[episode][metric]`.
    pub mean_values: Vec<Vec<f64>>,
    /// `[episode][step][metric]`, step 0 being the start.
    pub curves: Vec<Vec<Vec<f64>>>,
}

/// Run the test episodes of `model` (every team with its policy; `fix`'s channels overwritten), scoring
/// the study's metrics.
pub fn evaluate(study: &Study, model: &Path, fix: &Fixed) -> Result<Episodes> {
    evaluate_on(
        study,
        model,
        fix,
        (study.cfg.test_seed, study.cfg.test_episodes),
        &study.cfg.metrics,
    )
}

/// Run `episodes.1` episodes of `model` from seed `episodes.0` in the study's test world (every team with
/// its policy; `fix`'s channels overwritten), scoring `metrics`.
pub fn evaluate_on(
    study: &Study,
    model: &Path,
    fix: &Fixed,
    episodes: (u64, u64),
    metrics: &[String],
) -> Result<Episodes> {
    let args = crate::cli::eval::EvalArgs {
        model: Some(model.to_path_buf()),
        world: study.world.clone(),
        set: Vec::new(),
        episodes: episodes.1,
        seed: episodes.0,
        steps: study.cfg.test_steps,
        controller: "policy".into(),
        controller_config: None,
        without_team: None,
        out: PathBuf::new(),
    };
    let (names, curves, _) = crate::cli::eval::run_episodes_with(&args, |env, ctls| {
        let mut out = Vec::with_capacity(ctls.len());
        for (t, c) in ctls.into_iter().enumerate() {
            match fix.get(&env.team_names()[t]) {
                Some(chans) if !chans.is_empty() => {
                    let layout = env.action_layout(t);
                    let fixed = chans
                        .iter()
                        .map(|(c, &v)| Ok((layout.index(c)?, v)))
                        .collect::<Result<Vec<_>>>()?;
                    out.push(
                        Box::new(FixedChannels::new(c, layout.len(), fixed)) as Box<dyn Controller>
                    );
                }
                _ => out.push(c),
            }
        }
        Ok(out)
    })?;
    let idx: Vec<usize> = metrics
        .iter()
        .map(|m| {
            names
                .iter()
                .position(|n| n == m)
                .ok_or_else(|| Error::Invalid(format!("the task has no metric {m:?}")))
        })
        .collect::<Result<_>>()?;
    let pick = |row: &[f64]| idx.iter().map(|&i| row[i]).collect::<Vec<f64>>();
    let final_values = curves.iter().map(|e| pick(&e[e.len() - 1])).collect();
    let mean_values = curves
        .iter()
        .map(|e| {
            // the steps after the start (the start alone for an episode of 0 steps)
            let rows: Vec<Vec<f64>> = e[1.min(e.len() - 1)..].iter().map(|r| pick(r)).collect();
            let n = rows.len().max(1) as f64;
            (0..idx.len())
                .map(|m| rows.iter().map(|r| r[m]).sum::<f64>() / n)
                .collect()
        })
        .collect();
    let curves = curves
        .iter()
        .map(|e| e.iter().map(|r| pick(r)).collect())
        .collect();
    Ok(Episodes {
        final_values,
        mean_values,
        curves,
    })
}

/// A snapshot (or the final model) of a run, scored on the validation episodes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Candidate {
    /// Its model directory.
    pub model: PathBuf,
    /// The training episode of a snapshot; `None` for the final model.
    pub episode: Option<u64>,
    /// The [`Select`] statistic's mean over the validation episodes (NaN counts as the worst).
    pub score: f64,
}

/// How one run's model was chosen (`RUN/selection.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Selection {
    /// The rule.
    pub rule: Select,
    /// Every candidate in training order, the final model last.
    pub candidates: Vec<Candidate>,
    /// The index of the chosen one.
    pub chosen: usize,
}

impl Selection {
    /// The chosen candidate.
    pub fn model(&self) -> &Candidate {
        &self.candidates[self.chosen]
    }
}

/// The candidates of the run in `dir`: `dir/snapshots/epNNNNN/` in episode order, then `dir/model` when no
/// snapshot holds its episode.
fn candidates(dir: &Path) -> Result<Vec<(PathBuf, Option<u64>)>> {
    let mut out = Vec::new();
    let snaps = dir.join("snapshots");
    if snaps.is_dir() {
        for e in std::fs::read_dir(&snaps).map_err(|e| Error::io(&snaps, e))? {
            let e = e.map_err(|e| Error::io(&snaps, e))?;
            let name = e.file_name().to_string_lossy().to_string();
            if let Some(ep) = name.strip_prefix("ep").and_then(|n| n.parse::<u64>().ok()) {
                if e.path().join("model.json").exists() {
                    out.push((e.path(), Some(ep)));
                }
            }
        }
    }
    out.sort_by_key(|c| c.1);
    // the final model, unless the last snapshot already is it (a run whose length is a multiple of
    // `snapshot_every` writes its last network twice)
    let model = dir.join("model");
    let card = model.join("model.json");
    let last = crate::io::read_text(&card)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["counters"]["episode"].as_u64());
    if last.is_none() || out.last().and_then(|c| c.1) != last {
        out.push((model, None));
    }
    Ok(out)
}

/// Choose the model of the trained run in `dir` by `rule` on the validation episodes; reuses
/// `dir/selection.json` when it holds the same rule and candidates, else writes it.
pub fn select(study: &Study, rule: &Select, dir: &Path) -> Result<Selection> {
    let cands = candidates(dir)?;
    let path = dir.join("selection.json");
    if let Ok(text) = std::fs::read_to_string(&path) {
        if let Ok(old) = serde_json::from_str::<Selection>(&text) {
            let same = old.rule == *rule
                && old.candidates.len() == cands.len()
                && old
                    .candidates
                    .iter()
                    .zip(&cands)
                    .all(|(a, b)| a.model == b.0 && a.episode == b.1);
            if same {
                return Ok(old);
            }
        }
    }
    let metric = [rule.metric.clone()];
    let scored: Vec<Result<Candidate>> = cands
        .par_iter()
        .map(|(model, episode)| {
            let e = evaluate_on(
                study,
                model,
                &Fixed::new(),
                (rule.seed, rule.episodes),
                &metric,
            )?;
            let rows = match rule.statistic {
                Statistic::MeanOverSteps => &e.mean_values,
                Statistic::Final => &e.final_values,
            };
            let score = rows.iter().map(|r| r[0]).sum::<f64>() / rows.len().max(1) as f64;
            Ok(Candidate {
                model: model.clone(),
                episode: *episode,
                score,
            })
        })
        .collect();
    let candidates = scored.into_iter().collect::<Result<Vec<_>>>()?;
    let key = |c: &Candidate| match (c.score.is_finite(), rule.goal) {
        (false, _) => f64::INFINITY,
        (true, Goal::Min) => c.score,
        (true, Goal::Max) => -c.score,
    };
    let mut chosen = 0;
    for (i, c) in candidates.iter().enumerate() {
        if key(c) < key(&candidates[chosen]) {
            chosen = i;
        }
    }
    let sel = Selection {
        rule: rule.clone(),
        candidates,
        chosen,
    };
    crate::io::write_json(&path, &serde_json::json!(sel))?;
    Ok(sel)
}

/// A mean with its 95% t-interval and the number of values.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Interval {
    /// The mean.
    pub mean: f64,
    /// Lower end of the 95% interval.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Number of values.
    pub n: usize,
}

impl Interval {
    /// The interval of `values` ([`crate::stats::mean_ci`]).
    pub fn of(values: &[f64]) -> Self {
        let (mean, lo, hi) = mean_ci(values);
        Interval {
            mean,
            lo,
            hi,
            n: values.iter().filter(|v| v.is_finite()).count(),
        }
    }
}

/// `{metric: interval}` for the final values and the means over the steps of a set of episodes (or of
/// per-seed means).
fn intervals(
    metrics: &[String],
    final_values: &[Vec<f64>],
    mean_values: &[Vec<f64>],
) -> serde_json::Value {
    let table = |rows: &[Vec<f64>]| -> serde_json::Value {
        metrics
            .iter()
            .enumerate()
            .map(|(m, name)| {
                let v: Vec<f64> = rows.iter().map(|r| r[m]).collect();
                (name.clone(), serde_json::json!(Interval::of(&v)))
            })
            .collect::<serde_json::Map<_, _>>()
            .into()
    };
    serde_json::json!({"final": table(final_values), "mean_over_steps": table(mean_values)})
}

/// Column means of `[row][metric]`.
fn column_means(rows: &[Vec<f64>], m: usize) -> Vec<f64> {
    (0..m)
        .map(|j| rows.iter().map(|r| r[j]).sum::<f64>() / rows.len().max(1) as f64)
        .collect()
}

/// Action channels fixed per team: `team -> channel -> value`.
pub type Fixed = BTreeMap<String, BTreeMap<String, f32>>;

/// One model to evaluate: its condition's index, training seed (none for a reference), directory and fixed
/// channels.
type Job = (usize, Option<u64>, PathBuf, Fixed);

/// One evaluated condition: a variant's runs (one per training seed) or a reference.
struct Condition {
    name: String,
    kind: &'static str,
    /// `(training seed, model dir, episodes)`; the seed is `None` for a reference.
    models: Vec<(Option<u64>, PathBuf, Episodes)>,
    detail: serde_json::Value,
}

/// Run the whole study into `out` (training with `exe`, the swarmlens binary); returns the summary that
/// `ablation.json` holds.
pub fn run(config: &Path, out: &Path, exe: &Path) -> Result<serde_json::Value> {
    let study = Study::load(config)?;
    crate::io::create_dir(out)?;
    let start = std::time::Instant::now();
    let runs = train_all(&study, out, exe)?;
    let train_seconds = start.elapsed().as_secs_f64();
    let start = std::time::Instant::now();
    let selections: Vec<Option<Selection>> = match &study.cfg.select {
        Some(rule) => runs
            .iter()
            .map(|r| select(&study, rule, &r.dir).map(Some))
            .collect::<Result<_>>()?,
        None => vec![None; runs.len()],
    };
    let select_seconds = start.elapsed().as_secs_f64();
    let dir = config.parent().unwrap_or(Path::new("."));
    // every model to evaluate: (condition index, seed, model dir, fix)
    let mut jobs: Vec<Job> = Vec::new();
    let mut conditions: Vec<Condition> = Vec::new();
    for v in &study.cfg.variants {
        for (r, sel) in runs.iter().zip(&selections) {
            if r.variant != v.name {
                continue;
            }
            let model = match sel {
                Some(s) => s.model().model.clone(),
                None => r.dir.join("model"),
            };
            jobs.push((conditions.len(), Some(r.seed), model, BTreeMap::new()));
        }
        conditions.push(Condition {
            name: v.name.clone(),
            kind: "trained",
            models: Vec::new(),
            detail: serde_json::json!({"mask": v.mask}),
        });
    }
    for r in &study.cfg.references {
        jobs.push((
            conditions.len(),
            None,
            resolve(dir, &r.model),
            r.fix.clone(),
        ));
        conditions.push(Condition {
            name: r.name.clone(),
            kind: "reference",
            models: Vec::new(),
            detail: serde_json::json!({"model": r.model.display().to_string(), "fix": r.fix}),
        });
    }
    let start = std::time::Instant::now();
    let results: Vec<Result<Episodes>> = jobs
        .par_iter()
        .map(|(_, _, model, fix)| evaluate(&study, model, fix))
        .collect();
    let eval_seconds = start.elapsed().as_secs_f64();
    for ((c, seed, model, _), r) in jobs.into_iter().zip(results) {
        conditions[c].models.push((seed, model, r?));
    }
    let seconds = Seconds {
        train: train_seconds,
        select: select_seconds,
        eval: eval_seconds,
    };
    write_outputs(&study, out, &conditions, &runs, &selections, seconds)
}

/// Wall-clock seconds of the study's stages.
#[derive(Debug, Clone, Copy, Serialize)]
struct Seconds {
    train: f64,
    select: f64,
    eval: f64,
}

/// `episode N` for a snapshot, `the final model` else.
fn episode_label(c: &Candidate) -> String {
    match c.episode {
        Some(e) => format!("episode {e}"),
        None => "the final model".into(),
    }
}

/// Write `ablation.json`, `ablation.csv`, `episodes.csv` and the plots (and `selection.png`, each run's
/// validation scores, when models are chosen); returns the JSON.
fn write_outputs(
    study: &Study,
    out: &Path,
    conditions: &[Condition],
    runs: &[Run],
    selections: &[Option<Selection>],
    seconds: Seconds,
) -> Result<serde_json::Value> {
    let metrics = &study.cfg.metrics;
    let nm = metrics.len();
    let mut csv = String::from("condition,kind,train_seed,statistic,metric,mean,lo,hi,n\n");
    let mut episodes_csv = String::from("condition,train_seed,test_seed");
    for m in metrics {
        let _ = write!(episodes_csv, ",{m}_final,{m}_mean_over_steps");
    }
    episodes_csv.push('\n');
    let line = |csv: &mut String, c: &Condition, seed: &str, table: &serde_json::Value| {
        for stat in ["final", "mean_over_steps"] {
            for m in metrics {
                let i = &table[stat][m];
                let _ = writeln!(
                    csv,
                    "{},{},{seed},{stat},{m},{},{},{},{}",
                    c.name, c.kind, i["mean"], i["lo"], i["hi"], i["n"]
                );
            }
        }
    };
    let mut json_conditions = Vec::new();
    // bars: (label, [metric] interval of the finals)
    let mut bars: Vec<(String, Vec<Interval>)> = Vec::new();
    for c in conditions {
        let mut per_seed = Vec::new();
        let (mut seed_finals, mut seed_means) = (Vec::new(), Vec::new());
        let (mut all_finals, mut all_means) = (Vec::new(), Vec::new());
        for (seed, model, e) in &c.models {
            let t = intervals(metrics, &e.final_values, &e.mean_values);
            let seed_label = seed.map(|s| s.to_string()).unwrap_or_default();
            if seed.is_some() {
                line(&mut csv, c, &seed_label, &t);
                per_seed.push(serde_json::json!({"seed": seed, "model": model.display().to_string(), "episodes": t}));
                seed_finals.push(column_means(&e.final_values, nm));
                seed_means.push(column_means(&e.mean_values, nm));
            }
            for (k, (f, m)) in e.final_values.iter().zip(&e.mean_values).enumerate() {
                let _ = write!(
                    episodes_csv,
                    "{},{seed_label},{}",
                    c.name,
                    study.cfg.test_seed + k as u64
                );
                for (a, b) in f.iter().zip(m) {
                    let _ = write!(episodes_csv, ",{a:.6},{b:.6}");
                }
                episodes_csv.push('\n');
            }
            all_finals.extend(e.final_values.iter().cloned());
            all_means.extend(e.mean_values.iter().cloned());
        }
        let pooled = intervals(metrics, &all_finals, &all_means);
        let finals_of = |rows: &[Vec<f64>]| -> Vec<Interval> {
            (0..nm)
                .map(|m| Interval::of(&rows.iter().map(|r| r[m]).collect::<Vec<_>>()))
                .collect()
        };
        let mut entry = serde_json::json!({"name": c.name, "kind": c.kind, "episodes": pooled});
        if let (Some(d), Some(e)) = (c.detail.as_object(), entry.as_object_mut()) {
            e.extend(d.clone());
        }
        if c.kind == "trained" {
            let over = intervals(metrics, &seed_finals, &seed_means);
            line(&mut csv, c, "all", &over);
            entry["seeds"] = per_seed.into();
            entry["over_seeds"] = over;
            bars.push((
                format!("{} ({} seeds)", c.name, seed_finals.len()),
                finals_of(&seed_finals),
            ));
            for (seed, _, e) in &c.models {
                bars.push((
                    format!("{}, seed {}", c.name, seed.unwrap_or_default()),
                    finals_of(&e.final_values),
                ));
            }
        } else {
            line(&mut csv, c, "", &pooled);
            bars.push((
                format!("{} ({} episodes)", c.name, all_finals.len()),
                finals_of(&all_finals),
            ));
        }
        json_conditions.push(entry);
    }
    for (m, name) in metrics.iter().enumerate() {
        let mut chart = crate::plot::BarChart::new(
            format!("{name} at the final step, means and 95% intervals"),
            format!(
                "{name} (variants: over training seeds; single seeds and references: over {} test episodes)",
                study.cfg.test_episodes
            ),
            bars.iter().map(|b| b.0.clone()).collect(),
            bars.iter().map(|b| b.1[m].mean).collect(),
        );
        chart.errors = Some(bars.iter().map(|b| (b.1[m].hi - b.1[m].lo) / 2.0).collect());
        crate::plot::bar_chart(out.join(format!("ablation_{name}.png")), &chart)?;
        let mut plot = crate::plot::LinePlot::new(
            format!("{name} over the test episodes (mean and 95% band over all test episodes)"),
            "step (t = 0.1 s per step)",
            name.clone(),
        );
        for c in conditions {
            let curves: Vec<&Vec<Vec<f64>>> = c.models.iter().flat_map(|x| &x.2.curves).collect();
            let steps = curves.iter().map(|e| e.len()).min().unwrap_or(0);
            let (mut mu, mut lo, mut hi) = (Vec::new(), Vec::new(), Vec::new());
            for s in 0..steps {
                let (a, l, h) = mean_ci(&curves.iter().map(|e| e[s][m]).collect::<Vec<_>>());
                mu.push(a);
                lo.push(l);
                hi.push(h);
            }
            plot.series.push(
                crate::plot::Series::new(
                    c.name.clone(),
                    (0..steps).map(|s| s as f64).collect(),
                    mu,
                )
                .with_band(lo, hi),
            );
        }
        crate::plot::line_plot(out.join(format!("ablation_{name}_over_time.png")), &plot)?;
    }
    let selections_json: Vec<serde_json::Value> = runs
        .iter()
        .zip(selections)
        .filter_map(|(r, s)| {
            s.as_ref().map(|s| {
                serde_json::json!({"variant": r.variant, "seed": r.seed, "chosen": s.model(), "rule": s.rule, "candidates": s.candidates})
            })
        })
        .collect();
    if let Some(rule) = &study.cfg.select {
        let statistic = match rule.statistic {
            Statistic::MeanOverSteps => "mean over the steps",
            Statistic::Final => "final step",
        };
        let best = match rule.goal {
            Goal::Min => "lower is better",
            Goal::Max => "higher is better",
        };
        let mut plot = crate::plot::LinePlot::new(
            format!(
                "snapshot choice: {} episodes from seed {}",
                rule.episodes, rule.seed
            ),
            "training episode of the snapshot",
            format!("{} ({statistic}; {best})", rule.metric),
        );
        for (r, s) in runs.iter().zip(selections) {
            if let Some(s) = s {
                let snaps: Vec<&Candidate> = s
                    .candidates
                    .iter()
                    .filter(|c| c.episode.is_some())
                    .collect();
                plot.series.push(crate::plot::Series::new(
                    format!(
                        "{} seed {} (chose {})",
                        r.variant,
                        r.seed,
                        episode_label(s.model())
                    ),
                    snaps
                        .iter()
                        .map(|c| c.episode.unwrap_or(0) as f64)
                        .collect(),
                    snaps.iter().map(|c| c.score).collect(),
                ));
            }
        }
        crate::plot::line_plot(out.join("selection.png"), &plot)?;
    }
    let summary = serde_json::json!({
        "what": "ablation",
        "config": study.path.display().to_string(),
        "world": study.world.display().to_string(),
        "train_seeds": study.cfg.train_seeds,
        "test_episodes": study.cfg.test_episodes,
        "test_seed": study.cfg.test_seed,
        "metrics": metrics,
        "runs": runs,
        "train_seconds": seconds.train,
        "select_seconds": seconds.select,
        "eval_seconds": seconds.eval,
        "selections": selections_json,
        "conditions": json_conditions,
    });
    crate::io::write_atomic(out.join("ablation.csv"), csv.as_bytes())?;
    crate::io::write_atomic(out.join("episodes.csv"), episodes_csv.as_bytes())?;
    crate::io::write_json(out.join("ablation.json"), &summary)?;
    Ok(summary)
}
