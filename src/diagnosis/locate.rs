//! Locating a mismatch: frequency bands where the measured and predicted FRFs (road -> body
//! channel) differ beyond their statistical error, state regions where the residual force
//! concentrates (restoring-force analysis), and time windows of concentrated residual. Also the
//! recording's own noise level per channel and the test for a remaining, structured mismatch
//! (`unexplained`).

use super::compare::{Comparison, Data};
use super::library::Context;
use super::recording::{Channel, Recording};
use super::spectra::{frf, Frf};
use super::split::Split;
use super::stats::{autocorrelation_time, rms};
use crate::spectral::welch::Complex64;

/// Relative FRF magnitude difference always tolerated (what a calibrated gain leaves).
pub const FRF_TOLERANCE: f64 = 0.05;
/// FRF phase difference always tolerated \[rad\] (the magnitude tolerance's counterpart, 3 degrees).
pub const FRF_PHASE_TOLERANCE: f64 = 0.05;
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
    /// Time delay of the body_accel channel relative to the road channel \[s\], a nuisance removed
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

/// The restoring-force context of a model over the fit segment.
pub fn context<'a>(rec: &Recording, cmp: &'a Comparison, split: &Split) -> Context<'a> {
    let (susp, tire) = residual_forces(rec, cmp, split.fit());
    let g = cmp.params.gravity;
    let (m1, m2) = (cmp.params.m1, cmp.params.sprung_mass());
    let tire_force_estimate = match (
        cmp.measured_accel(rec, Channel::WheelAccel),
        cmp.measured_accel(rec, Channel::BodyAccel),
    ) {
        (Some(a1), Some(a2)) => Some(
            a1.iter()
                .zip(&a2)
                .map(|(a1, a2)| m1 * (a1 + g) + m2 * (a2 + g))
                .collect(),
        ),
        _ => None,
    };
    Context {
        params: &cmp.params,
        sim: cmp.sim(),
        range: split.fit(),
        susp_residual: susp,
        tire_residual: tire,
        tire_force_estimate,
        dt: rec.dt(),
    }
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

/// The delay of the measured output behind the measured road \[s\] that best explains the phase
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
    let f_max = (0.4 * rec.rate_hz)
        .min(30.0)
        .min(rec.trusted_hz(rec.body()).unwrap_or(f64::INFINITY));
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

/// A remaining validation residual above this many times the recording's own noise level (on
/// any channel) is a significant mismatch.
pub const RESIDUAL_OVER_NOISE_LIMIT: f64 = 1.5;

/// A significant, structured mismatch remains: some channel's validation residual exceeds
/// [`RESIDUAL_OVER_NOISE_LIMIT`] times its noise level (sensor and road-measurement noise,
/// [`super::noise`]: what the noise explains is by definition unstructured, so what exceeds it is
/// structure). Where it sits is the final model's remaining mismatch and the bands where the
/// residual's spectrum exceeds the noise's ([`super::noise::NoiseLevels::excess_bands_hz`]).
pub fn unexplained(noise: &super::noise::NoiseLevels) -> bool {
    noise
        .residual_over_noise
        .iter()
        .any(|(_, r)| *r > RESIDUAL_OVER_NOISE_LIMIT)
}

/// Two band lists merged (overlapping or touching bands joined), ascending.
pub fn merge_bands(a: &[[f64; 2]], b: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut all: Vec<[f64; 2]> = a.iter().chain(b).copied().collect();
    all.sort_by(|x, y| x[0].total_cmp(&y[0]));
    let mut out: Vec<[f64; 2]> = Vec::new();
    for band in all {
        match out.last_mut() {
            Some(last) if band[0] <= last[1] + 1e-9 => last[1] = last[1].max(band[1]),
            _ => out.push(band),
        }
    }
    out
}

/// The mismatch the report and diagnosis.json give: the calibrated model's, and when a mismatch
/// remains unexplained, also where the final model's residual still sits.
pub fn reported(
    calibrated: &Mismatch,
    remaining: &Mismatch,
    excess_bands: &[[f64; 2]],
    unexplained: bool,
) -> Mismatch {
    if !unexplained {
        return calibrated.clone();
    }
    let mut m = calibrated.clone();
    m.frequency_bands_hz = merge_bands(
        &merge_bands(
            &calibrated.frequency_bands_hz,
            &remaining.frequency_bands_hz,
        ),
        excess_bands,
    );
    for r in &remaining.state_regions {
        if !m
            .state_regions
            .iter()
            .any(|x| x.signal == r.signal && x.from == r.from && x.to == r.to)
        {
            m.state_regions.push(r.clone());
        }
    }
    m.time_windows_s = merge_bands(&calibrated.time_windows_s, &remaining.time_windows_s);
    m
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
