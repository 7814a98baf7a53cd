//! Sweeps: a grid of training seeds x settings x worlds expanded into jobs, each one training run from a
//! base config followed by one evaluation of its model on fixed test seeds, and one table of the results
//! (`swarmlens sweep`, [docs/sweep.md](../../../docs/sweep.md)).
//!
//! A sweep file ([`SweepFile`], TOML) names the base training config, the training seeds, the worlds and
//! a `[grid]` of settings: world keys as `--set` writes them ([`crate::world::World::load_with`]) and the
//! training-config keys of [`TRAIN_KEYS`]. [`Sweep::load`] checks it; [`Sweep::jobs`] lists its jobs in
//! one order, each with an id that names its directory `DIR/jobs/ID/`. [`run_job`] runs one job (nothing
//! when it is finished: [`job_done`]), [`run_local`] runs them all on a pool of worker threads, and
//! [`gather()`] writes the table from the finished jobs. The table holds nothing of how or where the jobs
//! ran, so the same sweep run by any pool, or job by job by another scheduler (`--list`, `--job ID`,
//! `--gather`), gives the same bytes.
//!
//! The files: this one (the sweep file, its checks, the jobs), [`run`](mod@run) (a job's training and
//! evaluation, the pool) and [`gather`](mod@gather) (the results table).

pub mod gather;
pub mod run;

pub use gather::{gather, Row};
pub use run::{job_done, run_job, run_local};

use crate::error::{Error, Result};
use crate::train::{Extension, TrainConfig};
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The training-config keys a `[grid]` may set (every other key is a world key, applied as `--set`
/// applies it). They are spelled as in the training config: `learn.lr_actor` is `lr_actor` of `[learn]`.
pub const TRAIN_KEYS: [&str; 21] = [
    "episodes",
    "episode_steps",
    "n_envs",
    "batch_size",
    "buffer_size",
    "warmup",
    "updates_per_episode",
    "snapshot_every",
    "net.hidden",
    "net.activation",
    "learn.lr_actor",
    "learn.lr_critic",
    "learn.gamma",
    "learn.tau",
    "learn.grad_clip",
    "learn.weight_decay",
    "learn.action_reg",
    "explore.noise",
    "explore.random_start",
    "explore.random_end",
    "explore.decay_episodes",
];

/// A sweep file (the `--config` of `swarmlens sweep`). Paths are relative to the file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// The base training config every job starts from (`models/pursuit_open/train.toml`).
    pub train: PathBuf,
    /// Training seeds: every grid point of every world is trained once per seed (at least 2 for an
    /// interval; 3 or more for one that means much).
    pub seeds: Vec<u64>,
    /// The worlds trained and evaluated in (default: the base config's world).
    #[serde(default)]
    pub worlds: Vec<PathBuf>,
    /// The settings, `"KEY" = [values]`: world keys as `--set` writes them, or keys of [`TRAIN_KEYS`].
    /// Absent: the base config as it is.
    #[serde(default)]
    pub grid: Option<toml::Table>,
    /// The evaluation of every job's model.
    #[serde(default)]
    pub eval: EvalSection,
}

/// `[eval]`: the test episodes of every job's model, every team with its policy.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalSection {
    /// Test episodes per model (default 10).
    #[serde(default = "default_eval_episodes")]
    pub episodes: u64,
    /// Seed of the first test episode, episode `k` using `seed + k` as `swarmlens eval` (default 1000).
    #[serde(default = "default_eval_seed")]
    pub seed: u64,
    /// Steps per test episode (default: the task's episode length in the job's world).
    #[serde(default)]
    pub steps: Option<u64>,
}

impl Default for EvalSection {
    fn default() -> Self {
        EvalSection {
            episodes: default_eval_episodes(),
            seed: default_eval_seed(),
            steps: None,
        }
    }
}

fn default_eval_episodes() -> u64 {
    10
}
fn default_eval_seed() -> u64 {
    1000
}

/// One job of a sweep: a training seed at a grid point in a world.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Job {
    /// Its name, also its directory `DIR/jobs/ID/`: letters, digits, `.`, `_`, `-` and `=`, the same
    /// for the same sweep file on any machine (the world's name, the settings, the seed and a hash of
    /// them).
    pub id: String,
    /// The training seed.
    pub seed: u64,
    /// The grid point: each key with its value.
    pub settings: BTreeMap<String, toml::Value>,
    /// The world, as the sweep file writes it (or as the base config does, without `worlds`).
    pub world: String,
}

impl Job {
    /// The world settings as `--set` overrides (`KEY=VALUE`), in key order.
    pub fn world_set(&self) -> Vec<String> {
        self.settings
            .iter()
            .filter(|(k, _)| !is_train_key(k))
            .map(|(k, v)| format!("{k}={v}"))
            .collect()
    }
}

/// Whether grid key `key` is a training-config key ([`TRAIN_KEYS`]) rather than a world key.
pub fn is_train_key(key: &str) -> bool {
    TRAIN_KEYS.contains(&key)
}

/// A sweep file loaded and checked.
#[derive(Debug, Clone)]
pub struct Sweep {
    /// The file as read.
    pub file: SweepFile,
    /// Where it was read from.
    pub path: PathBuf,
    /// The base training config, its paths absolute.
    pub base: TrainConfig,
    /// The worlds: as written (the jobs' `world`) and the file (absolute).
    pub worlds: Vec<(String, PathBuf)>,
    /// The grid: keys in order, each with its values in the file's order.
    pub grid: Vec<(String, Vec<toml::Value>)>,
}

/// `p` relative to `base` unless absolute, made absolute against the current directory.
fn absolute(base: &Path, p: &Path) -> Result<PathBuf> {
    let p = if p.is_absolute() {
        p.to_path_buf()
    } else {
        base.join(p)
    };
    std::path::absolute(&p).map_err(|e| Error::io(&p, e))
}

/// Refuse a grid value a setting cannot take: NaN or infinite numbers (in arrays too), dates, tables.
fn check_value(v: &toml::Value) -> std::result::Result<(), String> {
    match v {
        toml::Value::Float(x) if !x.is_finite() => Err(format!("{x} is not a finite number")),
        toml::Value::Array(items) => items.iter().try_for_each(check_value),
        toml::Value::Datetime(_) => Err("a date is no setting".into()),
        toml::Value::Table(_) => Err("a table is no setting (write one key per setting)".into()),
        _ => Ok(()),
    }
}

impl Sweep {
    /// Read the sweep file `path` and check it: the base training config, the seeds, the worlds (each
    /// loads and builds its task), every grid value alone in every world (world keys) or in the base
    /// config (training keys), and `[eval]`. Errors name the file and the key.
    pub fn load(path: &Path) -> Result<Sweep> {
        let text = crate::io::read_text(path)?;
        let file: SweepFile =
            toml::from_str(&text).map_err(|e| crate::io::toml_error(path, &text, &e))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let bad = |table: &str, key: &str, msg: String| Error::input(path, table, key, msg);
        let base_path = absolute(dir, &file.train)?;
        if !base_path.is_file() {
            return Err(bad(
                "sweep",
                "train",
                format!(
                    "{} is not a file (paths are relative to the sweep file)",
                    base_path.display()
                ),
            ));
        }
        let mut base = TrainConfig::load(&base_path)?;
        let base_dir = base_path.parent().unwrap_or(Path::new("."));
        let base_world = base.world.clone();
        base.world = absolute(base_dir, &base.world)?;
        for d in base.frozen.values_mut() {
            *d = absolute(base_dir, d)?;
        }
        for e in base.learn.extension.iter_mut() {
            match e {
                Extension::Imitate(im) => {
                    if let Some(c) = im.controller_config.as_mut() {
                        *c = absolute(base_dir, c)?;
                    }
                }
                Extension::Init(init) => init.model = absolute(base_dir, &init.model)?,
                _ => {}
            }
        }
        // a job's model is evaluated in its own world: the deploy table's worlds are not copied into it
        base.deploy = None;
        if file.seeds.is_empty() {
            return Err(bad("sweep", "seeds", "no training seeds".into()));
        }
        if let Some(s) = duplicate(&file.seeds) {
            return Err(bad("sweep", "seeds", format!("seed {s} is listed twice")));
        }
        let worlds: Vec<(String, PathBuf)> = if file.worlds.is_empty() {
            vec![(base_world.display().to_string(), base.world.clone())]
        } else {
            file.worlds
                .iter()
                .map(|w| Ok((w.display().to_string(), absolute(dir, w)?)))
                .collect::<Result<_>>()?
        };
        if let Some(w) = duplicate(&worlds.iter().map(|w| &w.0).collect::<Vec<_>>()) {
            return Err(bad("sweep", "worlds", format!("{w} is listed twice")));
        }
        for (name, w) in &worlds {
            if !w.is_file() {
                return Err(bad(
                    "sweep",
                    "worlds",
                    format!(
                        "{name}: {} is not a file (paths are relative to the sweep file)",
                        w.display()
                    ),
                ));
            }
            load_world(w, &[]).map_err(|e| bad("sweep", "worlds", e.one_line()))?;
        }
        let mut grid = Vec::new();
        if let Some(table) = &file.grid {
            if table.is_empty() {
                return Err(bad(
                    "grid",
                    "grid",
                    "an empty [grid]: leave the table out to sweep seeds and worlds only".into(),
                ));
            }
            for (key, values) in table {
                let here = |m: String| bad("grid", key, m);
                let toml::Value::Array(values) = values else {
                    return Err(here(format!(
                        "{values} is not a list of values (write {key:?} = [{values}])"
                    )));
                };
                if values.is_empty() {
                    return Err(here("no values: the grid would have no points".into()));
                }
                for v in values {
                    check_value(v).map_err(here)?;
                }
                let texts: Vec<String> = values.iter().map(|v| v.to_string()).collect();
                if let Some(v) = duplicate(&texts) {
                    return Err(here(format!("{v} is listed twice")));
                }
                for v in values {
                    if is_train_key(key) {
                        set_train_key(&base, key, v)
                            .and_then(|c| check_train(&c, &base_path))
                            .map_err(|m| here(format!("{v}: {m}")))?;
                    } else {
                        for (name, w) in &worlds {
                            load_world(w, &[format!("{key}={v}")])
                                .map_err(|e| here(format!("{v} in {name}: {}", e.one_line())))?;
                        }
                    }
                }
                grid.push((key.clone(), values.clone()));
            }
        }
        let e = &file.eval;
        if e.episodes == 0 {
            return Err(bad("eval", "episodes", "must be > 0".into()));
        }
        if e.steps == Some(0) {
            return Err(bad("eval", "steps", "must be > 0".into()));
        }
        if e.seed.checked_add(e.episodes).is_none() {
            return Err(bad(
                "eval",
                "seed",
                format!(
                    "seed {} + {} episodes runs past the largest seed",
                    e.seed, e.episodes
                ),
            ));
        }
        Ok(Sweep {
            file,
            path: path.to_path_buf(),
            base,
            worlds,
            grid,
        })
    }

    /// Every job, in one order: the worlds in the file's order, then the grid points (the keys in
    /// alphabetical order, the last one changing fastest, each key's values in the file's order), then
    /// the seeds in the file's order.
    pub fn jobs(&self) -> Vec<Job> {
        let mut points: Vec<BTreeMap<String, toml::Value>> = vec![BTreeMap::new()];
        for (key, values) in &self.grid {
            points = points
                .into_iter()
                .flat_map(|p| {
                    values.iter().map(move |v| {
                        let mut q = p.clone();
                        q.insert(key.clone(), v.clone());
                        q
                    })
                })
                .collect();
        }
        let mut jobs = Vec::new();
        for (world, file) in &self.worlds {
            for settings in &points {
                for &seed in &self.file.seeds {
                    jobs.push(Job {
                        id: job_id(world, file, settings, seed),
                        seed,
                        settings: settings.clone(),
                        world: world.clone(),
                    });
                }
            }
        }
        jobs
    }

    /// The world file of `job` (absolute).
    pub fn world_file(&self, job: &Job) -> Result<&Path> {
        self.worlds
            .iter()
            .find(|w| w.0 == job.world)
            .map(|w| w.1.as_path())
            .ok_or_else(|| {
                Error::Invalid(format!(
                    "job {}: the sweep has no world {:?}",
                    job.id, job.world
                ))
            })
    }

    /// The training config of `job`, with `threads` threads: the base config with the job's seed, world
    /// (its world settings as `world_set`) and training settings.
    pub fn train_config(&self, job: &Job, threads: usize) -> Result<TrainConfig> {
        let mut cfg = self.base.clone();
        for (k, v) in job.settings.iter().filter(|(k, _)| is_train_key(k)) {
            cfg = set_train_key(&cfg, k, v)
                .map_err(|m| Error::input(&self.path, "grid", k, format!("{v}: {m}")))?;
        }
        cfg.seed = job.seed;
        cfg.threads = threads.max(1);
        cfg.world = self.world_file(job)?.to_path_buf();
        cfg.world_set = job.world_set();
        Ok(cfg)
    }
}

/// The world `path` with `sets`, and its task built (so that a task key's value is checked too).
fn load_world(path: &Path, sets: &[String]) -> Result<()> {
    let w = crate::world::World::load_with(path, sets)?;
    crate::task::Env::new(&w, w.spec.seed).map(|_| ())
}

/// The checks of a training config that `TrainConfig::load` and the trainer make before a run starts.
fn check_train(cfg: &TrainConfig, path: &Path) -> std::result::Result<(), String> {
    cfg.check(path).map_err(|e| e.one_line())?;
    if cfg.n_envs == 0 || cfg.batch_size == 0 {
        return Err("n_envs and batch_size must be > 0".into());
    }
    Ok(())
}

/// `cfg` with the training key `key` (dotted, [`TRAIN_KEYS`]) set to `value`.
fn set_train_key(
    cfg: &TrainConfig,
    key: &str,
    value: &toml::Value,
) -> std::result::Result<TrainConfig, String> {
    let mut table = toml::Table::try_from(cfg).map_err(|e| e.to_string())?;
    let parts: Vec<&str> = key.split('.').collect();
    let (last, path) = parts.split_last().ok_or("an empty key")?;
    let mut at = &mut table;
    for p in path {
        at = at
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
            .as_table_mut()
            .ok_or_else(|| format!("{p} is not a table of the training config"))?;
    }
    at.insert(last.to_string(), value.clone());
    toml::Value::Table(table)
        .try_into()
        .map_err(|e: toml::de::Error| e.message().to_string())
}

/// The first item of `items` that an earlier one equals.
fn duplicate<T: PartialEq + std::fmt::Display>(items: &[T]) -> Option<String> {
    items
        .iter()
        .enumerate()
        .find(|(i, x)| items[..*i].contains(x))
        .map(|(_, x)| x.to_string())
}

/// The id of the job at `settings` with `seed` in `world` (as written; `file` is its path): its world's
/// name, the settings and the seed, cut to a length any file system takes, and the first 8 hex digits
/// of their SHA-256, so that two jobs whose names read alike still differ.
fn job_id(world: &str, file: &Path, settings: &BTreeMap<String, toml::Value>, seed: u64) -> String {
    let stem = file
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "world".into());
    let mut name = stem;
    for (k, v) in settings {
        name.push_str(&format!("_{k}={v}"));
    }
    name.push_str(&format!("_seed{seed}"));
    let safe: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-' | '=') {
                c
            } else {
                '-'
            }
        })
        .take(120)
        .collect();
    let canonical = serde_json::json!({"world": world, "settings": settings, "seed": seed});
    let hash = Sha256::digest(canonical.to_string().as_bytes());
    format!(
        "{safe}_{:02x}{:02x}{:02x}{:02x}",
        hash[0], hash[1], hash[2], hash[3]
    )
}
