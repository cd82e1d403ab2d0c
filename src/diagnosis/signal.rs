//! Accelerations derived from position channels: a stated zero-phase low-pass, then central
//! second differences.

use std::f64::consts::PI;

use crate::spectral::welch::Complex64;

/// Cut-off of the low-pass before differentiating positions \[Hz\]: `min(40 Hz, 0.2 fs)`.
pub fn derivation_cutoff_hz(rate_hz: f64) -> f64 {
    (0.2 * rate_hz).min(40.0)
}

/// How accelerations are derived from positions, in words (report and diagnosis.json).
pub fn derivation_description(rate_hz: f64) -> String {
    format!(
        "second central difference of the position after a zero-phase low-pass (2nd-order Butterworth run forward and backward, {:.1} Hz, gain -6 dB there)",
        derivation_cutoff_hz(rate_hz)
    )
}

/// Second-order Butterworth low-pass at `fc` for sampling rate `fs` (bilinear transform with
/// prewarping): `(b, a)` with `a0 = 1`.
fn butterworth2(fc: f64, fs: f64) -> ([f64; 3], [f64; 2]) {
    let k = (PI * fc / fs).tan();
    let norm = 1.0 / (1.0 + std::f64::consts::SQRT_2 * k + k * k);
    let b0 = k * k * norm;
    (
        [b0, 2.0 * b0, b0],
        [
            2.0 * (k * k - 1.0) * norm,
            (1.0 - std::f64::consts::SQRT_2 * k + k * k) * norm,
        ],
    )
}

/// Direct form II transposed, started in the steady state of a constant input `x[0]`.
fn biquad(b: [f64; 3], a: [f64; 2], x: &[f64]) -> Vec<f64> {
    let Some(&x0) = x.first() else {
        return vec![];
    };
    // Steady state for a constant input x0 (unit DC gain): y = x0.
    let mut z1 = x0 * (b[1] + b[2] - a[0] - a[1]);
    let mut z2 = x0 * (b[2] - a[1]);
    x.iter()
        .map(|&v| {
            let y = b[0] * v + z1;
            z1 = b[1] * v - a[0] * y + z2;
            z2 = b[2] * v - a[1] * y;
            y
        })
        .collect()
}

/// Zero-phase low-pass: the 2nd-order Butterworth at `fc` forward and backward (|H|^2, no phase),
/// with odd reflections at both ends so the start-up transients fall outside the record.
pub fn zero_phase_lowpass(x: &[f64], fc: f64, fs: f64) -> Vec<f64> {
    lowpass_reflected(x, fc, fs, true)
}

/// [`zero_phase_lowpass`] with odd (`2 x[0] - x[k]`: the slope kept, for smooth signals) or even
/// (`x[k]`: no step from a noisy end sample, for measured channels) reflections at the ends.
fn lowpass_reflected(x: &[f64], fc: f64, fs: f64, odd: bool) -> Vec<f64> {
    let n = x.len();
    if n < 3 || fc >= 0.5 * fs {
        return x.to_vec();
    }
    let (b, a) = butterworth2(fc, fs);
    let pad = ((3.0 * fs / fc).ceil() as usize).min(n - 1);
    let mut ext = Vec::with_capacity(n + 2 * pad);
    let (first, last) = if odd {
        (2.0 * x[0], 2.0 * x[n - 1])
    } else {
        (0.0, 0.0)
    };
    let sign = if odd { -1.0 } else { 1.0 };
    ext.extend((1..=pad).rev().map(|k| first + sign * x[k]));
    ext.extend_from_slice(x);
    ext.extend((1..=pad).map(|k| last + sign * x[n - 1 - k]));
    let mut y = biquad(b, a, &ext);
    y.reverse();
    let mut y = biquad(b, a, &y);
    y.reverse();
    y[pad..pad + n].to_vec()
}

/// A channel and its predictions as judged in their trusted band (below `fc`): the zero-phase
/// low-pass of [`zero_phase_lowpass`] applied twice (a fourth-order Butterworth run forward and
/// backward: -12 dB at `fc`, -40 dB at 2.5 `fc`), the same filter for the recording and every
/// model's prediction of it, with even reflections at the ends (a measured channel's noisy end
/// sample would start an odd reflection with a step).
pub fn trusted_band(x: &[f64], fc: f64, fs: f64) -> Vec<f64> {
    lowpass_reflected(&lowpass_reflected(x, fc, fs, false), fc, fs, false)
}

/// `x` (sampled at `fs`) through the response `table` ((frequency \[Hz\], gain, phase \[rad\])
/// points, ascending; linear between them, the end values beyond): applied in the frequency
/// domain ([`crate::spectral::filter_periodic`]) to the series extended by odd reflections of
/// half a second at both ends, so that the record's ends do not wrap onto each other.
pub fn apply_response(x: &[f64], fs: f64, table: &[(f64, f64, f64)]) -> Vec<f64> {
    let n = x.len();
    if n < 3 || table.is_empty() {
        return x.to_vec();
    }
    let pad = ((0.5 * fs) as usize).clamp(1, n - 1);
    let mut ext = Vec::with_capacity(n + 2 * pad);
    ext.extend((1..=pad).rev().map(|k| 2.0 * x[0] - x[k]));
    ext.extend_from_slice(x);
    ext.extend((1..=pad).map(|k| 2.0 * x[n - 1] - x[n - 1 - k]));
    let response = |f: f64| {
        let j = table.partition_point(|(t, _, _)| *t < f);
        let (g, p) = if j == 0 {
            // A phase starts from none at 0 Hz.
            let (f0, g0, p0) = table[0];
            (g0, if f0 > 0.0 { p0 * f / f0 } else { 0.0 })
        } else if j == table.len() {
            (table[j - 1].1, table[j - 1].2)
        } else {
            let ((f0, g0, p0), (f1, g1, p1)) = (table[j - 1], table[j]);
            let s = (f - f0) / (f1 - f0);
            (g0 + (g1 - g0) * s, p0 + (p1 - p0) * s)
        };
        Complex64::from_polar(g, p)
    };
    let out = crate::spectral::filter_periodic(&ext, fs, response);
    out[pad..pad + n].to_vec()
}

/// Central second difference `(x[k+1] - 2 x[k] + x[k-1]) fs^2`, the ends copied from their
/// neighbours.
pub fn second_difference(x: &[f64], fs: f64) -> Vec<f64> {
    let n = x.len();
    if n < 3 {
        return vec![0.0; n];
    }
    let mut d = vec![0.0; n];
    for k in 1..n - 1 {
        d[k] = (x[k + 1] - 2.0 * x[k] + x[k - 1]) * fs * fs;
    }
    d[0] = d[1];
    d[n - 1] = d[n - 2];
    d
}

/// The acceleration derived from a position record (see [`derivation_description`]).
pub fn derived_acceleration(position: &[f64], fs: f64) -> Vec<f64> {
    second_difference(
        &zero_phase_lowpass(position, derivation_cutoff_hz(fs), fs),
        fs,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_acceleration_of_a_sine_follows_minus_omega_squared() {
        let fs = 500.0;
        for f in [1.0, 5.0, 15.0] {
            let w = 2.0 * PI * f;
            let x: Vec<f64> = (0..10000).map(|k| (w * k as f64 / fs).sin()).collect();
            let a = derived_acceleration(&x, fs);
            // Expected: -w^2 times the low-pass |H|^2 times the difference's (2 - 2cos(wh))/(wh)^2.
            let fc = derivation_cutoff_hz(fs);
            let lowpass = 1.0 / (1.0 + (f / fc).powi(4));
            let wh = w / fs;
            let difference = (2.0 - 2.0 * wh.cos()) / (wh * wh);
            let worst = (1000..9000)
                .map(|k| {
                    let exact = -w * w * lowpass * difference * (w * k as f64 / fs).sin();
                    (a[k] - exact).abs() / (w * w)
                })
                .fold(0.0, f64::max);
            // The bilinear transform's prewarping leaves a small difference from |H|^2 above.
            assert!(worst < 2e-3, "f {f}: {worst}");
        }
    }
}
