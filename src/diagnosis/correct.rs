//! Modelling what the library cannot name (a generic correction). When, after the named
//! findings, the model's residual on the selection blocks of the fit segment is still more than
//! [`super::locate::RESIDUAL_OVER_NOISE_LIMIT`] times the recording's noise, a small
//! correction of the suspension force (in `d^2`, `d^3`, `sdot |sdot|`, `sdot^3`, `d sdot`, and a
//! damper valve's shape: a compression-side slope `max(sdot, 0)` and a knee on each side,
//! `tanh(max(sdot, 0) / 0.1 m/s)` and `tanh(min(sdot, 0) / 0.1 m/s)`) and of
//! the tire force (in `Δ^2`, `Δ^3`, Δ the dynamic tire compression) is fitted: the terms are
//! chosen by sparse regression of the residual forces (t statistic at least
//! [`super::rank::T_MIN`]), refitted with the whole calibration on the estimation blocks and kept
//! only if they pass the same significance rule as a named effect on the selection blocks, with
//! their number of coefficients as the degrees of freedom (what that many parameters buy by
//! chance). The coefficients are FMU parameters (`correction.*`), so `improved.json` runs it; it
//! is reported as the finding `generic_correction`, with where it acts.

use super::compare::Data;
use super::confirm::{fitted_values, judge, Candidate, State, Trial, REFIT_ITERATIONS};
use super::fit::{Spec, Transform};
use super::library::Context;
use super::rank::T_MIN;
use super::split::Part;
use super::stats::{autocorrelation_time, least_squares, rms};
use crate::model::KNEE_VELOCITY;

/// The effect name of the generic correction in diagnosis.json.
pub const NAME: &str = "generic_correction";

/// One term: its FMI coefficient, whether it acts on the suspension (else the tire), its value.
struct CorrectionTerm {
    name: &'static str,
    suspension: bool,
    label: &'static str,
    value: fn(d: f64, v: f64, dq: f64) -> f64,
}

const TERMS: [CorrectionTerm; 10] = [
    CorrectionTerm {
        name: "correction.susp_d2",
        suspension: true,
        label: "d^2",
        value: |d, _, _| d * d,
    },
    CorrectionTerm {
        name: "correction.susp_d3",
        suspension: true,
        label: "d^3",
        value: |d, _, _| d * d * d,
    },
    CorrectionTerm {
        name: "correction.susp_v2",
        suspension: true,
        label: "sdot |sdot|",
        value: |_, v, _| v * v.abs(),
    },
    CorrectionTerm {
        name: "correction.susp_v3",
        suspension: true,
        label: "sdot^3",
        value: |_, v, _| v * v * v,
    },
    CorrectionTerm {
        name: "correction.susp_dv",
        suspension: true,
        label: "d sdot",
        value: |d, v, _| d * v,
    },
    CorrectionTerm {
        name: "correction.susp_vc",
        suspension: true,
        label: "max(sdot, 0)",
        value: |_, v, _| v.max(0.0),
    },
    CorrectionTerm {
        name: "correction.susp_kc",
        suspension: true,
        label: "tanh(max(sdot, 0) / 0.1 m/s)",
        value: |_, v, _| (v.max(0.0) / KNEE_VELOCITY).tanh(),
    },
    CorrectionTerm {
        name: "correction.susp_kr",
        suspension: true,
        label: "tanh(min(sdot, 0) / 0.1 m/s)",
        value: |_, v, _| (v.min(0.0) / KNEE_VELOCITY).tanh(),
    },
    CorrectionTerm {
        name: "correction.tire_d2",
        suspension: false,
        label: "Δ^2",
        value: |_, _, dq| dq * dq,
    },
    CorrectionTerm {
        name: "correction.tire_d3",
        suspension: false,
        label: "Δ^3",
        value: |_, _, dq| dq * dq * dq,
    },
];

/// The terms the residual forces of `ctx` support, with their start values and scales: a joint
/// least-squares fit, the weakest term (t below [`T_MIN`]) dropped until all pass.
fn select(ctx: &Context) -> Vec<(usize, f64, f64)> {
    let sim = ctx.sim;
    let d0 = sim.equilibrium.d0;
    let column = |t: &CorrectionTerm| -> Vec<f64> {
        ctx.range
            .clone()
            .map(|k| {
                (t.value)(
                    ctx.compression(k),
                    sim.compression_rate[k],
                    sim.tire_compression[k] - d0,
                )
            })
            .collect()
    };
    // Rows: the suspension residual, then the tire residual (if the wheel is measured), each
    // weighted by its rms; a suspension term acts on the suspension rows only (an internal force
    // cancels in m1 a1 + M2 a2, the tire residual), a tire term on the tire rows only.
    let ws = 1.0 / rms(&ctx.susp_residual).max(1e-12);
    let wt = ctx.tire_residual.as_ref().map(|t| 1.0 / rms(t).max(1e-12));
    let mut y: Vec<f64> = ctx.susp_residual.iter().map(|v| v * ws).collect();
    if let (Some(t), Some(wt)) = (&ctx.tire_residual, wt) {
        y.extend(t.iter().map(|v| v * wt));
    }
    let n = ctx.range.len();
    let mut active: Vec<usize> = (0..TERMS.len())
        .filter(|&j| TERMS[j].suspension || wt.is_some())
        .collect();
    let raw: Vec<Vec<f64>> = TERMS.iter().map(column).collect();
    let design = |j: usize| -> Vec<f64> {
        let t = &TERMS[j];
        let mut c: Vec<f64> = if t.suspension {
            raw[j].iter().map(|v| v * ws).collect()
        } else {
            vec![0.0; n]
        };
        if let Some(wt) = wt {
            c.extend(
                raw[j]
                    .iter()
                    .map(|v| v * wt * if t.suspension { 0.0 } else { 1.0 }),
            );
        }
        c
    };
    let n_eff = y.len() as f64 / autocorrelation_time(&ctx.susp_residual);
    loop {
        if active.is_empty() {
            return vec![];
        }
        let columns: Vec<Vec<f64>> = active.iter().map(|&j| design(j)).collect();
        let Some((beta, t, _)) = least_squares(&y, &columns, n_eff) else {
            return vec![];
        };
        let weakest = (0..active.len()).min_by(|&a, &b| t[a].abs().total_cmp(&t[b].abs()));
        match weakest {
            Some(w) if t[w].abs() < T_MIN => {
                active.remove(w);
            }
            _ => {
                return active
                    .iter()
                    .enumerate()
                    .map(|(i, &j)| {
                        // Rows and columns are weighted alike: the coefficient is in newtons per
                        // unit term.
                        let coefficient = beta[i];
                        let typical = rms(&raw[j]).max(1e-300);
                        let force = if TERMS[j].suspension {
                            rms(&ctx.susp_residual)
                        } else {
                            ctx.tire_residual.as_ref().map_or(1.0, |t| rms(t))
                        };
                        (j, coefficient, (force / typical).max(coefficient.abs()))
                    })
                    .collect();
            }
        }
    }
}

/// Where the correction acts, in words: its terms and the force it adds against the residual.
fn evidence(terms: &[(usize, f64)]) -> String {
    let susp: Vec<&str> = terms
        .iter()
        .filter(|(j, _)| TERMS[*j].suspension)
        .map(|(j, _)| TERMS[*j].label)
        .collect();
    let tire: Vec<&str> = terms
        .iter()
        .filter(|(j, _)| !TERMS[*j].suspension)
        .map(|(j, _)| TERMS[*j].label)
        .collect();
    let mut parts = Vec::new();
    if !susp.is_empty() {
        parts.push(format!("the suspension force in {}", susp.join(", ")));
    }
    if !tire.is_empty() {
        parts.push(format!("the tire force in {}", tire.join(", ")));
    }
    format!(
        "no named effect explains the remaining mismatch; a correction of {} (d = z1 - z2, sdot its rate, Δ = q - z1) reproduces it on data the fit did not see: physics the library does not name acts there (check: the damper's and the tire's measured curves)",
        parts.join(" and of ")
    )
}

/// A kept correction: its coefficients, its evidence and the model with it.
#[derive(Clone)]
pub struct Kept {
    pub parameters: Vec<(&'static str, f64)>,
    pub evidence: String,
    pub state: State,
}

/// The generic correction on top of `current` (fitted on the estimation blocks) when the residual
/// on the selection blocks exceeds the noise; returns the trial and, if it passes, what is kept.
pub fn correct(
    data: &Data,
    ctx: &Context,
    current: &State,
    round: usize,
) -> Option<(Trial, Option<Kept>)> {
    let (ratio, floor) = super::noise::selection_noise(data, &current.comparison);
    if ratio <= super::locate::RESIDUAL_OVER_NOISE_LIMIT {
        return None;
    }
    let chosen = select(ctx);
    if chosen.is_empty() {
        return None;
    }
    let effect_specs: Vec<Spec> = chosen
        .iter()
        .map(|&(j, _, scale)| {
            // Started at 0, the model as it is (a regression's coefficients from the residual
            // forces can be far from a stable model); the regression sets the scale.
            Spec::param(
                TERMS[j].name,
                0.0,
                -100.0 * scale,
                100.0 * scale,
                Transform::Linear(scale),
            )
        })
        .collect();
    let mut specs = effect_specs.clone();
    specs.extend(current.specs.iter().cloned());
    let refit = super::calibrate::run(
        data,
        Part::Estimation,
        &current.params,
        &current.sensors,
        current.fixed.clone(),
        specs.clone(),
        REFIT_ITERATIONS,
    );
    let Some((params, sensors, result)) = refit else {
        return Some((
            Trial::not_simulated(round, NAME, "the refit could not be simulated"),
            None,
        ));
    };
    let state = State::of_refit(
        data,
        params,
        sensors,
        &specs,
        &result.x,
        current.fixed.clone(),
    )
    .ok()?;
    let values = fitted_values(&effect_specs, &result.x);
    let mut trial = judge(
        data,
        round,
        &current.comparison,
        floor,
        Candidate {
            effect: NAME,
            parameters: values.clone(),
            comparison: &state.comparison,
            free: values.len(),
        },
    );
    if !trial.accepted {
        return Some((trial, None));
    }
    trial.verdict = "kept".into();
    let terms: Vec<(usize, f64)> = chosen
        .iter()
        .zip(&values)
        .map(|(&(j, _, _), &(_, v))| (j, v))
        .collect();
    Some((
        trial,
        Some(Kept {
            parameters: values,
            evidence: evidence(&terms),
            state,
        }),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnosis::compare::simulate;
    use crate::diagnosis::synthetic::{Rng, Setup};
    use crate::model::Params;

    #[test]
    fn the_terms_a_residual_is_made_of_are_selected_with_their_coefficients() {
        // The states of a car on a road, and a suspension residual force built here from two of
        // the correction's terms (a cubic spring and a quadratic damper) plus white
        // noise: the selection keeps those two and no other, with their coefficients.
        let p = Params {
            solver_step: 0.002,
            ..Params::plausible()
        };
        let rec = Setup::car(p.clone(), 30.0, 100.0, 0.0, 5).record();
        let sim = simulate(&p, &rec, rec.len()).unwrap();
        let range = 200..rec.len();
        let d = |k: usize| -sim.susp_travel[k];
        let v = |k: usize| sim.compression_rate[k];
        let cubic = 2.0e7;
        let quadratic = 3000.0;
        let mut rng = Rng::new(3);
        let susp: Vec<f64> = range
            .clone()
            .map(|k| cubic * d(k).powi(3) + quadratic * v(k) * v(k).abs() + 5.0 * rng.normal())
            .collect();
        let ctx = Context {
            params: &p,
            sim: &sim,
            range: range.clone(),
            susp_residual: susp,
            tire_residual: None,
            tire_force_estimate: None,
            dt: rec.dt(),
        };
        let chosen = select(&ctx);
        let names: Vec<&str> = chosen.iter().map(|(j, _, _)| TERMS[*j].name).collect();
        assert_eq!(
            names,
            ["correction.susp_d3", "correction.susp_v2"],
            "{chosen:?}"
        );
        for ((_, coefficient, scale), truth) in chosen.iter().zip([cubic, quadratic]) {
            assert!(
                (coefficient - truth).abs() < 0.1 * truth,
                "{coefficient} {truth}"
            );
            assert!(*scale >= coefficient.abs());
        }
        // No tire residual: no tire term can be chosen, and the evidence names the suspension.
        let text = evidence(&chosen.iter().map(|(j, c, _)| (*j, *c)).collect::<Vec<_>>());
        assert!(
            text.contains("d^3") && text.contains("suspension") && !text.contains("tire force")
        );
        // White noise alone supports no term.
        let noise: Vec<f64> = range.clone().map(|_| 5.0 * rng.normal()).collect();
        let quiet = Context {
            susp_residual: noise,
            ..ctx
        };
        assert!(select(&quiet).is_empty());
    }
}
