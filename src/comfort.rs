//! Ride comfort after ISO 2631-1: the Wk frequency weighting for vertical whole-body vibration,
//! the weighted rms acceleration, the vibration dose value (VDV), the crest factor, and the
//! standard's comfort wording (Annex C).
//!
//! Wk is the product of the standard's analogue filters (Annex A): band limiting (high pass
//! f1 = 0.4 Hz and low pass f2 = 100 Hz, Butterworth, Q = 1/sqrt 2), the acceleration-velocity
//! transition (f3 = f4 = 12.5 Hz, Q4 = 0.63) and the upward step (f5 = 2.37 Hz, Q5 = 0.91,
//! f6 = 3.35 Hz, Q6 = 0.91). It is applied in the frequency domain (realfft) to the record taken
//! as one period, which is exact for the periodic multisine excitation of the study and leaves
//! a small wrap-around error on records that end far from where they began.

use std::f64::consts::{PI, SQRT_2};

use nalgebra::Complex;

const F1: f64 = 0.4;
const F2: f64 = 100.0;
const F3: f64 = 12.5;
const F4: f64 = 12.5;
const Q4: f64 = 0.63;
const F5: f64 = 2.37;
const Q5: f64 = 0.91;
const F6: f64 = 3.35;
const Q6: f64 = 0.91;

/// Complex response of the Wk weighting at `f` Hz.
pub fn wk_response(f: f64) -> Complex<f64> {
    let s = Complex::new(0.0, 2.0 * PI * f);
    let w = |hz: f64| 2.0 * PI * hz;
    let q1 = 1.0 / SQRT_2;
    let high_pass = s * s / (s * s + s * w(F1) / q1 + w(F1) * w(F1));
    let low_pass = w(F2) * w(F2) / (s * s + s * w(F2) / q1 + w(F2) * w(F2));
    let transition = (s / w(F3) + 1.0) / (s * s / (w(F4) * w(F4)) + s / (Q4 * w(F4)) + 1.0);
    let step = (s * s + s * w(F5) / Q5 + w(F5) * w(F5)) / (s * s + s * w(F6) / Q6 + w(F6) * w(F6));
    high_pass * low_pass * transition * step
}

/// The Wk-weighted acceleration of `accel` sampled at `rate` Hz (record taken as periodic).
pub fn wk_weighted(accel: &[f64], rate: f64) -> Vec<f64> {
    if accel.len() < 2 {
        return vec![0.0; accel.len()];
    }
    crate::spectral::filter_periodic(accel, rate, |f| {
        let w = wk_response(f);
        realfft::num_complex::Complex::new(w.re, w.im)
    })
}

/// ISO 2631-1 comfort figures of one acceleration record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Comfort {
    /// Frequency-weighted rms acceleration a_w [m/s^2].
    pub weighted_rms: f64,
    /// Vibration dose value `(integral of a_w^4 dt)^(1/4)` [m/s^1.75].
    pub vdv: f64,
    /// Peak of |a_w| over its rms.
    pub crest_factor: f64,
    /// Peak |a_w| [m/s^2].
    pub peak: f64,
}

/// Comfort figures of `accel` [m/s^2] sampled at `rate` Hz.
pub fn comfort(accel: &[f64], rate: f64) -> Comfort {
    let weighted = wk_weighted(accel, rate);
    let n = weighted.len().max(1) as f64;
    let weighted_rms = (weighted.iter().map(|a| a * a).sum::<f64>() / n).sqrt();
    let vdv = (weighted.iter().map(|a| a.powi(4)).sum::<f64>() / rate).powf(0.25);
    let peak = weighted.iter().fold(0.0f64, |m, a| m.max(a.abs()));
    let crest_factor = if weighted_rms > 0.0 {
        peak / weighted_rms
    } else {
        f64::NAN
    };
    Comfort {
        weighted_rms,
        vdv,
        crest_factor,
        peak,
    }
}

/// ISO 2631-1 Annex C's wording for a weighted rms acceleration (public transport). The
/// standard's bands overlap; every band that holds the value is named.
pub fn comfort_wording(weighted_rms: f64) -> String {
    const BANDS: [(f64, f64, &str); 6] = [
        (0.0, 0.315, "not uncomfortable"),
        (0.315, 0.63, "a little uncomfortable"),
        (0.5, 1.0, "fairly uncomfortable"),
        (0.8, 1.6, "uncomfortable"),
        (1.25, 2.5, "very uncomfortable"),
        (2.0, f64::INFINITY, "extremely uncomfortable"),
    ];
    let names: Vec<&str> = BANDS
        .iter()
        .filter(|(lo, hi, _)| weighted_rms >= *lo && weighted_rms < *hi)
        .map(|(_, _, name)| *name)
        .collect();
    names.join(" / ")
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ISO 2631-1:1997 Table 3, Wk (factor x 1000) at the one-third-octave centre frequencies.
    const TABLE3_WK: [(f64, f64); 14] = [
        (0.5, 418.0),
        (1.0, 482.0),
        (1.6, 494.0),
        (2.0, 531.0),
        (2.5, 631.0),
        (4.0, 967.0),
        (5.0, 1039.0),
        (6.3, 1054.0),
        (8.0, 1036.0),
        (10.0, 988.0),
        (16.0, 768.0),
        (31.5, 405.0),
        (50.0, 246.0),
        (100.0, 88.7),
    ];

    #[test]
    fn wk_matches_the_standards_table() {
        for (f, table) in TABLE3_WK {
            let w = wk_response(f).norm() * 1000.0;
            assert!(
                (w / table - 1.0).abs() < 0.006,
                "{f} Hz: {w} vs table {table}"
            );
        }
    }

    #[test]
    fn weighting_a_sine_scales_it_by_wk_and_gives_the_sine_figures() {
        let rate = 256.0;
        let n = 256 * 40;
        for f in [1.0, 4.0, 12.8] {
            let a = 0.7;
            let x: Vec<f64> = (0..n)
                .map(|k| a * (2.0 * PI * f * k as f64 / rate).sin())
                .collect();
            let c = comfort(&x, rate);
            let expected_rms = a / SQRT_2 * wk_response(f).norm();
            assert!(
                (c.weighted_rms / expected_rms - 1.0).abs() < 1e-9,
                "{f}: {c:?}"
            );
            // The sampled peak may miss the true one by up to half a sample of phase.
            let lowest = SQRT_2 * (PI * f / rate).cos();
            assert!(
                c.crest_factor <= SQRT_2 + 1e-12 && c.crest_factor >= lowest - 1e-12,
                "{f}: {c:?}"
            );
            // VDV of a sine of amplitude A over T seconds: A (3T/8)^(1/4).
            let amplitude = expected_rms * SQRT_2;
            let vdv = amplitude * (3.0 * (n as f64 / rate) / 8.0).powf(0.25);
            assert!((c.vdv / vdv - 1.0).abs() < 1e-9, "{f}: {c:?} {vdv}");
        }
    }

    #[test]
    fn wording_follows_annex_c() {
        assert_eq!(comfort_wording(0.2), "not uncomfortable");
        assert_eq!(
            comfort_wording(0.55),
            "a little uncomfortable / fairly uncomfortable"
        );
        assert_eq!(comfort_wording(3.0), "extremely uncomfortable");
    }
}
