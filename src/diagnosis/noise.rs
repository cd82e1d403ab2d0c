//! The recording's own noise level, per channel, and the statistic that says whether a model's
//! remaining residual is more than that noise (`residual_over_noise`, docs/guide/diagnose.md, "7.
//! Unexplained").
//!
//! A channel's noise is estimated twice from the recording and the smaller taken, since each can
//! only overestimate it:
//! - [`incoherent_level`]: the part of the model's residual not linearly coherent with the
//!   recorded inputs (sensor noise, and whatever the inputs cannot explain linearly: it grows with
//!   a nonlinear mismatch);
//! - [`difference_level`]: the white-noise level from fourth differences of the residual, robust
//!   (median absolute deviation): a smooth, band-limited residual (a model error below a third of
//!   the sampling rate) is suppressed by the differences, white sensor noise is not.
//!
//! The road sensor's own noise reaches every channel through the model: its white level is
//! estimated from the top of the recorded road's spectrum, and its effect on each channel by
//! simulating the model once more with that much white noise added to the road
//! (`road_noise_effect`). The noise level is the two together, in quadrature.

use super::compare::{predict, simulate, Comparison, Data, Evaluated, Sensors};
use super::recording::{Channel, Recording};
use super::spectra::welch_settings;
use super::stats::rms;
use crate::model::Params;
use crate::spectral::Welch;
use rand_chacha::rand_core::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A series' spectrum split into the part linearly coherent with the recorded inputs and the
/// rest, per bin of [`welch_settings`] over the range.
pub struct CoherentParts {
    pub frequency_hz: Vec<f64>,
    /// The series' auto spectral density.
    pub gyy: Vec<f64>,
    /// Its part explained by the inputs, `g^H G^-1 g` (the multiple coherence times `gyy`).
    pub explained: Vec<f64>,
    /// Averages of the estimate.
    pub averages: usize,
    /// Inputs it was read against.
    pub inputs: usize,
}

/// `y[range]` against the recording's inputs (the road, and the actuator command when
/// recorded): [`CoherentParts`].
pub fn coherent_parts(
    rec: &Recording,
    y: &[f64],
    range: std::ops::Range<usize>,
) -> Option<CoherentParts> {
    let settings = welch_settings(range.len(), rec.rate_hz);
    let mut welch = Welch::new(settings, rec.rate_hz).ok()?;
    let y = &y[range.clone()];
    let q = &rec.road_height[range.clone()];
    let sq = welch.cross(q, y).ok()?;
    let explained: Vec<f64> = if rec.has_actuator {
        let u = &rec.actuator_force[range.clone()];
        let su = welch.cross(u, y).ok()?;
        let squ = welch.cross(q, u).ok()?;
        (0..sq.gyy.len())
            .map(|k| {
                // Inputs x = (q, u): G = [[Gqq, Gqu], [Guq, Guu]], g = (Gqy, Guy).
                let (gqq, guu) = (sq.gxx[k], su.gxx[k]);
                let gqu = squ.gxy[k];
                let (gqy, guy) = (sq.gxy[k], su.gxy[k]);
                let det = gqq * guu - gqu.norm_sqr();
                let gyy = sq.gyy[k];
                if det > 1e-12 * gqq * guu && gyy > 0.0 {
                    // g^H G^-1 g with G^-1 = [[Guu, -Gqu], [-Guq, Gqq]] / det
                    let a = gqy.conj() * (gqy * guu - gqu * guy);
                    let b = guy.conj() * (guy * gqq - gqu.conj() * gqy);
                    ((a + b).re / det).clamp(0.0, gyy)
                } else if gqq > 0.0 {
                    (gqy.norm_sqr() / gqq).min(gyy)
                } else {
                    0.0
                }
            })
            .collect()
    } else {
        (0..sq.gyy.len())
            .map(|k| {
                if sq.gxx[k] > 0.0 {
                    (sq.gxy[k].norm_sqr() / sq.gxx[k]).min(sq.gyy[k])
                } else {
                    0.0
                }
            })
            .collect()
    };
    Some(CoherentParts {
        frequency_hz: sq.frequency_hz,
        gyy: sq.gyy,
        explained,
        averages: sq.averages,
        inputs: if rec.has_actuator { 2 } else { 1 },
    })
}

/// One estimate of a channel's noise over `range`, from the recording itself: the rms of the
/// part of the model's residual `residual` that is not linearly coherent with the recorded
/// inputs (the road, and the actuator command when recorded), `sum Grr (1 - gamma^2) df` with the
/// multiple coherence, corrected for the estimate's bias `(n_d - q) / n_d` (n_d averages, q
/// inputs). The residual rather than the channel: the car's own response, coherent with the road
/// but hard to estimate without leakage bias, is then already removed. Sensor and
/// road-measurement noise count; so does any output the inputs cannot explain linearly.
pub fn incoherent_level(
    rec: &Recording,
    residual: &[f64],
    range: std::ops::Range<usize>,
) -> Option<f64> {
    let parts = coherent_parts(rec, residual, range)?;
    let f = &parts.frequency_hz;
    if f.len() < 2 {
        return None;
    }
    let df = f[1] - f[0];
    let nd = parts.averages as f64;
    let incoherent = (1..parts.gyy.len())
        .map(|k| (parts.gyy[k] - parts.explained[k]) * df)
        .sum::<f64>()
        * nd
        / (nd - parts.inputs as f64).max(1.0);
    (incoherent.is_finite() && incoherent > 0.0).then(|| incoherent.sqrt())
}

/// `n` standard normal numbers from a seeded ChaCha8 stream (Box-Muller).
fn normal_sequence(n: usize, seed: u64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut uniform = || ((rng.next_u64() >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
    (0..n)
        .map(|_| {
            let (u, v) = (uniform(), uniform());
            (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
        })
        .collect()
}

/// Fourth differences `x[k] - 4 x[k+1] + 6 x[k+2] - 4 x[k+3] + x[k+4]` have 70 times the variance
/// of white noise: the level is `1.4826 median |d| / sqrt(70)` (the median absolute deviation,
/// so a few large local mismatches do not count as noise).
pub fn difference_level(x: &[f64]) -> f64 {
    if x.len() < 10 {
        return f64::NAN;
    }
    let mut d: Vec<f64> = x
        .windows(5)
        .map(|w| (w[0] - 4.0 * w[1] + 6.0 * w[2] - 4.0 * w[3] + w[4]).abs())
        .collect();
    let mid = d.len() / 2;
    let median = *d.select_nth_unstable_by(mid, f64::total_cmp).1;
    1.4826 * median / 70f64.sqrt()
}

/// The white noise level of the recorded road: its spectral density's median over the top of the
/// band, from 0.35 of the sampling rate to Nyquist (where a road, whose displacement spectrum falls
/// as 1/f^2, has the least of its own), taken as flat over the whole band. Road content left up
/// there counts as noise: an overestimate, never an underestimate.
pub fn road_noise_level(rec: &Recording, range: std::ops::Range<usize>) -> f64 {
    let q = &rec.road_height[range];
    let Some((f, g)) = super::spectra::psd(q, rec.rate_hz) else {
        return f64::NAN;
    };
    let nyquist = 0.5 * rec.rate_hz;
    let mut top: Vec<f64> = f
        .iter()
        .zip(&g)
        .filter(|(f, _)| **f >= 0.35 * rec.rate_hz && **f < nyquist)
        .map(|(_, g)| *g)
        .collect();
    if top.is_empty() {
        return f64::NAN;
    }
    let mid = top.len() / 2;
    let level = *top.select_nth_unstable_by(mid, f64::total_cmp).1;
    // one-sided density over [0, fs/2]: variance = level * fs / 2
    (level * nyquist).sqrt()
}

/// Per channel, the residual the road sensor's own noise causes through the model over `range`
/// of `rec`: the model `params` simulated once more on the recorded road plus white noise of the
/// road's [`road_noise_level`] (a fixed seed), through the same `sensors`, less the model's own
/// prediction `eval` (mean removed).
fn road_noise_effect(
    rec: &Recording,
    eval: &Evaluated,
    params: &Params,
    sensors: &Sensors,
    range: std::ops::Range<usize>,
) -> Vec<Vec<f64>> {
    let n = rec.channels.len();
    let sigma = road_noise_level(rec, range.clone());
    let zeros = || vec![vec![0.0; range.len()]; n];
    if !(sigma.is_finite() && sigma > 0.0) {
        return zeros();
    }
    let mut noisy = rec.clone();
    for (q, e) in noisy
        .road_height
        .iter_mut()
        .zip(normal_sequence(rec.len(), 0x05ee_d0ad_u64))
    {
        *q += sigma * e;
    }
    let Ok(sim) = simulate(params, &noisy, eval.sim.len()) else {
        return zeros();
    };
    let pred = predict(&noisy, &sim, sensors);
    (0..n)
        .map(|i| {
            let end = range.end.min(pred[i].len());
            let d: Vec<f64> = (range.start..end)
                .map(|k| pred[i][k] - eval.pred[i][k])
                .collect();
            let m = d.iter().sum::<f64>() / d.len().max(1) as f64;
            d.iter().map(|v| v - m).collect()
        })
        .collect()
}

/// A residual spectral density this many times the noise's marks a band of excess.
pub const EXCESS_FACTOR: f64 = 4.0;

/// Frequency bands where a channel's validation residual exceeds the noise: its spectral density
/// above [`EXCESS_FACTOR`] times the noise's (the white sensor level, flat, plus the road noise's
/// own spectrum through the model), two or more bins (gaps of one bridged), over every channel.
fn excess_bands(
    rec: &Recording,
    residuals: &[Vec<f64>],
    white: &[f64],
    road: &[Vec<f64>],
) -> Vec<[f64; 2]> {
    let nyquist = 0.5 * rec.rate_hz;
    let mut flagged: Vec<bool> = Vec::new();
    let mut freqs: Vec<f64> = Vec::new();
    for (i, r) in residuals.iter().enumerate() {
        let (Some((f, grr)), Some((_, gnn))) = (
            super::spectra::psd(r, rec.rate_hz),
            super::spectra::psd(&road[i], rec.rate_hz),
        ) else {
            continue;
        };
        if flagged.is_empty() {
            flagged = vec![false; f.len()];
            freqs = f.clone();
        }
        // The noise is spread over the channel's band: the recording's, or its trusted one.
        let band = rec.trusted_hz(i).unwrap_or(nyquist).min(nyquist);
        let floor = white[i] * white[i] / band;
        for k in 1..f.len().min(flagged.len()) {
            if f[k] <= band && grr[k] > EXCESS_FACTOR * (floor + gnn[k]) {
                flagged[k] = true;
            }
        }
    }
    let df = if freqs.len() > 1 {
        freqs[1] - freqs[0]
    } else {
        1.0
    };
    let mut bands = Vec::new();
    let mut k = 0;
    while k < flagged.len() {
        if !flagged[k] {
            k += 1;
            continue;
        }
        let start = k;
        while k + 1 < flagged.len() && (flagged[k + 1] || (k + 2 < flagged.len() && flagged[k + 2]))
        {
            k += 1;
        }
        if k > start {
            bands.push([(freqs[start] - 0.5 * df).max(0.0), freqs[k] + 0.5 * df]);
        }
        k += 1;
    }
    bands
}

/// The noise levels of the validation recording's channels.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseLevels {
    /// Per channel: the smaller of the incoherent and the difference estimates.
    pub sensor: Vec<f64>,
    /// Per channel: the road sensor's noise seen through the model.
    pub from_road: Vec<f64>,
    /// Per channel: both in quadrature.
    pub total: Vec<f64>,
    /// Per channel: the rms of the model's validation residual over `total`.
    pub residual_over_noise: Vec<(Channel, f64)>,
    /// Frequency bands where the validation residual exceeds the noise (any channel).
    pub excess_bands_hz: Vec<[f64; 2]>,
}

/// The noise levels of `rec`'s channels over `noise_range` and the residual of `eval` over
/// `samples` against them.
fn levels(
    rec: &Recording,
    eval: &Evaluated,
    cmp: &Comparison,
    noise_range: std::ops::Range<usize>,
    samples: &[usize],
) -> NoiseLevels {
    let road = road_noise_effect(rec, eval, &cmp.params, &cmp.sensors, noise_range.clone());
    let picked = |d: &[f64]| -> Vec<f64> {
        samples
            .iter()
            .filter_map(|&k| k.checked_sub(noise_range.start).and_then(|j| d.get(j)))
            .copied()
            .collect()
    };
    let from_road: Vec<f64> = road.iter().map(|d| rms(&picked(d))).collect();
    let contiguous = samples.windows(2).all(|w| w[1] == w[0] + 1);
    let mut sensor = Vec::new();
    let mut total = Vec::new();
    let mut ratios = Vec::new();
    let mut residuals = Vec::new();
    for (i, from_road_i) in from_road.iter().enumerate() {
        let r = eval.residual(rec, i);
        let end = noise_range.end.min(r.len());
        let span = noise_range.start.min(end)..end;
        let incoherent = incoherent_level(rec, &r, span.clone()).unwrap_or(f64::INFINITY);
        // A band-limited channel's noise is band-limited too: fourth differences, which read
        // white noise, would see almost none of it.
        let white = if rec.trusted_hz(i).is_some() {
            f64::NAN
        } else {
            difference_level(&r[span])
        };
        let level = incoherent.min(if white.is_finite() {
            white
        } else {
            f64::INFINITY
        });
        let all = (level * level + from_road_i * from_road_i).sqrt();
        let evaluated: Vec<f64> = samples.iter().filter_map(|&k| r.get(k)).copied().collect();
        ratios.push((rec.channels[i].0, rms(&evaluated) / all));
        residuals.push(evaluated);
        sensor.push(level);
        total.push(all);
    }
    let road_at_samples: Vec<Vec<f64>> = road.iter().map(|d| picked(d)).collect();
    NoiseLevels {
        excess_bands_hz: if contiguous {
            excess_bands(rec, &residuals, &sensor, &road_at_samples)
        } else {
            vec![]
        },
        sensor,
        from_road,
        total,
        residual_over_noise: ratios,
    }
}

/// The validation recording's noise levels and the model's residual over them.
pub fn noise_levels(data: &Data, cmp: &Comparison) -> NoiseLevels {
    let rec = data.validation_rec();
    // The noise is a property of the sensors: estimated over the whole validation recording
    // after its warm-up (for a validation segment, the whole recording after the fit's warm-up).
    let noise_range = if data.split.separate() {
        data.split.validation_start..rec.len()
    } else {
        data.split.fit_start..rec.len()
    };
    let samples: Vec<usize> = data.split.validation().collect();
    levels(rec, cmp.validation(), cmp, noise_range, &samples)
}

/// The noise on the selection blocks of the fit segment (for decisions: the validation data
/// decide nothing), estimated over the fit segment with `cmp`'s residual: the largest residual
/// over noise of the channels, and the cost (sum over the channels of NRMSE^2) the noise alone
/// would leave there.
pub fn selection_noise(data: &Data, cmp: &Comparison) -> (f64, f64) {
    let samples = data.split.indices(super::split::Part::Selection);
    let levels = levels(data.rec, &cmp.fit, cmp, data.split.fit(), &samples);
    let ratio = levels
        .residual_over_noise
        .iter()
        .map(|(_, r)| *r)
        .fold(0.0, f64::max);
    let floor = data
        .rec
        .channels
        .iter()
        .zip(&levels.total)
        .map(|((_, m), noise)| {
            let mean_square =
                samples.iter().map(|&k| m[k] * m[k]).sum::<f64>() / samples.len().max(1) as f64;
            noise * noise / mean_square.max(f64::MIN_POSITIVE)
        })
        .sum();
    (ratio, floor)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnosis::synthetic::{Multisine, Rng};

    #[test]
    fn the_noise_level_is_the_incoherent_part_of_the_channel() {
        let rate = 100.0;
        let n = 6000;
        let road = Multisine::new(0.01, 3);
        let time: Vec<f64> = (0..n).map(|k| k as f64 / rate).collect();
        let q: Vec<f64> = time.iter().map(|&t| road.at(t).0).collect();
        // A linear, dynamic response of the road (a 2 Hz resonance) plus white noise of 0.05.
        let mut y = vec![0.0; n];
        let mut clean = vec![0.0; n];
        let (w, z, h) = (2.0 * std::f64::consts::PI * 2.0, 0.2, 1.0 / rate);
        let (mut x, mut v) = (0.0, 0.0);
        let mut rng = Rng::new(9);
        for k in 0..n {
            for _ in 0..10 {
                let a = w * w * (q[k] - x) - 2.0 * z * w * v;
                v += a * h / 10.0;
                x += v * h / 10.0;
            }
            clean[k] = 100.0 * x;
            y[k] = clean[k] + 0.05 * rng.normal();
        }
        // The residual of a model whose gain is 5 % off: its coherent part is structure, not noise.
        let residual: Vec<f64> = y.iter().zip(&clean).map(|(y, c)| y - 0.95 * c).collect();
        let rec = Recording {
            file: "n.csv".into(),
            metadata: vec![],
            road_height: q,
            actuator_force: vec![0.0; n],
            has_actuator: false,
            channels: vec![(Channel::BodyAccel, y)],
            bands: vec![None],
            filter_restart: None,
            time,
            rate_hz: rate,
        };
        let level = incoherent_level(&rec, &residual, 200..n).unwrap();
        assert!((difference_level(&residual[200..]) - 0.05).abs() < 0.005);
        assert!((level - 0.05).abs() < 0.005, "{level}");
        // The residual's rms is well above it (the gain error is structure, not noise).
        let r = rms(&residual[200..]);
        assert!(r > 1.4 * level, "{r} {level}");
        // A smooth road without noise has (almost) no noise floor; with white noise, that.
        assert!(road_noise_level(&rec, 200..n) < 1e-3 * rms(&rec.road_height));
        let mut noisy = rec.clone();
        let e = normal_sequence(n, 3);
        for (q, e) in noisy.road_height.iter_mut().zip(&e) {
            *q += 1e-4 * e;
        }
        let level = road_noise_level(&noisy, 200..n);
        assert!((level - 1e-4).abs() < 2e-5, "{level}");
    }

    #[test]
    fn an_output_of_the_actuator_too_is_not_noise() {
        // y = a response to the road + a response to the actuator's command + white noise: with
        // both inputs the incoherent part is the noise alone; read against the road only, the
        // actuator's part would count as noise.
        let rate = 100.0;
        let n = 8000;
        let time: Vec<f64> = (0..n).map(|k| k as f64 / rate).collect();
        // Two independent random inputs (white noise through first-order low-passes).
        let mut rng = Rng::new(4);
        let mut random = |corner: f64, scale: f64| -> Vec<f64> {
            let mut x = 0.0;
            (0..n)
                .map(|_| {
                    x += (rng.normal() - x) * corner;
                    scale * x
                })
                .collect()
        };
        let q = random(0.2, 0.01);
        let u = random(0.4, 50.0);
        let sigma = 0.05;
        // A model's residual: a tenth of a lagged response to each input (first-order filters of
        // different corners) beside the noise.
        let (mut a, mut b) = (0.0, 0.0);
        let y: Vec<f64> = (0..n)
            .map(|k| {
                a += (q[k] - a) * 0.3;
                b += (u[k] - b) * 0.1;
                8.0 * a + 0.02 * b + sigma * rng.normal()
            })
            .collect();
        let rec = |has_actuator: bool| Recording {
            file: "n.csv".into(),
            metadata: vec![],
            road_height: q.clone(),
            actuator_force: u.clone(),
            has_actuator,
            channels: vec![(Channel::BodyAccel, y.clone())],
            bands: vec![None],
            filter_restart: None,
            time: time.clone(),
            rate_hz: rate,
        };
        let both = incoherent_level(&rec(true), &y, 200..n).unwrap();
        assert!((both - sigma).abs() < 0.1 * sigma, "{both}");
        let road_only = incoherent_level(&rec(false), &y, 200..n).unwrap();
        assert!(road_only > 1.8 * sigma, "{road_only}");
    }

    #[test]
    fn the_selection_blocks_noise_is_the_noise_put_in() {
        use crate::diagnosis::compare::{Comparison, Data, Sensors};
        use crate::diagnosis::split::Split;
        use crate::diagnosis::synthetic::Setup;
        // A car recorded with 3 % white noise on every channel (of each clean channel's rms),
        // compared with the true model: the residual is that noise, so the ratio is about 1 and
        // the floor is the cost the noise alone leaves.
        let truth = Params {
            solver_step: 0.002,
            ..Params::plausible()
        };
        let noise = 0.03;
        let mut setup = Setup::car(truth.clone(), 30.0, 100.0, noise, 8);
        setup.channels = vec![
            (Channel::BodyAccel, 1.0, 0.0, 0.0),
            (Channel::WheelAccel, 1.0, 0.0, 0.0),
            (Channel::SuspTravel, 1.0, 0.0, 0.0),
        ];
        let rec = setup.record();
        let data = Data {
            rec: &rec,
            other: None,
            split: Split::new(&rec, 0.3).unwrap(),
        };
        let cmp = Comparison::new(&truth, &Sensors::identity(3), &data).unwrap();
        let (ratio, floor) = selection_noise(&data, &cmp);
        assert!((0.85..1.25).contains(&ratio), "{ratio}");
        // The floor put in: per channel (noise rms / measured rms)^2 on the selection blocks,
        // with the measured rms about the clean one's (noise adds 0.09 % in quadrature).
        let put_in = 3.0 * noise * noise / (1.0 + noise * noise);
        assert!(
            (floor / put_in - 1.0).abs() < 0.25,
            "{floor} against {put_in}"
        );
        // A model 20 % off in its damper leaves a structured residual well above the noise.
        let off = Params { k2: 0.8, ..truth };
        let worse = Comparison::new(&off, &Sensors::identity(3), &data).unwrap();
        let (ratio, _) = selection_noise(&data, &worse);
        assert!(ratio > 1.5, "{ratio}");
    }
}
