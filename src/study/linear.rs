//! The linearization's view of each parameter set: modes (`qcar modes`) and the frequency
//! response from road height to body acceleration, `H(jw) = C (jw I - A)^-1 B(jw) + D(jw)` with
//! the road velocity `jw q` fed alongside the height (it acts through the tire damping only).
//!
//! The modal frequency `|lambda| / 2 pi` is not where |H| of the body *acceleration* peaks: the
//! acceleration response carries a factor w^2 and the base excitation adds a numerator, so the
//! peak sits above the mode (for `plausible`, 2.04 Hz mode against a 2.15 Hz peak). The report
//! gives both.

use std::f64::consts::PI;

use nalgebra::{Complex, Matrix4, Vector4};

use crate::model::linear::{linearize, Linearization, Mode};
use crate::model::{ModelError, Params};

/// Frequency grid of the linear response: from [`F_MIN_HZ`] to [`F_MAX_HZ`], [`POINTS`] points
/// spaced logarithmically.
pub const F_MIN_HZ: f64 = 0.1;
pub const F_MAX_HZ: f64 = 50.0;
pub const POINTS: usize = 2000;

/// A local maximum of the linear |H|, refined between grid points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearPeak {
    pub frequency_hz: f64,
    pub magnitude: f64,
}

/// Modes and road-to-body-acceleration response of one parameter set.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearModel {
    pub modes: Vec<Mode>,
    /// (frequency \[Hz\], |H| [(m/s^2)/m]) on the grid.
    pub response: Vec<(f64, f64)>,
    /// Local maxima of |H|, by increasing frequency.
    pub peaks: Vec<LinearPeak>,
}

impl LinearModel {
    /// The mode named `name` ("body" or "wheel hop").
    pub fn mode(&self, name: &str) -> Option<&Mode> {
        self.modes.iter().find(|m| m.name == name)
    }

    /// The local maximum of |H| nearest (in log frequency) to the mode `name`, within a factor
    /// [`PEAK_SEARCH_FACTOR`] of its frequency.
    pub fn peak_near(&self, name: &str) -> Option<LinearPeak> {
        let f = self.mode(name)?.frequency_hz;
        nearest(f, &self.peaks, |p| p.frequency_hz)
    }
}

/// A peak belongs to a mode when its frequency is within this factor of the mode's.
pub const PEAK_SEARCH_FACTOR: f64 = 1.4;

/// The item nearest to `f` in log frequency within [`PEAK_SEARCH_FACTOR`].
pub fn nearest<T: Clone>(f: f64, items: &[T], freq: impl Fn(&T) -> f64) -> Option<T> {
    items
        .iter()
        .filter(|p| {
            let r = freq(p) / f;
            r > 1.0 / PEAK_SEARCH_FACTOR && r < PEAK_SEARCH_FACTOR
        })
        .min_by(|a, b| {
            let d = |p: &T| (freq(p) / f).ln().abs();
            d(a).total_cmp(&d(b))
        })
        .cloned()
}

/// Linearizes `p` and evaluates its response.
pub fn linear_model(p: &Params) -> Result<LinearModel, ModelError> {
    let lin = linearize(p)?;
    let response: Vec<(f64, f64)> = (0..POINTS)
        .map(|i| {
            let f = F_MIN_HZ * (F_MAX_HZ / F_MIN_HZ).powf(i as f64 / (POINTS - 1) as f64);
            (f, body_accel_response(&lin, f).norm())
        })
        .collect();
    let mut peaks = Vec::new();
    for i in 1..response.len() - 1 {
        if response[i].1 > response[i - 1].1 && response[i].1 >= response[i + 1].1 {
            let (f, m) = refine(&lin, response[i - 1].0, response[i + 1].0);
            peaks.push(LinearPeak {
                frequency_hz: f,
                magnitude: m,
            });
        }
    }
    Ok(LinearModel {
        modes: lin.modes(),
        response,
        peaks,
    })
}

/// The ISO 2631-1 weighted rms body acceleration of the linearization driven by a road of
/// one-sided PSD `gq(f)` over `band` \[Hz\]: `a_w^2 = integral |Wk(f) H(f)|^2 Gq(f) df`
/// (trapezoid on the response grid).
pub fn weighted_rms(model: &LinearModel, gq: impl Fn(f64) -> f64, band: (f64, f64)) -> f64 {
    let integrand: Vec<(f64, f64)> = model
        .response
        .iter()
        .filter(|(f, _)| *f >= band.0 && *f <= band.1)
        .map(|&(f, h)| {
            (
                f,
                (crate::comfort::wk_response(f).norm() * h).powi(2) * gq(f),
            )
        })
        .collect();
    integrand
        .windows(2)
        .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
        .sum::<f64>()
        .sqrt()
}

/// The complex response road height -> body acceleration at `f` Hz.
pub fn body_accel_response(lin: &Linearization, f: f64) -> Complex<f64> {
    let out = Linearization::output_names()
        .iter()
        .position(|n| *n == "body_accel")
        .expect("body_accel is an output");
    let jw = Complex::new(0.0, 2.0 * PI * f);
    let a = Matrix4::from_fn(|i, j| Complex::from(lin.a[i][j]));
    let b = Vector4::from_fn(|i, _| lin.b[i][0] + jw * lin.b[i][1]);
    let m = Matrix4::identity() * jw - a;
    let x = m.lu().solve(&b).unwrap_or_else(Vector4::zeros);
    let c = (0..4).fold(Complex::new(0.0, 0.0), |s, j| s + lin.c[out][j] * x[j]);
    c + lin.d[out][0] + jw * lin.d[out][1]
}

/// Golden-section search of the maximum of |H| in `[lo, hi]`.
fn refine(lin: &Linearization, mut lo: f64, mut hi: f64) -> (f64, f64) {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let h = |f: f64| body_accel_response(lin, f).norm();
    let (mut a, mut b) = (hi - g * (hi - lo), lo + g * (hi - lo));
    let (mut ha, mut hb) = (h(a), h(b));
    for _ in 0..60 {
        if ha > hb {
            hi = b;
            (b, hb) = (a, ha);
            a = hi - g * (hi - lo);
            ha = h(a);
        } else {
            lo = a;
            (a, ha) = (b, hb);
            b = lo + g * (hi - lo);
            hb = h(b);
        }
    }
    let f = 0.5 * (lo + hi);
    (f, h(f))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plausible_body_peak_sits_above_the_mode() {
        let m = linear_model(&Params::plausible()).unwrap();
        let body = m.mode("body").unwrap();
        let peak = m.peak_near("body").unwrap();
        assert!((body.frequency_hz - 2.04).abs() < 0.01);
        // seed-findings.md: the acceleration FRF peaks near 2.15 Hz.
        assert!(
            peak.frequency_hz > body.frequency_hz && (peak.frequency_hz - 2.15).abs() < 0.1,
            "{peak:?}"
        );
        let wheel = m.peak_near("wheel hop").unwrap();
        assert!((wheel.frequency_hz - 14.3).abs() < 1.5, "{wheel:?}");
    }

    #[test]
    fn response_of_a_stiff_tire_tends_to_the_single_mass_base_excitation() {
        // At low frequency the body follows the road: |H| -> w^2 (acceleration of q).
        let lin = linearize(&Params::plausible()).unwrap();
        let f = 0.05;
        let h = body_accel_response(&lin, f).norm();
        let w2 = (2.0 * PI * f).powi(2);
        assert!((h / w2 - 1.0).abs() < 0.01, "{h} {w2}");
    }

    #[test]
    fn weighted_rms_of_a_flat_response_is_the_weighted_input() {
        // |H| = 1 at 4-8 Hz, where |Wk| is about 1: a_w^2 = integral of Gq.
        let model = LinearModel {
            modes: vec![],
            response: (0..=400).map(|k| (4.0 + 0.01 * k as f64, 1.0)).collect(),
            peaks: vec![],
        };
        let aw = weighted_rms(&model, |_| 2.0, (4.0, 8.0));
        let wk: f64 = (0..=400)
            .map(|k| crate::comfort::wk_response(4.0 + 0.01 * k as f64).norm_sqr())
            .sum::<f64>()
            / 401.0;
        assert!((aw * aw / (2.0 * 4.0 * wk) - 1.0).abs() < 1e-3, "{aw}");
    }

    #[test]
    fn nearest_respects_the_search_factor() {
        let items = [1.0, 2.2, 9.0];
        assert_eq!(nearest(2.0, &items, |f| *f), Some(2.2));
        assert_eq!(nearest(5.0, &items, |f| *f), None);
    }
}
