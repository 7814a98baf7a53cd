//! Speed and accuracy of the explainers against a high-precision Monte Carlo reference.

use super::{
    Attribution, Explainer, KernelConfig, Method, Model, PermutationConfig, MAX_EXACT_PLAYERS,
};
use crate::error::Result;
use serde::Serialize;
use std::time::Instant;

/// The seed of [`reference()`], kept apart from the seeds the explainers are benchmarked with (which
/// would otherwise share their first orderings with the reference and look more accurate than they are).
pub const REFERENCE_SEED: u64 = 0x5245_4645_5245_4e43;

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

/// A high-precision reference for the rows of `x`: antithetic permutation sampling with `pairs` pairs per
/// background row, seeded by [`REFERENCE_SEED`]. Compute it once (thousands of pairs in total per row)
/// and store it; its `std_err` says how precise it is.
pub fn reference<M: Model + ?Sized>(
    explainer: &Explainer<'_, M>,
    x: &[f32],
    pairs: usize,
) -> Result<Attribution> {
    explainer.permutation(
        x,
        &PermutationConfig {
            pairs: pairs as f64,
            block_rows: 1,
            seed: REFERENCE_SEED,
        },
    )
}

/// The cases of `swarmlens bench --what shap`: KernelSHAP at its default budget, antithetic permutation
/// sampling stratified over the background at 1.25, 2 and 4 pairs per background row, the same with every
/// permutation on the whole background (as the `shap` library does) at 2 pairs, and exact enumeration when
/// there are at most 12 players.
pub fn default_cases(players: usize) -> Vec<BenchCase> {
    let mut cases = vec![BenchCase {
        name: "kernel nsamples=2M+2048".into(),
        method: Method::Kernel(KernelConfig::default()),
    }];
    for pairs in [1.25, 2.0, 4.0] {
        cases.push(BenchCase {
            name: format!("permutation pairs={pairs} block_rows=1"),
            method: Method::Permutation(PermutationConfig::pairs(pairs)),
        });
    }
    cases.push(BenchCase {
        name: "permutation pairs=2 block_rows=all".into(),
        method: Method::Permutation(PermutationConfig {
            pairs: 2.0,
            block_rows: usize::MAX,
            ..PermutationConfig::default()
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
                background_rows: explainer.background.rows(),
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
