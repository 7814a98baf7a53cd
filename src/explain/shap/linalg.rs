//! Small dense symmetric solves for KernelSHAP's normal equations.

/// Solve `a x = rhs` for a symmetric positive semi-definite `n x n` matrix `a` (row-major) and `k`
/// right-hand sides (`rhs` is `[n][k]`); returns `x` as `[n][k]`. Cholesky when `a` is positive definite,
/// otherwise the minimum-norm least-squares solution through the eigendecomposition (the pseudo-inverse).
pub(super) fn solve_symmetric(a: &[f64], n: usize, rhs: &[f64], k: usize) -> Vec<f64> {
    match cholesky(a, n) {
        Some(l) => {
            let mut x = rhs.to_vec();
            for o in 0..k {
                // L y = b, then L^T x = y.
                for i in 0..n {
                    let mut s = x[i * k + o];
                    for p in 0..i {
                        s -= l[i * n + p] * x[p * k + o];
                    }
                    x[i * k + o] = s / l[i * n + i];
                }
                for i in (0..n).rev() {
                    let mut s = x[i * k + o];
                    for p in i + 1..n {
                        s -= l[p * n + i] * x[p * k + o];
                    }
                    x[i * k + o] = s / l[i * n + i];
                }
            }
            x
        }
        None => pseudo_inverse_solve(a, n, rhs, k),
    }
}

/// The lower Cholesky factor of `a`, or `None` when a pivot is not clearly positive.
fn cholesky(a: &[f64], n: usize) -> Option<Vec<f64>> {
    let scale = (0..n).map(|i| a[i * n + i].abs()).fold(0.0, f64::max);
    if scale == 0.0 {
        return None;
    }
    let mut l = vec![0.0; n * n];
    for j in 0..n {
        let d = a[j * n + j] - (0..j).map(|p| l[j * n + p] * l[j * n + p]).sum::<f64>();
        if d <= 1e-12 * scale {
            return None;
        }
        let djj = d.sqrt();
        l[j * n + j] = djj;
        for i in j + 1..n {
            let s = a[i * n + j] - (0..j).map(|p| l[i * n + p] * l[j * n + p]).sum::<f64>();
            l[i * n + j] = s / djj;
        }
    }
    Some(l)
}

/// `pinv(a) rhs` through a cyclic Jacobi eigendecomposition, eigenvalues below `1e-10` of the largest
/// treated as zero.
fn pseudo_inverse_solve(a: &[f64], n: usize, rhs: &[f64], k: usize) -> Vec<f64> {
    let mut m = a.to_vec();
    let mut v = vec![0.0; n * n];
    for i in 0..n {
        v[i * n + i] = 1.0;
    }
    for _sweep in 0..100 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| m[i * n + j] * m[i * n + j])
            .sum();
        let diag: f64 = (0..n).map(|i| m[i * n + i] * m[i * n + i]).sum();
        if off <= 1e-30 * diag.max(f64::MIN_POSITIVE) {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                let apq = m[p * n + q];
                if apq == 0.0 {
                    continue;
                }
                let theta = (m[q * n + q] - m[p * n + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for r in 0..n {
                    let (mrp, mrq) = (m[r * n + p], m[r * n + q]);
                    m[r * n + p] = c * mrp - s * mrq;
                    m[r * n + q] = s * mrp + c * mrq;
                }
                for r in 0..n {
                    let (mpr, mqr) = (m[p * n + r], m[q * n + r]);
                    m[p * n + r] = c * mpr - s * mqr;
                    m[q * n + r] = s * mpr + c * mqr;
                }
                for r in 0..n {
                    let (vrp, vrq) = (v[r * n + p], v[r * n + q]);
                    v[r * n + p] = c * vrp - s * vrq;
                    v[r * n + q] = s * vrp + c * vrq;
                }
            }
        }
    }
    let lambda: Vec<f64> = (0..n).map(|i| m[i * n + i]).collect();
    let top = lambda.iter().fold(0.0f64, |a, &l| a.max(l.abs()));
    let mut x = vec![0.0; n * k];
    for (e, &l) in lambda.iter().enumerate() {
        if l.abs() <= 1e-10 * top {
            continue;
        }
        for o in 0..k {
            let proj: f64 = (0..n).map(|r| v[r * n + e] * rhs[r * k + o]).sum::<f64>() / l;
            for r in 0..n {
                x[r * k + o] += v[r * n + e] * proj;
            }
        }
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_and_pseudo_inverse_agree_on_a_definite_matrix() {
        let a = [4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0];
        let b = [1.0, 2.0, 3.0, -1.0, 0.5, 0.0];
        let x1 = solve_symmetric(&a, 3, &b, 2);
        let x2 = pseudo_inverse_solve(&a, 3, &b, 2);
        for (p, q) in x1.iter().zip(&x2) {
            assert!((p - q).abs() < 1e-12, "{x1:?} vs {x2:?}");
        }
        for o in 0..2 {
            for i in 0..3 {
                let r: f64 = (0..3).map(|j| a[i * 3 + j] * x1[j * 2 + o]).sum();
                assert!((r - b[i * 2 + o]).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn a_singular_matrix_gets_the_minimum_norm_solution() {
        // [[1, 1], [1, 1]] x = [2, 2]: minimum norm solution (1, 1).
        let x = solve_symmetric(&[1.0, 1.0, 1.0, 1.0], 2, &[2.0, 2.0], 1);
        assert!(
            (x[0] - 1.0).abs() < 1e-12 && (x[1] - 1.0).abs() < 1e-12,
            "{x:?}"
        );
    }
}
