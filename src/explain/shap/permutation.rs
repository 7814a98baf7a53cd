//! Antithetic permutation sampling over the background, with a standard error per value.

use super::{row_rng, Attribution, Explainer, Groups, Model, Players, RowValues};
use crate::bail;
use crate::error::Result;
use rand::seq::{index, SliceRandom};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// The default antithetic pairs per background row of [`PermutationConfig::default`]: at 100 background
/// rows, 130 pairs per explained row, one on every background row and a second one on 30 of them, which
/// give the standard errors 30 degrees of freedom (at 1.1 pairs, 10 degrees of freedom leave only 83% of
/// the values of the shipped pursuit prey actor within 2 standard errors of the reference; at 1.3, 90%).
pub const DEFAULT_PAIRS: f64 = 1.3;

/// Settings of [`Explainer::permutation`].
#[derive(Debug, Clone, PartialEq)]
pub struct PermutationConfig {
    /// Antithetic pairs (a random ordering of the players and its reverse) per background block, on
    /// average.
    ///
    /// - At least 1 (*stratified design*): `round(pairs * blocks)` pairs in all, every block getting
    ///   `floor(pairs)` of them and a random choice of blocks one more; some block must get two pairs or
    ///   more, since the standard error comes from the spread within such blocks.
    /// - Below 1 (*sampled design*): `round(pairs * blocks)` blocks (at least 3) are drawn with probability
    ///   proportional to their background weight (systematic sampling over a random order of the blocks),
    ///   one pair on each, and the mean of the pairs is corrected by the background's outputs as a control
    ///   variate (their exact mean `E f` is known), which also makes the values add up exactly.
    pub pairs: f64,
    /// Background rows per block (1: every permutation pair sees one background row; the background's row
    /// count or more: one block, every permutation evaluated on the whole background, as the `shap`
    /// library's permutation explainer does). The cost does not depend on it: about
    /// `pairs * background rows * 2 (M - 1)` model rows per explained row for `M` players.
    pub block_rows: usize,
    /// Seed of the orderings (and of the blocks).
    pub seed: u64,
    /// Stratify the orderings of an explained row over the positions (a Latin hypercube): every player's
    /// position in its `n` orderings is spread over the `n` equal slices of the positions instead of being
    /// drawn independently, each ordering on its own still uniformly random. Otherwise independent
    /// orderings.
    pub stratified: bool,
}

impl Default for PermutationConfig {
    /// [`DEFAULT_PAIRS`] pairs per background row (stratified design), one row per block, stratified
    /// orderings, seed 0: about 5% relative RMS error on the shipped pursuit prey actor at 100 background
    /// rows (`swarmlens bench --what shap`).
    fn default() -> Self {
        PermutationConfig {
            pairs: DEFAULT_PAIRS,
            block_rows: 1,
            seed: 0,
            stratified: true,
        }
    }
}

impl PermutationConfig {
    /// `Ok` when these settings can explain against a background of `background_rows` rows: the
    /// `pairs` and block size give some block two pairs (stratified design) or at least three pairs
    /// (sampled design). [`Explainer::permutation`] checks the same before it starts.
    pub fn check(&self, background_rows: usize) -> Result<()> {
        self.blocks(background_rows).map(|_| ())
    }

    /// The rows per block and the number of blocks for a background of `background_rows` rows, once
    /// the settings are checked.
    fn blocks(&self, background_rows: usize) -> Result<(usize, usize)> {
        if self.block_rows == 0 {
            bail!("permutation sampling with blocks of 0 background rows");
        }
        let block_rows = self.block_rows.min(background_rows.max(1));
        let blocks = background_rows.div_ceil(block_rows);
        check(self, blocks)?;
        Ok((block_rows, blocks))
    }

    /// `pairs` antithetic pairs per background row, one row per block, stratified orderings, seed 0.
    pub fn pairs(pairs: f64) -> Self {
        PermutationConfig {
            pairs,
            ..PermutationConfig::default()
        }
    }

    /// `pairs` pairs per background row with independent orderings (the plain antithetic estimator).
    pub fn plain(pairs: f64) -> Self {
        PermutationConfig {
            pairs,
            stratified: false,
            ..PermutationConfig::default()
        }
    }
}

/// How many pairs every block gets (stratified design), and which blocks the standard error can be
/// estimated in.
fn allocate(
    pairs: f64,
    blocks: usize,
    rng: &mut ChaCha8Rng,
) -> std::result::Result<Vec<usize>, String> {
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

/// The number of pairs of the sampled design (`pairs < 1`), or why there is none.
fn sampled_pairs(pairs: f64, blocks: usize) -> std::result::Result<usize, String> {
    let n = (pairs * blocks as f64).round() as usize;
    if n < 3 {
        return Err(format!(
            "{pairs} antithetic pairs per block over {blocks} blocks are {n} pairs; the sampled design needs at least 3 (for the control variate and the standard error)"
        ));
    }
    Ok(n)
}

/// Check the settings (they depend on the counts only).
fn check(config: &PermutationConfig, blocks: usize) -> Result<()> {
    let pairs = config.pairs;
    if !(pairs.is_finite() && pairs > 0.0) {
        bail!("permutation sampling needs a positive number of antithetic pairs per block (got {pairs})");
    }
    let r = if pairs >= 1.0 {
        allocate(pairs, blocks, &mut row_rng(config.seed, 0)).map(|_| ())
    } else {
        sampled_pairs(pairs, blocks).map(|_| ())
    };
    r.map_err(crate::error::Error::Invalid)
}

/// `n` draws from the blocks with probability proportional to `weights` (summing to 1): systematic
/// sampling over a random order, so that a block is drawn `floor(n w)` or `ceil(n w)` times.
fn systematic(weights: &[f64], n: usize, rng: &mut ChaCha8Rng) -> Vec<usize> {
    let mut order: Vec<usize> = (0..weights.len()).collect();
    order.shuffle(rng);
    let total: f64 = weights.iter().sum();
    let u: f64 = rng.random();
    let mut picks = Vec::with_capacity(n);
    let mut cum = 0.0;
    for &l in &order {
        cum += weights[l] / total;
        while picks.len() < n && (u + picks.len() as f64) / (n as f64) < cum {
            picks.push(l);
        }
    }
    // rounding can leave the last point just past the end
    let last = order
        .iter()
        .rev()
        .find(|&&l| weights[l] > 0.0)
        .copied()
        .unwrap_or(0);
    picks.resize(n, last);
    picks
}

/// `n` random orderings of the `p` players; under a group structure the groups in random order, each
/// group's features together in random order. Stratified: every player's key (its uniform position) is
/// a Latin hypercube over the `n` orderings.
fn orderings(
    n: usize,
    p: usize,
    owen: Option<&Groups>,
    stratified: bool,
    rng: &mut ChaCha8Rng,
) -> Vec<Vec<usize>> {
    if !stratified {
        return (0..n).map(|_| draw_order(p, owen, rng)).collect();
    }
    // keys[i][j]: the uniform key of player (or group) j in ordering i
    let keys = |m: usize, rng: &mut ChaCha8Rng| -> Vec<Vec<f64>> {
        let mut strata: Vec<usize> = (0..n).collect();
        let columns: Vec<Vec<f64>> = (0..m)
            .map(|_| {
                strata.shuffle(rng);
                strata
                    .iter()
                    .map(|&s| (s as f64 + rng.random::<f64>()) / n as f64)
                    .collect()
            })
            .collect();
        (0..n)
            .map(|i| columns.iter().map(|c| c[i]).collect())
            .collect()
    };
    let sort = |ids: &mut [usize], key: &[f64]| ids.sort_by(|&a, &b| key[a].total_cmp(&key[b]));
    match owen {
        None => {
            let k = keys(p, rng);
            k.iter()
                .map(|ki| {
                    let mut order: Vec<usize> = (0..p).collect();
                    sort(&mut order, ki);
                    order
                })
                .collect()
        }
        Some(g) => {
            let kg = keys(g.len(), rng);
            let kf = keys(p, rng);
            kg.iter()
                .zip(&kf)
                .map(|(kgi, kfi)| {
                    let mut groups: Vec<usize> = (0..g.len()).collect();
                    sort(&mut groups, kgi);
                    let mut order = Vec::with_capacity(p);
                    for gi in groups {
                        let start = order.len();
                        order.extend_from_slice(&g.members()[gi]);
                        sort(&mut order[start..], kfi);
                    }
                    order
                })
                .collect()
        }
    }
}

/// One walk: ordering `item`'s players that are active on background row `row`, added one at a time
/// (forwards or backwards), from the background row to the explained row.
struct Walk {
    item: usize,
    row: usize,
    /// Weight of the row within its block.
    weight: f64,
    /// The active players in walk order: `active[start..start + len]`.
    start: usize,
    len: usize,
}

impl<M: Model + ?Sized> Explainer<'_, M> {
    /// Shapley (or, for [`Players::Owen`], Owen) values estimated by antithetic permutation sampling, for
    /// every row of `x` (`rows * inputs` values), with standard errors.
    ///
    /// The background is split into blocks of [`PermutationConfig::block_rows`] rows (strata). Each
    /// antithetic pair is a random ordering of the players walked forwards and backwards on one block's
    /// rows: starting from the background row, the players are added one at a time until the coalition
    /// is the explained row. A player's marginal contributions in the two directions are averaged into
    /// one sample (antithetic sampling: the average is exact for any game without interactions of three
    /// players or more), and every sample adds up to `f(x) - v_block(empty)`.
    ///
    /// - Stratified design ([`PermutationConfig::pairs`] at least 1): every block gets its share of the
    ///   pairs; the value is the weighted mean over blocks of the within-block means `m_l`, unbiased, and
    ///   adds up to `f(x) - E f` exactly. Its variance is estimated as `sum_l W_l^2 s_l^2 / n_l`, with
    ///   `W_l` the block's weight, `n_l` its pairs and `s_l^2` its sample variance, or, for a block with a
    ///   single pair, the pooled variance of the blocks with several.
    /// - Sampled design (below 1): the blocks of the pairs are drawn by weight, and the mean `Y_j` of the
    ///   samples is corrected with the control variate `S = f(x) - v_block(empty)`, whose mean over the
    ///   background `f(x) - E f` is known: `phi_j = mean Y_j - b_j (mean S - (f(x) - E f))`, `b_j` the
    ///   regression slope of `Y_j` on `S` (the slopes sum to 1, so the values add up exactly). The
    ///   standard error is that of the regression residuals as if the rows were drawn with replacement:
    ///   conservative on average (1.3 to 1.6 times the actual error in `tests/shap_reference.rs` and on
    ///   the pursuit actor).
    ///
    /// A player whose features are equal in the explained row and a background row (e.g. zero padding)
    /// is a null player of that row's game: it is skipped in that row's walks (no model evaluation; its
    /// contribution is zero and the others' are unchanged). For an MLP the walks update the first
    /// layer's pre-activation one column at a time and evaluate only the later layers. Owen orderings
    /// keep every group contiguous.
    pub fn permutation(&self, x: &[f32], config: &PermutationConfig) -> Result<Attribution> {
        let units = self.units();
        let p = units.len();
        let k = self.outputs;
        let d = self.inputs();
        let nb = self.background.rows();
        let weights = self.background.weights();
        let owen = match &self.players {
            Players::Owen(g) => Some(g),
            _ => None,
        };
        let (block_rows, nblocks) = config.blocks(nb)?;
        let sampled = config.pairs < 1.0;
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
            let block_weight: Vec<f64> = blocks
                .iter()
                .map(|b| b.iter().map(|&i| weights[i]).sum())
                .collect();
            // One block per pair.
            let (items, count) = if sampled {
                let n =
                    sampled_pairs(config.pairs, nblocks).map_err(crate::error::Error::Invalid)?;
                let items = systematic(&block_weight, n, &mut rng);
                let mut count = vec![0; nblocks];
                items.iter().for_each(|&l| count[l] += 1);
                (items, count)
            } else {
                let count = allocate(config.pairs, nblocks, &mut rng)
                    .map_err(crate::error::Error::Invalid)?;
                let items: Vec<usize> = count
                    .iter()
                    .enumerate()
                    .flat_map(|(l, &c)| std::iter::repeat_n(l, c))
                    .collect();
                (items, count)
            };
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
            // v_block(empty) of every block.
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
            let orders = orderings(items.len(), p, owen, config.stratified, &mut rng);
            // The players active on every background row (null players are left out of its walks).
            let is_active: Vec<bool> = (0..nb)
                .flat_map(|b| {
                    let row = self.background.row(b);
                    units
                        .iter()
                        .map(move |u| u.iter().any(|&f| row[f] != xr[f]))
                })
                .collect();
            // The walks, forwards then backwards for every pair.
            let mut active: Vec<usize> = Vec::new();
            let mut walks: Vec<Walk> = Vec::with_capacity(2 * items.len() * block_rows);
            for (item, (&l, order)) in items.iter().zip(&orders).enumerate() {
                for backwards in [false, true] {
                    for (&b, &w) in blocks[l].iter().zip(&within[l]) {
                        let on = &is_active[b * p..(b + 1) * p];
                        let start = active.len();
                        if backwards {
                            active.extend(order.iter().rev().filter(|&&j| on[j]));
                        } else {
                            active.extend(order.iter().filter(|&&j| on[j]));
                        }
                        walks.push(Walk {
                            item,
                            row: b,
                            weight: w,
                            start,
                            len: active.len() - start,
                        });
                    }
                }
            }
            // Evaluate the walks in batches of whole walks; accumulate every pair's sample.
            let mut samples = vec![0.0; items.len() * p * k];
            let mut evaluations = 0u64;
            let mut buf: Vec<f32> = Vec::new();
            let mut z: Vec<f32> = Vec::new();
            let mut prev = vec![0.0; k];
            let mut next = 0;
            while next < walks.len() {
                let first = next;
                let mut rows = 0;
                buf.clear();
                while next < walks.len() {
                    let walk = &walks[next];
                    let walk_rows = walk.len.saturating_sub(1);
                    if rows > 0 && rows + walk_rows > self.batch_rows {
                        break;
                    }
                    let bg = self.background.row(walk.row);
                    let steps = &active[walk.start..walk.start + walk_rows];
                    // the coalition after each step but the last (the last is x itself)
                    match &self.split {
                        Some(split) => {
                            let hw = split.hidden();
                            z.clear();
                            z.extend_from_slice(&self.background_pre[walk.row * hw..][..hw]);
                            for &j in steps {
                                for &f in &units[j] {
                                    let dv = xr[f] - bg[f];
                                    for (hv, &c) in z.iter_mut().zip(split.column(f)) {
                                        *hv += c * dv;
                                    }
                                }
                                buf.extend_from_slice(&z);
                            }
                        }
                        None => {
                            z.clear();
                            z.extend_from_slice(bg);
                            for &j in steps {
                                for &f in &units[j] {
                                    z[f] = xr[f];
                                }
                                buf.extend_from_slice(&z);
                            }
                        }
                    }
                    rows += walk_rows;
                    next += 1;
                }
                let y = self.forward_walk_rows(&mut buf, rows, d)?;
                evaluations += rows as u64;
                let mut offset = 0;
                for walk in &walks[first..next] {
                    let sample = &mut samples[walk.item * p * k..(walk.item + 1) * p * k];
                    prev.copy_from_slice(
                        &self.background_outputs[walk.row * k..(walk.row + 1) * k],
                    );
                    let players = &active[walk.start..walk.start + walk.len];
                    for (t, &j) in players.iter().enumerate() {
                        for (o, pv) in prev.iter_mut().enumerate() {
                            let cur = if t + 1 < walk.len {
                                y[(offset + t) * k + o] as f64
                            } else {
                                fx[o]
                            };
                            sample[j * k + o] += 0.5 * walk.weight * (cur - *pv);
                            *pv = cur;
                        }
                    }
                    offset += walk.len.saturating_sub(1);
                }
            }
            let (values, var) = if sampled {
                let s: Vec<Vec<f64>> = items
                    .iter()
                    .map(|&l| fx.iter().zip(&empty[l]).map(|(a, b)| a - b).collect())
                    .collect();
                let target: Vec<f64> = fx.iter().zip(&self.expected).map(|(a, b)| a - b).collect();
                control_variate(&samples, &s, &target, p, k)
            } else {
                stratified_estimate(&samples, &items, &count, &block_weight, p, k)
            };
            Ok(RowValues {
                values,
                std_err: Some(var.iter().map(|s| s.max(0.0).sqrt()).collect()),
                evaluations,
            })
        })
    }

    /// The model's outputs on a batch of walk rows: pre-activations for a split MLP (overwritten), inputs
    /// otherwise.
    fn forward_walk_rows(&self, buf: &mut [f32], rows: usize, d: usize) -> Result<Vec<f32>> {
        let Some(split) = &self.split else {
            return self.forward(&buf[..rows * d], rows);
        };
        if rows == 0 {
            return Ok(Vec::new());
        }
        self.finite(split.forward_pre(buf, rows)?)
    }
}

/// The stratified design's values and variances from the samples `[item][player][output]`.
fn stratified_estimate(
    samples: &[f64],
    items: &[usize],
    count: &[usize],
    block_weight: &[f64],
    p: usize,
    k: usize,
) -> (Vec<f64>, Vec<f64>) {
    let nblocks = count.len();
    let n = p * k;
    // Welford's update of every block's mean and sum of squared deviations.
    let mut mean = vec![0.0; nblocks * n];
    let mut m2 = vec![0.0; nblocks * n];
    let mut seen = vec![0usize; nblocks];
    for (i, &l) in items.iter().enumerate() {
        seen[l] += 1;
        let c = seen[l] as f64;
        let range = l * n..(l + 1) * n;
        for ((m, s), &v) in mean[range.clone()]
            .iter_mut()
            .zip(&mut m2[range])
            .zip(&samples[i * n..(i + 1) * n])
        {
            let dv = v - *m;
            *m += dv / c;
            *s += dv * (v - *m);
        }
    }
    // The pooled within-block variance, for the blocks with a single pair.
    let dof: usize = count.iter().filter(|&&c| c >= 2).map(|c| c - 1).sum();
    let mut pooled = vec![0.0; n];
    for (l, &c) in count.iter().enumerate() {
        if c >= 2 {
            for (s, &q) in pooled.iter_mut().zip(&m2[l * n..(l + 1) * n]) {
                *s += q / dof as f64;
            }
        }
    }
    let mut values = vec![0.0; n];
    let mut var = vec![0.0; n];
    for (l, (&wl, &c)) in block_weight.iter().zip(count).enumerate() {
        if c == 0 {
            continue;
        }
        let range = l * n..(l + 1) * n;
        let nl = c as f64;
        for ((((v, s), &m), &q), &pool) in values
            .iter_mut()
            .zip(var.iter_mut())
            .zip(&mean[range.clone()])
            .zip(&m2[range])
            .zip(&pooled)
        {
            *v += wl * m;
            let s2 = if c >= 2 { q / (nl - 1.0) } else { pool };
            *s += wl * wl * s2 / nl;
        }
    }
    (values, var)
}

/// The sampled design's values and variances: the mean of the samples `[item][player][output]`
/// corrected by the control variate `s[item][output]` (every sample's sum over players), whose exact mean
/// is `target[output]`.
fn control_variate(
    samples: &[f64],
    s: &[Vec<f64>],
    target: &[f64],
    p: usize,
    k: usize,
) -> (Vec<f64>, Vec<f64>) {
    let n = s.len();
    let nf = n as f64;
    let mut values = vec![0.0; p * k];
    let mut var = vec![0.0; p * k];
    for o in 0..k {
        let s_mean = s.iter().map(|v| v[o]).sum::<f64>() / nf;
        let ss: f64 = s.iter().map(|v| (v[o] - s_mean).powi(2)).sum();
        let gap = s_mean - target[o];
        for j in 0..p {
            let y = |i: usize| samples[(i * p + j) * k + o];
            let y_mean = (0..n).map(y).sum::<f64>() / nf;
            let cov: f64 = (0..n).map(|i| (y(i) - y_mean) * (s[i][o] - s_mean)).sum();
            // without spread in S (all blocks alike) the gap is shared equally
            let slope = if ss > 1e-20 * nf * (1.0 + s_mean * s_mean) {
                cov / ss
            } else {
                1.0 / p as f64
            };
            values[j * k + o] = y_mean - slope * gap;
            let resid: f64 = (0..n)
                .map(|i| (y(i) - y_mean - slope * (s[i][o] - s_mean)).powi(2))
                .sum();
            var[j * k + o] = resid / ((nf - 2.0).max(1.0) * nf);
        }
    }
    (values, var)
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
