//! The background distribution that absent features are drawn from: a sample of recorded observations,
//! optionally summarised by weighted k-means.

use crate::bail;
use crate::error::Result;
use rand::seq::index::sample;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The default number of background rows (the paper's protocol: 100 random observations).
pub const DEFAULT_BACKGROUND_ROWS: usize = 100;

/// Weighted background rows (`rows * inputs` values, weights summing to 1).
#[derive(Debug, Clone, PartialEq)]
pub struct Background {
    data: Vec<f32>,
    weights: Vec<f64>,
    inputs: usize,
}

impl Background {
    /// All rows of `data` (`rows * inputs` values), equally weighted.
    pub fn new(data: Vec<f32>, inputs: usize) -> Result<Self> {
        let rows = check_rows(&data, inputs)?;
        Ok(Background {
            data,
            weights: vec![1.0 / rows as f64; rows],
            inputs,
        })
    }

    /// Rows with weights (any positive scale; they are normalised to sum to 1).
    pub fn weighted(data: Vec<f32>, inputs: usize, weights: Vec<f64>) -> Result<Self> {
        let rows = check_rows(&data, inputs)?;
        if weights.len() != rows {
            bail!("{} background weights for {rows} rows", weights.len());
        }
        if let Some(i) = weights.iter().position(|w| !(w.is_finite() && *w >= 0.0)) {
            bail!(
                "background weight {i} is {} (must be finite and >= 0)",
                weights[i]
            );
        }
        let total: f64 = weights.iter().sum();
        if total <= 0.0 {
            bail!("the background weights sum to zero");
        }
        Ok(Background {
            data,
            weights: weights.iter().map(|w| w / total).collect(),
            inputs,
        })
    }

    /// `n` rows of `data` drawn at random without replacement (all of them when there are at most `n`),
    /// kept in their original order.
    pub fn sample(data: &[f32], inputs: usize, n: usize, seed: u64) -> Result<Self> {
        let rows = check_rows(data, inputs)?;
        if n == 0 {
            bail!("a background of 0 rows");
        }
        if n >= rows {
            return Background::new(data.to_vec(), inputs);
        }
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut idx = sample(&mut rng, rows, n).into_vec();
        idx.sort_unstable();
        let picked = idx
            .iter()
            .flat_map(|&r| data[r * inputs..(r + 1) * inputs].iter().copied())
            .collect();
        Background::new(picked, inputs)
    }

    /// `k` cluster centres of `data` by k-means (k-means++ start, Lloyd iterations until no row changes
    /// cluster, at most 300), each weighted by the share of rows in its cluster: a small background that
    /// keeps the data's spread. Empty clusters are dropped.
    pub fn kmeans(data: &[f32], inputs: usize, k: usize, seed: u64) -> Result<Self> {
        let rows = check_rows(data, inputs)?;
        if k == 0 {
            bail!("k-means with 0 clusters");
        }
        let k = k.min(rows);
        let row = |r: usize| &data[r * inputs..(r + 1) * inputs];
        let dist2 = |a: &[f32], c: &[f64]| -> f64 {
            a.iter().zip(c).map(|(&x, &y)| (x as f64 - y).powi(2)).sum()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // k-means++: each new centre drawn with probability proportional to the squared distance to
        // the nearest centre so far.
        let mut centres: Vec<f64> = Vec::with_capacity(k * inputs);
        let first = rng.random_range(0..rows);
        centres.extend(row(first).iter().map(|&v| v as f64));
        let mut nearest: Vec<f64> = (0..rows).map(|r| dist2(row(r), &centres)).collect();
        while centres.len() < k * inputs {
            let total: f64 = nearest.iter().sum();
            let pick = if total > 0.0 {
                let mut u = rng.random::<f64>() * total;
                nearest
                    .iter()
                    .position(|&d| {
                        u -= d;
                        u < 0.0
                    })
                    .unwrap_or(rows - 1)
            } else {
                rng.random_range(0..rows)
            };
            let start = centres.len();
            centres.extend(row(pick).iter().map(|&v| v as f64));
            for (r, n) in nearest.iter_mut().enumerate() {
                *n = n.min(dist2(row(r), &centres[start..]));
            }
        }
        let mut assign = vec![usize::MAX; rows];
        for _ in 0..300 {
            let mut changed = false;
            for (r, a) in assign.iter_mut().enumerate() {
                let best = (0..k)
                    .map(|c| (c, dist2(row(r), &centres[c * inputs..(c + 1) * inputs])))
                    .fold(
                        (0, f64::INFINITY),
                        |acc, cd| if cd.1 < acc.1 { cd } else { acc },
                    )
                    .0;
                if *a != best {
                    *a = best;
                    changed = true;
                }
            }
            if !changed {
                break;
            }
            let mut sums = vec![0.0; k * inputs];
            let mut counts = vec![0usize; k];
            for (r, &a) in assign.iter().enumerate() {
                counts[a] += 1;
                for (s, &v) in sums[a * inputs..(a + 1) * inputs].iter_mut().zip(row(r)) {
                    *s += v as f64;
                }
            }
            for c in 0..k {
                if counts[c] > 0 {
                    for (ce, s) in centres[c * inputs..(c + 1) * inputs]
                        .iter_mut()
                        .zip(&sums[c * inputs..(c + 1) * inputs])
                    {
                        *ce = s / counts[c] as f64;
                    }
                }
            }
        }
        let mut counts = vec![0usize; k];
        for &a in &assign {
            counts[a] += 1;
        }
        let mut out = Vec::new();
        let mut weights = Vec::new();
        for (c, &n) in counts.iter().enumerate() {
            if n > 0 {
                out.extend(
                    centres[c * inputs..(c + 1) * inputs]
                        .iter()
                        .map(|&v| v as f32),
                );
                weights.push(n as f64);
            }
        }
        Background::weighted(out, inputs, weights)
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.weights.len()
    }

    /// Number of inputs per row.
    pub fn inputs(&self) -> usize {
        self.inputs
    }

    /// Row `r`.
    pub fn row(&self, r: usize) -> &[f32] {
        &self.data[r * self.inputs..(r + 1) * self.inputs]
    }

    /// All rows, one after the other.
    pub fn data(&self) -> &[f32] {
        &self.data
    }

    /// The weights (summing to 1).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }
}

/// The number of rows in `data`, after checking its shape and values.
fn check_rows(data: &[f32], inputs: usize) -> Result<usize> {
    if inputs == 0 {
        bail!("background rows of 0 inputs");
    }
    if data.is_empty() || !data.len().is_multiple_of(inputs) {
        bail!(
            "{} background values are not a positive number of rows of {inputs} inputs",
            data.len()
        );
    }
    if let Some(i) = data.iter().position(|v| !v.is_finite()) {
        bail!(
            "background row {} has a non-finite value in input {}",
            i / inputs,
            i % inputs
        );
    }
    Ok(data.len() / inputs)
}
