//! Locating a mismatch: frequency bands where the measured and predicted FRFs (road -> body
//! channel) differ beyond their statistical error, state regions where the residual force
//! concentrates (restoring-force analysis), and time windows of concentrated residual. Also the
//! recording's own noise level per channel and the test for a remaining, structured mismatch
//! (`unexplained`).

use super::compare::{frf, rms, welch_settings, Comparison, Data, Frf};
use super::rank::autocorrelation_time;
use super::recording::{Channel, Recording};
use super::split::Split;
use crate::spectral::welch::Complex64;
use crate::spectral::Welch;

/// Relative FRF magnitude difference always tolerated (sensor gain errors).
pub const FRF_TOLERANCE: f64 = 0.1;
/// FRF phase difference always tolerated [rad] (the magnitude tolerance's counterpart, 6 degrees).
pub const FRF_PHASE_TOLERANCE: f64 = 0.1;
/// Standard errors an FRF difference must exceed.
pub const FRF_SIGMAS: f64 = 3.0;
/// Lowest measured coherence at which an FRF bin is compared.
pub const FRF_MIN_COHERENCE: f64 = 0.3;

/// A state region of concentrated residual force.
#[derive(Debug, Clone, PartialEq)]
pub struct StateRegion {
    pub signal: &'static str,
    pub from: f64,
    pub to: f64,
    /// Share of the residual force's energy in the region's mean force.
    pub share: f64,
}

/// Where the remaining mismatch lies.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Mismatch {
    pub frequency_bands_hz: Vec<[f64; 2]>,
    pub state_regions: Vec<StateRegion>,
    pub time_windows_s: Vec<[f64; 2]>,
    /// Time delay of the body_accel channel relative to the road channel [s], a nuisance removed
    /// before the FRF phases are compared (acquisition filters and skew differ per channel).
    pub delay_s: f64,
    /// Where each state signal came from: `measured` (from the recording) or `simulated`.
    pub state_sources: Vec<(&'static str, &'static str)>,
}

/// The residual forces of a model over `range` (restoring-force analysis): suspension
/// `M2 (a2_meas - a2_model)` and, with the wheel's acceleration, tire
/// `m1 (a1_meas - a1_model) + M2 (...)`; accelerations recorded or derived from positions.
pub fn residual_forces(
    rec: &Recording,
    cmp: &Comparison,
    range: std::ops::Range<usize>,
) -> (Vec<f64>, Option<Vec<f64>>) {
    let m2 = cmp.params.sprung_mass();
    let m1 = cmp.params.m1;
    let body = cmp
        .accel_residual(rec, Channel::BodyAccel)
        .expect("a recording has a body channel");
    let susp: Vec<f64> = range.clone().map(|k| m2 * body[k]).collect();
    let tire = cmp.accel_residual(rec, Channel::WheelAccel).map(|wheel| {
        range
            .clone()
            .map(|k| m1 * wheel[k] + m2 * body[k])
            .collect()
    });
    (susp, tire)
}

/// The bins compared: 0.5 Hz to `f_max`, measured coherence at least [`FRF_MIN_COHERENCE`], both
/// FRFs non-zero.
fn compared_bins(measured: &Frf, simulated: &Frf, f_max: f64) -> Vec<usize> {
    let f = &measured.frequency_hz;
    (0..f.len())
        .filter(|&k| {
            f[k] >= 0.5
                && f[k] <= f_max
                && measured.coherence[k] >= FRF_MIN_COHERENCE
                && measured.magnitude[k] > 0.0
                && simulated.magnitude[k] > 0.0
        })
        .collect()
}

fn combined_error(measured: &Frf, simulated: &Frf, k: usize) -> f64 {
    (measured.error[k].powi(2) + simulated.error[k].powi(2)).sqrt()
}

/// The delay of the measured output behind the measured road [s] that best explains the phase
/// of `H_measured / H_simulated` over the compared bins: weighted least squares of the phase on
/// `-2 pi f`, weights 1 / error^2, refitted twice without the bins whose phase then differs
/// beyond the band test's limit (so a local physical phase change does not bend it). A pure delay
/// is a sensor or acquisition property (an anti-alias filter's group delay, channel skew), not
/// physics.
pub fn delay_nuisance(measured: &Frf, simulated: &Frf, f_max: f64) -> f64 {
    let bins = compared_bins(measured, simulated, f_max);
    let omega = |k: usize| 2.0 * std::f64::consts::PI * measured.frequency_hz[k];
    let phase = |k: usize, delay: f64| {
        (measured.h1[k] / simulated.h1[k] * Complex64::from_polar(1.0, omega(k) * delay)).arg()
    };
    let mut delay = 0.0;
    let mut used = bins.clone();
    for _ in 0..3 {
        let (mut num, mut den) = (0.0, 0.0);
        for &k in &used {
            let w = 1.0 / combined_error(measured, simulated, k).powi(2).max(1e-12);
            // the phase left at the current delay gives the delay's correction
            num -= w * phase(k, delay) * omega(k);
            den += w * omega(k) * omega(k);
        }
        if !(den > 0.0 && num.is_finite()) {
            break;
        }
        delay += num / den;
        used = bins
            .iter()
            .copied()
            .filter(|&k| {
                phase(k, delay).abs()
                    <= FRF_SIGMAS * combined_error(measured, simulated, k) + FRF_PHASE_TOLERANCE
            })
            .collect();
    }
    delay
}

/// Bands where the measured and simulated FRFs differ beyond their statistical error: in
/// magnitude by more than [`FRF_SIGMAS`] combined standard errors plus [`FRF_TOLERANCE`], or in
/// phase (after removing the delay `delay_s`) by more than [`FRF_SIGMAS`] standard errors plus
/// [`FRF_PHASE_TOLERANCE`]. Two or more flagged bins (gaps of one bin bridged) make a band.
pub fn frequency_bands(measured: &Frf, simulated: &Frf, f_max: f64, delay_s: f64) -> Vec<[f64; 2]> {
    let f = &measured.frequency_hz;
    let df = if f.len() > 1 { f[1] - f[0] } else { 1.0 };
    let mut flagged = vec![false; f.len()];
    for k in compared_bins(measured, simulated, f_max) {
        let sigma = combined_error(measured, simulated, k);
        let ratio = measured.h1[k] / simulated.h1[k];
        let delay = Complex64::from_polar(1.0, 2.0 * std::f64::consts::PI * f[k] * delay_s);
        let magnitude = ratio.norm().ln().abs() > FRF_SIGMAS * sigma + (1.0 + FRF_TOLERANCE).ln();
        let phase = (ratio * delay).arg().abs() > FRF_SIGMAS * sigma + FRF_PHASE_TOLERANCE;
        flagged[k] = magnitude || phase;
    }
    let mut bands = Vec::new();
    let mut k = 0;
    while k < f.len() {
        if !flagged[k] {
            k += 1;
            continue;
        }
        let start = k;
        while k + 1 < f.len() && (flagged[k + 1] || (k + 2 < f.len() && flagged[k + 2])) {
            k += 1;
        }
        if k > start {
            bands.push([(f[start] - 0.5 * df).max(0.0), f[k] + 0.5 * df]);
        }
        k += 1;
    }
    bands
}

/// Regions of each signal where the binned mean of `residual` is significant (4 standard
/// errors with correlated samples) and at least a fifth of the residual's rms; the strongest
/// three (each with at least 5 % of the residual energy).
pub fn state_regions(signals: &[(&'static str, Vec<f64>, &[f64])]) -> Vec<StateRegion> {
    const BINS: usize = 20;
    let mut out = Vec::new();
    for (name, x, residual) in signals {
        let n = x.len().min(residual.len());
        if n < BINS * 10 {
            continue;
        }
        let total: f64 = residual.iter().map(|v| v * v).sum::<f64>().max(1e-300);
        let r_rms = rms(residual);
        let tau = autocorrelation_time(residual);
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| x[a].total_cmp(&x[b]));
        let per = n / BINS;
        let bins: Vec<(f64, f64, bool, f64)> = (0..BINS)
            .map(|b| {
                let idx = &order[b * per..if b + 1 == BINS { n } else { (b + 1) * per }];
                let m = idx.iter().map(|&i| residual[i]).sum::<f64>() / idx.len() as f64;
                let var =
                    idx.iter().map(|&i| (residual[i] - m).powi(2)).sum::<f64>() / idx.len() as f64;
                let se = (var / (idx.len() as f64 / tau).max(1.0)).sqrt();
                let flagged = m.abs() > 4.0 * se && m.abs() > 0.2 * r_rms;
                (
                    x[idx[0]],
                    x[idx[idx.len() - 1]],
                    flagged,
                    m * m * idx.len() as f64,
                )
            })
            .collect();
        let mut b = 0;
        while b < BINS {
            if !bins[b].2 {
                b += 1;
                continue;
            }
            let start = b;
            let mut energy = 0.0;
            while b < BINS && bins[b].2 {
                energy += bins[b].3;
                b += 1;
            }
            let share = energy / total;
            if share >= 0.05 {
                out.push(StateRegion {
                    signal: name,
                    from: bins[start].0,
                    to: bins[b - 1].1,
                    share,
                });
            }
        }
    }
    out.sort_by(|a, b| b.share.total_cmp(&a.share));
    out.truncate(3);
    out
}

/// Half-second windows whose mean squared normalized residual exceeds four times the median
/// window's; adjacent ones merged, the ten strongest, in time order.
pub fn time_windows(time: &[f64], residual: &[f64], rate: f64) -> Vec<[f64; 2]> {
    let w = ((0.5 * rate).round() as usize).max(4);
    let n = residual.len().min(time.len());
    if n < 4 * w {
        return vec![];
    }
    let energy: Vec<f64> = (0..n / w)
        .map(|i| {
            residual[i * w..(i + 1) * w]
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
                / w as f64
        })
        .collect();
    let mut sorted = energy.clone();
    sorted.sort_by(f64::total_cmp);
    let median = sorted[sorted.len() / 2].max(1e-300);
    // One predicate for "hot" (a NaN or infinite energy counts as hot), so every pass of the
    // outer loop advances.
    let hot = |e: f64| e.is_nan() || e > 4.0 * median;
    let mut windows: Vec<([f64; 2], f64)> = Vec::new();
    let mut i = 0;
    while i < energy.len() {
        if !hot(energy[i]) {
            i += 1;
            continue;
        }
        let start = i;
        let mut e = 0.0;
        while i < energy.len() && hot(energy[i]) {
            e += energy[i];
            i += 1;
        }
        let end = (i * w).min(n - 1);
        windows.push(([time[start * w], time[end]], e));
    }
    windows.sort_by(|a, b| b.1.total_cmp(&a.1));
    windows.truncate(10);
    let mut out: Vec<[f64; 2]> = windows.into_iter().map(|(w, _)| w).collect();
    out.sort_by(|a, b| a[0].total_cmp(&b[0]));
    out
}

/// The samples the location uses: after the warm-up, through the simulated end of the fit
/// recording.
pub fn located_range(rec: &Recording, cmp: &Comparison, split: &Split) -> std::ops::Range<usize> {
    split.fit_start..cmp.sim().len().min(rec.len())
}

/// The FRF road -> body channel of the recording and of a model's prediction (through the
/// sensors), over the samples after the warm-up.
pub fn frfs(rec: &Recording, cmp: &Comparison, split: &Split) -> Option<(Frf, Frf)> {
    let r = located_range(rec, cmp, split);
    let road = &rec.road_height[r.clone()];
    let body = cmp.body;
    let measured = frf(road, &rec.channels[body].1[r.clone()], rec.rate_hz)?;
    let simulated = frf(road, &cmp.fit.pred[body][r], rec.rate_hz)?;
    Some((measured, simulated))
}

/// Where a model still disagrees with the recording.
pub fn locate(data: &Data, cmp: &Comparison) -> Mismatch {
    let (rec, split) = (data.rec, &data.split);
    let f_max = (0.4 * rec.rate_hz).min(30.0);
    let (frequency_bands_hz, delay_s) = frfs(rec, cmp, split)
        .map(|(m, s)| {
            let delay = delay_nuisance(&m, &s, f_max);
            (frequency_bands(&m, &s, f_max, delay), delay)
        })
        .unwrap_or_default();
    let range = located_range(rec, cmp, split);
    let (susp, tire) = residual_forces(rec, cmp, range.clone());
    // The forces come from the measured accelerations; the states are measured where the
    // recording has them (travel; tire compression from wheel_pos and the model's static
    // compression), else the model's. Velocities stay the model's: differentiating a noisy
    // travel signal would smear the low-velocity band where friction lives.
    let sim = cmp.sim();
    let (travel, travel_source): (Vec<f64>, _) = match measured_travel(rec, cmp) {
        Some(m) => (m[range.clone()].to_vec(), "measured"),
        None => (sim.susp_travel[range.clone()].to_vec(), "simulated"),
    };
    let velocity: Vec<f64> = range.clone().map(|k| -sim.compression_rate[k]).collect();
    let (compression, compression_source): (Vec<f64>, _) =
        match physical(rec, cmp, Channel::WheelPos) {
            Some(z1) => {
                let d0 = sim.tire_compression[0] - rec.road_height[0] + sim.wheel_pos[0];
                (
                    range
                        .clone()
                        .map(|k| rec.road_height[k] - z1[k] + d0)
                        .collect(),
                    "measured",
                )
            }
            None => (sim.tire_compression[range.clone()].to_vec(), "simulated"),
        };
    let tire_ref: &[f64] = tire.as_deref().unwrap_or(&susp);
    let state_regions = state_regions(&[
        ("susp_travel", travel, &susp),
        ("susp_velocity", velocity, &susp),
        ("tire_compression", compression, tire_ref),
    ]);
    // Normalized residual summed over the channels.
    let mut total = vec![0.0; range.len()];
    for i in 0..rec.channels.len() {
        let r = cmp.residual(rec, i);
        let scale = rms(&rec.channels[i].1[range.clone()]).max(1e-12);
        for (t, k) in total.iter_mut().zip(range.clone()) {
            *t += (r[k] / scale).powi(2);
        }
    }
    let total: Vec<f64> = total.iter().map(|v| v.sqrt()).collect();
    let time_windows_s = time_windows(&rec.time[range.clone()], &total, rec.rate_hz);
    Mismatch {
        frequency_bands_hz,
        state_regions,
        time_windows_s,
        delay_s,
        state_sources: vec![
            ("susp_travel", travel_source),
            ("susp_velocity", "simulated"),
            ("tire_compression", compression_source),
        ],
    }
}

/// A recorded channel in physical units: offset removed, sensor gain divided out.
pub fn physical(rec: &Recording, cmp: &Comparison, c: Channel) -> Option<Vec<f64>> {
    let i = rec.index(c)?;
    let n = cmp.sim().len().min(rec.len());
    Some(
        (0..n)
            .map(|k| (rec.channels[i].1[k] - cmp.fit.offsets[i]) / cmp.sensors.gain[i])
            .collect(),
    )
}

/// The measured suspension travel: recorded, or `body_pos - wheel_pos` when both are.
pub fn measured_travel(rec: &Recording, cmp: &Comparison) -> Option<Vec<f64>> {
    physical(rec, cmp, Channel::SuspTravel).or_else(|| {
        let (z2, z1) = (
            physical(rec, cmp, Channel::BodyPos)?,
            physical(rec, cmp, Channel::WheelPos)?,
        );
        Some(z2.iter().zip(&z1).map(|(a, b)| a - b).collect())
    })
}

/// The share of the measured body_accel variance not coherent with the road (noise, road
/// measurement noise and nonlinear distortion), the floor the NRMSE^2 cannot go below.
pub fn noise_floor_fraction(measured: &Frf) -> f64 {
    let total: f64 = measured.gyy.iter().sum();
    if total <= 0.0 {
        return 0.0;
    }
    measured.noise_floor.iter().sum::<f64>() / total
}

/// Share of the measured body_accel variance in the residual spectrum's excess over the noise
/// floor: the sum over the bins where the residual PSD exceeds twice the floor (3 dB, beyond the
/// estimates' scatter) of `G_rr - floor`, over the sum of `G_yy`.
pub fn excess_over_floor(measured: &Frf, residual_psd: &[f64]) -> f64 {
    let total: f64 = measured.gyy.iter().sum();
    if total <= 0.0 {
        return 0.0;
    }
    residual_psd
        .iter()
        .zip(&measured.noise_floor)
        .filter(|(r, f)| **r > 2.0 * **f)
        .map(|(r, f)| r - f)
        .sum::<f64>()
        .max(0.0)
        / total
}

/// Smallest excess of the residual over the noise floor (share of the measured variance) that
/// counts as an unexplained mismatch.
pub const MIN_EXCESS: f64 = 0.01;

/// A significant structured mismatch remains: the body_accel residual spectrum exceeds the noise
/// floor (the part of the measured output not coherent with the measured road: sensor and road
/// measurement noise, and distortion) by more than [`MIN_EXCESS`] of the measured variance, and
/// the mismatch is located somewhere (a frequency band or a state region). Returns the flag, the
/// floor's share and the excess share.
pub fn unexplained(data: &Data, cmp: &Comparison, mismatch: &Mismatch) -> (bool, f64, f64) {
    let (rec, split) = (data.rec, &data.split);
    let Some((measured, _)) = frfs(rec, cmp, split) else {
        return (false, 0.0, 0.0);
    };
    let floor = noise_floor_fraction(&measured);
    let r = cmp.residual(rec, cmp.body);
    let excess = super::compare::psd(&r[located_range(rec, cmp, split)], rec.rate_hz)
        .map(|(_, g)| excess_over_floor(&measured, &g))
        .unwrap_or(0.0);
    let structured = !mismatch.frequency_bands_hz.is_empty() || !mismatch.state_regions.is_empty();
    (excess > MIN_EXCESS && structured, floor, excess)
}

/// The noise level of a channel over `range`, estimated from the recording itself: the rms of the
/// part of the model's residual `residual` that is not linearly coherent with the recorded
/// inputs (the road, and the actuator command when recorded), `sum Grr (1 - gamma^2) df` with the
/// multiple coherence, corrected for the estimate's bias `(n_d - q) / n_d` (n_d averages, q
/// inputs). The residual rather than the channel: the car's own response, coherent with the road
/// but hard to estimate without leakage bias, is then already removed. Sensor and
/// road-measurement noise count; so does any output the inputs cannot explain linearly.
pub fn noise_level(
    rec: &Recording,
    residual: &[f64],
    range: std::ops::Range<usize>,
) -> Option<f64> {
    let n = range.len();
    let settings = welch_settings(n, rec.rate_hz);
    let mut welch = Welch::new(settings, rec.rate_hz).ok()?;
    let y = &residual[range.clone()];
    let q = &rec.road_height[range.clone()];
    let sq = welch.cross(q, y).ok()?;
    let df = if sq.frequency_hz.len() > 1 {
        sq.frequency_hz[1] - sq.frequency_hz[0]
    } else {
        return None;
    };
    let nd = sq.averages as f64;
    let mut incoherent = 0.0;
    if rec.has_actuator {
        let u = &rec.actuator_force[range.clone()];
        let su = welch.cross(u, y).ok()?;
        let squ = welch.cross(q, u).ok()?;
        for k in 1..sq.gyy.len() {
            // Inputs x = (q, u): G = [[Gqq, Gqu], [Guq, Guu]], g = (Gqy, Guy).
            let (gqq, guu) = (sq.gxx[k], su.gxx[k]);
            let gqu = squ.gxy[k];
            let (gqy, guy) = (sq.gxy[k], su.gxy[k]);
            let det = gqq * guu - gqu.norm_sqr();
            let gyy = sq.gyy[k];
            let explained = if det > 1e-12 * gqq * guu && gyy > 0.0 {
                // g^H G^-1 g with G^-1 = [[Guu, -Gqu], [-Guq, Gqq]] / det
                let a = gqy.conj() * (gqy * guu - gqu * guy);
                let b = guy.conj() * (guy * gqq - gqu.conj() * gqy);
                ((a + b).re / det).clamp(0.0, gyy)
            } else if gqq > 0.0 {
                (gqy.norm_sqr() / gqq).min(gyy)
            } else {
                0.0
            };
            incoherent += (gyy - explained) * df;
        }
        incoherent *= nd / (nd - 2.0).max(1.0);
    } else {
        for k in 1..sq.gyy.len() {
            let explained = if sq.gxx[k] > 0.0 {
                (sq.gxy[k].norm_sqr() / sq.gxx[k]).min(sq.gyy[k])
            } else {
                0.0
            };
            incoherent += (sq.gyy[k] - explained) * df;
        }
        incoherent *= nd / (nd - 1.0).max(1.0);
    }
    (incoherent.is_finite() && incoherent > 0.0).then(|| incoherent.sqrt())
}

/// Per channel, the rms of the model's validation residual over the validation data's own noise
/// level ([`noise_level`]).
pub fn residual_over_noise(data: &Data, cmp: &Comparison) -> Vec<(Channel, f64)> {
    let rec = data.validation_rec();
    let range = data.split.validation();
    let val = cmp.validation();
    // The noise is a property of the sensors: estimated over the whole validation recording
    // after its warm-up (for a validation segment, the whole recording after the fit's warm-up).
    let noise_range = if data.split.separate() {
        data.split.validation_start..rec.len()
    } else {
        data.split.fit_start..rec.len()
    };
    (0..rec.channels.len())
        .map(|i| {
            let r = val.residual(rec, i);
            let end = range.end.min(r.len());
            let level = rms(&r[range.start.min(end)..end]);
            let noise_end = noise_range.end.min(r.len());
            let noise = noise_level(rec, &r, noise_range.start..noise_end).unwrap_or(f64::NAN);
            (rec.channels[i].0, level / noise)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const TAU: f64 = 2.0 * std::f64::consts::PI;

    /// An FRF on 0.1 Hz bins up to 40 Hz with coherence 0.9 and relative error 0.02 everywhere;
    /// `h(f)` gives H1.
    fn frf(h: impl Fn(f64) -> Complex64) -> Frf {
        let frequency_hz: Vec<f64> = (0..=400).map(|k| 0.1 * k as f64).collect();
        let h1: Vec<Complex64> = frequency_hz.iter().map(|&f| h(f)).collect();
        let n = h1.len();
        Frf {
            magnitude: h1.iter().map(|h| h.norm()).collect(),
            frequency_hz,
            h1,
            coherence: vec![0.9; n],
            error: vec![0.02; n],
            gyy: vec![1.0; n],
            noise_floor: vec![0.1; n],
            averages: 40,
        }
    }

    /// A body-like FRF: a resonance at 1.2 Hz.
    fn model(f: f64) -> Complex64 {
        let s = Complex64::new(0.0, f / 1.2);
        Complex64::new(1.0, 0.0) / (Complex64::new(1.0, 0.0) + 0.6 * s + s * s)
    }

    fn delayed(f: f64, delay_s: f64) -> Complex64 {
        Complex64::from_polar(1.0, -TAU * f * delay_s)
    }

    #[test]
    fn time_windows_end_on_non_finite_residuals() {
        // Two overflowing samples (1.8e308 squared): the windows stay bounded and name them.
        let rate = 100.0;
        let time: Vec<f64> = (0..6000).map(|k| k as f64 / rate).collect();
        let mut r: Vec<f64> = time.iter().map(|t| (7.0 * t).sin()).collect();
        r[3000] = f64::MAX;
        r[3001] = f64::INFINITY;
        r[3002] = f64::NAN;
        let w = time_windows(&time, &r, rate);
        assert_eq!(w.len(), 1, "{w:?}");
        assert!(w[0][0] <= 30.0 && w[0][1] >= 30.0, "{w:?}");
    }

    #[test]
    fn a_pure_channel_delay_is_recovered_and_flags_no_band() {
        let simulated = frf(model);
        let measured = frf(|f| model(f) * delayed(f, 0.004));
        let delay = delay_nuisance(&measured, &simulated, 30.0);
        assert!((delay - 0.004).abs() < 1e-12, "{delay}");
        assert!(frequency_bands(&measured, &simulated, 30.0, delay).is_empty());
        // Not removed, the same delay's phase is a mismatch where 2 pi f tau exceeds the limit.
        let bands = frequency_bands(&measured, &simulated, 30.0, 0.0);
        let limit = FRF_SIGMAS * 0.02 * 2f64.sqrt() + FRF_PHASE_TOLERANCE;
        let onset = limit / (TAU * 0.004);
        assert_eq!(bands.len(), 1, "{bands:?}");
        assert!(
            (bands[0][0] - onset).abs() < 0.1 && bands[0][1] > 29.9,
            "{bands:?} {onset}"
        );
    }

    #[test]
    fn magnitude_and_phase_mismatches_are_located_in_their_bands() {
        let simulated = frf(model);
        // 50 % more gain between 4 and 6 Hz; 0.5 rad of phase (same magnitude) from 10 to 12 Hz.
        let measured = frf(|f| {
            let mut h = model(f) * delayed(f, 0.002);
            if (4.0..=6.0).contains(&f) {
                h *= 1.5;
            }
            if (10.0..=12.0).contains(&f) {
                h *= Complex64::from_polar(1.0, 0.5);
            }
            h
        });
        let delay = delay_nuisance(&measured, &simulated, 30.0);
        assert!((delay - 0.002).abs() < 1e-12, "{delay}");
        let bands = frequency_bands(&measured, &simulated, 30.0, delay);
        assert_eq!(bands.len(), 2, "{bands:?}");
        for (band, (lo, hi)) in bands.iter().zip([(4.0, 6.0), (10.0, 12.0)]) {
            assert!(
                (band[0] - lo).abs() < 0.11 && (band[1] - hi).abs() < 0.11,
                "{bands:?}"
            );
        }
        // Bins below the coherence limit are never compared.
        let mut incoherent = measured.clone();
        incoherent.coherence = vec![0.1; incoherent.coherence.len()];
        assert!(frequency_bands(&incoherent, &simulated, 30.0, delay).is_empty());
    }
}

#[cfg(test)]
mod noise_tests {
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
            time,
            rate_hz: rate,
        };
        let level = noise_level(&rec, &residual, 200..n).unwrap();
        assert!((level - 0.05).abs() < 0.005, "{level}");
        // The residual's rms is well above it (the gain error is structure, not noise).
        let r = rms(&residual[200..]);
        assert!(r > 1.4 * level, "{r} {level}");
    }
}
