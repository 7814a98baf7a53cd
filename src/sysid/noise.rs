//! The actuator noise, from the residuals of a fitted model.
//!
//! Each grid step's realised command is read from the real poses (for a unicycle, the displacement along
//! the heading over `h` and the heading change over `h`; for a holonomic base, the displacement and the
//! heading change over `h`) and the model's command subtracted. Averaged over blocks of `k` steps, white
//! actuator noise of `s` per step leaves a variance `s^2 / k`, the pose measurement's own noise (`m`,
//! in m or rad) `2 m^2 / (k h)^2`, and what the model misses, slowly varying, about the same at every
//! `k`. The three are separated by a non-negative least-squares fit of `a + b / k + c / k^2` to the block
//! variances at `k = 1, 2, 4, ..., 64` (each weighed by its own size, so every `k` counts alike):
//! `s = sqrt(b)`, `m = h sqrt(c / 2)`.

use super::{Params, Replay};
use crate::error::Result;
use crate::log::wrap_angle;
use crate::robot::Drive;
use serde::Serialize;

/// The block sizes looked at.
const BLOCKS: [usize; 7] = [1, 2, 4, 8, 16, 32, 64];

/// The fewest blocks a size needs to count.
const MIN_BLOCKS: usize = 10;

/// What the residuals say of the noise, per channel (`[v, omega, -]` or `[vx, vy, omega]`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoiseEstimate {
    /// The actuator noise per step of the grid, m/s or rad/s.
    pub std: [f64; 3],
    /// The pose measurement's noise, m or rad.
    pub measurement: [f64; 3],
    /// The standard deviation of what the model misses that does not average out, m/s or rad/s.
    pub unexplained: [f64; 3],
    /// The block sizes used and the residual variance of each channel at each.
    pub blocks: Vec<(usize, [f64; 3])>,
}

/// Estimate the noise of `params` on `slice` of `replay`'s tracks.
#[allow(clippy::needless_range_loop)] // j indexes the poses, their measured flags and eff alike
pub fn estimate_noise(
    replay: &Replay,
    params: &Params,
    slice: (f64, f64),
) -> Result<NoiseEstimate> {
    let eff = replay.effective(params)?;
    let channels = replay.robot.drive.channels();
    let unicycle = replay.robot.drive == Drive::UnicycleVelocity;
    let h = replay.h;
    // per track, the runs of joined residuals
    let mut runs: Vec<Vec<[f64; 3]>> = Vec::new();
    for (k, tr) in replay.tracks.iter().enumerate() {
        let last = tr.poses.len() - 1;
        let lo = (slice.0 * last as f64).round() as usize;
        let hi = ((slice.1 * last as f64).round() as usize).min(last);
        let mut run = Vec::new();
        for j in lo..hi {
            if !tr.measured(j) {
                if !run.is_empty() {
                    runs.push(std::mem::take(&mut run));
                }
                continue;
            }
            let (a, b) = (tr.poses[j], tr.poses[j + 1]);
            let turn = wrap_angle(b[2] - a[2]) / h;
            let real = if unicycle {
                let (s, c) = a[2].sin_cos();
                [((b[0] - a[0]) * c + (b[1] - a[1]) * s) / h, turn, 0.0]
            } else {
                [(b[0] - a[0]) / h, (b[1] - a[1]) / h, turn]
            };
            let e = eff[k][j];
            run.push([real[0] - e[0], real[1] - e[1], real[2] - e[2]]);
        }
        if !run.is_empty() {
            runs.push(run);
        }
    }
    let mut blocks = Vec::new();
    for &k in &BLOCKS {
        let mut means: Vec<[f64; 3]> = Vec::new();
        for run in &runs {
            for chunk in run.chunks_exact(k) {
                let mut m = [0.0; 3];
                for r in chunk {
                    for c in 0..3 {
                        m[c] += r[c] / k as f64;
                    }
                }
                means.push(m);
            }
        }
        if means.len() < MIN_BLOCKS {
            break;
        }
        let mut var = [0.0; 3];
        for c in 0..channels {
            let mu = means.iter().map(|m| m[c]).sum::<f64>() / means.len() as f64;
            var[c] =
                means.iter().map(|m| (m[c] - mu).powi(2)).sum::<f64>() / (means.len() - 1) as f64;
        }
        blocks.push((k, var));
    }
    let (mut std, mut measurement, mut unexplained) = ([0.0; 3], [0.0; 3], [0.0; 3]);
    for c in 0..channels {
        let pts: Vec<(f64, f64)> = blocks.iter().map(|(k, v)| (*k as f64, v[c])).collect();
        let [a, b, m] = fit_variance(&pts);
        std[c] = b.sqrt();
        measurement[c] = h * (m / 2.0).sqrt();
        unexplained[c] = a.sqrt();
    }
    Ok(NoiseEstimate {
        std,
        measurement,
        unexplained,
        blocks,
    })
}

/// `[a, b, c] >= 0` minimising the relative squared error of `a + b / k + c / k^2` to the points `(k,
/// variance)`: every subset of the three terms solved by least squares, the best one whose
/// coefficients are all non-negative kept.
fn fit_variance(points: &[(f64, f64)]) -> [f64; 3] {
    let basis = |k: f64| [1.0, 1.0 / k, 1.0 / (k * k)];
    let mut best = ([0.0; 3], f64::INFINITY);
    for mask in 1u8..8 {
        let terms: Vec<usize> = (0..3).filter(|i| mask & (1 << i) != 0).collect();
        let n = terms.len();
        if points.len() < n {
            continue;
        }
        // normal equations of the weighted problem (rows divided by the variance)
        let mut ata = [[0.0f64; 3]; 3];
        let mut atb = [0.0f64; 3];
        for &(k, v) in points {
            if v <= 0.0 {
                continue;
            }
            let row: Vec<f64> = terms.iter().map(|&t| basis(k)[t] / v).collect();
            for i in 0..n {
                for j in 0..n {
                    ata[i][j] += row[i] * row[j];
                }
                atb[i] += row[i];
            }
        }
        let Some(x) = solve(&ata, &atb, n) else {
            continue;
        };
        if x[..n].iter().any(|&c| c < 0.0) {
            continue;
        }
        let mut coef = [0.0; 3];
        for (i, &t) in terms.iter().enumerate() {
            coef[t] = x[i];
        }
        let err: f64 = points
            .iter()
            .filter(|p| p.1 > 0.0)
            .map(|&(k, v)| {
                let b = basis(k);
                ((coef[0] * b[0] + coef[1] * b[1] + coef[2] * b[2]) / v - 1.0).powi(2)
            })
            .sum();
        if err < best.1 {
            best = (coef, err);
        }
    }
    best.0
}

/// Solve the `n x n` system `a x = b` (n <= 3) by Gaussian elimination with partial pivoting.
#[allow(clippy::needless_range_loop)] // Gaussian elimination reads clearest with row and column indices
fn solve(a: &[[f64; 3]; 3], b: &[f64; 3], n: usize) -> Option<[f64; 3]> {
    let (mut m, mut r) = (*a, *b);
    for col in 0..n {
        let p = (col..n).max_by(|&i, &j| m[i][col].abs().total_cmp(&m[j][col].abs()))?;
        if m[p][col].abs() < 1e-300 {
            return None;
        }
        m.swap(col, p);
        r.swap(col, p);
        for row in col + 1..n {
            let f = m[row][col] / m[col][col];
            for k in col..n {
                m[row][k] -= f * m[col][k];
            }
            r[row] -= f * r[col];
        }
    }
    let mut x = [0.0; 3];
    for row in (0..n).rev() {
        let s: f64 = (row + 1..n).map(|k| m[row][k] * x[k]).sum();
        x[row] = (r[row] - s) / m[row][row];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::fit_variance;

    #[test]
    fn variance_fit_separates_white_noise_from_measurement_noise() {
        let pts: Vec<(f64, f64)> = [1.0, 2.0, 4.0, 8.0, 16.0]
            .iter()
            .map(|&k: &f64| (k, 0.01 + 0.04 / k + 0.5 / (k * k)))
            .collect();
        let [a, b, c] = fit_variance(&pts);
        assert!((a - 0.01).abs() < 1e-9 && (b - 0.04).abs() < 1e-9 && (c - 0.5).abs() < 1e-9);
    }
}
