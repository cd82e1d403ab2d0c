//! The statistics the diagnosis stages share, below all of them: means, least squares with
//! correlated residuals, the autocorrelation time that counts their independent samples, the
//! chi-square points of the likelihood-ratio test, and the rounding of reported numbers
//! (docs/guide/diagnose.md, "3. Missing physics, chosen on fit data alone").

use nalgebra::{DMatrix, DVector};

pub fn mean(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        x.iter().sum::<f64>() / x.len() as f64
    }
}

pub fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        0.0
    } else {
        (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
    }
}

/// Integrated autocorrelation time of `x` in samples (at least 1): `1 + 2 sum rho_k`, summed
/// up to the first lag where the autocorrelation falls below 0.05.
pub fn autocorrelation_time(x: &[f64]) -> f64 {
    let n = x.len();
    if n < 4 {
        return 1.0;
    }
    let m = x.iter().sum::<f64>() / n as f64;
    let c: Vec<f64> = x.iter().map(|v| v - m).collect();
    let c0: f64 = c.iter().map(|v| v * v).sum();
    if c0 <= 0.0 {
        return 1.0;
    }
    let mut tau = 1.0;
    for lag in 1..(n / 4).min(2000) {
        let r: f64 = (0..n - lag).map(|i| c[i] * c[i + lag]).sum::<f64>() / c0;
        if r < 0.05 {
            break;
        }
        tau += 2.0 * r;
    }
    tau.min(n as f64 / 10.0).max(1.0)
}

/// Least squares of `y` on `columns`: coefficients, their t statistics and the residual sum.
pub fn least_squares(
    y: &[f64],
    columns: &[Vec<f64>],
    n_eff: f64,
) -> Option<(Vec<f64>, Vec<f64>, f64)> {
    let p = columns.len();
    let n = y.len();
    let x = DMatrix::from_fn(n, p, |i, j| columns[j][i]);
    let mut xtx = x.transpose() * &x;
    for i in 0..p {
        xtx[(i, i)] *= 1.0 + 1e-10;
        xtx[(i, i)] += 1e-300;
    }
    let xty = x.transpose() * DVector::from_column_slice(y);
    let inv = xtx.try_inverse()?;
    let beta = &inv * xty;
    let fitted = &x * &beta;
    let ssr: f64 = (0..n).map(|i| (y[i] - fitted[i]).powi(2)).sum();
    // Variance of the coefficients with the effective sample size of correlated residuals.
    let sigma2 = ssr / (n_eff - p as f64).max(1.0) * (n_eff / n as f64);
    let t = (0..p)
        .map(|j| beta[j] / (inv[(j, j)] * sigma2 * n as f64 / n_eff).sqrt().max(1e-300))
        .collect();
    Some((beta.iter().copied().collect(), t, ssr))
}

/// Upper 0.1 % point of chi-square with `p` degrees of freedom (p = 1..=8).
pub fn chi2_999(p: usize) -> f64 {
    [10.83, 13.82, 16.27, 18.47, 20.52, 22.46, 24.32, 26.12][p.clamp(1, 8) - 1]
}

/// `v` rounded to 6 significant digits (JSON and report readability).
pub fn round6(v: f64) -> f64 {
    if !v.is_finite() || v == 0.0 {
        return if v.is_finite() { 0.0 } else { f64::NAN };
    }
    format!("{v:.5e}").parse().unwrap_or(v)
}
