//! Resonance peaks of |H1| with their half-power bandwidth, damping estimate and PSD bias error.
//!
//! # The rule that picks a peak
//! A bin `i` is a peak when
//! 1. it is a local maximum of |H1|: larger than the previous bin and at least as large as the
//!    next (a flat top counts once, at its first bin), with defined neighbours on both sides (the
//!    first and last bins and bins next to an undefined value are never peaks);
//! 2. its prominence is at least [`MIN_PROMINENCE_DB`] (3.01 dB, a factor `sqrt(2)`), with the
//!    prominence as `scipy.signal.peak_prominences` defines it: walk from the peak to each side
//!    until a higher value, an undefined bin or the end of the spectrum, take the lowest value of
//!    each walk, and compare the peak with the higher of the two minima, the base;
//! 3. the prominence still holds beyond the random error: with `e` the normalized random error
//!    of |H| (`error_h_random`, Bendat and Piersol) at the peak and at the base,
//!    `peak (1 - e_peak) >= sqrt(2) base (1 + e_base)`. Noise ripples of a short record (a few
//!    averages, coherence below 1) are not reported as resonances. A peak whose random error is
//!    undefined (zero coherence) is not reported.
//!
//! The 3 dB threshold is the half-power level itself, so every peak picked has a -3 dB crossing
//! on both sides before any higher part of the curve: its half-power bandwidth is always defined
//! and belongs to that peak alone.
//!
//! # What is reported
//! - `frequency_hz`, `magnitude`: the bin of the peak and |H1| there (no interpolation);
//! - `bandwidth_hz` Br: between the -3 dB crossings (`|H1| = peak / sqrt(2)`) nearest to the peak
//!   on each side, each found by linear interpolation of |H1| between the two bins around it;
//! - `damping_ratio`: `Br / (2 f)`, the half-power estimate of a lightly damped mode;
//! - `psd_bias_error`: `(1/3) (Be / Br)^2`, Be the Hann window's equivalent noise bandwidth
//!   `1.5 rate / nperseg` ([`super::estimates::psd_bias_error`]).

use serde::Serialize;

use super::estimates::psd_bias_error;

/// Minimum prominence of a peak of |H1| \[dB\]: `20 log10(sqrt 2)`, the half-power level.
pub const MIN_PROMINENCE_DB: f64 = 3.010_299_956_639_812;

/// One resonance peak (the `peaks` objects of `spectra.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Peak {
    /// Frequency of the peak bin \[Hz\].
    pub frequency_hz: f64,
    /// |H1| at the peak [output unit / input unit].
    pub magnitude: f64,
    /// Half-power bandwidth Br \[Hz\].
    pub bandwidth_hz: f64,
    /// Damping-ratio estimate `Br / (2 f)`.
    pub damping_ratio: Option<f64>,
    /// Normalized PSD bias error at the peak, `(1/3) (Be / Br)^2`.
    pub psd_bias_error: Option<f64>,
}

/// The peaks of `magnitude` (|H1| per bin at `frequency_hz`) with its normalized random error
/// per bin `random_error`, in increasing frequency, for the analysis bandwidth `be_hz` (see the
/// module documentation for the rule).
pub fn find_peaks(
    frequency_hz: &[f64],
    magnitude: &[Option<f64>],
    random_error: &[Option<f64>],
    be_hz: f64,
) -> Vec<Peak> {
    let n = magnitude.len().min(frequency_hz.len());
    let values: Vec<Option<f64>> = magnitude[..n]
        .iter()
        .map(|v| v.filter(|v| v.is_finite()))
        .collect();
    let value = |i: usize| values.get(i).copied().flatten();
    // 1 / sqrt(2): the base must lie at or below the half-power level.
    let threshold = 10f64.powf(-MIN_PROMINENCE_DB / 20.0);
    let mut peaks = Vec::new();
    let mut i = 1;
    while i + 1 < n {
        let (Some(left), Some(top)) = (value(i - 1), value(i)) else {
            i += 1;
            continue;
        };
        // The end of a flat top starting at i.
        let mut j = i;
        while value(j + 1) == Some(top) {
            j += 1;
        }
        let is_peak = top > left && value(j + 1).is_some_and(|right| right < top);
        if is_peak {
            let left_base = side_minimum(&values, i, top, Side::Left);
            let right_base = side_minimum(&values, j, top, Side::Right);
            let (base_index, base) = if left_base.1 >= right_base.1 {
                left_base
            } else {
                right_base
            };
            let error = |k: usize| random_error.get(k).copied().flatten();
            let significant = match (error(i), error(base_index)) {
                (Some(e_top), Some(e_base)) => {
                    top * (1.0 - e_top) * threshold >= base * (1.0 + e_base)
                }
                _ => false,
            };
            if significant {
                let half = top * std::f64::consts::FRAC_1_SQRT_2;
                let lo = crossing(&values, frequency_hz, i, half, Side::Left);
                let hi = crossing(&values, frequency_hz, j, half, Side::Right);
                if let (Some(lo), Some(hi)) = (lo, hi) {
                    let bandwidth = hi - lo;
                    let f = frequency_hz[i];
                    peaks.push(Peak {
                        frequency_hz: f,
                        magnitude: top,
                        bandwidth_hz: bandwidth,
                        damping_ratio: (f > 0.0).then(|| bandwidth / (2.0 * f)),
                        psd_bias_error: psd_bias_error(be_hz, bandwidth),
                    });
                }
            }
        }
        i = j + 1;
    }
    peaks
}

#[derive(Clone, Copy)]
enum Side {
    Left,
    Right,
}

/// The defined value next to bin `i` towards `side`, with its index; `None` at the end of the
/// spectrum or at an undefined bin.
fn next(values: &[Option<f64>], i: usize, side: Side) -> Option<(usize, f64)> {
    let k = match side {
        Side::Left => i.checked_sub(1)?,
        Side::Right => i + 1,
    };
    Some((k, values.get(k).copied().flatten()?))
}

/// The lowest value (index, value) walking from `start` towards `side` until a value above
/// `top`, an undefined value or the end.
fn side_minimum(values: &[Option<f64>], start: usize, top: f64, side: Side) -> (usize, f64) {
    let mut lowest = (start, top);
    let mut i = start;
    while let Some((k, v)) = next(values, i, side) {
        if v > top {
            break;
        }
        if v < lowest.1 {
            lowest = (k, v);
        }
        i = k;
    }
    lowest
}

/// The frequency where the curve first falls below `level` walking from `start` towards `side`,
/// interpolated linearly between the last bin at or above it and the first bin below it.
fn crossing(
    values: &[Option<f64>],
    frequency_hz: &[f64],
    start: usize,
    level: f64,
    side: Side,
) -> Option<f64> {
    let mut i = start;
    let mut above = values.get(i).copied().flatten()?;
    while let Some((k, v)) = next(values, i, side) {
        if v < level {
            let t = (above - level) / (above - v);
            return Some(frequency_hz[i] + t * (frequency_hz[k] - frequency_hz[i]));
        }
        above = v;
        i = k;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Zero random error in every bin (analytic curves).
    fn exact(m: &[Option<f64>]) -> Vec<Option<f64>> {
        vec![Some(0.0); m.len()]
    }

    /// |H| of a single-degree-of-freedom oscillator (displacement per force, static gain 1).
    fn sdof(f: f64, fn_hz: f64, zeta: f64) -> f64 {
        let r = f / fn_hz;
        1.0 / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2)).sqrt()
    }

    #[test]
    fn half_power_bandwidth_of_a_known_resonance() {
        let (fn_hz, zeta) = (10.0, 0.02);
        let df = 0.01;
        let f: Vec<f64> = (0..3000).map(|k| k as f64 * df).collect();
        let m: Vec<Option<f64>> = f.iter().map(|&f| Some(sdof(f, fn_hz, zeta))).collect();
        let peaks = find_peaks(&f, &m, &exact(&m), 0.05);
        assert_eq!(peaks.len(), 1, "{peaks:?}");
        let p = &peaks[0];
        // Peak at fn sqrt(1 - 2 zeta^2), height 1 / (2 zeta sqrt(1 - zeta^2)).
        assert!((p.frequency_hz - fn_hz * (1.0 - 2.0 * zeta * zeta).sqrt()).abs() <= df);
        assert!((p.magnitude - 1.0 / (2.0 * zeta * (1.0 - zeta * zeta).sqrt())).abs() < 0.01);
        // Half-power bandwidth 2 zeta fn (to first order in zeta).
        assert!((p.bandwidth_hz - 2.0 * zeta * fn_hz).abs() < 0.01, "{p:?}");
        let z = p.damping_ratio.unwrap();
        assert!((z - zeta).abs() < 0.001, "{z}");
        let b = p.psd_bias_error.unwrap();
        assert!((b - (0.05f64 / p.bandwidth_hz).powi(2) / 3.0).abs() < 1e-15);
    }

    #[test]
    fn two_modes_and_the_prominence_rule() {
        // Two well separated modes plus a small ripple that must not count.
        let f: Vec<f64> = (0..5000).map(|k| k as f64 * 0.01).collect();
        let m: Vec<Option<f64>> = f
            .iter()
            .map(|&f| {
                let ripple = 1.0 + 0.05 * (2.0 * PI * f / 0.37).sin();
                Some((sdof(f, 1.2, 0.25) + 0.3 * sdof(f, 11.0, 0.1)) * ripple)
            })
            .collect();
        let peaks = find_peaks(&f, &m, &exact(&m), 0.1);
        let freqs: Vec<f64> = peaks.iter().map(|p| p.frequency_hz).collect();
        assert_eq!(peaks.len(), 2, "{freqs:?}");
        assert!(
            (freqs[0] - 1.1).abs() < 0.2 && (freqs[1] - 11.0).abs() < 0.5,
            "{freqs:?}"
        );
        for p in &peaks {
            assert!(p.bandwidth_hz > 0.0);
        }
    }

    #[test]
    fn edges_plateaus_and_undefined_bins() {
        let f: Vec<f64> = (0..7).map(|k| k as f64).collect();
        // Maximum at the edge: no peak.
        let m: Vec<Option<f64>> = [9.0, 5.0, 4.0, 3.0, 2.0, 1.0, 0.5].map(Some).to_vec();
        assert!(find_peaks(&f, &m, &exact(&m), 1.0).is_empty());
        // A flat top is one peak, at its first bin.
        let m: Vec<Option<f64>> = [1.0, 1.0, 4.0, 4.0, 1.0, 1.0, 1.0].map(Some).to_vec();
        let p = find_peaks(&f, &m, &exact(&m), 1.0);
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].frequency_hz, 2.0);
        // Crossings at 4 / sqrt 2 = 2.83: between bins 1 and 2, and 3 and 4.
        let t = (4.0 - 4.0 * std::f64::consts::FRAC_1_SQRT_2) / 3.0;
        assert!((p[0].bandwidth_hz - (3.0 + t - (2.0 - t))).abs() < 1e-12);
        // 4 between two higher values stands only 4/3 above its base; 5 stands 5/3 above 3.
        let m: Vec<Option<f64>> = [5.0, 3.0, 4.0, 3.0, 5.0, 1.0, 0.0].map(Some).to_vec();
        let p = find_peaks(&f, &m, &exact(&m), 1.0);
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].frequency_hz, 4.0);
        // An undefined bin ends the walk like the end of the spectrum: a base of 3, no peak.
        let m = vec![
            Some(1.0),
            None,
            Some(3.0),
            Some(4.0),
            Some(1.0),
            Some(1.0),
            Some(1.0),
        ];
        assert!(find_peaks(&f, &m, &exact(&m), 1.0).is_empty());
    }

    #[test]
    fn a_peak_within_the_random_error_is_not_reported() {
        let f: Vec<f64> = (0..7).map(|k| k as f64).collect();
        // 4.5 over a base of 3 (1.5 > sqrt 2) is a peak when the estimate is exact ...
        let m: Vec<Option<f64>> = [5.0, 3.0, 4.5, 3.0, 5.0, 1.0, 0.0].map(Some).to_vec();
        let found = |e: f64| find_peaks(&f, &m, &[Some(e); 7], 1.0).len();
        assert_eq!(found(0.0), 2);
        // ... but not with a 5 % random error: 4.5 * 0.95 / sqrt 2 < 3 * 1.05.
        assert_eq!(found(0.05), 1);
        // Undefined errors (zero coherence): no peak at all.
        assert!(find_peaks(&f, &m, &[None; 7], 1.0).is_empty());
    }
}
