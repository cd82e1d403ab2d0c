//! Channels whose bandwidth is narrower than the recording's (docs/guide/diagnose.md, "Special
//! recordings"): an acceleration differentiated from an encoder with some smoothing, or an
//! accelerometer behind its own low-pass. Above its bandwidth such a channel holds less than the
//! motion it measures; that is a property of the sensor, not missing physics. A band-limited
//! channel is judged only where it is trustworthy: below [`TRUSTED_SHARE`] of its bandwidth both
//! the recorded channel and every model's prediction of it pass the same zero-phase low-pass
//! ([`super::signal::trusted_band`]), in the fit, the noise level and every verdict.
//!
//! The prediction also passes the sensor's own response, so that the top of the trusted band
//! is compared like for like: measured against the encoder where that is how the bandwidth was
//! found, else a Butterworth magnitude fitted to the drop (one cut-off and an order: too little
//! to absorb what a model gets wrong), with the phase of the analogue Butterworth filter
//! (a sensor's own low-pass is causal) or none (a linear-phase digital filter: a delay), as
//! the measured cross-spectrum's phase says after the best delay of each.
//!
//! A channel's bandwidth is found two ways, the first wherever it applies:
//! - **against its own mass's position** (`body_accel` beside `body_pos`, `wheel_accel` beside
//!   `wheel_pos`): the transfer function from the position to the acceleration over `-omega^2`
//!   is the acceleration channel's response relative to the encoder, measured without any model
//!   (where the two are coherent), its delay too;
//! - **against the calibrated model**: the ratio of the channel's spectrum to the model's
//!   prediction of it. A drop that the other recorded channels show as well at the same
//!   frequencies is the input or the physics (a tire's footprint filters the road for every
//!   channel), not this sensor, and is left to the diagnosis; so is a drop where no other
//!   channel is seen not to drop (none holds more than its noise there).
//!
//! Either way the channel is band-limited at `f_b` when its amplitude ratio is at most
//! [`DROPPED`] in every evaluable third-octave band from `f_b` up (at least two of them), it is
//! flat below `f_b / 2` (median ratio within [`FLAT`]), and `f_b` is at most [`MAX_SHARE`] of
//! the sampling rate (a data-acquisition anti-alias filter sits higher and is a delay).

use super::compare::Comparison;
use super::recording::{AccelSource, Channel, Recording};
use super::recording::{Band, BandLimit};
use super::signal::second_difference;
use super::spectra::welch_settings;
use crate::spectral::welch::Complex64;
use crate::spectral::Welch;

/// An amplitude ratio at most this is a band the channel has dropped.
pub const DROPPED: f64 = 0.5;
/// Below half its bandwidth a channel is flat: its median amplitude ratio within this range.
pub const FLAT: [f64; 2] = [0.7, 1.4];
/// The highest bandwidth that counts as narrower than the recording's, as a share of the rate.
pub const MAX_SHARE: f64 = 0.3;
/// A band-limited channel is judged below this share of its bandwidth.
pub const TRUSTED_SHARE: f64 = 0.6;
/// Least coherence of a position and an acceleration in a band compared against each other.
pub const MIN_COHERENCE: f64 = 0.8;
/// A band is evaluable against the model where the model's prediction holds this many times the
/// channel's noise there.
pub const MIN_SIGNAL_OVER_NOISE: f64 = 4.0;

/// Samples left out of every residual at the edges of the band-limited channels' filters (two
/// periods of the lowest trusted band's edge): their transients are the filter's, not the
/// model's.
pub fn margin(limits: &[BandLimit], rate_hz: f64) -> usize {
    limits
        .iter()
        .map(|l| (2.0 * rate_hz / l.band.trusted_hz).ceil() as usize)
        .max()
        .unwrap_or(0)
}

/// The bands' amplitude ratios as a response table (the evaluable bands up to twice the
/// bandwidth).
fn measured_gain(bands: &[(f64, Option<f64>)], bandwidth: f64) -> Vec<(f64, f64)> {
    bands
        .iter()
        .filter(|(c, _)| *c <= 2.0 * bandwidth)
        .filter_map(|&(c, r)| r.map(|r| (c, r)))
        .collect()
}

/// A Butterworth low-pass of `order` at `fc` [Hz]: `1 / prod(i f / fc - p_k)` over its poles
/// `p_k = exp(i pi (2k + order - 1) / (2 order))` on the left half of the unit circle.
fn butterworth(f: f64, fc: f64, order: i32) -> Complex64 {
    let s = Complex64::new(0.0, f / fc);
    (1..=order).fold(Complex64::new(1.0, 0.0), |h, k| {
        let angle = std::f64::consts::PI * (2 * k + order - 1) as f64 / (2 * order) as f64;
        h / (s - Complex64::from_polar(1.0, angle))
    })
}

/// The phase of [`butterworth`], unwrapped: `-sum arg(i f / fc - p_k)`, each term within a
/// quarter turn (the poles lie left of the imaginary axis).
fn butterworth_phase(f: f64, fc: f64, order: i32) -> f64 {
    let s = Complex64::new(0.0, f / fc);
    -(1..=order)
        .map(|k| {
            let angle = std::f64::consts::PI * (2 * k + order - 1) as f64 / (2 * order) as f64;
            (s - Complex64::from_polar(1.0, angle)).arg()
        })
        .sum::<f64>()
}

/// The Butterworth magnitude `1 / sqrt(1 + (f / fc)^(2 order))` closest (in log amplitude) to
/// the bands' ratios over their flat level up to twice the bandwidth (the flat level is a gain,
/// the sensor's gain nuisance's): `(fc, order)`.
fn fitted_butterworth(bands: &[(f64, Option<f64>)], bandwidth: f64) -> (f64, i32) {
    let flat = median(
        bands
            .iter()
            .filter(|(c, _)| *c <= 0.5 * bandwidth)
            .filter_map(|(_, r)| *r)
            .collect(),
    )
    .unwrap_or(1.0);
    let points: Vec<(f64, f64)> = measured_gain(bands, bandwidth)
        .into_iter()
        .map(|(f, r)| (f, r / flat))
        .collect();
    let mut best = (f64::INFINITY, bandwidth, 2);
    for order in 1..=4 {
        for step in 0..=60 {
            let fc = bandwidth * 2f64.powf(-2.0 + step as f64 / 20.0);
            let cost: f64 = points
                .iter()
                .map(|&(f, r)| (r.max(1e-6).ln() - butterworth(f, fc, order).norm().ln()).powi(2))
                .sum();
            if cost < best.0 {
                best = (cost, fc, order);
            }
        }
    }
    (best.1, best.2)
}

/// The squared misfit of phases `(f [Hz], phase [rad])` to `model(f) - 2 pi f tau` at the best
/// delay `tau` (least squares).
fn phase_misfit(phases: &[(f64, f64)], model: impl Fn(f64) -> f64) -> f64 {
    let w: Vec<(f64, f64)> = phases
        .iter()
        .map(|&(f, p)| (-2.0 * std::f64::consts::PI * f, p - model(f)))
        .collect();
    let den: f64 = w.iter().map(|(a, _)| a * a).sum();
    let tau = if den > 0.0 {
        w.iter().map(|(a, r)| a * r).sum::<f64>() / den
    } else {
        0.0
    };
    w.iter().map(|(a, r)| (r - a * tau).powi(2)).sum()
}

/// The sensor's response from its bands' amplitude ratios and its measured phases against the
/// model (`(f, phase)` where evaluable, below the bandwidth): the fitted Butterworth's magnitude,
/// with the analogue filter's phase where that fits the phases better than none, at the band
/// centres up to twice the bandwidth.
fn fitted_response(
    bands: &[(f64, Option<f64>)],
    phases: &[(f64, f64)],
    bandwidth: f64,
) -> Vec<(f64, f64, f64)> {
    let (fc, order) = fitted_butterworth(bands, bandwidth);
    let causal =
        phase_misfit(phases, |f| butterworth_phase(f, fc, order)) < phase_misfit(phases, |_| 0.0);
    measured_gain(bands, bandwidth)
        .iter()
        .map(|&(f, _)| {
            let phase = if causal {
                butterworth_phase(f, fc, order)
            } else {
                0.0
            };
            (f, butterworth(f, fc, order).norm(), phase)
        })
        .collect()
}

/// Third-octave bands: (centre [Hz], bins) over the bins of `f` from `lo` to `hi`.
fn third_octaves(f: &[f64], lo: f64, hi: f64) -> Vec<(f64, Vec<usize>)> {
    let mut out = Vec::new();
    let mut centre = lo;
    let step = 2f64.powf(1.0 / 3.0);
    while centre <= hi {
        let (a, b) = (centre / step.sqrt(), centre * step.sqrt());
        let bins: Vec<usize> = (1..f.len()).filter(|&k| f[k] >= a && f[k] < b).collect();
        if !bins.is_empty() {
            out.push((centre, bins));
        }
        centre *= step;
    }
    out
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    let mid = v.len() / 2;
    Some(*v.select_nth_unstable_by(mid, f64::total_cmp).1)
}

/// The bandwidth of a channel from its amplitude ratio per band (`None`: not evaluable), by the
/// module's rule; `None` if it is not band-limited.
pub fn bandwidth_of(bands: &[(f64, Option<f64>)], rate_hz: f64) -> Option<f64> {
    let step = 2f64.powf(1.0 / 6.0);
    let evaluable: Vec<(f64, f64)> = bands
        .iter()
        .filter_map(|&(c, r)| r.filter(|r| r.is_finite()).map(|r| (c, r)))
        .collect();
    // The lowest band from which every evaluable band has dropped.
    let mut first = None;
    for j in (0..evaluable.len()).rev() {
        if evaluable[j].1 <= DROPPED {
            first = Some(j);
        } else {
            break;
        }
    }
    let first = first?;
    if evaluable.len() - first < 2 {
        return None;
    }
    let edge = evaluable[first].0 / step;
    if edge > MAX_SHARE * rate_hz {
        return None;
    }
    let below: Vec<f64> = evaluable
        .iter()
        .filter(|(c, _)| *c <= 0.5 * edge)
        .map(|(_, r)| *r)
        .collect();
    if below.len() < 2 {
        return None;
    }
    let flat = median(below)?;
    (FLAT[0]..=FLAT[1]).contains(&flat).then_some(edge)
}

/// The position channel of the same mass as acceleration channel `c`.
fn position_of(c: Channel) -> Option<Channel> {
    match c {
        Channel::BodyAccel => Some(Channel::BodyPos),
        Channel::WheelAccel => Some(Channel::WheelPos),
        _ => None,
    }
}

/// Acceleration channels recorded beside their own mass's position, checked against it over
/// `range` (module documentation).
pub fn kinematic(rec: &Recording, range: std::ops::Range<usize>) -> Vec<BandLimit> {
    let mut out = Vec::new();
    for (c, a) in &rec.channels {
        let Some(p) = position_of(*c).and_then(|p| rec.channel(p)) else {
            continue;
        };
        if !matches!(rec.acceleration(*c), Some(AccelSource::Measured(_))) {
            continue;
        }
        let Some(limit) = against_position(rec, *c, &p[range.clone()], &a[range.clone()]) else {
            continue;
        };
        out.push(limit);
    }
    out
}

fn against_position(rec: &Recording, c: Channel, p: &[f64], a: &[f64]) -> Option<BandLimit> {
    let fs = rec.rate_hz;
    // Long segments (a quarter of the record): a position's spectrum is steep, and the window's
    // leakage must not blur a response measured to a percent.
    let mut nperseg = 64;
    while nperseg * 2 <= p.len() / 4 {
        nperseg *= 2;
    }
    let settings = crate::spectral::WelchSettings {
        nperseg,
        overlap: 0.5,
    };
    let mut welch = Welch::new(settings, fs).ok()?;
    // Against the position's second difference, whose spectrum has the acceleration's shape (so
    // that the leakage is alike in both); the difference's own response (2 - 2 cos wh) / (wh)^2
    // relative to the second derivative is part of the acceleration channel's.
    let s = welch.cross(&second_difference(p, fs), a).ok()?;
    let f = &s.frequency_hz;
    let difference = |k: usize| {
        let wh = 2.0 * std::f64::consts::PI * f[k] / fs;
        (2.0 - 2.0 * wh.cos()) / (wh * wh)
    };
    // The acceleration channel relative to the position's second derivative.
    let relative = |k: usize| s.gxy[k] / s.gxx[k] * difference(k);
    let coherent = |k: usize| {
        let g = s.gxy[k].norm_sqr() / (s.gxx[k] * s.gyy[k]);
        s.gxx[k] > 0.0 && s.gyy[k] > 0.0 && g >= MIN_COHERENCE
    };
    let lo = (2.0 * f.get(1).copied().unwrap_or(0.1)).max(0.2);
    let bands: Vec<(f64, Option<f64>)> = third_octaves(f, lo, 0.45 * fs)
        .into_iter()
        .map(|(centre, bins)| {
            let good: Vec<f64> = bins
                .iter()
                .filter(|&&k| coherent(k))
                .map(|&k| relative(k).norm())
                .collect();
            (centre, median(good))
        })
        .collect();
    let bandwidth = bandwidth_of(&bands, fs)?;
    let band = Band {
        trusted_hz: TRUSTED_SHARE * bandwidth,
        response: measured_gain(&bands, bandwidth)
            .into_iter()
            .map(|(f, g)| (f, g, 0.0))
            .collect(),
    };
    let trusted = band.trusted_hz;
    // The delay from the phase in the trusted band, weighted by frequency (a pure delay's phase
    // grows with it): least squares of phase = -omega tau.
    let (mut num, mut den) = (0.0, 0.0);
    for k in (1..f.len()).filter(|&k| f[k] <= trusted && coherent(k)) {
        let w = 2.0 * std::f64::consts::PI * f[k];
        let phase = (relative(k) / Complex64::new(relative(k).norm(), 0.0)).arg();
        num -= phase * w;
        den += w * w;
    }
    let delay = (den > 0.0).then(|| num / den);
    let position = position_of(c)
        .expect("an acceleration with a position")
        .name();
    Some(BandLimit {
        channel: c,
        bandwidth_hz: bandwidth,
        band,
        delay_s: delay,
        how: format!(
            "against {position}: its response relative to the encoder's second derivative drops to {DROPPED} at {bandwidth:.1} Hz"
        ),
    })
}

/// Acceleration channels not in `known` whose spectrum drops below the calibrated model's
/// prediction `cmp` over `range`, where the other channels do not drop with them.
pub fn against_model(
    rec: &Recording,
    cmp: &Comparison,
    range: std::ops::Range<usize>,
    known: &[Channel],
) -> Vec<BandLimit> {
    let fs = rec.rate_hz;
    let end = range.end.min(cmp.fit.sim.len());
    let range = range.start.min(end)..end;
    let Ok(mut welch) = Welch::new(welch_settings(range.len(), fs), fs) else {
        return vec![];
    };
    // Per channel: band centres with the amplitude ratio measured / predicted, where the model
    // expects the channel to hold more than its noise (the measured power not coherent with the
    // road and the actuator's command): where the noise dominates, a ratio says nothing.
    let mut ratios: Vec<Vec<(f64, Option<f64>)>> = Vec::new();
    for (i, (_, m)) in rec.channels.iter().enumerate() {
        let (Some(parts), Ok(gp)) = (
            super::noise::coherent_parts(rec, m, range.clone()),
            welch.auto(&cmp.fit.pred[i][range.clone()]),
        ) else {
            return vec![];
        };
        // The ratio of the measured power coherent with the inputs to the prediction's: the
        // sensor's response where the model is right, without the noise's bias in the bands
        // the sensor has dropped.
        let bands = third_octaves(&parts.frequency_hz, 0.5, 0.45 * fs);
        ratios.push(
            bands
                .iter()
                .map(|(centre, b)| {
                    let coherent: f64 = b.iter().map(|&k| parts.explained[k]).sum();
                    let noise: f64 = b.iter().map(|&k| parts.gyy[k] - parts.explained[k]).sum();
                    let predicted: f64 = b.iter().map(|&k| gp.gxx[k]).sum();
                    let r = (predicted > MIN_SIGNAL_OVER_NOISE * noise && predicted > 0.0)
                        .then(|| (coherent / predicted).sqrt());
                    (*centre, r)
                })
                .collect(),
        );
    }
    let mut out = Vec::new();
    for (i, (c, _)) in rec.channels.iter().enumerate() {
        if !c.is_acceleration() || known.contains(c) {
            continue;
        }
        let Some(bandwidth) = bandwidth_of(&ratios[i], fs) else {
            continue;
        };
        // The other channels over an octave and a half above: a shared drop is not this sensor,
        // and without another channel seen not to drop there (none evaluable: its noise above
        // what the model expects) the sensor cannot be told from the physics.
        let others: Vec<f64> = ratios
            .iter()
            .enumerate()
            .filter(|(j, _)| *j != i)
            .filter_map(|(_, r)| {
                let above: Vec<f64> = r
                    .iter()
                    .filter(|(centre, _)| *centre >= bandwidth && *centre <= 3.0 * bandwidth)
                    .filter_map(|(_, r)| *r)
                    .collect();
                if above.len() >= 2 {
                    median(above)
                } else {
                    None
                }
            })
            .collect();
        let shared = others.iter().any(|&m| m <= DROPPED);
        let seen_flat = others.iter().any(|&m| m > DROPPED);
        if shared || !seen_flat {
            continue;
        }
        // The phase of the channel against its prediction in the evaluable bands below the
        // bandwidth, unwrapped from the lowest band up.
        let Ok(cross) = welch.cross(
            &cmp.fit.pred[i][range.clone()],
            &rec.channels[i].1[range.clone()],
        ) else {
            continue;
        };
        let mut phases: Vec<(f64, f64)> = Vec::new();
        for ((centre, bins), (_, r)) in third_octaves(&cross.frequency_hz, 0.5, 0.45 * fs)
            .iter()
            .zip(&ratios[i])
        {
            if r.is_none() || *centre > bandwidth {
                continue;
            }
            let sum: Complex64 = bins.iter().map(|&k| cross.gxy[k]).sum();
            let mut phase = sum.arg();
            if let Some(&(_, last)) = phases.last() {
                phase -= std::f64::consts::TAU * ((phase - last) / std::f64::consts::TAU).round();
            }
            phases.push((*centre, phase));
        }
        out.push(BandLimit {
            channel: *c,
            bandwidth_hz: bandwidth,
            band: Band {
                trusted_hz: TRUSTED_SHARE * bandwidth,
                response: fitted_response(&ratios[i], &phases, bandwidth),
            },
            delay_s: None,
            how: format!(
                "against the calibrated model: its spectrum drops to {DROPPED} of the model's at {bandwidth:.1} Hz where the other channels do not"
            ),
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    type BandsAndPhases = (Vec<(f64, Option<f64>)>, Vec<(f64, f64)>);

    /// Band ratios and phases of an analogue second-order Butterworth at `fc` behind a delay
    /// `tau` [s], or of a zero-phase one when `causal` is false, in closed form.
    fn second_order(fc: f64, tau: f64, causal: bool) -> BandsAndPhases {
        let centres: Vec<f64> = (0..24).map(|j| 0.5 * 2f64.powf(j as f64 / 3.0)).collect();
        let gain = |f: f64| 1.0 / (1.0 + (f / fc).powi(4)).sqrt();
        let phase = |f: f64| {
            let x = f / fc;
            let own = if causal {
                -(std::f64::consts::SQRT_2 * x).atan2(1.0 - x * x)
            } else {
                0.0
            };
            own - std::f64::consts::TAU * f * tau
        };
        let bands: Vec<(f64, Option<f64>)> = centres.iter().map(|&f| (f, Some(gain(f)))).collect();
        let bandwidth = bandwidth_of(&bands, 500.0).unwrap();
        let phases = centres
            .iter()
            .filter(|&&f| f <= bandwidth)
            .map(|&f| (f, phase(f)))
            .collect();
        (bands, phases)
    }

    #[test]
    fn a_sensors_response_has_its_filters_phase_when_the_phase_says_so() {
        let fc = 20.0;
        for (tau, causal) in [(0.004, true), (0.0, true), (0.01, false), (0.0, false)] {
            let (bands, phases) = second_order(fc, tau, causal);
            let bandwidth = bandwidth_of(&bands, 500.0).unwrap();
            let response = fitted_response(&bands, &phases, bandwidth);
            assert!(!response.is_empty());
            for &(f, g, p) in &response {
                let x = f / fc;
                let true_gain = 1.0 / (1.0 + x.powi(4)).sqrt();
                assert!(
                    (g - true_gain).abs() < 0.05 * true_gain.max(0.1),
                    "{f} Hz: {g} against {true_gain}"
                );
                let true_phase = if causal {
                    -(std::f64::consts::SQRT_2 * x).atan2(1.0 - x * x)
                } else {
                    0.0
                };
                assert!(
                    (p - true_phase).abs() < 0.1,
                    "tau {tau}, causal {causal}, {f} Hz: {p} against {true_phase}"
                );
            }
        }
    }

    #[test]
    fn a_response_table_shifts_a_sine_by_its_phase() {
        // A 10 Hz sine through the table of the analogue second-order Butterworth at 20 Hz: in
        // the middle of the record, the steady state |H| sin(w t + arg H) in closed form.
        let (fs, f, fc) = (500.0, 10.0, 20.0);
        let w = std::f64::consts::TAU * f;
        let table: Vec<(f64, f64, f64)> = (0..40)
            .map(|j| {
                let v = 1.0 + j as f64;
                let h = butterworth(v, fc, 2);
                (v, h.norm(), butterworth_phase(v, fc, 2))
            })
            .collect();
        let x: Vec<f64> = (0..5000).map(|k| (w * k as f64 / fs).sin()).collect();
        let y = crate::diagnosis::signal::apply_response(&x, fs, &table);
        // x = f / fc = 0.5: |H| = 1 / sqrt(1 + x^4), arg H = -atan2(sqrt(2) x, 1 - x^2).
        let phi = -(std::f64::consts::SQRT_2 * 0.5).atan2(1.0 - 0.25);
        for (k, &yk) in y.iter().enumerate().take(4000).skip(1000) {
            let t = k as f64 / fs;
            let expected = (1.0 / (1.0 + 0.0625f64).sqrt()) * (w * t + phi).sin();
            assert!((yk - expected).abs() < 2e-3, "{k}: {yk} against {expected}");
        }
    }

    #[test]
    fn a_drop_to_the_top_of_the_band_is_a_bandwidth_and_a_dip_is_not() {
        let rate = 500.0;
        let centres: Vec<f64> = (0..24).map(|j| 0.5 * 2f64.powf(j as f64 / 3.0)).collect();
        let lowpass = |fc: f64| -> Vec<(f64, Option<f64>)> {
            centres
                .iter()
                .map(|&f| (f, Some(1.0 / (1.0 + (f / fc).powi(4)).sqrt())))
                .collect()
        };
        // A second-order low-pass at 15 Hz: amplitude 0.5 at 15 * 3^(1/4) = 19.7 Hz.
        let b = bandwidth_of(&lowpass(15.0), rate).unwrap();
        assert!((b - 19.7).abs() < 0.2 * 19.7, "{b}");
        // A resonance the model misses (a dip in one band) is not a bandwidth.
        let mut dip = lowpass(1e6);
        dip[10].1 = Some(0.3);
        assert_eq!(bandwidth_of(&dip, rate), None);
        // A drop near the Nyquist frequency is the acquisition's own anti-alias filter.
        assert_eq!(bandwidth_of(&lowpass(140.0), rate), None);
        // Not flat below: no verdict.
        let mut tilted = lowpass(15.0);
        for b in tilted.iter_mut().take(8) {
            b.1 = Some(3.0);
        }
        assert_eq!(bandwidth_of(&tilted, rate), None);
    }
}
