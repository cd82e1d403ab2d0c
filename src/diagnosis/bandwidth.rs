//! Channels whose bandwidth is narrower than the recording's (diagnosis.md, "Filtered
//! channels"): an acceleration differentiated from an encoder with some smoothing, or an
//! accelerometer behind its own low-pass. Above its bandwidth such a channel holds less than the
//! motion it measures; that is a property of the sensor, not missing physics. A band-limited
//! channel is judged only where it is trustworthy: below [`TRUSTED_SHARE`] of its bandwidth both
//! the recorded channel and every model's prediction of it pass the same zero-phase low-pass
//! ([`super::signal::trusted_band`]), in the fit, the noise level and every verdict.
//!
//! The prediction also passes the sensor's own response, so that the top of the trusted band
//! is compared like for like: measured against the encoder where that is how the bandwidth was
//! found, else a Butterworth magnitude fitted to the drop (one cut-off and an order: too little
//! to absorb what a model gets wrong).
//!
//! A channel's bandwidth is found two ways, the first wherever it applies:
//! - **against its own mass's position** (`body_accel` beside `body_pos`, `wheel_accel` beside
//!   `wheel_pos`): the transfer function from the position to the acceleration over `-omega^2`
//!   is the acceleration channel's response relative to the encoder, measured without any model
//!   (where the two are coherent), its delay too;
//! - **against the calibrated model**: the ratio of the channel's spectrum to the model's
//!   prediction of it. A drop that the other recorded channels show as well at the same
//!   frequencies is the input or the physics (a tire's footprint filters the road for every
//!   channel), not this sensor, and is left to the diagnosis.
//!
//! Either way the channel is band-limited at `f_b` when its amplitude ratio is at most
//! [`DROPPED`] in every evaluable third-octave band from `f_b` up (at least two of them), it is
//! flat below `f_b / 2` (median ratio within [`FLAT`]), and `f_b` is at most [`MAX_SHARE`] of
//! the sampling rate (a data-acquisition anti-alias filter sits higher and is a delay).

use super::compare::{welch_settings, Comparison};
use super::recording::{AccelSource, Channel, Recording};
use super::signal::second_difference;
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
/// A band is evaluable against the model where the model's prediction holds at least this share
/// of its largest band's power.
pub const MIN_POWER_SHARE: f64 = 1e-5;

/// How a band-limited channel is judged.
#[derive(Debug, Clone, PartialEq)]
pub struct Band {
    /// Below this frequency only [Hz]: [`TRUSTED_SHARE`] of the bandwidth.
    pub trusted_hz: f64,
    /// The sensor's amplitude response: (frequency [Hz], gain) points, ascending, that every
    /// prediction of the channel passes (zero-phase; a delay is the sensor's delay nuisance).
    pub response: Vec<(f64, f64)>,
}

/// A band-limited channel.
#[derive(Debug, Clone, PartialEq)]
pub struct BandLimit {
    /// The channel (its kind: the same on the validation recording).
    pub channel: Channel,
    /// Where its amplitude ratio drops to [`DROPPED`] [Hz].
    pub bandwidth_hz: f64,
    pub band: Band,
    /// Its delay against the position it was compared with [s], when measured so.
    pub delay_s: Option<f64>,
    /// How the bandwidth was found, in words.
    pub how: String,
}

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
fn measured_response(bands: &[(f64, Option<f64>)], bandwidth: f64) -> Vec<(f64, f64)> {
    bands
        .iter()
        .filter(|(c, _)| *c <= 2.0 * bandwidth)
        .filter_map(|&(c, r)| r.map(|r| (c, r)))
        .collect()
}

/// The Butterworth magnitude `1 / sqrt(1 + (f / fc)^(2 order))` closest (in log amplitude) to
/// the bands' ratios over their flat level up to twice the bandwidth, as a response table at
/// their centres (the flat level is a gain, the sensor's gain nuisance's).
fn fitted_response(bands: &[(f64, Option<f64>)], bandwidth: f64) -> Vec<(f64, f64)> {
    let flat = median(
        bands
            .iter()
            .filter(|(c, _)| *c <= 0.5 * bandwidth)
            .filter_map(|(_, r)| *r)
            .collect(),
    )
    .unwrap_or(1.0);
    let points: Vec<(f64, f64)> = measured_response(bands, bandwidth)
        .into_iter()
        .map(|(f, r)| (f, r / flat))
        .collect();
    let magnitude = |f: f64, fc: f64, order: i32| 1.0 / (1.0 + (f / fc).powi(2 * order)).sqrt();
    let mut best = (f64::INFINITY, bandwidth, 2);
    for order in 1..=4 {
        for step in 0..=60 {
            let fc = bandwidth * 2f64.powf(-2.0 + step as f64 / 20.0);
            let cost: f64 = points
                .iter()
                .map(|&(f, r)| (r.max(1e-6).ln() - magnitude(f, fc, order).ln()).powi(2))
                .sum();
            if cost < best.0 {
                best = (cost, fc, order);
            }
        }
    }
    let (_, fc, order) = best;
    points
        .iter()
        .map(|&(f, _)| (f, magnitude(f, fc, order)))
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
        response: measured_response(&bands, bandwidth),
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
    // Per channel: band centres with the amplitude ratio measured / predicted.
    let mut ratios: Vec<Vec<(f64, Option<f64>)>> = Vec::new();
    for (i, (_, m)) in rec.channels.iter().enumerate() {
        let (Ok(gm), Ok(gp)) = (
            welch.auto(&m[range.clone()]),
            welch.auto(&cmp.fit.pred[i][range.clone()]),
        ) else {
            return vec![];
        };
        let bands = third_octaves(&gm.frequency_hz, 0.5, 0.45 * fs);
        let power: Vec<f64> = bands
            .iter()
            .map(|(_, b)| b.iter().map(|&k| gp.gxx[k]).sum())
            .collect();
        let largest = power.iter().copied().fold(0.0, f64::max);
        ratios.push(
            bands
                .iter()
                .zip(&power)
                .map(|((centre, b), &p)| {
                    let measured: f64 = b.iter().map(|&k| gm.gxx[k]).sum();
                    let r =
                        (p > MIN_POWER_SHARE * largest && p > 0.0).then(|| (measured / p).sqrt());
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
        // The other channels over an octave and a half above: a shared drop is not this sensor.
        let shared = ratios.iter().enumerate().any(|(j, r)| {
            if j == i {
                return false;
            }
            let above: Vec<f64> = r
                .iter()
                .filter(|(centre, _)| *centre >= bandwidth && *centre <= 3.0 * bandwidth)
                .filter_map(|(_, r)| *r)
                .collect();
            above.len() >= 2 && median(above).is_some_and(|m| m <= DROPPED)
        });
        if shared {
            continue;
        }
        out.push(BandLimit {
            channel: *c,
            bandwidth_hz: bandwidth,
            band: Band {
                trusted_hz: TRUSTED_SHARE * bandwidth,
                response: fitted_response(&ratios[i], bandwidth),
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
