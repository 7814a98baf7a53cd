//! Each trained run's model chosen among its snapshots on validation seeds, by the study's [`Select`]
//! rule (`RUN/selection.json`).

use super::{evaluate_on, Fixed, Goal, Select, Statistic, Study};
use crate::error::{Error, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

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
