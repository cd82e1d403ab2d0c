//! `qcar diagnose` (`../shared/spec/diagnosis.md`): where a quarter-car simulation and a recording
//! disagree, which physics the model leaves out, and a better model.
//!
//! The pipeline, one module per step:
//! - [`recording`]: read and validate the recording; [`split`]: fit and validation segments;
//! - [`compare`]: simulate a parameter set with the recorded road; biases, NRMSE, spectra, FRFs;
//! - [`wear`]: least squares (Levenberg-Marquardt) and the re-estimation of k1, k2, k3;
//! - [`locate`]: frequency bands, state regions and time windows of the remaining mismatch;
//! - [`library`]: the open library of candidate effects (signature, regressors, parameters);
//! - [`rank`]: sparse regression of the residual forces on the candidates' terms;
//! - [`confirm`]: refits with each candidate switched on, the significance rule, greedy findings;
//! - [`report`]: diagnosis.json, report.md with plots, improved.json; [`cli`]: the command.

pub mod cli;
pub mod compare;
pub mod confirm;
pub mod library;
pub mod locate;
pub mod plot;
pub mod rank;
pub mod recording;
pub mod report;
pub mod split;
pub mod wear;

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

use compare::Comparison;
use confirm::Outcome;
use library::{library, Context};
use locate::Mismatch;
use rank::Ranked;
use recording::{Channel, Recording};
use split::Split;
use wear::FitResult;

/// Everything the report needs.
pub struct Diagnosis {
    pub split: Split,
    /// The baseline exactly as given.
    pub baseline: Comparison,
    /// The baseline with re-estimated wear factors.
    pub wear: Comparison,
    pub wear_fit: FitResult,
    /// Candidates by evidence, with their library names.
    pub ranking: Vec<(&'static str, Ranked)>,
    pub outcome: Outcome,
    /// Where the wear-refitted model disagrees with the recording.
    pub mismatch: Mismatch,
    /// Where the final model still disagrees.
    pub remaining: Mismatch,
    pub unexplained: bool,
    /// Share of the body_accel variance not coherent with the road.
    pub noise_floor: f64,
    /// Share of the body_accel variance in the final residual's excess over the noise floor.
    pub excess: f64,
}

/// The restoring-force context of a model over the fit segment.
pub fn context<'a>(rec: &Recording, cmp: &'a Comparison, split: &Split) -> Context<'a> {
    let (susp, tire) = locate::residual_forces(rec, cmp, split.fit());
    let g = cmp.params.gravity;
    let (m1, m2) = (cmp.params.m1, cmp.params.sprung_mass());
    let tire_force_estimate = rec
        .channels
        .iter()
        .position(|(c, _)| *c == Channel::WheelAccel)
        .map(|i| {
            let (a1, a2) = (&rec.channels[i].1, &rec.channels[0].1);
            (0..rec.len())
                .map(|k| m1 * (a1[k] - cmp.biases[i] + g) + m2 * (a2[k] - cmp.biases[0] + g))
                .collect()
        });
    Context {
        params: &cmp.params,
        sim: &cmp.sim,
        range: split.fit(),
        susp_residual: susp,
        tire_residual: tire,
        tire_force_estimate,
    }
}

/// Runs the whole diagnosis of `rec` against `baseline`.
pub fn diagnose(
    rec: &Recording,
    baseline: &Params,
    validation_fraction: f64,
) -> Result<Diagnosis, DiagnosisError> {
    let split = Split::new(rec, validation_fraction)?;
    let base = Comparison::new(baseline, rec, &split).map_err(|e| {
        DiagnosisError::Model(format!(
            "{}: the baseline cannot be simulated with the recorded road: {e}",
            rec.file
        ))
    })?;
    let (wear_params, wear_fit) = wear::estimate_wear(rec, &split, baseline).ok_or_else(|| {
        DiagnosisError::Model(format!(
            "{}: re-estimating the wear factors failed (the model cannot be simulated)",
            rec.file
        ))
    })?;
    let wear = Comparison::new(&wear_params, rec, &split)
        .map_err(|e| DiagnosisError::Model(format!("{}: {e}", rec.file)))?;
    let lib = library();
    let ctx = context(rec, &wear, &split);
    let ranked = rank::rank(&ctx, &lib);
    let mismatch = locate::locate(rec, &wear, &split);
    let outcome = confirm::confirm(rec, &split, &lib, &ranked, &ctx, &wear);
    let remaining = locate::locate(rec, &outcome.improved, &split);
    let (unexplained, noise_floor, excess) =
        locate::unexplained(rec, &outcome.improved, &split, &remaining);
    let ranking = ranked
        .into_iter()
        .map(|r| (lib[r.effect].name(), r))
        .collect();
    Ok(Diagnosis {
        split,
        baseline: base,
        wear,
        wear_fit,
        ranking,
        outcome,
        mismatch,
        remaining,
        unexplained,
        noise_floor,
        excess,
    })
}
