//! The results table of a sweep, from its finished jobs' evaluations: per grid point (world and
//! settings), every metric of the evaluation (`final`, `mean_over_steps` and `derived` of its
//! `summary.json`, each the mean over the test episodes) over the training seeds: their mean with a 95%
//! t-interval ([`crate::stats::mean_ci`]; a count's lower end clipped at zero as `swarmlens eval` clips
//! it) and every seed's value. Written as `DIR/results.csv`, `DIR/results.json` and `DIR/results.md`,
//! from the jobs' files alone and in the jobs' order, so the bytes do not depend on which process ran a
//! job or when it finished.

use super::run::{job_dir, job_done, EVAL};
use super::{Job, Sweep};
use crate::error::{Error, Result};
use serde::Serialize;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The statistics of an evaluation summary the table holds, in its order.
pub const STATISTICS: [&str; 3] = ["final", "mean_over_steps", "derived"];

/// One line of the table: a metric's statistic at a grid point, over the training seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Row {
    /// The world, as the sweep file writes it.
    pub world: String,
    /// The grid point.
    pub settings: BTreeMap<String, toml::Value>,
    /// The metric.
    pub metric: String,
    /// `final` (the value at the last step), `mean_over_steps` or `derived`, each a mean over the test
    /// episodes.
    pub statistic: String,
    /// The seeds with a finite value.
    pub n: usize,
    /// The mean over those seeds.
    pub mean: f64,
    /// Lower end of its 95% t-interval.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Every seed's value, in the order of the sweep's `seeds` (NaN where the evaluation had none).
    pub values: Vec<f64>,
}

/// Write the table of `sweep`'s jobs in `out` (`results.csv`, `results.json`, `results.md`); returns the
/// CSV's path. Refused, listing them, while any job is unfinished.
pub fn gather(sweep: &Sweep, out: &Path) -> Result<PathBuf> {
    let jobs = sweep.jobs();
    let missing: Vec<&str> = jobs
        .iter()
        .filter(|j| !job_done(out, j))
        .map(|j| j.id.as_str())
        .collect();
    if !missing.is_empty() {
        return Err(Error::Invalid(format!(
            "{} of {} jobs of {} are not finished in {}: {}",
            missing.len(),
            jobs.len(),
            sweep.path.display(),
            out.display(),
            missing.join(", ")
        )));
    }
    let rows = rows(sweep, out, &jobs)?;
    let csv = out.join("results.csv");
    crate::io::write_atomic(&csv, csv_text(sweep, &rows).as_bytes())?;
    crate::io::write_json(out.join("results.json"), &json(sweep, &rows))?;
    crate::io::write_atomic(out.join("results.md"), markdown(sweep, &rows).as_bytes())?;
    Ok(csv)
}

/// The rows of the table: the grid points in job order, each point's metrics in the order of its first
/// job's evaluation.
fn rows(sweep: &Sweep, out: &Path, jobs: &[Job]) -> Result<Vec<Row>> {
    let summaries: Vec<serde_json::Value> = jobs
        .iter()
        .map(|j| {
            let path = job_dir(out, j).join(EVAL);
            let text = crate::io::read_text(&path)?;
            serde_json::from_str(&text)
                .map_err(|e| Error::input(&path, "json", "summary", e.to_string()))
        })
        .collect::<Result<_>>()?;
    let seeds = sweep.file.seeds.len();
    let mut rows = Vec::new();
    for (point, group) in jobs.chunks(seeds).zip(summaries.chunks(seeds)) {
        for stat in STATISTICS {
            let Some(metrics) = group[0][stat].as_object() else {
                continue;
            };
            for metric in metrics.keys() {
                let values: Vec<f64> = group
                    .iter()
                    .map(|s| s[stat][metric]["mean"].as_f64().unwrap_or(f64::NAN))
                    .collect();
                let (mean, lo, hi) = crate::stats::mean_ci(&values);
                let lo = if crate::eval::summary::COUNTS.contains(&metric.as_str()) && lo < 0.0 {
                    0.0
                } else {
                    lo
                };
                rows.push(Row {
                    world: point[0].world.clone(),
                    settings: point[0].settings.clone(),
                    metric: metric.clone(),
                    statistic: stat.into(),
                    n: values.iter().filter(|v| v.is_finite()).count(),
                    mean,
                    lo,
                    hi,
                    values,
                });
            }
        }
    }
    Ok(rows)
}

/// A setting's value as the table writes it: a string without its quotes, anything else as TOML.
pub fn value_text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        v => v.to_string(),
    }
}

/// `s` as a CSV field: quoted (quotes doubled) when it holds a comma, a quote or a line break.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// `world,KEY...,metric,statistic,n,mean,lo,hi,seed_S...`, numbers in full precision.
fn csv_text(sweep: &Sweep, rows: &[Row]) -> String {
    let mut s = String::from("world");
    for (k, _) in &sweep.grid {
        let _ = write!(s, ",{}", field(k));
    }
    s.push_str(",metric,statistic,n,mean,lo,hi");
    for seed in &sweep.file.seeds {
        let _ = write!(s, ",seed_{seed}");
    }
    s.push('\n');
    for r in rows {
        s.push_str(&field(&r.world));
        for (k, _) in &sweep.grid {
            let _ = write!(
                s,
                ",{}",
                field(&r.settings.get(k).map(value_text).unwrap_or_default())
            );
        }
        let _ = write!(
            s,
            ",{},{},{},{},{},{}",
            field(&r.metric),
            r.statistic,
            r.n,
            r.mean,
            r.lo,
            r.hi
        );
        for v in &r.values {
            let _ = write!(s, ",{v}");
        }
        s.push('\n');
    }
    s
}

/// The table with what made it: the base config and worlds as the sweep file writes them, the seeds,
/// the grid and the evaluation.
fn json(sweep: &Sweep, rows: &[Row]) -> serde_json::Value {
    let grid: serde_json::Map<String, serde_json::Value> = sweep
        .grid
        .iter()
        .map(|(k, v)| (k.clone(), serde_json::json!(v)))
        .collect();
    serde_json::json!({
        "what": "sweep",
        "train": sweep.file.train.display().to_string(),
        "worlds": sweep.worlds.iter().map(|w| &w.0).collect::<Vec<_>>(),
        "seeds": sweep.file.seeds,
        "grid": grid,
        "eval": sweep.file.eval,
        "rows": rows,
    })
}

/// The table for people: `mean [lo, hi]` and the seeds' values with 3 significant digits.
fn markdown(sweep: &Sweep, rows: &[Row]) -> String {
    use crate::stats::sig;
    let e = &sweep.file.eval;
    let seeds: Vec<String> = sweep.file.seeds.iter().map(|s| s.to_string()).collect();
    let mut s = format!(
        "# Sweep results\n\nBase training config `{}`; training seeds {}; every model evaluated on {} \
         episodes from seed {}{}. Each value is a mean over the test episodes; `mean [lo, hi]` is its \
         mean over the training seeds with a 95% t-interval.\n\n",
        sweep.file.train.display(),
        seeds.join(", "),
        e.episodes,
        e.seed,
        e.steps.map(|n| format!(" of {n} steps")).unwrap_or_default()
    );
    s.push_str("| world |");
    for (k, _) in &sweep.grid {
        let _ = write!(s, " `{k}` |");
    }
    s.push_str(" metric | statistic | mean [95% interval] |");
    for seed in &seeds {
        let _ = write!(s, " seed {seed} |");
    }
    s.push('\n');
    s.push_str(&"|---".repeat(sweep.grid.len() + 4 + seeds.len()));
    s.push_str("|\n");
    for r in rows {
        let _ = write!(s, "| {} |", r.world);
        for (k, _) in &sweep.grid {
            let v = r.settings.get(k).map(value_text).unwrap_or_default();
            let _ = write!(s, " {} |", v.replace('|', "\\|"));
        }
        let _ = write!(
            s,
            " {} | {} | {} [{}, {}] |",
            r.metric,
            r.statistic,
            sig(r.mean, 3),
            sig(r.lo, 3),
            sig(r.hi, 3)
        );
        for v in &r.values {
            let _ = write!(s, " {} |", sig(*v, 3));
        }
        s.push('\n');
    }
    s
}
