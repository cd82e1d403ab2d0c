//! The spectral estimates of the diagnosis, over the project's Welch core: the settings for a
//! record's length, the FRF road -> output with its coherence and random error (Bendat and
//! Piersol), and auto spectra (docs/guide/diagnose.md, "2. Where the calibrated model still
//! disagrees").

use crate::spectral::welch::Complex64;
use crate::spectral::{estimates, Welch, WelchSettings};

/// Welch settings for `n` samples at `rate`: a power-of-two segment of about an eighth of the
/// record (at most 10 s, at least 64 samples), half overlap.
pub fn welch_settings(n: usize, rate: f64) -> WelchSettings {
    let target = (n / 8).min((10.0 * rate) as usize).max(64);
    let mut nperseg = 64;
    while nperseg * 2 <= target {
        nperseg *= 2;
    }
    WelchSettings {
        nperseg: nperseg.min(n.max(2)),
        overlap: 0.5,
    }
}

/// A transfer function road -> output estimated from a record: H1, coherence, the normalized
/// random error of H (of |H| relative, and of its phase in radians: the same number, Bendat and
/// Piersol), and the output's incoherent part Gyy (1 - gamma^2) (noise floor).
#[derive(Debug, Clone, PartialEq)]
pub struct Frf {
    pub frequency_hz: Vec<f64>,
    /// H1 = Gxy / Gxx (0 where Gxx = 0).
    pub h1: Vec<Complex64>,
    pub magnitude: Vec<f64>,
    pub coherence: Vec<f64>,
    /// Normalized random error of |H1| (Bendat and Piersol), a standard deviation over |H|.
    pub error: Vec<f64>,
    /// Output auto spectrum Gyy.
    pub gyy: Vec<f64>,
    /// The part of Gyy not coherent with the road.
    pub noise_floor: Vec<f64>,
    pub averages: usize,
}

/// The FRF road -> `y` (both over the same samples).
pub fn frf(road: &[f64], y: &[f64], rate: f64) -> Option<Frf> {
    let settings = welch_settings(road.len(), rate);
    let mut welch = Welch::new(settings, rate).ok()?;
    let s = welch.cross(road, y).ok()?;
    let gamma2 = estimates::coherence(&s);
    let errors = estimates::random_errors(&gamma2, s.averages);
    let magnitude = estimates::h1_magnitude(&s);
    let bins = s.gxx.len();
    let coherence: Vec<f64> = gamma2.iter().map(|g| g.unwrap_or(0.0).min(1.0)).collect();
    let h1 = (0..bins)
        .map(|k| {
            let h = s.gxy[k] / s.gxx[k];
            if h.is_finite() {
                h
            } else {
                Complex64::new(0.0, 0.0)
            }
        })
        .collect();
    Some(Frf {
        frequency_hz: s.frequency_hz.clone(),
        h1,
        magnitude: magnitude.iter().map(|m| m.unwrap_or(0.0)).collect(),
        error: errors
            .h
            .iter()
            .map(|e| e.unwrap_or(f64::INFINITY))
            .collect(),
        noise_floor: (0..bins).map(|k| s.gyy[k] * (1.0 - coherence[k])).collect(),
        gyy: s.gyy,
        coherence,
        averages: s.averages,
    })
}

/// Auto spectrum of `x` with the same settings as [`frf`].
pub fn psd(x: &[f64], rate: f64) -> Option<(Vec<f64>, Vec<f64>)> {
    let mut welch = Welch::new(welch_settings(x.len(), rate), rate).ok()?;
    let s = welch.auto(x).ok()?;
    Some((s.frequency_hz, s.gxx))
}
