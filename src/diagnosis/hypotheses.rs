//! Hypotheses of the manual weighed, not ordered (docs/guide/diagnose.md, "1. Calibration first").
//! When the wear-only calibration leaves the wear, the payload or an estimate at a bound or outside
//! its physical range, the manual may be off, physics may be missing that the wear stands in for
//! (friction makes a damper look stronger, a bump stop a spring stiffer), or both. Each is searched
//! and refitted on the fit data:
//!
//! - `wear`: the manual as given, the wear and the library's effects (the search from the
//!   wear-only calibration);
//! - `manual`: the base parameters calibrated within the manual's tolerances (soft priors), the
//!   vehicle's scale held; when `wear` leaves its wear out of range even with its findings, with
//!   the effects a search from that calibration finds on top (the findings of a manual as given
//!   that is off may stand in for its errors);
//! - `both`: the effects the `wear` search found, with the manual calibrated around them.
//!
//! The criterion is on the fit data: `n_eff ln J + k ln n_eff + P`, J the sum of the channels'
//! squared NRMSE, k the free variables, P the priors' penalty (the sum of their `z^2`), n_eff the
//! samples over the residual's autocorrelation time (one value for all, from the wear-only
//! calibration). A hypothesis whose final wear, payload or calibrated parameter still says the
//! baseline is off ([`calibrate::reasons_of`]) is not admissible while another is; the
//! admissible one of least criterion is kept.

use super::calibrate::{self, After, Calibration, Escalation, Estimate};
use super::compare::{Comparison, Data};
use super::confirm::{self, State};
use super::error::DiagnosisError;
use super::fit::Target;
use super::library::library;
use super::locate::context;
use super::priors::Overrides;
use super::search::{final_findings, search, unsearched, Searched};
use super::split::Part;
use crate::model::Params;

/// One hypothesis as weighed.
#[derive(Debug, Clone, PartialEq)]
pub struct Weighed {
    /// `wear`, `manual` or `both`.
    pub name: &'static str,
    pub description: &'static str,
    /// The effects of its final model.
    pub findings: Vec<&'static str>,
    /// Its fit's cost on the fit data (sum of the channels' squared NRMSE).
    pub cost: f64,
    /// Its free variables.
    pub freed: usize,
    /// Its priors' penalty (sum of `z^2`).
    pub prior_penalty: f64,
    pub criterion: f64,
    /// Why it is not admissible (its final model still says the baseline is off), if not.
    pub implausible: Option<String>,
}

/// The hypotheses weighed and the one kept.
#[derive(Debug, Clone, PartialEq)]
pub struct Weighing {
    /// What the wear-only calibration said of the baseline and what escalating calibrates.
    pub escalation: Escalation,
    pub hypotheses: Vec<Weighed>,
    /// Index of the kept one.
    pub kept: usize,
    /// The effective sample count of the criterion.
    pub effective_samples: f64,
}

impl Weighing {
    /// Whether a hypothesis with the manual calibrated was kept.
    pub fn escalation_kept(&self) -> bool {
        self.hypotheses[self.kept].name != WEAR
    }

    /// Why the escalation lost, when it did: to which findings, by how much.
    pub fn lost_to(&self) -> Option<String> {
        if self.escalation_kept() {
            return None;
        }
        let kept = &self.hypotheses[self.kept];
        let best_other = self
            .hypotheses
            .iter()
            .filter(|h| h.name != WEAR)
            .min_by(|a, b| a.criterion.total_cmp(&b.criterion))?;
        let findings = if kept.findings.is_empty() {
            "no finding".to_string()
        } else {
            kept.findings.join(", ")
        };
        Some(format!(
            "the manual as given with the wear and {findings} (criterion {:.1}) against the manual calibrated ({}: criterion {:.1}{})",
            kept.criterion,
            best_other.name,
            best_other.criterion,
            best_other
                .implausible
                .as_ref()
                .map_or(String::new(), |w| format!(", and {w}"))
        ))
    }
}

/// The hypothesis of the manual as given.
pub const WEAR: &str = "wear";

/// The parameters of `s`'s findings.
fn effect_parameters(s: &Searched) -> Vec<&'static str> {
    s.outcome
        .findings
        .iter()
        .flat_map(|f| f.parameters.iter().map(|(n, _)| *n))
        .collect()
}

/// What still says the baseline is off in `s`'s final model (its findings' own parameters aside).
fn implausible(s: &Searched) -> Option<String> {
    let effects = effect_parameters(s);
    let estimates: Vec<Estimate> = s
        .estimates
        .iter()
        .filter(|e| !effects.contains(&e.name.as_str()))
        .cloned()
        .collect();
    let reasons = calibrate::reasons_of(&estimates, s.improved.params.m2);
    (!reasons.is_empty()).then(|| reasons.join("; "))
}

fn weighed(name: &'static str, description: &'static str, s: &Searched, n_eff: f64) -> Weighed {
    let cost = s.fit.cost;
    let freed = s.specs.len();
    let prior_penalty = s.fit.prior_penalty;
    Weighed {
        name,
        description,
        findings: s.outcome.findings.iter().map(|f| f.effect).collect(),
        cost,
        freed,
        prior_penalty,
        criterion: n_eff * cost.max(f64::MIN_POSITIVE).ln()
            + freed as f64 * n_eff.max(1.0).ln()
            + prior_penalty,
        implausible: implausible(s),
    }
}

/// The `both` hypothesis: `wear`'s findings with the base parameters calibrated around them
/// (the manual's priors, the scale held), all refitted together on the fit data; `None` when
/// `wear` found nothing (then it is `manual` without findings) or the refit fails.
fn both(
    data: &Data,
    baseline: &Params,
    requested: &[String],
    sensors: &Overrides,
    wear: &Searched,
    escalation: &Escalation,
) -> Result<Option<Searched>, DiagnosisError> {
    if wear.outcome.findings.is_empty() {
        return Ok(None);
    }
    let effects = effect_parameters(wear);
    let effect_specs: Vec<_> = wear
        .specs
        .iter()
        .filter(|s| matches!(s.target, Target::Param(n) if effects.contains(&n)))
        .cloned()
        .collect();
    let start = calibrate::folded(baseline, &wear.improved.params);
    let (_, names) = calibrate::escalated_names(requested, &start);
    let Ok(mut c) = calibrate::calibrate_from(
        data,
        Part::Fit,
        &start,
        &names,
        sensors,
        Some(After {
            sensors: &wear.improved.sensors,
            baseline,
            effects: &effect_specs,
            suspect: &wear.calibration.suspect,
        }),
    ) else {
        return Ok(None);
    };
    c.escalated = Some(escalation.clone());
    // The findings checked again around the calibrated manual (a finding of a manual as given
    // that is off may stand in for its error): on the estimation blocks, as they were found.
    let lib = library();
    let mut outcome = wear.outcome.clone();
    let Some((p, s, r)) = calibrate::run(
        data,
        Part::Estimation,
        &c.params,
        &c.sensors,
        vec![],
        c.specs.clone(),
        confirm::REFIT_ITERATIONS,
    ) else {
        return Ok(None);
    };
    let Ok(state) = State::of_refit(data, p, s, &c.specs, &r.x, vec![]) else {
        return Ok(None);
    };
    let round = outcome.trials.iter().map(|t| t.round).max().unwrap_or(0) + 1;
    let found = outcome.findings.len();
    let (state, findings) = confirm::recheck(
        data,
        &lib,
        state,
        outcome.findings.clone(),
        &mut outcome.trials,
        (round, 1),
    );
    if findings.len() < found {
        // What is left refitted on the whole fit data.
        let Some((p, s, r)) = state.final_fit(data) else {
            return Ok(None);
        };
        c.estimates = Estimate::all(data.rec, &state.specs, &r);
        c.specs = calibrate::restarted(&state.specs, &r.x);
        c.params = p;
        c.sensors = s;
        c.fit = r;
    }
    outcome.findings = findings;
    let Ok(improved) = Comparison::new(&c.params, &c.sensors, data) else {
        return Ok(None);
    };
    let ctx = context(data.rec, &wear.calibrated, &data.split);
    outcome.findings = final_findings(&outcome, &c.params, &ctx, &lib);
    Ok(Some(Searched {
        estimates: c.estimates.clone(),
        fit: c.fit.clone(),
        specs: c.specs.clone(),
        calibration: c,
        calibrated: wear.calibrated.clone(),
        ranking: wear.ranking.clone(),
        outcome,
        corrected: wear.corrected,
        improved,
    }))
}

/// Weighs `wear` (the search from the wear-only calibration) against `manual` (the `escalated`
/// calibration and its model, searched when `wear` is not admissible) and `both` (module
/// documentation); returns the kept search and the weighing, or `wear` alone when there was no
/// escalation.
pub fn weigh(
    data: &Data,
    baseline: &Params,
    requested: &[String],
    sensors: &Overrides,
    wear: Searched,
    escalated: Option<(Calibration, Comparison)>,
) -> Result<(Searched, Option<Weighing>), DiagnosisError> {
    let Some((calibration, calibrated)) = escalated else {
        return Ok((wear, None));
    };
    let Some(escalation) = calibration.escalated.clone() else {
        return Ok((wear, None));
    };
    let fit = data.split.indices(Part::Fit);
    let n_eff = confirm::effective_samples(data, &wear.calibrated, &fit);
    let mut candidates = vec![(
        weighed(
            WEAR,
            "the manual as given, the wear and the library's effects",
            &wear,
            n_eff,
        ),
        wear,
    )];
    if let Some(both) = both(
        data,
        baseline,
        requested,
        sensors,
        &candidates[0].1,
        &escalation,
    )? {
        candidates.push((
            weighed(
                "both",
                "the wear's findings with the manual calibrated around them",
                &both,
                n_eff,
            ),
            both,
        ));
    }
    let (manual, description) = if candidates[0].0.implausible.is_none() {
        (
            unsearched(calibration, calibrated),
            "the manual calibrated within its tolerances, no effect",
        )
    } else {
        (
            search(data, calibration, calibrated)?,
            "the manual calibrated within its tolerances, the effects found on top",
        )
    };
    candidates.insert(1, (weighed("manual", description, &manual, n_eff), manual));
    let any_admissible = candidates.iter().any(|(w, _)| w.implausible.is_none());
    let kept = candidates
        .iter()
        .enumerate()
        .filter(|(_, (w, _))| !any_admissible || w.implausible.is_none())
        .min_by(|a, b| a.1 .0.criterion.total_cmp(&b.1 .0.criterion))
        .map_or(0, |(i, _)| i);
    let hypotheses: Vec<Weighed> = candidates.iter().map(|(w, _)| w.clone()).collect();
    let chosen = candidates.swap_remove(kept).1;
    Ok((
        chosen,
        Some(Weighing {
            escalation,
            hypotheses,
            kept,
            effective_samples: n_eff,
        }),
    ))
}
