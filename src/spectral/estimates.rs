//! Estimates derived from the averaged spectra of [`super::welch`]: ordinary coherence, the H1
//! and H2 transfer-function estimates, and the Bendat and Piersol normalized errors.
//!
//! Every per-bin value is an `Option<f64>`: `None` where it is undefined (a ratio with a zero
//! denominator or a non-finite result), written as JSON `null`. The formulas follow scipy where
//! scipy has the quantity, in the same order of operations:
//! - coherence `gamma2 = |Gxy|^2 / Gxx / Gyy` (`scipy.signal.coherence`);
//! - `H1 = Gxy / Gxx`: `|H1| = |Gxy| / Gxx`, phase `angle(Gxy)` unwrapped from the lowest
//!   defined bin as `numpy.unwrap`, in degrees;
//! - `H2 = Gyy / Gyx = Gyy / conj(Gxy)`: `|H2| = Gyy / |Gxy|` (its phase equals H1's).
//!
//! Normalized random errors (standard deviation over the value, Bendat and Piersol, Random Data,
//! Table 9.6), with nd the number of averaged segments and `|gamma| = sqrt(gamma2)`:
//! - auto spectrum `1 / sqrt(nd)`;
//! - cross-spectrum magnitude `1 / (|gamma| sqrt(nd))`;
//! - coherence `sqrt(2) (1 - gamma2) / (|gamma| sqrt(nd))`;
//! - transfer-function magnitude `sqrt(1 - gamma2) / (|gamma| sqrt(2 nd))`;
//!
//! and the normalized bias error of an auto spectrum at a resonance peak,
//! `(1/3) (Be / Br)^2`, with Be the window's equivalent noise bandwidth (Hann:
//! [`hann_noise_bandwidth`] `= 1.5 rate / nperseg`) and Br the half-power bandwidth of the peak.
//! `1 - gamma2` is taken as 0 where roundoff makes the coherence exceed 1.

use super::welch::CrossSpectra;

/// `num / den` where it is finite and `den != 0`.
fn ratio(num: f64, den: f64) -> Option<f64> {
    let r = num / den;
    (den != 0.0 && r.is_finite()).then_some(r)
}

/// Ordinary coherence per bin, `|Gxy|^2 / Gxx / Gyy`.
pub fn coherence(s: &CrossSpectra) -> Vec<Option<f64>> {
    (0..s.gxx.len())
        .map(|k| {
            let a = s.gxy[k].norm();
            let a2 = a * a;
            if a2.is_normal() || (a2 == 0.0 && a == 0.0) {
                let g = ratio(a2, s.gxx[k])?;
                ratio(g, s.gyy[k])
            } else {
                // |Gxy|^2 overflows or underflows although the coherence (at most 1) does not.
                let r = ratio(ratio(a, s.gxx[k].sqrt())?, s.gyy[k].sqrt())?;
                Some(r * r)
            }
        })
        .collect()
}

/// |H1| = |Gxy| / Gxx per bin.
pub fn h1_magnitude(s: &CrossSpectra) -> Vec<Option<f64>> {
    (0..s.gxx.len())
        .map(|k| ratio(s.gxy[k].norm(), s.gxx[k]))
        .collect()
}

/// The phase of H1 in degrees, unwrapped from the lowest bin (undefined where Gxx = 0).
pub fn h1_phase_deg(s: &CrossSpectra) -> Vec<Option<f64>> {
    let wrapped: Vec<Option<f64>> = (0..s.gxx.len())
        .map(|k| (s.gxx[k] != 0.0 && s.gxy[k].is_finite()).then(|| s.gxy[k].arg()))
        .collect();
    unwrap_radians(&wrapped)
        .into_iter()
        .map(|p| p.map(f64::to_degrees))
        .collect()
}

/// |H2| = Gyy / |Gxy| per bin.
pub fn h2_magnitude(s: &CrossSpectra) -> Vec<Option<f64>> {
    (0..s.gxx.len())
        .map(|k| ratio(s.gyy[k], s.gxy[k].norm()))
        .collect()
}

/// `numpy.unwrap` (period 2 pi, discontinuity pi) over the defined values, in order; `None`
/// entries are skipped and stay `None`.
pub fn unwrap_radians(phase: &[Option<f64>]) -> Vec<Option<f64>> {
    use std::f64::consts::PI;
    let mut out = Vec::with_capacity(phase.len());
    let mut previous: Option<f64> = None;
    let mut correction = 0.0;
    for p in phase {
        let Some(p) = *p else {
            out.push(None);
            continue;
        };
        if let Some(q) = previous {
            let dd = p - q;
            let mut ddmod = (dd + PI).rem_euclid(2.0 * PI) - PI;
            if ddmod == -PI && dd > 0.0 {
                ddmod = PI;
            }
            if dd.abs() >= PI {
                correction += ddmod - dd;
            }
        }
        previous = Some(p);
        out.push(Some(p + correction));
    }
    out
}

/// Bendat and Piersol normalized random errors per bin.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomErrors {
    /// Auto spectra: `1 / sqrt(nd)` in every bin.
    pub psd: Vec<Option<f64>>,
    /// Cross-spectrum magnitude: `1 / (|gamma| sqrt(nd))`.
    pub csd: Vec<Option<f64>>,
    /// Coherence: `sqrt(2) (1 - gamma2) / (|gamma| sqrt(nd))`.
    pub coherence: Vec<Option<f64>>,
    /// Transfer-function magnitude: `sqrt(1 - gamma2) / (|gamma| sqrt(2 nd))`.
    pub h: Vec<Option<f64>>,
}

/// The random errors for the coherence `gamma2` per bin and `nd` averages.
pub fn random_errors(gamma2: &[Option<f64>], nd: usize) -> RandomErrors {
    let nd = nd as f64;
    let gamma = |g2: Option<f64>| g2.filter(|g| *g > 0.0).map(f64::sqrt);
    let complement = |g2: f64| (1.0 - g2).max(0.0);
    RandomErrors {
        psd: vec![Some(1.0 / nd.sqrt()); gamma2.len()],
        csd: gamma2
            .iter()
            .map(|&g2| ratio(1.0, gamma(g2)? * nd.sqrt()))
            .collect(),
        coherence: gamma2
            .iter()
            .map(|&g2| ratio(2f64.sqrt() * complement(g2?), gamma(g2)? * nd.sqrt()))
            .collect(),
        h: gamma2
            .iter()
            .map(|&g2| ratio(complement(g2?).sqrt(), gamma(g2)? * (2.0 * nd).sqrt()))
            .collect(),
    }
}

/// Equivalent noise bandwidth of the Hann window \[Hz\]: `1.5 * rate / nperseg`.
pub fn hann_noise_bandwidth(rate_hz: f64, nperseg: usize) -> f64 {
    1.5 * rate_hz / nperseg as f64
}

/// Normalized bias error of an auto spectrum at a resonance peak, `(1/3) (Be / Br)^2`, for the
/// analysis bandwidth `be_hz` and the half-power bandwidth `br_hz` (undefined for `br_hz = 0`).
pub fn psd_bias_error(be_hz: f64, br_hz: f64) -> Option<f64> {
    ratio(be_hz, br_hz).map(|r| r * r / 3.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spectral::testutil::{biquad, white_noise};
    use crate::spectral::welch::{Complex64, Welch, WelchSettings};
    use std::f64::consts::PI;

    fn spectra(x: &[f64], y: &[f64], nperseg: usize, overlap: f64, rate: f64) -> CrossSpectra {
        Welch::new(WelchSettings { nperseg, overlap }, rate)
            .unwrap()
            .cross(x, y)
            .unwrap()
    }

    /// Exact frequency response of the biquad at `f` Hz.
    fn biquad_response(b: [f64; 3], a: [f64; 2], f: f64, rate: f64) -> Complex64 {
        let z1 = Complex64::from_polar(1.0, -2.0 * PI * f / rate);
        let z2 = z1 * z1;
        (b[0] + z1 * b[1] + z2 * b[2]) / (1.0 + z1 * a[0] + z2 * a[1])
    }

    #[test]
    fn recovers_a_known_filter_from_white_noise() {
        // A resonant biquad: poles at radius 0.97, angle 2 pi 10 / 100 (10 Hz at 100 Hz).
        let rate = 100.0;
        let (r, theta) = (0.97, 2.0 * PI * 10.0 / rate);
        let a = [-2.0 * r * theta.cos(), r * r];
        let b = [0.2, 0.1, -0.05];
        let x = white_noise(400_000, 11);
        let y = biquad(b, a, &x);
        let s = spectra(&x, &y, 1024, 0.5, rate);
        let nd = s.averages;
        assert!(nd > 700);
        let (mag, phase, h2) = (h1_magnitude(&s), h1_phase_deg(&s), h2_magnitude(&s));
        let coh = coherence(&s);
        let errors = random_errors(&coh, nd);
        let mut worst = 0.0f64;
        for k in 1..s.frequency_hz.len() - 1 {
            let h = biquad_response(b, a, s.frequency_hz[k], rate);
            let rel = (mag[k].unwrap() - h.norm()).abs() / h.norm();
            worst = worst.max(rel);
            // Noise free: the coherence is 1 up to the window's leakage at the sharp peak.
            assert!(coh[k].unwrap() > 0.95, "bin {k}: {:?}", coh[k]);
            let dphi = phase[k].unwrap() - h.arg().to_degrees();
            let dphi = (dphi + 180.0).rem_euclid(360.0) - 180.0;
            assert!(dphi.abs() < 1.0, "bin {k}: phase off by {dphi} deg");
            // H2 >= H1 (Cauchy-Schwarz), equal where the coherence is 1.
            assert!(h2[k].unwrap() >= mag[k].unwrap() * (1.0 - 1e-12));
            assert!(errors.h[k].unwrap() < 0.01);
        }
        // The bias of a 1024-point Hann estimate of a resonance with a ~1 Hz half-power band.
        assert!(worst < 0.02, "worst relative |H1| error {worst}");
    }

    #[test]
    fn independent_noise_coherence_sits_at_its_bias_level() {
        // Independent signals: E[gamma2] = 1 / nd for non-overlapping segments. The mean over
        // 511 bins has a relative standard deviation of about 0.05.
        let rate = 1.0;
        let x = white_noise(1024 * 200, 21);
        let y = white_noise(1024 * 200, 22);
        let mean_coherence = |overlap: f64| {
            let s = spectra(&x, &y, 1024, overlap, rate);
            let coh = coherence(&s);
            let inner = &coh[1..coh.len() - 1];
            let mean = inner.iter().map(|c| c.unwrap()).sum::<f64>() / inner.len() as f64;
            (mean, s.averages)
        };
        let (mean, nd) = mean_coherence(0.0);
        assert_eq!(nd, 200);
        assert!((mean * nd as f64 - 1.0).abs() < 0.2, "mean {mean}, nd {nd}");
        // Overlapped Hann segments are correlated: the level rises by about 1 + 2 (1/6)^2.
        let (mean, nd) = mean_coherence(0.5);
        assert_eq!(nd, 399);
        assert!(
            (mean * nd as f64 - 1.058).abs() < 0.2,
            "mean {mean}, nd {nd}"
        );
    }

    #[test]
    fn undefined_ratios_are_none() {
        let s = CrossSpectra {
            frequency_hz: vec![0.0, 1.0],
            gxx: vec![0.0, 2.0],
            gyy: vec![1.0, 0.0],
            gxy: vec![Complex64::new(0.0, 0.0), Complex64::new(0.0, 0.0)],
            averages: 4,
        };
        assert_eq!(coherence(&s), vec![None, None]);
        assert_eq!(h1_magnitude(&s), vec![None, Some(0.0)]);
        assert_eq!(h1_phase_deg(&s), vec![None, Some(0.0)]);
        assert_eq!(h2_magnitude(&s), vec![None, None]);
        let e = random_errors(&[None, Some(0.0), Some(1.0)], 4);
        assert_eq!(e.psd, vec![Some(0.5); 3]);
        assert_eq!(e.csd, vec![None, None, Some(0.5)]);
        assert_eq!(e.coherence[2], Some(0.0));
        assert_eq!(e.h[2], Some(0.0));
    }

    #[test]
    fn errors_follow_the_formulas() {
        // The seed findings: nd = 100, gamma2 = 0.72 gives 0.10 and 0.118.
        let e = random_errors(&[Some(0.72)], 100);
        assert!((e.psd[0].unwrap() - 0.1).abs() < 1e-15);
        assert!((e.csd[0].unwrap() - 1.0 / (0.72f64.sqrt() * 10.0)).abs() < 1e-15);
        assert!((e.csd[0].unwrap() - 0.118).abs() < 5e-4);
        let g = 0.72f64.sqrt();
        assert!((e.coherence[0].unwrap() - 2f64.sqrt() * 0.28 / (g * 10.0)).abs() < 1e-15);
        assert!((e.h[0].unwrap() - 0.28f64.sqrt() / (g * 200f64.sqrt())).abs() < 1e-15);
        // Bias: 1/10.24 s resolution over a 1.03 Hz half-power band gives 0.003;
        // the Hann bandwidth of a 1024-point, 100 Hz record gives 0.0067.
        let b = psd_bias_error(1.0 / 10.24, 1.03).unwrap();
        assert!((b - 0.003).abs() < 1e-4, "{b}");
        let b = psd_bias_error(hann_noise_bandwidth(100.0, 1024), 1.03).unwrap();
        assert!((b - 0.0067).abs() < 1e-4, "{b}");
        assert_eq!(psd_bias_error(1.0, 0.0), None);
        // Roundoff above 1 does not make the errors undefined.
        let e = random_errors(&[Some(1.0 + 1e-16)], 1);
        assert_eq!(e.h[0], Some(0.0));
    }

    #[test]
    fn unwrap_matches_numpy() {
        // np.unwrap([0, 3, -3, 2.9, -0.5]) with a None kept in place.
        let p = [
            Some(0.0),
            Some(3.0),
            None,
            Some(-3.0),
            Some(2.9),
            Some(-0.5),
        ];
        let u = unwrap_radians(&p);
        let tau = 2.0 * PI;
        let expected = [
            Some(0.0),
            Some(3.0),
            None,
            Some(-3.0 + tau),
            Some(2.9),
            Some(-0.5 + tau),
        ];
        for (a, b) in u.iter().zip(expected) {
            match (a, b) {
                (Some(a), Some(b)) => assert!((a - b).abs() < 1e-12, "{a} {b}"),
                (a, b) => assert_eq!(*a, b),
            }
        }
        // A steadily falling phase keeps falling.
        let falling: Vec<Option<f64>> = (0..50)
            .map(|k| {
                let p = -0.4 * k as f64;
                Some((p + PI).rem_euclid(tau) - PI)
            })
            .collect();
        for (k, p) in unwrap_radians(&falling).iter().enumerate() {
            assert!((p.unwrap() + 0.4 * k as f64).abs() < 1e-12);
        }
    }
}
