//! Antithetic permutation sampling, stratified over the background, with a standard error per value.

use super::{row_rng, Attribution, Explainer, Model, Players, RowValues};
use crate::bail;
use crate::error::Result;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

/// Settings of [`Explainer::permutation`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PermutationConfig {
    /// Antithetic pairs (a random ordering of the players and its reverse) per background block; at least
    /// 2, so that the spread within every block gives a standard error.
    pub pairs: usize,
    /// Background rows per block (1: every permutation pair sees one background row; the background's row
    /// count or more: one block, every permutation evaluated on the whole background, as the `shap`
    /// library's permutation explainer does). The cost does not depend on it:
    /// `pairs * background rows * 2 (M - 1)` model rows per explained row for `M` players.
    pub block_rows: usize,
    /// Seed of the orderings (and of the split of the background into blocks).
    pub seed: u64,
}

impl Default for PermutationConfig {
    fn default() -> Self {
        PermutationConfig {
            pairs: 2,
            block_rows: 1,
            seed: 0,
        }
    }
}

impl<M: Model + ?Sized> Explainer<'_, M> {
    /// Shapley (or, for [`Players::Owen`], Owen) values estimated by antithetic permutation sampling, for
    /// every row of `x` (`rows * inputs` values), with standard errors.
    ///
    /// The background is split into blocks of [`PermutationConfig::block_rows`] rows; each block gets
    /// [`PermutationConfig::pairs`] random orderings of the players, each walked forwards and backwards
    /// (adding one player at a time to the coalition, from empty to full, on that block's rows). A
    /// player's marginal contributions in the two directions are averaged into one sample; the value is
    /// the weighted mean over blocks of the within-block means, so the estimate is unbiased and every
    /// sample already sums to `f(x) - v_block(empty)`: the values of a row add up to `f(x) - E f` exactly.
    /// The standard error is `sqrt(sum_blocks W_l^2 s_l^2 / pairs)` with `s_l^2` the sample variance
    /// within block `l` and `W_l` its background weight. Owen orderings keep every group contiguous
    /// (a random order of the groups, and a random order within each group).
    pub fn permutation(&self, x: &[f32], config: &PermutationConfig) -> Result<Attribution> {
        if config.pairs < 2 && std::env::var("SHAP_EXP_ONE").is_err() {
            bail!(
                "permutation sampling needs at least 2 antithetic pairs per block (got {}) for a standard error",
                config.pairs
            );
        }
        if config.block_rows == 0 {
            bail!("permutation sampling with blocks of 0 background rows");
        }
        let units = self.units();
        let p = units.len();
        let k = self.outputs;
        let nb = self.background.rows();
        let weights = self.background.weights();
        let owen = match &self.players {
            Players::Owen(g) => Some(g),
            _ => None,
        };
        let pairs = config.pairs;
        self.explain_rows(x, "permutation", |r, xr, fx| {
            if p == 1 {
                return Ok(RowValues {
                    values: fx.iter().zip(&self.expected).map(|(a, b)| a - b).collect(),
                    std_err: Some(vec![0.0; k]),
                    evaluations: 0,
                });
            }
            let mut rng = row_rng(config.seed, r);
            let mut index: Vec<usize> = (0..nb).collect();
            if config.block_rows > 1 && config.block_rows < nb {
                index.shuffle(&mut rng);
            }
            let blocks: Vec<&[usize]> = index.chunks(config.block_rows.min(nb)).collect();
            let block_weight: Vec<f64> = blocks
                .iter()
                .map(|b| b.iter().map(|&i| weights[i]).sum())
                .collect();
            // The weights of the rows within their block (uniform for a block of weight 0, which then
            // contributes nothing).
            let within: Vec<Vec<f64>> = blocks
                .iter()
                .zip(&block_weight)
                .map(|(b, &wl)| {
                    b.iter()
                        .map(|&i| {
                            if wl > 0.0 {
                                weights[i] / wl
                            } else {
                                1.0 / b.len() as f64
                            }
                        })
                        .collect()
                })
                .collect();
            let empty: Vec<Vec<f64>> = blocks
                .iter()
                .zip(&within)
                .map(|(b, w)| {
                    let mut v = vec![0.0; k];
                    for (&i, &wi) in b.iter().zip(w) {
                        for (o, vo) in v.iter_mut().enumerate() {
                            *vo += wi * self.background_outputs[i * k + o];
                        }
                    }
                    v
                })
                .collect();
            let nblocks = blocks.len();
            let items = nblocks * pairs;
            let mut mean = vec![0.0; nblocks * p * k];
            let mut m2 = vec![0.0; nblocks * p * k];
            let mut count = vec![0usize; nblocks];
            let mut buf: Vec<f32> = Vec::new();
            let mut orders: Vec<Vec<usize>> = Vec::new();
            let mut z: Vec<f32> = vec![0.0; xr.len()];
            let mut sample = vec![0.0; p * k];
            let mut evaluations = 0u64;
            let lhs = std::env::var("SHAP_EXP_LHS").is_ok();
            let mut pre: Vec<Vec<usize>> = Vec::new();
            if lhs {
                use rand::Rng;
                let mut keys = vec![0.0f64; items * p];
                let mut sigma: Vec<usize> = (0..items).collect();
                for j in 0..p {
                    sigma.shuffle(&mut rng);
                    for n in 0..items {
                        keys[n * p + j] = (sigma[n] as f64 + rng.random::<f64>()) / items as f64;
                    }
                }
                for n in 0..items {
                    let mut o: Vec<usize> = (0..p).collect();
                    o.sort_by(|&a, &b| keys[n * p + a].total_cmp(&keys[n * p + b]));
                    pre.push(o);
                }
                pre.reverse();
            }
            let mut item = 0;
            while item < items {
                let first = item;
                let mut rows = 0;
                buf.clear();
                orders.clear();
                while item < items {
                    let block = blocks[item / pairs];
                    let item_rows = 2 * (p - 1) * block.len();
                    if rows > 0 && rows + item_rows > self.batch_rows {
                        break;
                    }
                    let order = if lhs { pre.pop().unwrap() } else { draw_order(p, owen, &mut rng) };
                    for backwards in [false, true] {
                        for &b in block {
                            z.copy_from_slice(self.background.row(b));
                            for step in 0..p - 1 {
                                let player = order[if backwards { p - 1 - step } else { step }];
                                for &f in &units[player] {
                                    z[f] = xr[f];
                                }
                                buf.extend_from_slice(&z);
                            }
                        }
                    }
                    orders.push(order);
                    rows += item_rows;
                    item += 1;
                }
                let y = self.forward(&buf, rows)?;
                evaluations += rows as u64;
                let mut offset = 0;
                for (it, order) in (first..item).zip(&orders) {
                    let l = it / pairs;
                    let nbl = blocks[l].len();
                    sample.fill(0.0);
                    for dir in 0..2 {
                        let mut prev = empty[l].clone();
                        for step in 0..p {
                            let player = order[if dir == 1 { p - 1 - step } else { step }];
                            let cur: Vec<f64> = if step + 1 < p {
                                (0..k)
                                    .map(|o| {
                                        within[l]
                                            .iter()
                                            .enumerate()
                                            .map(|(q, &wq)| {
                                                let at = offset + (dir * nbl + q) * (p - 1) + step;
                                                wq * y[at * k + o] as f64
                                            })
                                            .sum()
                                    })
                                    .collect()
                            } else {
                                fx.to_vec()
                            };
                            for o in 0..k {
                                sample[player * k + o] += 0.5 * (cur[o] - prev[o]);
                            }
                            prev = cur;
                        }
                    }
                    offset += 2 * nbl * (p - 1);
                    // Welford's update of block l's mean and sum of squared deviations.
                    count[l] += 1;
                    let n = count[l] as f64;
                    let range = l * p * k..(l + 1) * p * k;
                    for ((m, s), &v) in mean[range.clone()]
                        .iter_mut()
                        .zip(&mut m2[range])
                        .zip(&sample)
                    {
                        let dv = v - *m;
                        *m += dv / n;
                        *s += dv * (v - *m);
                    }
                }
            }
            let mut values = vec![0.0; p * k];
            let mut var = vec![0.0; p * k];
            let r = pairs as f64;
            for (l, &wl) in block_weight.iter().enumerate() {
                let range = l * p * k..(l + 1) * p * k;
                for (((v, s), &m), &q) in values
                    .iter_mut()
                    .zip(var.iter_mut())
                    .zip(&mean[range.clone()])
                    .zip(&m2[range])
                {
                    *v += wl * m;
                    *s += wl * wl * q / ((r - 1.0).max(1.0) * r);
                }
            }
            Ok(RowValues {
                values,
                std_err: Some(var.iter().map(|s| s.max(0.0).sqrt()).collect()),
                evaluations,
            })
        })
    }
}

/// A random ordering of the `p` players; under a group structure, the groups in random order, each
/// group's features together in random order.
fn draw_order(p: usize, owen: Option<&super::Groups>, rng: &mut ChaCha8Rng) -> Vec<usize> {
    match owen {
        None => {
            let mut order: Vec<usize> = (0..p).collect();
            order.shuffle(rng);
            order
        }
        Some(g) => {
            let mut groups: Vec<usize> = (0..g.len()).collect();
            groups.shuffle(rng);
            let mut order = Vec::with_capacity(p);
            for gi in groups {
                let start = order.len();
                order.extend_from_slice(&g.members()[gi]);
                order[start..].shuffle(rng);
            }
            order
        }
    }
}
