//! `--what shap`: speed and accuracy of the SHAP explainers ([`crate::explain::shap`]) against a
//! high-precision Monte Carlo reference.
//!
//! The measurement explains the rows of a stored reference ([`StoredReference`], default
//! `tests/data/shap_reference`: 100 background rows and 32 explained rows recorded under the shipped
//! pursuit prey actor, their values from 500 antithetic pairs per background row) with every case of
//! [`default_cases`], and reports each case's seconds per row and its error, one record each. The
//! reference is checked against the model first (SHA-256 of the actor file and the outputs on the stored
//! rows); a stale one is an error that gives the command to remake it ([`reference`] makes one).

pub mod reference;

pub use reference::{
    make_reference, record_observations, reference, reference_model, split_rows, write_reference,
    ReferenceSpec, REFERENCE_SEED,
};

use crate::error::Result;
use crate::explain::shap::{
    Attribution, Explainer, KernelConfig, Method, Model, PermutationConfig, StoredReference,
    DEFAULT_PAIRS, MAX_EXACT_PLAYERS,
};
use serde::Serialize;
use std::path::Path;
use std::time::Instant;

/// One explainer setting to measure.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchCase {
    /// A label, e.g. `permutation pairs=2`.
    pub name: String,
    /// The explainer and its settings.
    pub method: Method,
}

/// Speed and error of one [`BenchCase`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchResult {
    /// The case's label.
    pub name: String,
    /// `exact`, `kernel`, `permutation`.
    pub method: String,
    /// Rows explained.
    pub rows: usize,
    /// Players per row.
    pub players: usize,
    /// Background rows.
    pub background_rows: usize,
    /// rayon threads the rows were spread over.
    pub threads: usize,
    /// Wall-clock seconds per explained row (all threads working).
    pub seconds_per_row: f64,
    /// CPU seconds of the whole process per explained row (Linux only, from `/proc/self/task/*/schedstat`;
    /// on a shared machine this is steadier than the wall clock).
    pub cpu_seconds_per_row: Option<f64>,
    /// Model rows evaluated per explained row.
    pub evaluations_per_row: f64,
    /// Root mean square error against the reference over all (row, feature, output) values.
    pub rmse: f64,
    /// `rmse` divided by the root mean square of the reference values.
    pub relative_rmse: f64,
    /// Largest absolute error.
    pub max_abs_error: f64,
    /// Root mean square standard error the explainer reported, if it reports one.
    pub rms_std_err: Option<f64>,
    /// Root mean square standard error of the reference itself (the floor of the measurable error).
    pub reference_rms_std_err: Option<f64>,
}

/// The cases of `swarmlens bench --what shap`: KernelSHAP at its default budget; the default permutation
/// sampler ([`PermutationConfig::default`]: [`DEFAULT_PAIRS`] pairs per background row, stratified
/// orderings); the same at 1.25 pairs with independent orderings (this project's earlier default); the
/// sampled design at 0.7 pairs per background row (fewer pairs than background rows, with the control
/// variate); the `shap` library's permutation explainer's design and budget (`max_evals = 500`:
/// `500 / (2 M + 1)` independent antithetic pairs, each on the whole background); and exact enumeration
/// when there are at most 12 players.
pub fn default_cases(players: usize) -> Vec<BenchCase> {
    let mut cases = vec![
        BenchCase {
            name: "kernel nsamples=2M+2048".into(),
            method: Method::Kernel(KernelConfig::default()),
        },
        BenchCase {
            name: format!("permutation default (pairs={})", DEFAULT_PAIRS),
            method: Method::Permutation(PermutationConfig::default()),
        },
        BenchCase {
            name: "permutation pairs=1.25 plain".into(),
            method: Method::Permutation(PermutationConfig::plain(1.25)),
        },
        BenchCase {
            name: "permutation pairs=0.7 sampled".into(),
            method: Method::Permutation(PermutationConfig::pairs(0.7)),
        },
    ];
    let shap_pairs = (500 / (2 * players + 1)).max(2);
    cases.push(BenchCase {
        name: format!("permutation pairs={shap_pairs} block_rows=all plain (shap max_evals=500)"),
        method: Method::Permutation(PermutationConfig {
            pairs: shap_pairs as f64,
            block_rows: usize::MAX,
            ..PermutationConfig::plain(1.0)
        }),
    });
    if players <= 12.min(MAX_EXACT_PLAYERS) {
        cases.push(BenchCase {
            name: "exact".into(),
            method: Method::Exact,
        });
    }
    cases
}

/// Explain the rows of `x` with every case, timing each and measuring its error against `reference`
/// (from [`reference()`] on the same explainer and rows).
pub fn bench<M: Model + ?Sized>(
    explainer: &Explainer<'_, M>,
    x: &[f32],
    reference: &Attribution,
    cases: &[BenchCase],
) -> Result<Vec<BenchResult>> {
    let scale = reference.rms();
    cases
        .iter()
        .map(|case| {
            let cpu_start = process_cpu_seconds();
            let start = Instant::now();
            let a = explainer.explain(x, &case.method)?;
            let seconds = start.elapsed().as_secs_f64();
            let cpu = cpu_start.zip(process_cpu_seconds()).map(|(a, b)| b - a);
            let rmse = a.rmse(reference)?;
            let rows = a.rows.max(1) as f64;
            Ok(BenchResult {
                name: case.name.clone(),
                method: case.method.name().into(),
                rows: a.rows,
                players: a.players,
                background_rows: explainer.background().rows(),
                threads: rayon::current_num_threads(),
                seconds_per_row: seconds / rows,
                cpu_seconds_per_row: cpu.map(|c| c / rows),
                evaluations_per_row: a.evaluations as f64 / rows,
                rmse,
                relative_rmse: if scale > 0.0 { rmse / scale } else { 0.0 },
                max_abs_error: a.max_abs_diff(reference)?,
                rms_std_err: a.rms_std_err(),
                reference_rms_std_err: reference.rms_std_err(),
            })
        })
        .collect()
}

/// CPU time of all the process's threads so far, where `/proc` tells it.
fn process_cpu_seconds() -> Option<f64> {
    let mut ns = 0u64;
    for entry in std::fs::read_dir("/proc/self/task").ok()? {
        let stat = std::fs::read_to_string(entry.ok()?.path().join("schedstat")).ok()?;
        ns += stat.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(ns as f64 * 1e-9)
}

/// One record of `shap`: one case against the stored reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ShapRecord {
    /// Always `shap`.
    pub what: &'static str,
    /// The reference's model directory.
    pub model: String,
    /// The SHA-256 of its actor file.
    pub actor_sha256: String,
    /// The team whose actor is explained.
    pub team: String,
    /// The reference directory.
    pub reference: String,
    /// The reference's antithetic pairs per background row.
    pub reference_pairs_per_background_row: usize,
    /// The case's speed and error.
    pub result: BenchResult,
}

/// Measure every [`default_cases`] case on the stored reference in `reference` (default:
/// `ROOT/tests/data/shap_reference`), its model read from `root`.
pub fn run(
    root: &Path,
    reference: Option<&Path>,
    emit: &mut dyn FnMut(serde_json::Value),
) -> Result<()> {
    let dir = reference
        .map(Path::to_path_buf)
        .unwrap_or_else(|| root.join("tests/data/shap_reference"));
    let stored = StoredReference::load(&dir)?;
    let policy = reference_model(root, &dir, &stored)?;
    let names = policy.obs_layout.names();
    let ex = Explainer::new(&policy.actor, &stored.background)?.with_feature_names(names)?;
    let d = stored.background.inputs();
    for r in bench(&ex, &stored.rows, &stored.attribution, &default_cases(d))? {
        emit(super::record(&ShapRecord {
            what: "shap",
            model: stored.meta.model.clone(),
            actor_sha256: stored.meta.actor_sha256.clone(),
            team: stored.meta.team.clone(),
            reference: dir.display().to_string(),
            reference_pairs_per_background_row: stored.meta.pairs_per_background_row,
            result: r,
        })?);
    }
    Ok(())
}
