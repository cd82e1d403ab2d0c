//! The gains of fixed sensors checked (docs/guide/diagnose.md, "1. Calibration
//! first"). An
//! encoder counts, so its gain is fixed at 1 and never a place for the model's structural
//! error; but a pulley's radius or a lever's arm can still be off by a share of a percent, and
//! then the model cannot reach the recording's noise however it is calibrated. Each gain its
//! prior fixes is freed within [`SUSPECT_GAIN`](calibrate::SUSPECT_GAIN) in one refit of the
//! whole calibration, when the calibrated model's residual on the selection blocks is more than
//! [`RESIDUAL_OVER_NOISE_LIMIT`] times the recording's noise (a mismatch that would be called
//! unexplained). The calibration is refitted without them first, from where it ended, so that
//! the comparison is of the gains alone and not of a fit that had not converged. When the refit
//! with them passes the information criterion ([`confirm::BIC_MARGIN`]), takes away at least
//! [`SUSPECT_SHARE`] of the cost above the noise and some gain reads off by more than two of its
//! standard errors, the gains stay calibrated within that range, reported as `suspect_gain`: a
//! sensor matter, not physics. Otherwise the calibration refitted without them is kept.

use super::calibrate::{self, suspect_spec, Calibration, Estimate};
use super::compare::{Comparison, Data, Sensors};
use super::confirm;
use super::fit::Spec;
use super::locate::RESIDUAL_OVER_NOISE_LIMIT;
use super::priors::GainPrior;
use super::split::Part;
use crate::model::Params;

/// The share of the selection blocks' cost above the noise that freed gains must take away to
/// be suspect: most of the mismatch is theirs, not a sliver of missing physics's.
pub const SUSPECT_SHARE: f64 = 0.5;

/// `c` with the gains of its fixed sensors calibrated within [`SUSPECT_GAIN`](calibrate::SUSPECT_GAIN) when the fit data
/// say they read off (module documentation), else `c` as it is.
pub fn with_suspect_gains(data: &Data, c: Calibration) -> Calibration {
    let fixed: Vec<usize> = c
        .priors
        .iter()
        .enumerate()
        .filter(|(i, p)| p.gain == GainPrior::Fixed && !c.suspect.contains(i))
        .map(|(i, _)| i)
        .collect();
    if fixed.is_empty() {
        return c;
    }
    let Ok(ended) = Comparison::new(&c.params, &c.sensors, data) else {
        return c;
    };
    let (ratio, _) = super::noise::selection_noise(data, &ended);
    if ratio <= RESIDUAL_OVER_NOISE_LIMIT {
        return c;
    }
    let refit = |specs: &[Spec], params: &Params, sensors: &Sensors| {
        let (p, s, r) = calibrate::run(
            data,
            Part::Fit,
            params,
            sensors,
            vec![],
            specs.to_vec(),
            calibrate::ITERATIONS,
        )?;
        let cmp = Comparison::new(&p, &s, data).ok()?;
        Some((p, s, r, cmp))
    };
    let rec = data.rec;
    let mut specs = c.specs.clone();
    specs.extend(fixed.iter().map(|&i| suspect_spec(i)));
    let Some((params, sensors, r, with)) = refit(&specs, &c.params, &c.sensors) else {
        return c;
    };
    let estimates = Estimate::all(rec, &specs, &r);
    let off = fixed.iter().any(|&i| {
        let name = format!("{}.gain", rec.channels[i].0.name());
        estimates
            .iter()
            .any(|e| e.name == name && (e.value - 1.0).abs() > 2.0 * e.sd)
    });
    // The gains freed against the calibration without them (its model and its fit's cost).
    let selection = data.split.indices(Part::Selection);
    let n_eff = confirm::effective_samples(data, &with, &data.split.indices(Part::Fit));
    let suspected = |without: &Comparison, cost: f64| {
        let (_, floor) = super::noise::selection_noise(data, without);
        let (v0, v1) = (
            without.cost_over(rec, &selection),
            with.cost_over(rec, &selection),
        );
        let delta_bic = n_eff * (r.cost / cost).ln() + fixed.len() as f64 * n_eff.ln();
        let structured = v0 - floor;
        off && delta_bic < -confirm::BIC_MARGIN
            && structured > 0.0
            && v0 - v1 >= SUSPECT_SHARE * structured
    };
    // Not even against the calibration as it ended: not against one refitted further either.
    if !suspected(&ended, c.fit.cost) {
        return c;
    }
    let Some((p0, s0, r0, without)) = refit(&c.specs, &c.params, &c.sensors) else {
        return c;
    };
    let refitted = Calibration {
        params: p0,
        sensors: s0,
        estimates: Estimate::all(rec, &c.specs, &r0),
        specs: calibrate::restarted(&c.specs, &r0.x),
        fit: r0,
        ..c
    };
    if !suspected(&without, refitted.fit.cost) {
        return refitted;
    }
    let mut suspect = refitted.suspect.clone();
    suspect.extend(&fixed);
    Calibration {
        params,
        sensors,
        estimates,
        specs: calibrate::restarted(&specs, &r.x),
        fit: r,
        suspect,
        ..refitted
    }
}

/// The suspect gain of channel `i` (named `channel`) of calibration `c` among the final
/// `estimates`, when it reads off significantly (more than two standard errors from 1):
/// (value, sd).
pub fn suspect_gain(
    c: &Calibration,
    estimates: &[Estimate],
    i: usize,
    channel: &str,
) -> Option<(f64, f64)> {
    if !c.suspect.contains(&i) {
        return None;
    }
    let name = format!("{channel}.gain");
    estimates
        .iter()
        .find(|e| e.name == name)
        .filter(|e| (e.value - 1.0).abs() > 2.0 * e.sd)
        .map(|e| (e.value, e.sd))
}
