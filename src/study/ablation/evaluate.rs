//! The test episodes of one model, with the evaluation code of `swarmlens eval`
//! ([`crate::eval::run_episodes_with`]), optionally with action channels fixed.

use super::Study;
use crate::control::Controller;
use crate::error::{Error, Result};
use crate::eval::EvalOptions;
use crate::task::Env;
use std::collections::BTreeMap;
use std::path::Path;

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
    let options = EvalOptions {
        model: Some(model.to_path_buf()),
        episodes: episodes.1,
        seed: episodes.0,
        steps: study.cfg.test_steps,
        ..EvalOptions::new(&study.world)
    };
    let rollouts = crate::eval::run_episodes_with(&options, |env, ctls| {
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
    let (names, curves) = (rollouts.metrics, rollouts.curves);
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

/// Action channels fixed per team: `team -> channel -> value`.
pub type Fixed = BTreeMap<String, BTreeMap<String, f32>>;
