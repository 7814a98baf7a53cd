//! Antithetic permutation sampling, stratified over the background, with a standard error per value.

use super::{row_rng, Attribution, Explainer, Groups, Model, Players, RowValues};
use crate::bail;
use crate::error::Result;
use rand::seq::{index, SliceRandom};
use rand_chacha::ChaCha8Rng;

/// Settings of [`Explainer::permutation`].
#[derive(Debug, Clone, PartialEq)]
pub struct PermutationConfig {
    /// Antithetic pairs (a random ordering of the players and its reverse) per background block, on
    /// average: `round(pairs * blocks)` pairs in all, every block getting `floor(pairs)` of them and a
    /// random choice of blocks one more. At least 1, and some block must get two pairs or more: the
    /// standard error comes from the spread within such blocks.
    pub pairs: f64,
    /// Background rows per block (1: every permutation pair sees one background row; the background's row
    /// count or more: one block, every permutation evaluated on the whole background, as the `shap`
    /// library's permutation explainer does). The cost does not depend on it:
    /// `pairs * background rows * 2 (M - 1)` model rows per explained row for `M` players.
    pub block_rows: usize,
    /// Seed of the orderings (and of the blocks).
    pub seed: u64,
}

impl Default for PermutationConfig {
    /// 1.25 pairs per background row, one row per block.
    fn default() -> Self {
        PermutationConfig {
            pairs: 1.25,
            block_rows: 1,
            seed: 0,
        }
    }
}

impl PermutationConfig {
    /// `pairs` antithetic pairs per background row, one row per block, seed 0.
    pub fn pairs(pairs: f64) -> Self {
        PermutationConfig {
            pairs,
            ..PermutationConfig::default()
        }
    }
}

/// How many pairs every block gets, and which blocks the standard error can be estimated in.
fn allocate(
    pairs: f64,
    blocks: usize,
    rng: &mut ChaCha8Rng,
) -> std::result::Result<Vec<usize>, String> {
    if !(pairs.is_finite() && pairs >= 1.0) {
        return Err(format!(
            "permutation sampling needs at least 1 antithetic pair per block (got {pairs})"
        ));
    }
    let total = (pairs * blocks as f64).round() as usize;
    let base = total / blocks;
    let extra = total - base * blocks;
    let mut count = vec![base; blocks];
    for b in index::sample(rng, blocks, extra) {
        count[b] += 1;
    }
    if count.iter().all(|&c| c < 2) {
        return Err(format!(
            "{pairs} antithetic pairs per block over {blocks} blocks leave no block with 2 pairs, which the standard error needs"
        ));
    }
    Ok(count)
}

impl<M: Model + ?Sized> Explainer<'_, M> {
    /// Shapley (or, for [`Players::Owen`], Owen) values estimated by antithetic permutation sampling, for
    /// every row of `x` (`rows * inputs` values), with standard errors.
    ///
    /// The background is split into blocks of [`PermutationConfig::block_rows`] rows (strata); each block
    /// gets its share of [`PermutationConfig::pairs`] random orderings of the players, each walked
    /// forwards and backwards (adding one player at a time to the coalition, from empty to full, on that
    /// block's rows). A player's marginal contributions in the two directions are averaged into one
    /// sample; the value is the weighted mean over blocks of the within-block means `m_l`, unbiased, and
    /// every sample already sums to `f(x) - v_block(empty)`, so the values of a row add up to
    /// `f(x) - E f` exactly. The variance is estimated as `sum_l W_l^2 s_l^2 / n_l`, with `W_l` the
    /// block's background weight, `n_l` its pairs and `s_l^2` its sample variance, or, for a block with a
    /// single pair, the pooled variance of the blocks with several. Owen orderings keep every group
    /// contiguous (a random order of the groups, and a random order within each group).
    pub fn permutation(&self, x: &[f32], config: &PermutationConfig) -> Result<Attribution> {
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
        let block_rows = config.block_rows.min(nb);
        let nblocks = nb.div_ceil(block_rows);
        // Fail before any work when the allocation is impossible (it depends on the counts only).
        allocate(config.pairs, nblocks, &mut row_rng(config.seed, 0))
            .map_err(crate::error::Error::Invalid)?;
        self.explain_rows(x, "permutation", |r, xr, fx| {
            if p == 1 {
                return Ok(RowValues {
                    values: fx.iter().zip(&self.expected).map(|(a, b)| a - b).collect(),
                    std_err: Some(vec![0.0; k]),
                    evaluations: 0,
                });
            }
            let mut rng = row_rng(config.seed, r);
            let mut order_of_rows: Vec<usize> = (0..nb).collect();
            if block_rows > 1 && block_rows < nb {
                order_of_rows.shuffle(&mut rng);
            }
            let blocks: Vec<&[usize]> = order_of_rows.chunks(block_rows).collect();
            let count =
                allocate(config.pairs, nblocks, &mut rng).map_err(crate::error::Error::Invalid)?;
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
            // One item per pair: its block.
            let items: Vec<usize> = count
                .iter()
                .enumerate()
                .flat_map(|(l, &c)| std::iter::repeat_n(l, c))
                .collect();
            let mut mean = vec![0.0; nblocks * p * k];
            let mut m2 = vec![0.0; nblocks * p * k];
            let mut seen = vec![0usize; nblocks];
            let mut buf: Vec<f32> = Vec::new();
            let mut orders: Vec<Vec<usize>> = Vec::new();
            let mut z: Vec<f32> = vec![0.0; xr.len()];
            let mut sample = vec![0.0; p * k];
            let mut prev = vec![0.0; k];
            let mut cur = vec![0.0; k];
            let mut evaluations = 0u64;
            let mut next = 0;
            while next < items.len() {
                let first = next;
                let mut rows = 0;
                buf.clear();
                orders.clear();
                while next < items.len() {
                    let block = blocks[items[next]];
                    let item_rows = 2 * (p - 1) * block.len();
                    if rows > 0 && rows + item_rows > self.batch_rows {
                        break;
                    }
                    let order = draw_order(p, owen, &mut rng);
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
                    next += 1;
                }
                let y = self.forward(&buf, rows)?;
                evaluations += rows as u64;
                let mut offset = 0;
                for (&l, order) in items[first..next].iter().zip(&orders) {
                    let nbl = blocks[l].len();
                    sample.fill(0.0);
                    for dir in 0..2 {
                        prev.copy_from_slice(&empty[l]);
                        for step in 0..p {
                            let player = order[if dir == 1 { p - 1 - step } else { step }];
                            if step + 1 < p {
                                cur.fill(0.0);
                                for (q, &wq) in within[l].iter().enumerate() {
                                    let at = (offset + (dir * nbl + q) * (p - 1) + step) * k;
                                    for (c, &v) in cur.iter_mut().zip(&y[at..at + k]) {
                                        *c += wq * v as f64;
                                    }
                                }
                            } else {
                                cur.copy_from_slice(fx);
                            }
                            for o in 0..k {
                                sample[player * k + o] += 0.5 * (cur[o] - prev[o]);
                            }
                            std::mem::swap(&mut prev, &mut cur);
                        }
                    }
                    offset += 2 * nbl * (p - 1);
                    // Welford's update of block l's mean and sum of squared deviations.
                    seen[l] += 1;
                    let n = seen[l] as f64;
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
            // The pooled within-block variance, for the blocks with a single pair.
            let dof: usize = count.iter().filter(|&&c| c >= 2).map(|c| c - 1).sum();
            let mut pooled = vec![0.0; p * k];
            for (l, &c) in count.iter().enumerate() {
                if c >= 2 {
                    for (s, &q) in pooled.iter_mut().zip(&m2[l * p * k..(l + 1) * p * k]) {
                        *s += q / dof as f64;
                    }
                }
            }
            let mut values = vec![0.0; p * k];
            let mut var = vec![0.0; p * k];
            for (l, (&wl, &c)) in block_weight.iter().zip(&count).enumerate() {
                let range = l * p * k..(l + 1) * p * k;
                let n = c as f64;
                for ((((v, s), &m), &q), &pool) in values
                    .iter_mut()
                    .zip(var.iter_mut())
                    .zip(&mean[range.clone()])
                    .zip(&m2[range])
                    .zip(&pooled)
                {
                    *v += wl * m;
                    let s2 = if c >= 2 { q / (n - 1.0) } else { pool };
                    *s += wl * wl * s2 / n;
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
fn draw_order(p: usize, owen: Option<&Groups>, rng: &mut ChaCha8Rng) -> Vec<usize> {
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
