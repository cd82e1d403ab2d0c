//! The biased, normalized cross-correlation of an input `x` and an output `y` of `n` samples:
//!
//! `r(k) = (1/n) sum_t (x[t] - mean x) (y[t + k] - mean y) / (sd x * sd y)`
//!
//! for lags `k = -L ..= L` samples (`tau = k / rate`), the sum over the `n - |k|` pairs inside the
//! record, and the standard deviations with divisor `n` (so `r(0) = 1` for `y = x`). A positive
//! lag means the output follows the input: a delayed copy `y[t] = x[t - d]` peaks at `k = d`.
//! This is numpy's `correlate(y - mean y, x - mean x, 'full') / (n sd_x sd_y)` around lag 0.
//!
//! Short problems (`n * (2L + 1)` up to [`DIRECT_LIMIT`]) are summed directly; longer ones use
//! one real FFT pair of a 5-smooth length `>= n + L` (zero padding keeps the circular correlation
//! free of wrap-around for `|k| <= L`).

use realfft::RealFftPlanner;

use super::welch::Complex64;
use super::SpectraError;

/// Multiply-adds (`n * (2L + 1)`) up to which the correlation is summed directly.
pub const DIRECT_LIMIT: usize = 1 << 20;

/// The normalized cross-correlation over `-L ..= L` samples.
#[derive(Debug, Clone, PartialEq)]
pub struct CrossCorrelation {
    /// Lags \[s\], `k / rate` for `k = -L ..= L`.
    pub lag_s: Vec<f64>,
    /// r(k); all `None` when either signal is constant.
    pub r: Vec<Option<f64>>,
}

/// The lag range in samples for `max_lag_s` seconds at `rate_hz`: `floor(max_lag_s * rate)`
/// (up to a relative 1e-9, so 5 s at 100 Hz is 500 samples), at most `n - 1`.
pub fn max_lag_samples(max_lag_s: f64, rate_hz: f64, n: usize) -> Result<usize, SpectraError> {
    if !(max_lag_s.is_finite() && max_lag_s >= 0.0) {
        return Err(SpectraError::Settings(format!(
            "the maximum lag must be a non-negative number of seconds, got {max_lag_s}"
        )));
    }
    let samples = (max_lag_s * rate_hz * (1.0 + 1e-9)).floor();
    Ok((samples as usize).min(n.saturating_sub(1)))
}

/// r(k) of `x` and `y` (equal lengths, at least one sample) for `|k| <= max_lag` samples.
pub fn normalized_xcorr(x: &[f64], y: &[f64], max_lag: usize, rate_hz: f64) -> CrossCorrelation {
    assert_eq!(x.len(), y.len(), "input and output lengths");
    let n = x.len();
    let max_lag = max_lag.min(n.saturating_sub(1));
    let centred = |v: &[f64]| {
        let v = unit_scaled(v);
        let mean = v.iter().sum::<f64>() / n as f64;
        v.iter().map(|a| a - mean).collect::<Vec<f64>>()
    };
    let (xc, yc) = (centred(x), centred(y));
    let energy = |v: &[f64]| v.iter().map(|a| a * a).sum::<f64>();
    // n sd_x sd_y with divisor-n standard deviations.
    let denominator = (energy(&xc) * energy(&yc)).sqrt();
    let sums = if n.saturating_mul(2 * max_lag + 1) <= DIRECT_LIMIT {
        direct(&xc, &yc, max_lag)
    } else {
        via_fft(&xc, &yc, max_lag)
    };
    let lags = -(max_lag as i64)..=max_lag as i64;
    CrossCorrelation {
        lag_s: lags.map(|k| k as f64 / rate_hz).collect(),
        r: sums
            .into_iter()
            .map(|c| {
                let r = c / denominator;
                (denominator > 0.0 && r.is_finite()).then_some(r)
            })
            .collect(),
    }
}

/// `v` scaled by a power of two (exact, so r(k) is the same to the last bit) so that its largest
/// magnitude is near 1 when it is far from it: otherwise the product of the two energies
/// overflows for values beyond about 1e75 (r would be 0) or underflows below about 1e-75 (r
/// undefined). Signals between 2^-200 and 2^200 (about 1e-60 to 1e60) are not touched.
fn unit_scaled(v: &[f64]) -> Vec<f64> {
    let peak = v.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
    if !(peak.is_finite() && peak > 0.0) {
        return v.to_vec();
    }
    let exponent = peak.log2().floor() as i32;
    if (-200..=200).contains(&exponent) {
        return v.to_vec();
    }
    // Two factors, each a normal power of two, for the whole exponent range.
    let half = -exponent / 2;
    let (a, b) = (2f64.powi(half), 2f64.powi(-exponent - half));
    v.iter().map(|x| x * a * b).collect()
}

/// `sum_t x[t] y[t + k]` for `k = -L ..= L`, summed directly.
fn direct(x: &[f64], y: &[f64], max_lag: usize) -> Vec<f64> {
    let n = x.len();
    let lagged = |k: usize, a: &[f64], b: &[f64]| -> f64 {
        a[..n - k].iter().zip(&b[k..]).map(|(p, q)| p * q).sum()
    };
    let negative = (1..=max_lag).rev().map(|k| lagged(k, y, x));
    let positive = (0..=max_lag).map(|k| lagged(k, x, y));
    negative.chain(positive).collect()
}

/// `sum_t x[t] y[t + k]` for `k = -L ..= L` as the inverse real FFT of `conj(X) Y`.
fn via_fft(x: &[f64], y: &[f64], max_lag: usize) -> Vec<f64> {
    let n = x.len();
    let m = fast_len(n + max_lag);
    let mut planner = RealFftPlanner::<f64>::new();
    let forward = planner.plan_fft_forward(m);
    let inverse = planner.plan_fft_inverse(m);
    let mut scratch =
        vec![Complex64::new(0.0, 0.0); forward.get_scratch_len().max(inverse.get_scratch_len())];
    let mut buffer = forward.make_input_vec();
    let mut spectrum_x = forward.make_output_vec();
    let mut spectrum_y = forward.make_output_vec();
    for (signal, spectrum) in [(x, &mut spectrum_x), (y, &mut spectrum_y)] {
        buffer[..n].copy_from_slice(signal);
        buffer[n..].fill(0.0);
        forward
            .process_with_scratch(&mut buffer, spectrum, &mut scratch)
            .expect("lengths from the plan");
    }
    for (a, b) in spectrum_x.iter_mut().zip(&spectrum_y) {
        *a = a.conj() * b;
    }
    // The DC (and, for even m, Nyquist) bins of a real signal's product are real.
    spectrum_x[0].im = 0.0;
    if m.is_multiple_of(2) {
        spectrum_x[m / 2].im = 0.0;
    }
    inverse
        .process_with_scratch(&mut spectrum_x, &mut buffer, &mut scratch)
        .expect("lengths from the plan");
    let scale = 1.0 / m as f64;
    let negative = (1..=max_lag).rev().map(|k| buffer[m - k] * scale);
    let positive = (0..=max_lag).map(|k| buffer[k] * scale);
    negative.chain(positive).collect()
}

/// The smallest `2^a 3^b 5^c >= n` (fast FFT lengths).
fn fast_len(n: usize) -> usize {
    (n.max(1)..)
        .find(|&m| {
            let mut r = m;
            for p in [2, 3, 5] {
                while r % p == 0 {
                    r /= p;
                }
            }
            r == 1
        })
        .expect("5-smooth numbers are unbounded")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectral::testutil::white_noise;

    #[test]
    fn power_of_two_scaling_leaves_r_unchanged_to_the_bit() {
        let x = white_noise(3000, 3);
        let y: Vec<f64> = x.iter().zip(&x[2..]).map(|(a, b)| a - 0.3 * b).collect();
        let x = &x[..y.len()];
        let reference = normalized_xcorr(x, &y, 40, 100.0);
        for s in [2f64.powi(900), 2f64.powi(-900), 2f64.powi(1000)] {
            let xs: Vec<f64> = x.iter().map(|a| a * s).collect();
            let ys: Vec<f64> = y.iter().map(|a| a / s.sqrt()).collect();
            assert_eq!(
                normalized_xcorr(&xs, &ys, 40, 100.0).r,
                reference.r,
                "{s:e}"
            );
        }
    }

    #[test]
    fn delayed_copy_peaks_at_the_delay() {
        let (rate, d) = (100.0, 7);
        let x = white_noise(5000, 31);
        let y: Vec<f64> = (0..x.len())
            .map(|i| if i >= d { 2.0 * x[i - d] + 1.0 } else { 1.0 })
            .collect();
        let c = normalized_xcorr(&x, &y, 50, rate);
        assert_eq!(c.lag_s.len(), 101);
        assert_eq!(c.lag_s[50], 0.0);
        let best = (0..c.r.len())
            .max_by(|&a, &b| c.r[a].unwrap().total_cmp(&c.r[b].unwrap()))
            .unwrap();
        assert!((c.lag_s[best] - d as f64 / rate).abs() < 1e-12);
        assert!(c.r[best].unwrap() > 0.99);
        // Autocorrelation: r(0) = 1 and symmetric.
        let a = normalized_xcorr(&x, &x, 20, rate);
        assert!((a.r[20].unwrap() - 1.0).abs() < 1e-14);
        for k in 0..20 {
            assert!((a.r[k].unwrap() - a.r[40 - k].unwrap()).abs() < 1e-14);
        }
    }

    #[test]
    fn fft_and_direct_sums_agree() {
        let x = white_noise(3001, 32);
        let y = white_noise(3001, 33);
        let (a, b) = (direct(&x, &y, 400), via_fft(&x, &y, 400));
        assert_eq!(a.len(), 801);
        let scale = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (p, q) in a.iter().zip(&b) {
            assert!((p - q).abs() < 1e-12 * scale, "{p} {q}");
        }
        // The whole lag range, n - 1 each side.
        let (a, b) = (
            direct(&x[..50], &y[..50], 49),
            via_fft(&x[..50], &y[..50], 49),
        );
        for (p, q) in a.iter().zip(&b) {
            assert!((p - q).abs() < 1e-12, "{p} {q}");
        }
    }

    #[test]
    fn lag_range_and_constant_signals() {
        assert_eq!(max_lag_samples(5.0, 100.0, 10_000).unwrap(), 500);
        assert_eq!(max_lag_samples(0.29, 100.0, 10_000).unwrap(), 29);
        assert_eq!(max_lag_samples(5.0, 100.0, 100).unwrap(), 99);
        assert!(max_lag_samples(-1.0, 100.0, 100).is_err());
        assert!(max_lag_samples(f64::NAN, 100.0, 100).is_err());
        let c = normalized_xcorr(
            &[1.0; 10],
            &[0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0, 0.0, 1.0],
            3,
            1.0,
        );
        assert_eq!(c.r, vec![None; 7]);
        assert_eq!(fast_len(1), 1);
        assert_eq!(fast_len(7), 8);
        assert_eq!(fast_len(1_000_501), 1_012_500);
    }
}
