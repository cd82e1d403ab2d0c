//! The search for physics from one calibration: the candidates ranked by the residual forces
//! ([`super::rank`]), confirmed greedily on the fit data ([`super::confirm`]), what the named
//! effects leave given to the generic correction ([`super::correct`]), and everything refitted
//! together on the whole fit data. The diagnosis runs it from each hypothesis of the manual it
//! weighs ([`super::hypotheses`]).

use super::calibrate::{self, Calibration, Estimate};
use super::compare::{Comparison, Data};
use super::confirm::{self, Finding, Outcome, State};
use super::correct;
use super::error::DiagnosisError;
use super::fit::{FitResult, Spec};
use super::library::{library, Context, Effect};
use super::locate::context;
use super::rank::{self, Ranked};
use super::recording::Recording;
use super::split::Part;
use crate::model::Params;

/// What a search from one calibration found.
pub struct Searched {
    /// The calibration it started from, and its model through the calibrated sensors.
    pub calibration: Calibration,
    pub calibrated: Comparison,
    /// Candidates by evidence.
    pub ranking: Vec<Ranked>,
    pub outcome: Outcome,
    /// Whether the generic correction was kept (the named effects left a structured mismatch).
    pub corrected: bool,
    /// The final model: calibration and findings refitted together on the whole fit data.
    pub improved: Comparison,
    /// Its estimates with their standard errors, and the fit they come from.
    pub estimates: Vec<Estimate>,
    pub fit: FitResult,
    /// Its free variables.
    pub specs: Vec<Spec>,
}

fn model_error(rec: &Recording) -> impl Fn(crate::model::ModelError) -> DiagnosisError + '_ {
    move |e| {
        DiagnosisError::Model(format!(
            "{}: the model cannot be simulated with the recorded road: {e}",
            rec.file
        ))
    }
}

/// `calibration` (its model `calibrated`) as a final model with no search for physics.
pub fn unsearched(calibration: Calibration, calibrated: Comparison) -> Searched {
    Searched {
        ranking: vec![],
        outcome: Outcome {
            findings: vec![],
            trials: vec![],
            last: State {
                params: calibration.params.clone(),
                sensors: calibration.sensors.clone(),
                specs: calibration.specs.clone(),
                fixed: vec![],
                comparison: calibrated.clone(),
            },
            restart: None,
        },
        corrected: false,
        improved: calibrated.clone(),
        estimates: calibration.estimates.clone(),
        fit: calibration.fit.clone(),
        specs: calibration.specs.clone(),
        calibration,
        calibrated,
    }
}

/// Searches for physics from `calibration` (its model `calibrated`) and refits the final model.
pub fn search(
    data: &Data,
    calibration: Calibration,
    calibrated: Comparison,
) -> Result<Searched, DiagnosisError> {
    let rec = data.rec;
    let lib = library();
    // The greedy search starts from the calibration refitted on the estimation blocks only.
    let failed = || {
        DiagnosisError::Model(format!(
            "{}: refitting the calibration failed (the model cannot be simulated)",
            rec.file
        ))
    };
    let (p, s, r) = calibrate::run(
        data,
        Part::Estimation,
        &calibration.params,
        &calibration.sensors,
        vec![],
        calibration.specs.clone(),
        confirm::REFIT_ITERATIONS,
    )
    .ok_or_else(failed)?;
    let mut start =
        State::of_refit(data, p, s, &calibration.specs, &r.x, vec![]).map_err(model_error(rec))?;
    // Ranked on the calibrated model's residual forces; from a better calibration the search
    // found on its way (confirm::Outcome::restart), ranked and searched again.
    let mut ranked_on = calibrated.clone();
    let mut earlier: Vec<confirm::Trial> = Vec::new();
    let mut restarts = 0;
    let (mut outcome, ranked) = loop {
        let ctx = context(rec, &ranked_on, &data.split);
        let ranked = rank::rank(&ctx, &lib);
        let may_restart = restarts < confirm::MAX_RESTARTS;
        let outcome = confirm::confirm(data, &lib, &ranked, start, may_restart);
        match outcome.restart {
            Some(better) => {
                restarts += 1;
                earlier.extend(outcome.trials);
                ranked_on = better.comparison.clone();
                start = better;
            }
            None => break (outcome, ranked),
        }
    };
    let recalibrated = restarts > 0;
    if recalibrated {
        // The rounds before a restart, numbered before the search's own.
        let offset = earlier.iter().map(|t| t.round).max().unwrap_or(0);
        for t in &mut outcome.trials {
            t.round += offset;
        }
        earlier.append(&mut outcome.trials);
        outcome.trials = earlier;
    }
    let ctx = context(rec, &ranked_on, &data.split);
    let corrected = corrected(data, &lib, &mut outcome);
    // The final model: everything refitted together on the whole fit data (the calibration as
    // it was when nothing was found from it).
    let (improved, estimates, fit, specs) = if outcome.findings.is_empty() && !recalibrated {
        (
            calibrated.clone(),
            calibration.estimates.clone(),
            calibration.fit.clone(),
            calibration.specs.clone(),
        )
    } else {
        let last = &outcome.last;
        let (p, s, r) = last.final_fit(data).ok_or_else(failed)?;
        let estimates = Estimate::all(rec, &last.specs, &r);
        let specs = calibrate::restarted(&last.specs, &r.x);
        (
            Comparison::new(&p, &s, data).map_err(model_error(rec))?,
            estimates,
            r,
            specs,
        )
    };
    outcome.findings = final_findings(&outcome, &improved.params, &ctx, &lib);
    Ok(Searched {
        calibration,
        calibrated,
        ranking: ranked,
        outcome,
        corrected,
        improved,
        estimates,
        fit,
        specs,
    })
}

/// What the named findings of `outcome` leave, if structured, gets the generic correction; each
/// named finding is then held against it ([`confirm::against_correction`]), those it stands in
/// for are dropped and the correction fitted again on top of the rest. Returns whether a
/// correction was kept (then it is the last finding and `outcome.last` has it).
fn corrected(data: &Data, lib: &[Box<dyn Effect>], outcome: &mut Outcome) -> bool {
    let correct_at = |state: &State, round: usize| {
        let c = context(data.rec, &state.comparison, &data.split);
        correct::correct(data, &c, state, round)
    };
    let round = outcome.trials.iter().map(|t| t.round).max().unwrap_or(0) + 1;
    let Some((trial, kept)) = correct_at(&outcome.last, round) else {
        return false;
    };
    outcome.trials.push(trial);
    let Some(mut kept) = kept else {
        return false;
    };
    if !outcome.findings.is_empty() {
        let unnamed = |state: &State, round: usize| {
            correct_at(state, round).map(|(t, k)| (t, k.map(|k| k.state)))
        };
        let (dropped, trials) =
            confirm::against_correction(data, lib, outcome, &unnamed, round + 1);
        outcome.trials.extend(trials);
        let rest = (!dropped.is_empty())
            .then(|| confirm::without_all(data, lib, &outcome.findings, &dropped, &outcome.last))
            .flatten();
        // The correction fitted again on top of what is left; if it no longer passes there,
        // the findings stay as they were, with the first correction.
        if let Some(rest) = rest {
            if let Some((trial, Some(again))) = correct_at(&rest, round + 2) {
                outcome.trials.push(trial);
                kept = again;
                outcome.last = rest;
                let mut i = 0;
                outcome.findings.retain(|_| {
                    i += 1;
                    !dropped.contains(&(i - 1))
                });
            }
        }
    }
    let (validation_gain, validation_gain_model) =
        confirm::validation_gains(data, &outcome.last.comparison, &kept.state.comparison);
    outcome.findings.push(Finding {
        effect: correct::NAME,
        index: usize::MAX,
        parameters: kept.parameters,
        evidence: kept.evidence,
        validation_gain,
        validation_gain_model,
    });
    outcome.last = kept.state;
    true
}

fn parameter_value(p: &Params, name: &str) -> Option<f64> {
    match crate::variables::by_name(name)?.slot {
        crate::variables::Slot::Param(param) => Some(param.get(p)),
        _ => None,
    }
}

/// The findings' parameters and evidence with the final model's values.
pub fn final_findings(
    outcome: &Outcome,
    improved: &Params,
    ctx: &Context,
    lib: &[Box<dyn Effect>],
) -> Vec<Finding> {
    outcome
        .findings
        .iter()
        .map(|f| {
            let parameters: Vec<(&'static str, f64)> = f
                .parameters
                .iter()
                .map(|(n, v)| (*n, parameter_value(improved, n).unwrap_or(*v)))
                .collect();
            if f.effect == correct::NAME {
                return Finding {
                    parameters,
                    ..f.clone()
                };
            }
            Finding {
                evidence: lib[f.index].evidence(&parameters, ctx),
                parameters,
                ..f.clone()
            }
        })
        .collect()
}
