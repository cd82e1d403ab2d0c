//! `qcar diagnose` (docs/guide/diagnose.md; its outputs: docs/reference/diagnosis-json.md): where a
//! quarter-car simulation and a recording disagree, which physics the model leaves out, and a
//! better model.
//!
//! The pipeline, one module per step:
//! - [`stats`], [`spectra`], [`signal`]: the statistics, spectral estimates and filters the stages
//!   share, at the bottom of the stack every import points down (docs/architecture.md);
//! - [`recording`]: read and validate the recording; [`split`]: fit data (with its inner
//!   estimation and selection blocks) and validation data that decide nothing;
//! - [`compare`]: simulate a parameter set with the recorded road and see it through the
//!   sensors (gain, delay, offset per channel); NRMSE, residuals, spectra, FRFs;
//! - [`fit`]: bounded Levenberg-Marquardt with soft priors, standard errors and collinearity
//!   analysis;
//! - [`calibrate`]: wear, signed payload, actuator gain and lag, `--calibrate` parameters and
//!   the sensors; escalated to the manual's base parameters (within its tolerances) when the
//!   wear-only calibration says the baseline is off; [`suspect`]: the gains of fixed sensors
//!   checked;
//! - [`locate`]: frequency bands, state regions and time windows of the remaining mismatch, the
//!   recording's own noise level;
//! - [`library`](mod@library): the open library of candidate effects (signature, regressors,
//!   parameters);
//! - [`rank`]: sparse regression of the residual forces on the candidates' terms;
//! - [`confirm`]: refits with each candidate switched on, judged on the selection blocks, every
//!   kept one checked again once the others are in; [`search`]: the whole search from one
//!   calibration;
//! - [`hypotheses`]: the manual as given, calibrated, or both, weighed on the fit data;
//! - [`report`]: diagnosis.json, report.md with plots, improved.json; [`cli`]: the command.

pub mod bandwidth;
pub mod calibrate;
pub mod cli;
pub mod compare;
pub mod confirm;
pub mod correct;
pub mod error;
pub mod fit;
pub mod hypotheses;
pub mod library;
pub mod locate;
pub mod noise;
pub mod plot;
pub mod priors;
pub mod rank;
pub mod recording;
pub mod report;
pub mod search;
pub mod signal;
pub mod spectra;
pub mod split;
pub mod stats;
pub mod suspect;
#[cfg(test)]
pub mod synthetic;

pub use error::DiagnosisError;

use crate::model::Params;

use calibrate::{Calibration, Estimate};
use compare::{Comparison, Data, Sensors};
use confirm::{Finding, Outcome};
use hypotheses::Weighing;
use library::library;
use locate::Mismatch;
use rank::Ranked;
use recording::{Channel, Recording};
use split::Split;

/// What the engineer asks for besides the recording and the baseline.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Share of the recording at its end that validates (without a second recording).
    pub validation_fraction: f64,
    /// Baseline parameters to calibrate besides the wear, payload, actuator and sensors.
    pub calibrate: Vec<String>,
    /// Per-channel overrides of the sensors' priors (`--sensor-gain`, `--sensor-delay`).
    pub sensors: priors::Overrides,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            validation_fraction: 0.3,
            calibrate: vec![],
            sensors: priors::Overrides::default(),
        }
    }
}

/// Everything the report needs.
pub struct Diagnosis {
    pub split: Split,
    /// The channels narrower than the recording's band, judged in their trusted band.
    pub band_limits: Vec<recording::BandLimit>,
    /// The recording as judged (band-limited channels low-passed to their trusted band) and the
    /// validation recording likewise: what every figure of the diagnosis compares with.
    pub recording: Recording,
    pub other: Option<Recording>,
    /// The baseline exactly as given (perfect sensors, offsets removed).
    pub baseline: Comparison,
    /// Wear and calibration, no findings: the `degradation` stage.
    pub calibrated: Comparison,
    /// The same model alone, seen by perfect sensors (what its parameter file predicts in an FMU).
    pub calibrated_alone: Comparison,
    pub calibration: Calibration,
    /// The hypotheses of the manual weighed, when the wear-only calibration said it is off.
    pub weighing: Option<Weighing>,
    /// Candidates by evidence, with their library names.
    pub ranking: Vec<(&'static str, Ranked)>,
    pub outcome: Outcome,
    /// The final model: calibration and findings refitted together on the whole fit data.
    pub improved: Comparison,
    /// The final model alone, seen by perfect sensors: what `improved.json` predicts in an FMU.
    pub improved_alone: Comparison,
    /// Its validation NRMSE with the recorded samples held over each interval, as `qcar
    /// simulate` or an FMU stepping at the recording's rate runs it ([`compare::held_validation_nrmse`]).
    pub improved_held: Option<Vec<(Channel, f64)>>,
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

/// The recordings as the diagnosis judges them, their split and their calibrations.
struct Judged {
    rec: Recording,
    other: Option<Recording>,
    split: Split,
    limits: Vec<recording::BandLimit>,
    /// The wear-only calibration and its model.
    wear: (Calibration, Comparison),
    /// The escalated one, when the wear-only one said the baseline is off.
    escalated: Option<(Calibration, Comparison)>,
    /// The sensors' priors as the calibrations had them (the engineer's overrides and the
    /// delays measured without a model).
    sensors: priors::Overrides,
}

/// The wear-only calibration of `baseline` on `data` and, when it says the baseline is off, the
/// escalated one ([`calibrate::escalate`]), each with the gains of its fixed sensors checked
/// ([`suspect`]) and its model.
type Calibrations = ((Calibration, Comparison), Option<(Calibration, Comparison)>);

fn calibrations(
    data: &Data,
    baseline: &Params,
    options: &Options,
    sensors: &priors::Overrides,
) -> Result<Calibrations, DiagnosisError> {
    let compared = |c: Calibration| {
        let c = suspect::with_suspect_gains(data, c);
        let cmp = Comparison::new(&c.params, &c.sensors, data).map_err(|e| {
            DiagnosisError::Model(format!(
                "{}: the model cannot be simulated with the recorded road: {e}",
                data.rec.file
            ))
        })?;
        Ok::<_, DiagnosisError>((c, cmp))
    };
    let first = calibrate::calibrate(
        data,
        split::Part::Fit,
        baseline,
        &options.calibrate,
        sensors,
    )?;
    let escalated = calibrate::escalate(data, baseline, &options.calibrate, sensors, &first)?;
    Ok((compared(first)?, escalated.map(compared).transpose()?))
}

/// Finds the channels whose bandwidth is narrower than the recording's ([`bandwidth`]): first
/// against their own mass's encoder, before any model, then against the calibrated model (the
/// escalated one if any); each is judged in its trusted band from then on, and the calibrations
/// made on the recordings as judged.
fn judge_and_calibrate(
    rec: &Recording,
    other: Option<&Recording>,
    split: &Split,
    baseline: &Params,
    options: &Options,
) -> Result<Judged, DiagnosisError> {
    let restart = (!split.separate()).then_some(split.validation_start);
    let judge = |limits: &[recording::BandLimit]| {
        (
            rec.band_limited(limits, restart),
            other.map(|o| o.band_limited(limits, None)),
            split.guarded(bandwidth::margin(limits, rec.rate_hz), rec, other),
        )
    };
    let calibrated =
        |r: &Recording, o: Option<&Recording>, split: &Split, sensors: &priors::Overrides| {
            let data = Data {
                rec: r,
                other: o,
                split: split.clone(),
            };
            calibrations(&data, baseline, options, sensors)
        };
    let mut limits = bandwidth::kinematic(rec, split.fit());
    let mut sensors = options.sensors.clone();
    sensors.measured_delay = limits
        .iter()
        .filter_map(|l| l.delay_s.map(|d| (l.channel, d)))
        .collect();
    let (mut judged, mut judged_other, mut guarded) = judge(&limits);
    let (mut wear, mut escalated) = calibrated(&judged, judged_other.as_ref(), &guarded, &sensors)?;
    let known: Vec<Channel> = limits.iter().map(|l| l.channel).collect();
    let model = &escalated.as_ref().unwrap_or(&wear).1;
    let more = bandwidth::against_model(&judged, model, guarded.fit(), &known);
    if !more.is_empty() {
        limits.extend(more);
        (judged, judged_other, guarded) = judge(&limits);
        (wear, escalated) = calibrated(&judged, judged_other.as_ref(), &guarded, &sensors)?;
    }
    Ok(Judged {
        rec: judged,
        other: judged_other,
        split: guarded,
        limits,
        wear,
        escalated,
        sensors,
    })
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
    let model_error = |e: crate::model::ModelError| {
        DiagnosisError::Model(format!(
            "{}: the model cannot be simulated with the recorded road: {e}",
            rec.file
        ))
    };
    let Judged {
        rec: judged,
        other: judged_other,
        split,
        limits,
        wear,
        escalated,
        sensors,
    } = judge_and_calibrate(rec, other, &split, baseline, options)?;
    let data = Data {
        rec: &judged,
        other: judged_other.as_ref(),
        split,
    };
    let rec = data.rec;
    let n = rec.channels.len();
    let base = Comparison::new(baseline, &Sensors::identity(n), &data).map_err(model_error)?;
    // Each hypothesis of the manual searched, then weighed on the fit data.
    let wear = search::search(&data, wear.0, wear.1)?;
    let (chosen, weighing) = hypotheses::weigh(
        &data,
        baseline,
        &options.calibrate,
        &sensors,
        wear,
        escalated,
    )?;
    let search::Searched {
        calibration,
        calibrated,
        ranking: ranked,
        outcome,
        corrected,
        improved,
        estimates: improved_estimates,
        ..
    } = chosen;
    let calibrated_alone = calibrated.alone(&data).map_err(model_error)?;
    let mismatch = locate::locate(&data, &calibrated);
    let improved_alone = improved.alone(&data).map_err(model_error)?;
    let improved_held = compare::held_validation_nrmse(&improved.params, &data);
    let remaining = locate::locate(&data, &improved);
    let noise = noise::noise_levels(&data, &improved);
    // Unexplained: the named effects leave a structured mismatch (the generic correction was
    // needed, decided on the fit data), or the final model's validation residual still exceeds
    // the noise. The second is read on the validation data on purpose: `unexplained` is a
    // verdict measured on data that decided nothing, never a decision that changes the model
    // (`improved.json` is the same whatever it says).
    let unexplained = corrected || locate::unexplained(&noise);
    let mismatch = locate::reported(&mismatch, &remaining, &noise.excess_bands_hz, unexplained);
    let lib = library();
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
    let Data { split, .. } = data;
    Ok(Diagnosis {
        split,
        band_limits: limits,
        recording: judged.clone(),
        other: judged_other.clone(),
        baseline: base,
        calibrated,
        calibrated_alone,
        calibration,
        weighing,
        ranking,
        outcome,
        improved,
        improved_alone,
        improved_held,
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
        s.push_str(&format!(
            "noise: sensor {:?}, from the road {:?}, residual over noise {:?}, excess bands {:?}\n",
            d.noise.sensor, d.noise.from_road, d.noise.residual_over_noise, d.noise.excess_bands_hz
        ));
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
        // The damper's mismatch is not left unseen either: something models it, or it is
        // flagged.
        assert!(!d.findings().is_empty() || d.unexplained, "{s}");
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

    /// `p` with every mass and force-per-unit parameter scaled by `s`: the same motion under
    /// forces `s` times as large (a rig, a car and a truck of one shape).
    fn scaled(p: &Params, s: f64) -> Params {
        let c = p.correction;
        Params {
            m1: s * p.m1,
            m2: s * p.m2,
            c1: s * p.c1,
            c2: s * p.c2,
            c3: s * p.c3,
            c4: s * p.c4,
            c5: s * p.c5,
            x1: s * p.x1,
            x2: s * p.x2,
            x3: s * p.x3,
            x4: s * p.x4,
            friction_force: s * p.friction_force,
            bump_stop_stiffness: s * p.bump_stop_stiffness,
            tire_damping: s * p.tire_damping,
            payload_mass: s * p.payload_mass,
            top_mount_stiffness: s * p.top_mount_stiffness,
            top_mount_damping: s * p.top_mount_damping,
            correction: crate::model::Correction {
                susp_d2: s * c.susp_d2,
                susp_d3: s * c.susp_d3,
                susp_v2: s * c.susp_v2,
                susp_v3: s * c.susp_v3,
                susp_dv: s * c.susp_dv,
                susp_vc: s * c.susp_vc,
                susp_kc: s * c.susp_kc,
                susp_kr: s * c.susp_kr,
                tire_d2: s * c.tire_d2,
                tire_d3: s * c.tire_d3,
            },
            ..p.clone()
        }
    }

    #[test]
    fn a_recording_scaled_to_a_rig_a_car_and_a_truck_gives_the_same_answers() {
        // The same motion of a 2 kg rig, a 250 kg car and a 4 t truck: every mass, rate and
        // force (the actuator's command too) scaled together. Every start, bound and threshold
        // comes from the vehicle, so the answers are the same, the forces scaled.
        let truth = Params {
            friction_force: 70.0,
            k2: 0.85,
            actuator_gain: 1.5,
            actuator_lag: 0.01,
            solver_step: 0.002,
            ..Params::plausible()
        };
        let mut setup = Setup::car(truth, 24.0, 100.0, 0.02, 17);
        setup.actuator_rms = 150.0;
        let rec = setup.record();
        let base = Params {
            solver_step: 0.002,
            ..Params::plausible()
        };
        let run = |s: f64| {
            let mut r = rec.clone();
            for f in &mut r.actuator_force {
                *f *= s;
            }
            diagnose(&r, None, &scaled(&base, s), &Options::default()).unwrap()
        };
        let car = run(1.0);
        let s_car = summary(&car);
        assert!(
            car.findings().iter().any(|f| f.effect == "strut_friction"),
            "{s_car}"
        );
        for s in [2.0 / 250.0, 16.0] {
            let d = run(s);
            let s_d = summary(&d);
            let close = |a: f64, b: f64, what: &str| {
                assert!(
                    (a - b).abs() <= 1e-6 * a.abs().max(b.abs()).max(1e-12),
                    "scale {s}: {what} {a} against {b}\n{s_d}\n{s_car}"
                );
            };
            let names =
                |d: &Diagnosis| -> Vec<&str> { d.findings().iter().map(|f| f.effect).collect() };
            assert_eq!(names(&d), names(&car), "scale {s}\n{s_d}\n{s_car}");
            assert_eq!(d.unexplained, car.unexplained);
            assert_eq!(d.weighing.is_some(), car.weighing.is_some());
            assert_eq!(
                d.weighing.as_ref().map(|w| w.kept),
                car.weighing.as_ref().map(|w| w.kept)
            );
            for (f, g) in d.findings().iter().zip(car.findings()) {
                for ((n, a), (_, b)) in f.parameters.iter().zip(&g.parameters) {
                    let unit = crate::variables::by_name(n).and_then(|v| v.unit);
                    let per_force = matches!(unit, Some("N") | Some("N/m") | Some("N.s/m"));
                    close(*a, if per_force { s * b } else { *b }, n);
                }
            }
            let (p, q) = (&d.improved.params, &car.improved.params);
            close(p.k1, q.k1, "k1");
            close(p.k2, q.k2, "k2");
            close(p.k3, q.k3, "k3");
            close(p.payload_mass, s * q.payload_mass, "payload.mass");
            close(p.actuator_gain, q.actuator_gain, "actuator.gain");
            close(p.actuator_lag, q.actuator_lag, "actuator.lag");
            for ((_, a), (_, b)) in d
                .improved
                .validation_nrmse
                .iter()
                .zip(&car.improved.validation_nrmse)
            {
                close(*a, *b, "validation NRMSE");
            }
        }
    }

    #[test]
    fn the_validation_data_decide_nothing_and_a_mismatch_only_they_see_is_unexplained() {
        // A bump stop the fit segment's road never reaches. Two recordings identical up to the
        // validation segment: a plain road there, and one with two humps that hit the stop.
        let truth = Params {
            bump_stop_gap: 0.04,
            bump_stop_stiffness: 3e5,
            solver_step: 0.002,
            ..Params::plausible()
        };
        let base = Params {
            bump_stop_gap: 0.04,
            solver_step: 0.002,
            ..Params::plausible()
        };
        let mut setup = Setup::car(truth, 30.0, 100.0, 0.02, 21);
        let plain = setup.record();
        setup.humps = vec![(24.0, 0.25, 0.06), (27.0, 0.25, 0.06)];
        let mut bumped = setup.record();
        let split = Split::new(&plain, 0.3).unwrap();
        assert!(split.validation_s[0] < 23.9);
        let fit_end = split.validation_start;
        // (The synthetic noise scales with a channel's rms over the whole recording: the fit
        // segment is taken from the plain one, as the car drove it the same.)
        for (b, a) in bumped.channels.iter_mut().zip(&plain.channels) {
            b.1[..fit_end].copy_from_slice(&a.1[..fit_end]);
        }
        for (a, b) in plain.channels.iter().zip(&bumped.channels) {
            assert_eq!(a.1[..fit_end], b.1[..fit_end]);
            assert_ne!(a.1[fit_end..], b.1[fit_end..]);
        }
        let d_plain = diagnose(&plain, None, &base, &Options::default()).unwrap();
        let d_bumped = diagnose(&bumped, None, &base, &Options::default()).unwrap();
        let (s_plain, s_bumped) = (summary(&d_plain), summary(&d_bumped));
        // The same calibration, findings and improved.json from the same fit data.
        assert_eq!(
            report::improved_json(&d_plain),
            report::improved_json(&d_bumped),
            "{s_plain}\n{s_bumped}"
        );
        assert_eq!(
            d_plain.calibration.estimates,
            d_bumped.calibration.estimates
        );
        assert_eq!(d_plain.improved_estimates, d_bumped.improved_estimates);
        let found = |d: &Diagnosis| -> Vec<(&str, Vec<(&str, f64)>)> {
            d.findings()
                .iter()
                .map(|f| (f.effect, f.parameters.clone()))
                .collect()
        };
        assert_eq!(found(&d_plain), found(&d_bumped));
        assert!(
            d_bumped
                .findings()
                .iter()
                .all(|f| f.effect != correct::NAME),
            "{s_bumped}"
        );
        // Only the validation data see the stop: the mismatch is flagged from their residual
        // over the noise alone (no correction was kept).
        assert!(!d_plain.unexplained, "{s_plain}");
        assert!(d_bumped.unexplained, "{s_bumped}");
        let worst = |d: &Diagnosis| {
            d.noise
                .residual_over_noise
                .iter()
                .map(|r| r.1)
                .fold(0.0, f64::max)
        };
        assert!(
            worst(&d_bumped) > locate::RESIDUAL_OVER_NOISE_LIMIT,
            "{s_bumped}"
        );
        // With a second recording: only the other file differs, and nothing it holds decides.
        let mut other = Setup::car(
            Params {
                bump_stop_gap: 0.04,
                bump_stop_stiffness: 3e5,
                solver_step: 0.002,
                ..Params::plausible()
            },
            20.0,
            100.0,
            0.02,
            22,
        );
        let calm = other.record();
        other.humps = vec![(10.0, 0.25, 0.06)];
        let rough = other.record();
        let first = Setup::car(
            Params {
                bump_stop_gap: 0.04,
                bump_stop_stiffness: 3e5,
                solver_step: 0.002,
                ..Params::plausible()
            },
            20.0,
            100.0,
            0.02,
            23,
        )
        .record();
        let with_calm = diagnose(&first, Some(&calm), &base, &Options::default()).unwrap();
        let with_rough = diagnose(&first, Some(&rough), &base, &Options::default()).unwrap();
        assert_eq!(
            report::improved_json(&with_calm),
            report::improved_json(&with_rough)
        );
        assert_eq!(found(&with_calm), found(&with_rough));
        assert_ne!(
            with_calm.improved.validation_nrmse,
            with_rough.improved.validation_nrmse
        );
    }

    /// A laboratory rig: carts of a few kilograms on linear springs, a linear damper, an
    /// actuator of unknown gain between them.
    fn rig() -> Params {
        Params {
            m1: 1.2,
            m2: 2.6,
            c1: 1100.0,
            c2: 0.0,
            c3: 6000.0,
            c4: 0.0,
            x2: 12.0,
            x3: 12.0,
            x4: 0.0,
            x6: 0.0,
            actuator_gain: -3.0,
            actuator_lag: 0.01,
            solver_step: 0.002,
            ..Params::plausible()
        }
    }

    fn rig_recording(truth: &Params, rate: f64, seed: u64) -> Recording {
        let mut setup = Setup::car(truth.clone(), 24.0, rate, 0.01, seed);
        setup.channels = vec![
            (Channel::BodyPos, 1.0, 0.0, 4e-4),
            (Channel::WheelPos, 1.0, 0.0, -3e-4),
        ];
        setup.road_rms = 0.002;
        setup.actuator_rms = 1.0;
        setup.record()
    }

    #[test]
    fn a_manual_that_is_off_is_calibrated_before_any_wear_or_physics() {
        // No --calibrate: the wear factors cannot take a manual this far off without leaving
        // their physical range, so the tool calibrates the rates itself.
        let truth = rig();
        let rec = rig_recording(&truth, 200.0, 31);
        // The manual names the rig's masses, rates and linear damper, all off, and leaves the
        // car's nonlinear tire and spring terms in place (what a parameter file that names only
        // what the manual prints keeps from the defaults).
        let manual = Params {
            m1: 0.7,
            m2: truth.m2,
            c1: 2400.0,
            c3: 3000.0,
            x2: 40.0,
            x3: 40.0,
            x4: 0.0,
            solver_step: truth.solver_step,
            ..Params::plausible()
        };
        let d = diagnose(&rec, None, &manual, &Options::default()).unwrap();
        let s = summary(&d);
        let w = d
            .weighing
            .as_ref()
            .unwrap_or_else(|| panic!("not escalated: {s}"));
        let e = &w.escalation;
        assert!(
            !e.reasons.is_empty() && e.parameters.contains(&"spring.c1"),
            "{s}"
        );
        // The manual's rates are off: the calibrated manual wins the weighing.
        assert!(w.escalation_kept() && w.lost_to().is_none(), "{s}");
        assert!(d.calibration.escalated.is_some(), "{s}");
        // The car's tire law does not belong to the rig: freed as well.
        assert!(e.parameters.contains(&"tire.c4"), "{s}");
        // Encoders count: their gains are not estimated.
        assert_eq!(d.improved.sensors.gain, vec![1.0, 1.0], "{s}");
        assert!(
            d.improved_estimates
                .iter()
                .all(|e| !e.name.ends_with(".gain") || e.name == "actuator.gain"),
            "{s}"
        );
        assert!(d.findings().is_empty(), "{s}");
        // The model alone predicts the validation data about as well as the truth does (the
        // manual's leftover position term of the car's damper, damper.x6, stays in it).
        let data = Data {
            rec: &rec,
            other: None,
            split: d.split.clone(),
        };
        let true_model = Comparison::new(&truth, &Sensors::identity(2), &data).unwrap();
        for ((c, got), (_, floor)) in d
            .improved_alone
            .validation_nrmse
            .iter()
            .zip(&true_model.validation_nrmse)
        {
            assert!(
                *got < 1.2 * floor,
                "{}: {got} against {floor}\n{s}",
                c.name()
            );
        }
        // No wear factor claims a part better than new.
        for k in [
            d.improved.params.k1,
            d.improved.params.k2,
            d.improved.params.k3,
        ] {
            assert!(k <= calibrate::MAX_PHYSICAL_WEAR, "{s}");
        }
    }

    #[test]
    fn an_acceleration_derived_from_its_encoder_is_judged_in_its_band_only() {
        // The body's acceleration differentiated from its encoder and smoothed (a centred moving
        // average of 15 samples of the second difference at 500 Hz: half amplitude near 20 Hz);
        // nothing is missing from the model.
        let truth = rig();
        let mut rec = rig_recording(&truth, 500.0, 33);
        let fs = rec.rate_hz;
        let x = rec.channels[0].1.clone();
        let n = x.len();
        let mut d2 = vec![0.0; n];
        for k in 1..n - 1 {
            d2[k] = (x[k + 1] - 2.0 * x[k] + x[k - 1]) * fs * fs;
        }
        let half = 7;
        let smoothed: Vec<f64> = (0..n)
            .map(|k| {
                let (a, b) = (k.saturating_sub(half), (k + half + 1).min(n));
                d2[a..b].iter().sum::<f64>() / (b - a) as f64
            })
            .collect();
        rec.channels.insert(0, (Channel::BodyAccel, smoothed));
        rec.bands.insert(0, None);
        let d = diagnose(&rec, None, &truth, &Options::default()).unwrap();
        let s = format!("{}\n{:?}", summary(&d), d.band_limits);
        assert_eq!(d.band_limits.len(), 1, "{s}");
        let l = &d.band_limits[0];
        assert_eq!(l.channel, Channel::BodyAccel);
        assert!((15.0..26.0).contains(&l.bandwidth_hz), "{l:?}");
        assert!(!d.unexplained, "{s}");
        assert!(d.findings().is_empty(), "{s}");
    }

    #[test]
    fn an_accelerometer_behind_its_own_causal_low_pass_is_judged_in_its_band_only() {
        // A car on a road of lines to 60 Hz recorded at 2 kHz, its body accelerometer behind an
        // analogue second-order Butterworth low-pass at 20 Hz (integrated here as its own ODE,
        // RK4 on the 2 kHz grid), then sampled at 200 Hz with 2 % noise; nothing is missing from
        // the model.
        let truth = Params {
            k2: 0.8,
            solver_step: 0.002,
            ..Params::plausible()
        };
        let fine = Setup {
            road_top_hz: 60.0,
            ..Setup::car(truth.clone(), 40.0, 2000.0, 0.0, 46)
        }
        .record();
        let wc = 2.0 * std::f64::consts::PI * 20.0;
        let h = 1.0 / fine.rate_hz;
        let u = &fine.channels[0].1;
        let rate = |y: [f64; 2], input: f64| {
            [
                y[1],
                wc * wc * (input - y[0]) - std::f64::consts::SQRT_2 * wc * y[1],
            ]
        };
        let mut y = [u[0], 0.0];
        let mut filtered = vec![u[0]];
        for k in 1..u.len() {
            let (a, b) = (u[k - 1], u[k]);
            let mid = 0.5 * (a + b);
            let k1 = rate(y, a);
            let k2 = rate([y[0] + 0.5 * h * k1[0], y[1] + 0.5 * h * k1[1]], mid);
            let k3 = rate([y[0] + 0.5 * h * k2[0], y[1] + 0.5 * h * k2[1]], mid);
            let k4 = rate([y[0] + h * k3[0], y[1] + h * k3[1]], b);
            for j in 0..2 {
                y[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
            }
            filtered.push(y[0]);
        }
        let every = 10;
        let pick = |x: &[f64]| -> Vec<f64> { x.iter().step_by(every).copied().collect() };
        let mut rng = crate::diagnosis::synthetic::Rng::new(91);
        let mut channels: Vec<(Channel, Vec<f64>)> =
            fine.channels.iter().map(|(c, x)| (*c, pick(x))).collect();
        channels[0].1 = pick(&filtered);
        for (_, x) in &mut channels {
            let r = (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt();
            for v in x.iter_mut() {
                *v += 0.02 * r * rng.normal();
            }
        }
        let rec = Recording {
            bands: vec![None; channels.len()],
            time: pick(&fine.time),
            road_height: pick(&fine.road_height),
            actuator_force: pick(&fine.actuator_force),
            rate_hz: fine.rate_hz / every as f64,
            channels,
            ..fine
        };
        let base = Params {
            solver_step: 0.002,
            ..Params::plausible()
        };
        let d = diagnose(&rec, None, &base, &Options::default()).unwrap();
        let s = format!("{}\n{:?}", summary(&d), d.band_limits);
        assert_eq!(d.band_limits.len(), 1, "{s}");
        let l = &d.band_limits[0];
        assert_eq!(l.channel, Channel::BodyAccel);
        // Half amplitude of the filter at 20 * 3^(1/4) = 26.3 Hz.
        assert!((21.0..32.0).contains(&l.bandwidth_hz), "{l:?}");
        assert!(!d.unexplained, "{s}");
        assert!(d.findings().is_empty(), "{s}");
        assert!((d.improved.params.k2 - 0.8).abs() < 0.03, "{s}");
    }

    #[test]
    fn a_friction_the_wear_took_for_damping_wins_over_a_calibrated_manual() {
        // Much strut friction on a worn damper: without the friction the wear-only calibration
        // drives k2 out of its range, which looks like a wrong manual; once the friction is found
        // the manual's rates with the wear fit as well, and the weighing keeps the wear.
        let truth = Params {
            friction_force: 200.0,
            k2: 0.8,
            solver_step: 0.002,
            ..Params::plausible()
        };
        let rec = Setup::car(truth, 30.0, 100.0, 0.02, 44).record();
        let base = Params {
            solver_step: 0.002,
            ..Params::plausible()
        };
        let d = diagnose(&rec, None, &base, &Options::default()).unwrap();
        let s = summary(&d);
        let w = d
            .weighing
            .as_ref()
            .unwrap_or_else(|| panic!("not escalated: {s}"));
        assert!(!w.escalation_kept() && w.lost_to().is_some(), "{s}");
        assert!(d.calibration.escalated.is_none(), "{s}");
        let f = d.findings();
        assert!(f.len() == 1 && f[0].effect == "strut_friction", "{s}");
        assert!((f[0].parameters[0].1 - 200.0).abs() < 0.1 * 200.0, "{s}");
        assert!((d.improved.params.k2 - 0.8).abs() < 0.05, "{s}");
        // The manual's rates are back, the wear on them.
        assert_eq!(
            (d.improved.params.c1, d.improved.params.x2),
            (base.c1, base.x2)
        );
    }
}
