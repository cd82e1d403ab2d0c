//! `qcar diagnose` (`../shared/spec/diagnosis.md`): where a quarter-car simulation and a recording
//! disagree, which physics the model leaves out, and a better model.
//!
//! The pipeline, one module per step:
//! - [`recording`]: read and validate the recording; [`split`]: fit data (with its inner
//!   estimation and selection blocks) and validation data that decide nothing;
//! - [`compare`]: simulate a parameter set with the recorded road and see it through the
//!   sensors (gain, delay, offset per channel); NRMSE, residuals, spectra, FRFs;
//! - [`fit`]: bounded Levenberg-Marquardt with standard errors and collinearity analysis;
//! - [`calibrate`]: wear, signed payload, actuator gain and lag, `--calibrate` parameters and
//!   the sensors, estimated before anything is called missing physics;
//! - [`locate`]: frequency bands, state regions and time windows of the remaining mismatch, the
//!   recording's own noise level;
//! - [`library`]: the open library of candidate effects (signature, regressors, parameters);
//! - [`rank`]: sparse regression of the residual forces on the candidates' terms;
//! - [`confirm`]: refits with each candidate switched on, judged on the selection blocks;
//! - [`report`]: diagnosis.json, report.md with plots, improved.json; [`cli`]: the command.

pub mod calibrate;
pub mod cli;
pub mod compare;
pub mod confirm;
pub mod correct;
pub mod fit;
pub mod library;
pub mod locate;
pub mod noise;
pub mod plot;
pub mod rank;
pub mod recording;
pub mod report;
pub mod signal;
pub mod split;
#[cfg(test)]
pub mod synthetic;

/// Why a diagnosis failed. One line each; input errors name the file, the line and the column.
#[derive(Debug, thiserror::Error)]
pub enum DiagnosisError {
    /// A bad recording, baseline or option.
    #[error("{0}")]
    Input(String),
    /// The baseline cannot be simulated with the recorded road.
    #[error("{0}")]
    Model(String),
    /// Rendering or writing the outputs failed.
    #[error("{0}")]
    Output(String),
}

use crate::model::Params;

use calibrate::{Calibration, Estimate};
use compare::{Comparison, Data, Sensors};
use confirm::{Finding, Outcome, State};
use library::{library, Context};
use locate::Mismatch;
use rank::Ranked;
use recording::{Channel, Recording};
use split::{Part, Split};

/// What the engineer asks for besides the recording and the baseline.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Share of the recording at its end that validates (without a second recording).
    pub validation_fraction: f64,
    /// Baseline parameters to calibrate besides the wear, payload, actuator and sensors.
    pub calibrate: Vec<String>,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            validation_fraction: 0.3,
            calibrate: vec![],
        }
    }
}

/// Everything the report needs.
pub struct Diagnosis {
    pub split: Split,
    /// The baseline exactly as given (perfect sensors, offsets removed).
    pub baseline: Comparison,
    /// Wear and calibration, no findings: the `degradation` stage.
    pub calibrated: Comparison,
    pub calibration: Calibration,
    /// Candidates by evidence, with their library names.
    pub ranking: Vec<(&'static str, Ranked)>,
    pub outcome: Outcome,
    /// The final model: calibration and findings refitted together on the whole fit data.
    pub improved: Comparison,
    /// The final model's estimates with their standard errors.
    pub improved_estimates: Vec<Estimate>,
    /// Where the calibrated model disagrees with the recording.
    pub mismatch: Mismatch,
    /// Where the final model still disagrees.
    pub remaining: Mismatch,
    pub unexplained: bool,
    /// The validation recording's noise levels and the final model's residual over them.
    pub noise: noise::NoiseLevels,
    /// Accelerations the analysis derived from position channels: (acceleration, from).
    pub derived: Vec<(Channel, Channel)>,
}

impl Diagnosis {
    pub fn findings(&self) -> &[Finding] {
        &self.outcome.findings
    }
}

/// The restoring-force context of a model over the fit segment.
pub fn context<'a>(rec: &Recording, cmp: &'a Comparison, split: &Split) -> Context<'a> {
    let (susp, tire) = locate::residual_forces(rec, cmp, split.fit());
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

/// The channels of the validation recording must be those of the fit recording.
fn check_other(rec: &Recording, other: &Recording) -> Result<(), DiagnosisError> {
    if rec.names() != other.names() {
        return Err(DiagnosisError::Input(format!(
            "{}: --validate-with needs the channels of {} ({}), this file has {}",
            other.file,
            rec.file,
            rec.names().join(", "),
            other.names().join(", ")
        )));
    }
    if rec.has_actuator != other.has_actuator {
        return Err(DiagnosisError::Input(format!(
            "{}: --validate-with: {} an actuator_force and {} not",
            other.file,
            if rec.has_actuator {
                rec.file.as_str()
            } else {
                other.file.as_str()
            },
            if rec.has_actuator {
                other.file.as_str()
            } else {
                rec.file.as_str()
            },
        )));
    }
    Ok(())
}

fn parameter_value(p: &Params, name: &str) -> Option<f64> {
    match crate::variables::by_name(name)?.slot {
        crate::variables::Slot::Param(param) => Some(param.get(p)),
        _ => None,
    }
}

/// The findings' parameters and evidence with the final model's values.
fn final_findings(outcome: &Outcome, improved: &Params, ctx: &Context) -> Vec<Finding> {
    let lib = library();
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

/// Runs the whole diagnosis of `rec` (validated on `other` if given) against `baseline`.
pub fn diagnose(
    rec: &Recording,
    other: Option<&Recording>,
    baseline: &Params,
    options: &Options,
) -> Result<Diagnosis, DiagnosisError> {
    let split = match other {
        Some(o) => {
            check_other(rec, o)?;
            Split::with_other(rec, o)
        }
        None => Split::new(rec, options.validation_fraction)?,
    };
    let data = Data { rec, other, split };
    let model_error = |e: crate::model::ModelError| {
        DiagnosisError::Model(format!(
            "{}: the model cannot be simulated with the recorded road: {e}",
            rec.file
        ))
    };
    let n = rec.channels.len();
    let base = Comparison::new(baseline, &Sensors::identity(n), &data).map_err(model_error)?;
    let calibration = calibrate::calibrate(&data, Part::Fit, baseline, &options.calibrate)?;
    let calibrated =
        Comparison::new(&calibration.params, &calibration.sensors, &data).map_err(model_error)?;
    let lib = library();
    let ctx = context(rec, &calibrated, &data.split);
    let ranked = rank::rank(&ctx, &lib);
    let mismatch = locate::locate(&data, &calibrated);
    // The greedy search starts from the calibration refitted on the estimation blocks only.
    let failed = || {
        DiagnosisError::Model(format!(
            "{}: refitting the calibration failed (the model cannot be simulated)",
            rec.file
        ))
    };
    let (p, s, r) = calibrate::run(
        &data,
        Part::Estimation,
        &calibration.params,
        &calibration.sensors,
        vec![],
        calibration.specs.clone(),
        confirm::REFIT_ITERATIONS,
    )
    .ok_or_else(failed)?;
    let start = State {
        comparison: Comparison::new(&p, &s, &data).map_err(model_error)?,
        specs: calibrate::restarted(&calibration.specs, &r.x),
        params: p,
        sensors: s,
        fixed: vec![],
    };
    let unnamed = |state: &State, round: usize| {
        let c = context(rec, &state.comparison, &data.split);
        correct::correct(&data, &c, state, round)
    };
    let mut outcome = confirm::confirm(&data, &lib, &ranked, &ctx, start, &unnamed);
    // What the named effects leave, if structured, gets the generic correction (already fitted
    // from there if it ended the search as a rival).
    let kept = match outcome.correction_at_last.take() {
        Some(kept) => kept,
        None => {
            let round = outcome.trials.iter().map(|t| t.round).max().unwrap_or(0) + 1;
            unnamed(&outcome.last, round).and_then(|(trial, kept)| {
                outcome.trials.push(trial);
                kept
            })
        }
    };
    let corrected = kept.is_some();
    if let Some(kept) = kept {
        let gain = 1.0 - kept.validation_nrmse / outcome.last.comparison.body_validation_nrmse();
        outcome.findings.push(Finding {
            effect: correct::NAME,
            index: usize::MAX,
            parameters: kept.parameters,
            evidence: kept.evidence,
            validation_gain: gain,
        });
        outcome.findings.extend(kept.on_top);
        outcome.last = kept.state;
    }
    // The final model: everything refitted together on the whole fit data.
    let (improved, improved_estimates) = if outcome.findings.is_empty() {
        (calibrated.clone(), calibration.estimates.clone())
    } else {
        let last = &outcome.last;
        let (p, s, r) = calibrate::run(
            &data,
            Part::Fit,
            &last.params,
            &last.sensors,
            last.fixed.clone(),
            last.specs.clone(),
            calibrate::ITERATIONS,
        )
        .ok_or_else(failed)?;
        let estimates = last
            .specs
            .iter()
            .enumerate()
            .map(|(j, spec)| Estimate {
                name: spec.name(rec),
                value: r.x[j],
                sd: r.sd[j],
                at_bound: r.at_bound[j],
                lower: spec.lower,
                upper: spec.upper,
            })
            .collect();
        (
            Comparison::new(&p, &s, &data).map_err(model_error)?,
            estimates,
        )
    };
    outcome.findings = final_findings(&outcome, &improved.params, &ctx);
    let remaining = locate::locate(&data, &improved);
    let noise = noise::noise_levels(&data, &improved);
    // Unexplained: the named effects leave a structured mismatch (the generic correction was
    // needed), or the final model's validation residual still exceeds the noise.
    let unexplained = corrected || locate::unexplained(&noise);
    let mismatch = locate::reported(&mismatch, &remaining, &noise.excess_bands_hz, unexplained);
    let ranking = ranked
        .into_iter()
        .map(|r| (lib[r.effect].name(), r))
        .collect();
    let derived = [Channel::BodyAccel, Channel::WheelAccel]
        .into_iter()
        .filter_map(|c| match rec.acceleration(c) {
            Some(recording::AccelSource::Derived(i)) => Some((c, rec.channels[i].0)),
            _ => None,
        })
        .collect();
    Ok(Diagnosis {
        split: data.split,
        baseline: base,
        calibrated,
        calibration,
        ranking,
        outcome,
        improved,
        improved_estimates,
        mismatch,
        remaining,
        unexplained,
        noise,
        derived,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnosis::synthetic::Setup;

    fn baseline() -> Params {
        Params::plausible()
    }

    fn summary(d: &Diagnosis) -> String {
        let mut s = cli::summary(d, std::path::Path::new("-"), 0.0);
        for e in &d.improved_estimates {
            s.push_str(&format!("{e:?}\n"));
        }
        for t in &d.outcome.trials {
            s.push_str(&format!("{t:?}\n"));
        }
        for (n, r) in &d.ranking {
            s.push_str(&format!(
                "{n}: coef {} t {} score {} kept {}\n",
                r.coefficient, r.t_stat, r.score, r.kept
            ));
        }
        s
    }

    /// A car measured by imperfect sensors: gains, delays, offsets.
    fn imperfect(truth: Params, seed: u64) -> Recording {
        let mut setup = Setup::car(truth, 30.0, 100.0, 0.03, seed);
        setup.channels = vec![
            (Channel::BodyAccel, 1.05, 0.003, 0.05),
            (Channel::WheelAccel, 0.96, 0.001, -0.1),
            (Channel::SuspTravel, 1.02, 0.0, 0.001),
        ];
        setup.record()
    }

    #[test]
    fn strut_friction_is_found_behind_calibrated_sensors_and_a_heavier_body() {
        let truth = Params {
            friction_force: 60.0,
            k2: 0.9,
            payload_mass: 30.0,
            ..Params::plausible()
        };
        let rec = imperfect(truth, 5);
        let d = diagnose(&rec, None, &baseline(), &Options::default()).unwrap();
        let s = summary(&d);
        let f = d.findings();
        assert!(f.len() == 1 && f[0].effect == "strut_friction", "{s}");
        let force = f[0].parameters[0].1;
        assert!((force - 60.0).abs() < 12.0, "{s}");
        assert!((d.improved.params.payload_mass - 30.0).abs() < 6.0, "{s}");
        assert!((d.improved.sensors.gain[0] - 1.05).abs() < 0.02, "{s}");
        assert!(
            d.improved.body_validation_nrmse() <= 0.6 * d.calibrated.body_validation_nrmse(),
            "{s}"
        );
        // improved.json parses as a parameter file and reproduces the improved fit.
        let text = report::improved_json(&d);
        let p = crate::paramfile::parse(&text, "improved.json").unwrap();
        assert_eq!(p, d.improved.params);
        let data = Data {
            rec: &rec,
            other: None,
            split: d.split.clone(),
        };
        let again = Comparison::new(&p, &d.improved.sensors, &data).unwrap();
        for (a, b) in again
            .validation_nrmse
            .iter()
            .zip(&d.improved.validation_nrmse)
        {
            assert!((a.1 - b.1).abs() < 1e-12, "{a:?} {b:?}");
        }
        // diagnosis.json has the contract's keys, in order.
        let j = report::diagnosis_json(&rec, &d);
        let keys: Vec<&str> = j.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(
            keys,
            [
                "recording",
                "split",
                "baseline",
                "degradation",
                "calibration",
                "mismatch",
                "findings",
                "improved",
                "unexplained"
            ]
        );
        let f0 = &j["findings"][0];
        assert_eq!(f0["effect"], "strut_friction");
        assert!(f0["parameters"]["friction.force"].is_f64());
        let payload = &j["calibration"]["parameters"]["payload.mass"];
        assert!(payload["sd"].as_f64().unwrap() > 0.0, "{payload}");
        assert_eq!(payload["at_bound"], false);
        assert!(j["improved"]["residual_over_noise"]["body_accel"].is_f64());
        assert!(j["improved"]["degradation"]["k2"].is_f64());
    }

    #[test]
    fn a_lighter_worn_car_behind_imperfect_sensors_yields_no_finding() {
        let truth = Params {
            k1: 0.97,
            k2: 0.85,
            k3: 0.9,
            payload_mass: -40.0,
            ..Params::plausible()
        };
        let rec = imperfect(truth, 9);
        let d = diagnose(&rec, None, &baseline(), &Options::default()).unwrap();
        let s = summary(&d);
        assert!(d.findings().is_empty(), "{s}");
        assert!(!d.unexplained, "{s}");
        assert!((d.improved.params.payload_mass + 40.0).abs() < 6.0, "{s}");
        assert!((d.improved.params.k2 - 0.85).abs() < 0.03, "{s}");
        assert!((d.improved.sensors.delay_s[0] - 0.003).abs() < 0.001, "{s}");
        // The noise level is the recording's own: the final residual is of its order.
        for (c, r) in &d.noise.residual_over_noise {
            assert!((0.7..1.6).contains(r), "{}: {r} {s}", c.name());
        }
    }

    #[test]
    fn a_compliant_top_mount_is_named_with_its_stiffness() {
        let truth = Params {
            top_mount_stiffness: 2.5e5,
            ..Params::plausible()
        };
        let rec = Setup::car(truth, 30.0, 200.0, 0.02, 11).record();
        let d = diagnose(&rec, None, &baseline(), &Options::default()).unwrap();
        let s = summary(&d);
        let f = d.findings();
        assert!(f.len() == 1 && f[0].effect == "top_mount", "{s}");
        let km = f[0].parameters[0].1;
        assert!((km - 2.5e5).abs() < 0.2 * 2.5e5, "{s}");
        assert!(!d.unexplained, "{s}");
    }

    #[test]
    fn a_damper_whose_valves_differ_from_the_baseline_is_not_called_friction() {
        // Compression softer, rebound firmer and more digressive than the baseline's damper: a
        // damper curve the wear factor k2 cannot scale into; friction would take up part of it.
        let truth = Params {
            x2: 1000.0,
            x3: 3800.0,
            x4: -500.0,
            ..Params::plausible()
        };
        let mut setup = Setup::car(truth, 30.0, 200.0, 0.02, 13);
        setup.road_rms = 0.012;
        let rec = setup.record();
        let d = diagnose(&rec, None, &baseline(), &Options::default()).unwrap();
        let s = summary(&d);
        assert!(
            d.findings()
                .iter()
                .all(|f| f.effect != "strut_friction" || f.validation_gain <= 0.1),
            "{s}"
        );
    }

    #[test]
    fn a_spring_law_outside_the_library_is_unexplained_and_corrected() {
        // A strongly progressive spring (cubic term 500 times the baseline's): no named effect,
        // and the wear factor scales c1 and c2 together, so it cannot absorb it.
        let truth = Params {
            c2: 5.0e6,
            ..Params::plausible()
        };
        let mut setup = Setup::car(truth, 30.0, 200.0, 0.02, 12);
        setup.road_rms = 0.012;
        let rec = setup.record();
        let d = diagnose(&rec, None, &baseline(), &Options::default()).unwrap();
        let s = summary(&d);
        assert!(d.unexplained, "{s}");
        let names: Vec<&str> = d.findings().iter().map(|f| f.effect).collect();
        assert_eq!(names, [correct::NAME], "{s}");
        assert!(
            d.improved.body_validation_nrmse() < 0.6 * d.calibrated.body_validation_nrmse(),
            "{s}"
        );
        // It runs in the model: improved.json carries the correction's coefficients.
        assert!(!d.improved.params.correction.is_zero(), "{s}");
    }
}
