//! Small statistics: means with 95% Student-t intervals (over episodes or seeds, never over agents or steps).

/// The 0.975 quantile of Student's t with `df` degrees of freedom (exact table to 30, then the normal
/// approximation with the first Cornish-Fisher correction).
pub fn t975(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    match df {
        0 => f64::INFINITY,
        1..=30 => T[df - 1],
        _ => {
            let z = 1.959964;
            z + (z * z * z + z) / (4.0 * df as f64)
        }
    }
}

/// Mean and 95% t-interval of finite `values` (`(mean, lo, hi)`; NaN for no values, an infinite-width
/// interval for one).
pub fn mean_ci(values: &[f64]) -> (f64, f64, f64) {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mean = v.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return (mean, f64::NEG_INFINITY, f64::INFINITY);
    }
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
    let h = t975(n - 1) * (var / n as f64).sqrt();
    (mean, mean - h, mean + h)
}

/// `x` with `digits` significant digits, for people to read (the files keep full precision): `0.0123`,
/// `12.3`, `1230`; below 0.001 in scientific notation (`1.23e-5`); never `-0`; `nan`, `inf`, `-inf`.
pub fn sig(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return if x.is_nan() {
            "nan".into()
        } else if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    let digits = digits.max(1);
    if x == 0.0 {
        return "0".into();
    }
    if x.abs() < 1e-3 {
        return format!("{:.*e}", digits - 1, x);
    }
    let magnitude = x.abs().log10().floor() as i64;
    let mut decimals = (digits as i64 - 1 - magnitude).max(0) as usize;
    let mut s = format!("{x:.decimals$}");
    // rounding up to the next power of ten (0.99996 -> 1.0000) takes one digit too many
    if decimals > 0
        && s.parse::<f64>()
            .is_ok_and(|r| r.abs() >= 10f64.powi(magnitude as i32 + 1))
    {
        decimals -= 1;
        s = format!("{x:.decimals$}");
    }
    // a value that rounds to zero prints without its sign
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        return s.trim_start_matches('-').to_string();
    }
    s
}

/// The `q` quantile (0 to 1) of `values` by linear interpolation between order statistics (numpy's
/// default); NaN for no values. NaNs sort last.
pub fn quantile(values: &[f64], q: f64) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let pos = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (lo, frac) = (pos.floor() as usize, pos.fract());
    if lo + 1 < v.len() {
        v[lo] + (v[lo + 1] - v[lo]) * frac
    } else {
        v[lo]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn sig_keeps_the_significant_digits() {
        assert_eq!(sig(0.012345, 3), "0.0123");
        assert_eq!(sig(12.345, 3), "12.3");
        assert_eq!(sig(1234.6, 3), "1235");
        assert_eq!(sig(-0.5, 3), "-0.500");
        assert_eq!(sig(0.0, 3), "0");
        assert_eq!(sig(-0.0, 3), "0");
        assert_eq!(sig(0.000012345, 3), "1.23e-5");
        assert_eq!(sig(0.99996, 4), "1.000");
        assert_eq!(sig(f64::NAN, 3), "nan");
    }
    #[test]
    fn t_interval_matches_scipy() {
        // scipy.stats.t.interval(0.95, df=4, loc=3, scale=stats.sem([1,2,3,4,5])) = (1.0367, 4.9633)
        let (m, lo, hi) = mean_ci(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert!(
            (m - 3.0).abs() < 1e-12 && (lo - 1.0367).abs() < 1e-3 && (hi - 4.9633).abs() < 1e-3
        );
        // scipy.stats.t.ppf(0.975, 60) = 2.0003
        assert!((t975(60) - 2.0003).abs() < 2e-3);
    }
}
