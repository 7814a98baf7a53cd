//! KernelSHAP (Lundberg & Lee 2017): Shapley-kernel weighted least squares over sampled coalitions.

use super::linalg::solve_symmetric;
use super::{row_rng, Attribution, Explainer, Model, Players, RowValues};
use crate::bail;
use crate::error::Result;
use rand::seq::SliceRandom;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::collections::HashMap;

/// Settings of [`Explainer::kernel`].
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct KernelConfig {
    /// Coalitions per explained row; `None`: `2 M + 2048` for `M` players (the `shap` library's
    /// default). At least `2^M - 2` means every coalition, and then the values are exact.
    pub nsamples: Option<usize>,
    /// Seed of the coalition sampling.
    pub seed: u64,
}

impl KernelConfig {
    /// The coalition budget for `players` players.
    pub fn budget(&self, players: usize) -> usize {
        self.nsamples.unwrap_or(2 * players + 2048)
    }
}

/// Coalitions (`[n][players]` indicators) and their regression weights.
pub(super) struct Design {
    masks: Vec<bool>,
    weights: Vec<f64>,
}

impl Design {
    fn push(&mut self, mask: &[bool], w: f64) {
        self.masks.extend_from_slice(mask);
        self.weights.push(w);
    }
    fn len(&self) -> usize {
        self.weights.len()
    }
}

/// `C(n, k)` in floating point.
fn binomial(n: usize, k: usize) -> f64 {
    (0..k).fold(1.0, |c, i| c * (n - i) as f64 / (i + 1) as f64)
}

/// Choose the coalitions for `p` players and a budget of `nsamples`, as the `shap` library's
/// KernelExplainer does: coalition sizes `s` and `p - s` are enumerated completely, from the smallest,
/// while the budget share their kernel weight earns covers all their coalitions; the remaining budget is
/// drawn at random by size (from the kernel's weights of the remaining sizes), each drawn coalition
/// paired with its complement, repeats adding to the weight of the first draw. With `nsamples >= 2^p - 2`
/// every coalition is used with its exact kernel weight.
pub(super) fn design(p: usize, nsamples: usize, rng: &mut ChaCha8Rng) -> Design {
    let mut d = Design {
        masks: Vec::new(),
        weights: Vec::new(),
    };
    if p < 2 {
        return d;
    }
    if p < 40 && nsamples >= (1usize << p) - 2 {
        let mut mask = vec![false; p];
        for c in 1..(1usize << p) - 1 {
            for (j, m) in mask.iter_mut().enumerate() {
                *m = c >> j & 1 == 1;
            }
            let s = c.count_ones() as usize;
            let w = (p - 1) as f64 / (binomial(p, s) * (s * (p - s)) as f64);
            d.push(&mask, w);
        }
        return d;
    }
    let sizes = (p - 1).div_ceil(2);
    let paired = (p - 1) / 2;
    let mut weight: Vec<f64> = (1..=sizes)
        .map(|s| (p - 1) as f64 / (s * (p - s)) as f64)
        .collect();
    for w in weight.iter_mut().take(paired) {
        *w *= 2.0;
    }
    let total: f64 = weight.iter().sum();
    for w in &mut weight {
        *w /= total;
    }
    let mut left = nsamples as f64;
    let mut remaining = weight.clone();
    let mut full_sizes = 0;
    let mut mask = vec![false; p];
    for s in 1..=sizes {
        let is_paired = s <= paired;
        let count = binomial(p, s) * if is_paired { 2.0 } else { 1.0 };
        if left * remaining[s - 1] / count < 1.0 - 1e-8 {
            break;
        }
        full_sizes += 1;
        left -= count;
        if remaining[s - 1] < 1.0 {
            let scale = 1.0 - remaining[s - 1];
            for r in &mut remaining {
                *r /= scale;
            }
        }
        let w = weight[s - 1] / count;
        for_each_subset(p, s, |subset| {
            mask.fill(false);
            for &j in subset {
                mask[j] = true;
            }
            d.push(&mask, w);
            if is_paired {
                mask.iter_mut().for_each(|m| *m = !*m);
                d.push(&mask, w);
            }
        });
    }
    if full_sizes == sizes {
        return d;
    }
    let fixed = d.len();
    let mut samples_left = nsamples.saturating_sub(fixed);
    let mut size_weight: Vec<f64> = weight.clone();
    for w in size_weight.iter_mut().take(paired) {
        *w /= 2.0;
    }
    let size_weight = &size_weight[full_sizes..];
    let size_total: f64 = size_weight.iter().sum();
    let mut used: HashMap<Vec<u64>, usize> = HashMap::new();
    let mut order: Vec<usize> = (0..p).collect();
    let mut draws = 4 * samples_left;
    while samples_left > 0 && draws > 0 {
        draws -= 1;
        let mut u = rng.random::<f64>() * size_total;
        let index = size_weight
            .iter()
            .position(|&w| {
                u -= w;
                u < 0.0
            })
            .unwrap_or(size_weight.len() - 1);
        let s = index + full_sizes + 1;
        let (chosen, _) = order.partial_shuffle(rng, s);
        mask.fill(false);
        for &j in chosen.iter() {
            mask[j] = true;
        }
        let key = bits(&mask);
        let first = match used.get(&key) {
            Some(&at) => {
                d.weights[at] += 1.0;
                Some(at)
            }
            None => {
                used.insert(key, d.len());
                samples_left -= 1;
                d.push(&mask, 1.0);
                None
            }
        };
        if samples_left > 0 && s <= paired {
            mask.iter_mut().for_each(|m| *m = !*m);
            match first {
                Some(at) => d.weights[at + 1] += 1.0,
                None => {
                    samples_left -= 1;
                    d.push(&mask, 1.0);
                }
            }
        }
    }
    let weight_left: f64 = weight[full_sizes..].iter().sum();
    let sampled: f64 = d.weights[fixed..].iter().sum();
    if sampled > 0.0 {
        for w in &mut d.weights[fixed..] {
            *w *= weight_left / sampled;
        }
    }
    d
}

/// A coalition as bits, for recognising repeats.
fn bits(mask: &[bool]) -> Vec<u64> {
    mask.chunks(64)
        .map(|c| {
            c.iter()
                .enumerate()
                .fold(0u64, |b, (i, &m)| b | (m as u64) << i)
        })
        .collect()
}

/// Call `f` with every `s`-subset of `0..p` in lexicographic order.
fn for_each_subset(p: usize, s: usize, mut f: impl FnMut(&[usize])) {
    let mut idx: Vec<usize> = (0..s).collect();
    loop {
        f(&idx);
        let Some(i) = (0..s).rev().find(|&i| idx[i] != i + p - s) else {
            return;
        };
        idx[i] += 1;
        for j in i + 1..s {
            idx[j] = idx[j - 1] + 1;
        }
    }
}

/// The constrained weighted least-squares fit: minimise `sum_i w_i (y_i - z_i . phi)^2` subject to
/// `sum phi = delta`, per output, with the last player eliminated through the constraint.
/// `y` is `[n][k]` (`v(S) - E f`), `delta` is `[k]` (`f(x) - E f`); returns `[p][k]`.
pub(super) fn constrained_fit(
    d: &Design,
    p: usize,
    y: &[f64],
    delta: &[f64],
    k: usize,
) -> Vec<f64> {
    let n = p - 1;
    let mut a = vec![0.0; n * n];
    let mut rhs = vec![0.0; n * k];
    let mut row = vec![0.0; n];
    for (i, (z, &w)) in d.masks.chunks(p).zip(&d.weights).enumerate() {
        let last = z[p - 1] as u8 as f64;
        for (r, &zj) in row.iter_mut().zip(z) {
            *r = zj as u8 as f64 - last;
        }
        for (j, &rj) in row.iter().enumerate() {
            if rj == 0.0 {
                continue;
            }
            let wr = w * rj;
            for (aj, &rl) in a[j * n..(j + 1) * n].iter_mut().zip(&row) {
                *aj += wr * rl;
            }
            for o in 0..k {
                rhs[j * k + o] += wr * (y[i * k + o] - last * delta[o]);
            }
        }
    }
    let beta = solve_symmetric(&a, n, &rhs, k);
    let mut phi = Vec::with_capacity(p * k);
    phi.extend_from_slice(&beta);
    for o in 0..k {
        let s: f64 = (0..n).map(|j| beta[j * k + o]).sum();
        phi.push(delta[o] - s);
    }
    phi
}

impl<M: Model + ?Sized> Explainer<'_, M> {
    /// KernelSHAP values for every row of `x` (`rows * inputs` values): the coalitions chosen by the
    /// Shapley kernel with paired sampling, `v(S)` of each over the whole background, then the weighted
    /// least-squares fit under the efficiency constraint (no L1 pruning). For features or groups, not
    /// [`Players::Owen`].
    pub fn kernel(&self, x: &[f32], config: &KernelConfig) -> Result<Attribution> {
        if let Players::Owen(_) = self.players {
            bail!("KernelSHAP does not compute Owen values (use the exact or the permutation explainer)");
        }
        let units = self.units();
        let p = units.len();
        let k = self.outputs;
        let nb = self.background.rows() as u64;
        let budget = config.budget(p);
        if budget == 0 && p > 1 {
            bail!("KernelSHAP with nsamples 0");
        }
        self.explain_rows(x, "kernel", |r, xr, fx| {
            let delta: Vec<f64> = fx.iter().zip(&self.expected).map(|(a, b)| a - b).collect();
            if p == 1 {
                return Ok(RowValues {
                    values: delta,
                    std_err: None,
                    evaluations: 0,
                });
            }
            let mut rng = row_rng(config.seed, r);
            let d = design(p, budget, &mut rng);
            let mut v = self.coalition_values(xr, d.len(), |c, mask| {
                for (z, u) in d.masks[c * p..(c + 1) * p].iter().zip(&units) {
                    if *z {
                        for &f in u {
                            mask[f] = true;
                        }
                    }
                }
            })?;
            for (vc, e) in v.iter_mut().zip(self.expected.iter().cycle()) {
                *vc -= e;
            }
            Ok(RowValues {
                values: constrained_fit(&d, p, &v, &delta, k),
                std_err: None,
                evaluations: d.len() as u64 * nb,
            })
        })
    }
}
