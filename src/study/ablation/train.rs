//! The study's training runs: one config per variant and training seed, trained (or resumed) as child
//! processes of the swarmlens binary, a few at a time on the sweeps' pool ([`crate::study::sweep`]).

use super::Study;
use crate::error::{Error, Result};
use serde::Serialize;
use std::path::{Path, PathBuf};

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
    // `parallel` workers take the next run as soon as theirs ends: the sweeps' pool
    let bar = crate::io::progress(todo.len() as u64, "training runs");
    let trained = crate::study::sweep::run::pool(todo.len(), study.parallel(), |k| {
        let r = train_one(exe, &runs[todo[k]].dir);
        bar.inc(1);
        r
    });
    bar.finish_and_clear();
    for (&i, (status, seconds)) in todo.iter().zip(trained?) {
        runs[i].status = status;
        runs[i].seconds = seconds;
    }
    Ok(runs)
}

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
    // the study owns its runs' directories: a run that stopped before its first checkpoint starts over
    cmd.arg(if resume { "--resume" } else { "--force" });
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
