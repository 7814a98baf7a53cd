//! `swarmlens train`: a run from its config to its model directory (fresh or resumed, with the CSV log,
//! the checkpoints, the snapshots and the learning curve), `--export` of a checkpoint as a model
//! directory, and `swarmlens curve`'s plot of a training log.

use super::Trainer;
use crate::error::{Error, Result};
use crate::io::{create_dir, read_text, write_atomic};
use std::fmt::Write as _;
use std::path::Path;

/// The files and folders of a training run in its directory (`--out`): what `--force` removes, and what
/// makes a directory hold a run. Nothing else in the directory is touched.
pub const RUN_FILES: [&str; 8] = [
    "log.csv",
    "checkpoint",
    ".checkpoint.tmp",
    ".checkpoint.old",
    "model",
    "snapshots",
    "learning_curve.png",
    CONFIG_FILE,
];

/// The run's config as it was started (`OUT/run_config.json`), which `--resume` compares with the one it
/// is given.
pub const CONFIG_FILE: &str = "run_config.json";

/// The files of [`RUN_FILES`] that exist in `out`.
pub fn run_files(out: &Path) -> Vec<std::path::PathBuf> {
    RUN_FILES
        .iter()
        .map(|f| out.join(f))
        .filter(|p| p.symlink_metadata().is_ok())
        .collect()
}

/// What a call of [`run`] did.
#[derive(Debug, Clone, PartialEq)]
pub enum RunOutcome {
    /// Episodes were trained and the model written.
    Trained(RunReport),
    /// `--resume` of a run that had already trained all its episodes and written its model: nothing done.
    Finished {
        /// The run's episodes.
        episodes: u64,
        /// Its model directory.
        model: std::path::PathBuf,
    },
}

/// The closing figures of a training run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunReport {
    /// Episodes of the run (all of them, done now or before a resume).
    pub episodes: u64,
    /// Episodes trained by this call.
    pub trained: u64,
    /// Wall-clock seconds of this call.
    pub seconds: f64,
    /// Each team's mean return per agent, averaged over the last (up to) 10 episodes.
    pub returns: Vec<(String, f64)>,
    /// The task metrics at the end of the last episode.
    pub metrics: Vec<(String, f64)>,
    /// The model directory written.
    pub model: std::path::PathBuf,
}

/// The config of a run as `run_config.json` records it: every key of the training config, the world file
/// as the path it resolved to and the hash of its contents.
fn config_record(tr: &Trainer, config: &Path) -> Result<serde_json::Value> {
    let mut v = serde_json::to_value(&tr.cfg).map_err(|e| Error::Invalid(e.to_string()))?;
    let base = config.parent().unwrap_or(Path::new("."));
    let world = base.join(&tr.cfg.world);
    let world = world.canonicalize().unwrap_or(world);
    if let Some(o) = v.as_object_mut() {
        o.insert("world".into(), world.display().to_string().into());
        o.insert("world_hash".into(), tr.world.hash.clone().into());
    }
    Ok(v)
}

/// `value` as `(dotted key, value)` pairs of its leaves (a list is one leaf).
fn flatten(prefix: &str, value: &serde_json::Value, out: &mut Vec<(String, serde_json::Value)>) {
    match value {
        serde_json::Value::Object(o) => {
            for (k, v) in o {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, v, out);
            }
        }
        v => out.push((prefix.to_string(), v.clone())),
    }
}

/// The keys in which config `now` differs from the run's `stored`, as `key: OLD in the run, NEW now`
/// (`episodes` may grow or shrink: a finished run is continued by raising it; the world's path may move
/// when its contents, `world_hash`, stay the same).
pub fn config_changes(stored: &serde_json::Value, now: &serde_json::Value) -> Vec<String> {
    let (mut a, mut b) = (Vec::new(), Vec::new());
    flatten("", stored, &mut a);
    flatten("", now, &mut b);
    let a: std::collections::BTreeMap<_, _> = a.into_iter().collect();
    let b: std::collections::BTreeMap<_, _> = b.into_iter().collect();
    let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    let none = serde_json::Value::String("(not set)".into());
    keys.into_iter()
        .filter(|k| !matches!(k.as_str(), "episodes" | "world"))
        .filter_map(|k| {
            let (old, new) = (a.get(k).unwrap_or(&none), b.get(k).unwrap_or(&none));
            (old != new).then(|| format!("{k}: {old} in the run, {new} now"))
        })
        .collect()
}

/// Run `swarmlens train`: fresh or resumed, with a progress bar on stderr (hidden when it is not a
/// terminal), the CSV log `DIR/log.csv`, checkpoints in `DIR/checkpoint/`, the model in `DIR/model/` and
/// the config it was started with in `DIR/run_config.json`. A resumed run is refused when its config
/// changed (naming the first changed key), and returns [`RunOutcome::Finished`] without training when the
/// run has already done all its episodes. Whether `out` may be written over is the caller's to decide
/// ([`run_files`]).
pub fn run(config: &Path, out: &Path, resume: bool) -> Result<RunOutcome> {
    run_with(config, out, resume, true)
}

/// [`run`] without its progress bar: for runs made side by side in one process (`swarmlens sweep`),
/// whose bars would draw over each other.
pub fn run_quiet(config: &Path, out: &Path, resume: bool) -> Result<RunOutcome> {
    run_with(config, out, resume, false)
}

/// [`run`], with the progress bar where `progress`.
fn run_with(config: &Path, out: &Path, resume: bool, progress: bool) -> Result<RunOutcome> {
    let started = std::time::Instant::now();
    let mut tr = Trainer::new(config)?;
    let ck = out.join("checkpoint");
    if resume && !ck.join("counters.json").exists() {
        return Err(Error::input(
            &ck,
            "checkpoint",
            "counters.json",
            "no checkpoint to resume from",
        ));
    }
    let record = config_record(&tr, config)?;
    let record_path = out.join(CONFIG_FILE);
    if resume {
        // a run started before the config was recorded is resumed as it is
        if let Ok(text) = read_text(&record_path) {
            let stored: serde_json::Value = serde_json::from_str(&text)
                .map_err(|e| Error::input(&record_path, "json", "config", e.to_string()))?;
            if let Some(change) = config_changes(&stored, &record).first() {
                return Err(Error::flag(
                    "--resume",
                    format!(
                        "the config changed since the run in {} started: {change} (resume with the run's \
                         config, or start a new run in another --out)",
                        out.display()
                    ),
                ));
            }
        }
    }
    create_dir(out)?;
    let log_path = out.join("log.csv");
    let names = tr.metric_names();
    let mut log = String::new();
    if resume {
        tr.load_checkpoint(&ck)?;
        let model = out.join("model");
        if tr.counters.episode >= tr.cfg.episodes && model.join("model.json").exists() {
            return Ok(RunOutcome::Finished {
                episodes: tr.counters.episode,
                model,
            });
        }
        // keep the log rows up to the checkpoint
        if let Ok(old) = read_text(&log_path) {
            for (i, line) in old.lines().enumerate() {
                if i as u64 <= tr.counters.episode {
                    log.push_str(line);
                    log.push('\n');
                }
            }
        }
    }
    crate::io::write_json(&record_path, &record)?;
    if log.is_empty() {
        log.push_str("episode,epsilon,updates,seconds");
        for t in &tr.world.teams {
            let _ = write!(log, ",return_{t},critic_loss_{t}");
        }
        for m in names {
            let _ = write!(log, ",{m}");
        }
        log.push('\n');
    }
    let total = tr.cfg.episodes;
    let first = tr.counters.episode;
    let bar = if progress {
        crate::io::progress(total, "episodes")
    } else {
        indicatif::ProgressBar::hidden()
    };
    bar.set_position(first);
    bar.reset_eta();
    let mut last = Vec::new();
    // the returns of the last (up to) 10 episodes, for the bar and the closing line
    let mut recent: std::collections::VecDeque<Vec<f64>> = std::collections::VecDeque::new();
    while tr.counters.episode < total {
        let start = std::time::Instant::now();
        let row = tr.episode()?;
        tr.counters.seconds += start.elapsed().as_secs_f64();
        let _ = write!(
            log,
            "{},{:.4},{},{:.1}",
            row.episode, row.epsilon, tr.counters.updates, tr.counters.seconds
        );
        for (r, c) in row.returns.iter().zip(&row.critic_loss) {
            let _ = write!(log, ",{r:.5},{c:.6}");
        }
        for m in &row.metrics {
            let _ = write!(log, ",{m:.5}");
        }
        log.push('\n');
        if recent.len() == 10 {
            recent.pop_front();
        }
        recent.push_back(row.returns.clone());
        let returns = mean_returns(&tr.world.teams, &recent);
        bar.set_message(format!(
            "return (last {}) {}; {}",
            recent.len(),
            pairs(&returns),
            pairs(
                &names
                    .iter()
                    .map(|n| n.to_string())
                    .zip(row.metrics.iter().copied())
                    .collect::<Vec<_>>()
            )
        ));
        bar.inc(1);
        last = row.metrics.clone();
        if tr.cfg.snapshot_every > 0 && tr.counters.episode % tr.cfg.snapshot_every == 0 {
            let snap = out
                .join("snapshots")
                .join(format!("ep{:05}", tr.counters.episode));
            tr.save_model(&snap, metrics_json(names, &row.metrics))?;
        }
        if tr.counters.episode % tr.cfg.checkpoint_every == 0 || tr.counters.episode == total {
            write_atomic(&log_path, log.as_bytes())?;
            tr.save_checkpoint(&ck)?;
        }
    }
    bar.finish_and_clear();
    write_atomic(&log_path, log.as_bytes())?;
    let model = out.join("model");
    tr.save_model(&model, metrics_json(names, &last))?;
    plot_log(&log_path, &out.join("learning_curve.png"))?;
    Ok(RunOutcome::Trained(RunReport {
        episodes: total,
        trained: tr.counters.episode - first,
        seconds: started.elapsed().as_secs_f64(),
        returns: mean_returns(&tr.world.teams, &recent),
        metrics: names.iter().map(|n| n.to_string()).zip(last).collect(),
        model,
    }))
}

/// Each team's return averaged over the rows of `recent`.
fn mean_returns(
    teams: &[String],
    recent: &std::collections::VecDeque<Vec<f64>>,
) -> Vec<(String, f64)> {
    teams
        .iter()
        .enumerate()
        .map(|(t, name)| {
            let n = recent.len().max(1) as f64;
            (name.clone(), recent.iter().map(|r| r[t]).sum::<f64>() / n)
        })
        .collect()
}

/// `name value, name value` with 3 significant digits.
pub fn pairs(values: &[(String, f64)]) -> String {
    values
        .iter()
        .map(|(k, v)| format!("{k} {}", crate::stats::sig(*v, 3)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// A JSON object of named metric values.
fn metrics_json(names: &[&str], values: &[f64]) -> serde_json::Value {
    serde_json::Value::Object(
        names
            .iter()
            .zip(values)
            .map(|(k, v)| (k.to_string(), (*v).into()))
            .collect(),
    )
}

/// Write the latest checkpoint of the run in `out` as a model directory `dir` (no training).
pub fn export(config: &Path, out: &Path, dir: &Path) -> Result<()> {
    let mut tr = Trainer::new(config)?;
    tr.load_checkpoint(&out.join("checkpoint"))?;
    // keep the final metrics of a finished run's model card where there is one
    let card = out.join("model").join("model.json");
    let metrics = read_text(&card)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .map(|v| v["final_metrics"].clone())
        .filter(|m| !m.is_null());
    tr.save_model(
        dir,
        metrics.unwrap_or_else(
            || serde_json::json!({"exported_from_checkpoint_at_episode": tr.counters.episode}),
        ),
    )
}

/// Draw the learning curve of a training log (`log.csv`): each team's mean return per agent and episode,
/// smoothed over a window of 25 episodes, into `png`.
pub fn plot_log(log_csv: &Path, png: &Path) -> Result<()> {
    learning_curve(log_csv)?.render(png)
}

/// The description of the learning curve of a training log (`log.csv`), as [`plot_log`] draws it.
pub fn learning_curve(log_csv: &Path) -> Result<crate::plot::Figure> {
    use crate::plot::{Figure, LinePlot, Series};
    let text = read_text(log_csv)?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| Error::input(log_csv, "csv", "header", "empty log"))?
        .split(',')
        .collect();
    let cols: Vec<(usize, String)> = header
        .iter()
        .enumerate()
        .filter_map(|(i, h)| h.strip_prefix("return_").map(|t| (i, t.to_string())))
        .collect();
    // every row as long as the header and all numbers (a NaN the training wrote is a number here)
    let rows: Vec<Vec<f64>> = lines
        .enumerate()
        .filter(|(_, l)| !l.trim().is_empty())
        .map(|(k, l)| {
            let at = format!("line {}", k + 2);
            let values: Vec<&str> = l.split(',').collect();
            if values.len() != header.len() {
                return Err(Error::input(
                    log_csv,
                    at,
                    "columns",
                    format!("{} values, the header has {}", values.len(), header.len()),
                ));
            }
            values
                .iter()
                .zip(&header)
                .map(|(v, h)| {
                    v.trim().parse::<f64>().map_err(|_| {
                        Error::input(log_csv, &at, *h, format!("{v:?} is not a number"))
                    })
                })
                .collect()
        })
        .collect::<Result<_>>()?;
    if rows.is_empty() || cols.is_empty() {
        return Err(Error::input(
            log_csv,
            "csv",
            "return_*",
            "no episodes or no return columns",
        ));
    }
    let x: Vec<f64> = rows.iter().map(|r| r[0]).collect();
    let mut plot = LinePlot::new(
        "learning curve: each team's return per agent and episode",
        "training episode",
        "return per agent (moving mean of 25 episodes)",
    );
    for (i, team) in cols {
        let y: Vec<f64> = rows
            .iter()
            .map(|r| r.get(i).copied().unwrap_or(f64::NAN))
            .collect();
        let smooth: Vec<f64> = (0..y.len())
            .map(|k| {
                let w = &y[k.saturating_sub(24)..=k];
                w.iter().sum::<f64>() / w.len() as f64
            })
            .collect();
        plot.push(Series::new(team, x.clone(), smooth));
    }
    Ok(Figure::Lines(plot))
}
