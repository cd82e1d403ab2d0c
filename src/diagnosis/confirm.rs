//! Confirming candidates: each is refitted on the fit segment with its term switched on (its
//! parameters plus the wear factors), and kept only if it passes the significance rule:
//!
//! 1. fit segment: the Bayesian information criterion improves by more than [`BIC_MARGIN`]
//!    (`n_eff ln(J1 / J0) + p ln(n_eff)`, J the sum of squared NRMSE, p the effect's extra free
//!    parameters, n_eff the samples over the residual's autocorrelation time);
//! 2. validation segment (never fitted): a likelihood-ratio test at 0.1 %
//!    (`n_eff ln(J0 / J1) > chi2_0.999(p)`), a relative reduction of J of at least
//!    [`MIN_VALIDATION_REDUCTION`], and a better body_accel NRMSE.
//!
//! Findings are added greedily: in each round every remaining candidate is refitted on top of
//! the findings so far (in parallel threads) and the one with the lowest validation cost among
//! those that pass is kept; the rounds stop when none passes. A candidate whose refit did not
//! even lower the fit-segment BIC is not tried again in later rounds.

use crate::model::Params;

use super::compare::Comparison;
use super::library::{Context, Effect};
use super::rank::{autocorrelation_time, Ranked};
use super::recording::Recording;
use super::split::Split;
use super::wear::{fit, par_map, wear_specs, Objective};

/// Required BIC improvement on the fit segment.
pub const BIC_MARGIN: f64 = 10.0;
/// Required relative reduction of the validation cost.
pub const MIN_VALIDATION_REDUCTION: f64 = 0.1;
/// Levenberg-Marquardt iterations per candidate refit.
pub const REFIT_ITERATIONS: usize = 12;

/// A kept effect.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    pub effect: &'static str,
    pub parameters: Vec<(&'static str, f64)>,
    pub evidence: String,
    /// 1 - NRMSE(body_accel, with) / NRMSE(body_accel, without), validation segment.
    pub validation_gain: f64,
}

/// One candidate refit and its verdict, for the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    pub round: usize,
    pub effect: &'static str,
    pub parameters: Vec<(&'static str, f64)>,
    pub fit_cost: [f64; 2],
    pub delta_bic: f64,
    pub validation_cost: [f64; 2],
    pub body_nrmse: [f64; 2],
    pub likelihood_ratio: f64,
    pub accepted: bool,
    pub verdict: String,
}

/// The findings and the final model.
pub struct Outcome {
    pub findings: Vec<Finding>,
    pub trials: Vec<Trial>,
    pub improved: Comparison,
}

/// Upper 0.1 % point of chi-square with `p` degrees of freedom (p = 1..=4).
fn chi2_999(p: usize) -> f64 {
    [10.83, 13.82, 16.27, 18.47][p.clamp(1, 4) - 1]
}

fn fit_cost(c: &Comparison) -> f64 {
    c.fit_nrmse.iter().map(|(_, e)| e * e).sum()
}

struct Refit {
    index: usize,
    values: Vec<(&'static str, f64)>,
    comparison: Comparison,
    free: usize,
}

fn refit(
    rec: &Recording,
    split: &Split,
    effect: &dyn Effect,
    ranked: &Ranked,
    current: &Params,
    index: usize,
) -> Option<Refit> {
    let effect_specs = effect.parameters(&ranked.term, ranked.coefficient);
    let free = effect_specs.len().max(1);
    let mut specs = effect_specs.clone();
    specs.extend(wear_specs(current));
    let objective = Objective::new(rec, split, current.clone(), effect.fixed(), specs);
    let result = fit(&objective, REFIT_ITERATIONS)?;
    let params = objective.params(&result.x)?;
    let comparison = Comparison::new(&params, rec, split).ok()?;
    let mut values: Vec<(&'static str, f64)> = effect.fixed();
    values.extend(
        effect_specs
            .iter()
            .zip(&result.x)
            .map(|(s, &v)| (s.name, v)),
    );
    Some(Refit {
        index,
        values,
        comparison,
        free,
    })
}

/// Runs the greedy confirmation from the wear-refitted model `wear`.
pub fn confirm(
    rec: &Recording,
    split: &Split,
    library: &[Box<dyn Effect>],
    ranking: &[Ranked],
    ctx: &Context,
    wear: &Comparison,
) -> Outcome {
    let mut current = wear.clone();
    let mut findings = Vec::new();
    let mut trials = Vec::new();
    let mut remaining: Vec<&Ranked> = ranking.iter().collect();
    for round in 1..=library.len() {
        if remaining.is_empty() {
            break;
        }
        let refits = par_map(remaining.len(), |i| {
            let r = remaining[i];
            refit(
                rec,
                split,
                library[r.effect].as_ref(),
                r,
                &current.params,
                i,
            )
        });
        let j0 = fit_cost(&current);
        let v0 = current.validation_cost();
        let b0 = current.body_validation_nrmse();
        let mut best: Option<(f64, Refit)> = None;
        for (i, r) in refits.into_iter().enumerate() {
            let effect = library[remaining[i].effect].name();
            let Some(r) = r else {
                trials.push(Trial {
                    round,
                    effect,
                    parameters: vec![],
                    fit_cost: [j0, f64::NAN],
                    delta_bic: f64::NAN,
                    validation_cost: [v0, f64::NAN],
                    body_nrmse: [b0, f64::NAN],
                    likelihood_ratio: f64::NAN,
                    accepted: false,
                    verdict: "the refit could not be simulated".into(),
                });
                continue;
            };
            let c = &r.comparison;
            let j1 = fit_cost(c);
            let v1 = c.validation_cost();
            let b1 = c.body_validation_nrmse();
            let fit_residual = &c.residual(rec, 0)[split.fit()];
            let val_residual = &c.residual(rec, 0)[split.validation()];
            let n_fit = split.fit().len() as f64 / autocorrelation_time(fit_residual);
            let n_val = split.validation().len() as f64 / autocorrelation_time(val_residual);
            let delta_bic = n_fit * (j1 / j0).ln() + r.free as f64 * n_fit.ln();
            let lr = n_val * (v0 / v1).ln();
            let mut reasons = Vec::new();
            if delta_bic >= -BIC_MARGIN {
                reasons.push(format!(
                    "fit-segment BIC change {delta_bic:.1} > -{BIC_MARGIN}"
                ));
            }
            if lr <= chi2_999(r.free) {
                reasons.push(format!(
                    "validation likelihood ratio {lr:.1} <= {:.2}",
                    chi2_999(r.free)
                ));
            }
            if v1 > (1.0 - MIN_VALIDATION_REDUCTION) * v0 {
                reasons.push(format!(
                    "validation cost reduced by {:.1} % < {:.0} %",
                    100.0 * (1.0 - v1 / v0),
                    100.0 * MIN_VALIDATION_REDUCTION
                ));
            }
            if b1 >= b0 {
                reasons.push("body_accel validation NRMSE not reduced".into());
            }
            let accepted = reasons.is_empty();
            trials.push(Trial {
                round,
                effect,
                parameters: r.values.clone(),
                fit_cost: [j0, j1],
                delta_bic,
                validation_cost: [v0, v1],
                body_nrmse: [b0, b1],
                likelihood_ratio: lr,
                accepted: false,
                verdict: if accepted {
                    "passes".into()
                } else {
                    reasons.join("; ")
                },
            });
            if accepted && best.as_ref().is_none_or(|(v, _)| v1 < *v) {
                best = Some((v1, r));
            }
        }
        let Some((_, r)) = best else {
            break;
        };
        let chosen = remaining[r.index].effect;
        let hopeless: Vec<usize> = trials
            .iter()
            .filter(|t| t.round == round && (t.delta_bic.is_nan() || t.delta_bic >= 0.0))
            .filter_map(|t| library.iter().position(|e| e.name() == t.effect))
            .collect();
        let effect = library[remaining[r.index].effect].as_ref();
        if let Some(t) = trials
            .iter_mut()
            .rev()
            .find(|t| t.round == round && t.effect == effect.name())
        {
            t.accepted = true;
            t.verdict = "kept".into();
        }
        let b1 = r.comparison.body_validation_nrmse();
        findings.push(Finding {
            effect: effect.name(),
            evidence: effect.evidence(&r.values, ctx),
            parameters: r.values.clone(),
            validation_gain: 1.0 - b1 / current.body_validation_nrmse(),
        });
        current = r.comparison;
        remaining.retain(|c| c.effect != chosen && !hopeless.contains(&c.effect));
    }
    Outcome {
        findings,
        trials,
        improved: current,
    }
}

#[cfg(test)]
mod tests {
    use crate::diagnosis::diagnose;
    use crate::diagnosis::wear::tests::synthetic;
    use crate::model::Params;

    /// The baseline of the tests: 2 ms RK4 substeps keep the debug-mode test suite fast.
    fn baseline() -> Params {
        Params {
            solver_step: 0.002,
            ..Params::plausible()
        }
    }

    fn summary(d: &crate::diagnosis::Diagnosis) -> String {
        let mut s = crate::diagnosis::cli::summary(d, std::path::Path::new("-"), 0.0);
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

    #[test]
    fn strut_friction_is_found_and_halves_the_validation_error() {
        let truth = Params {
            friction_force: 60.0,
            k2: 0.9,
            ..Params::plausible()
        };
        let rec = synthetic(&truth, 30.0, 100.0, 0.03, 5);
        let d = diagnose(&rec, &baseline(), 0.3).unwrap();
        let s = summary(&d);
        let f = &d.outcome.findings;
        assert!(!f.is_empty() && f[0].effect == "strut_friction", "{s}");
        let force = f[0].parameters[0].1;
        assert!((force - 60.0).abs() < 12.0, "{s}");
        assert!(
            d.outcome.improved.body_validation_nrmse() <= 0.5 * d.wear.body_validation_nrmse(),
            "{s}"
        );
        // improved.json parses as a parameter file and reproduces the improved fit.
        let text = crate::diagnosis::report::improved_json(&d);
        let p = crate::paramfile::parse(&text, "improved.json").unwrap();
        assert_eq!(p, d.outcome.improved.params);
        let split = crate::diagnosis::split::Split::new(&rec, 0.3).unwrap();
        let again = crate::diagnosis::compare::Comparison::new(&p, &rec, &split).unwrap();
        for (a, b) in again
            .validation_nrmse
            .iter()
            .zip(&d.outcome.improved.validation_nrmse)
        {
            assert!((a.1 - b.1).abs() < 1e-12, "{a:?} {b:?}");
        }
        // diagnosis.json has exactly the contract's keys.
        let j = crate::diagnosis::report::diagnosis_json(&rec, &d);
        let keys: Vec<&str> = j.as_object().unwrap().keys().map(String::as_str).collect();
        assert_eq!(
            keys,
            [
                "recording",
                "split",
                "baseline",
                "degradation",
                "mismatch",
                "findings",
                "improved",
                "unexplained"
            ]
        );
        let f0 = &j["findings"][0];
        assert_eq!(f0["effect"], "strut_friction");
        assert!(f0["parameters"]["friction.force"].is_f64());
        assert!(f0["validation_gain"].as_f64().unwrap() > 0.4);
    }

    #[test]
    fn a_worn_control_yields_no_finding() {
        let truth = Params {
            k1: 0.97,
            k2: 0.85,
            k3: 0.9,
            ..Params::plausible()
        };
        let rec = synthetic(&truth, 30.0, 100.0, 0.05, 9);
        let d = diagnose(&rec, &baseline(), 0.3).unwrap();
        let s = summary(&d);
        assert!(d.outcome.findings.is_empty(), "{s}");
        assert!(!d.unexplained, "{s}");
    }
}
