//! Confirming candidates on fit data alone (docs/guide/diagnose.md, "3. Missing physics,
//! chosen on fit data alone").
//! Each candidate is refitted on the **estimation** blocks of the fit segment with its term
//! switched on (its parameters plus the whole calibration: wear, payload, actuator, the
//! `--calibrate` parameters and the sensors) and judged on the **selection** blocks, which the
//! refit never saw:
//!
//! 1. estimation blocks: the Bayesian information criterion improves by more than
//!    [`BIC_MARGIN`] (`n_eff ln(J1 / J0) + p ln(n_eff)`, J the sum of squared NRMSE, p the
//!    effect's extra free parameters, n_eff the samples over the residual's autocorrelation
//!    time);
//! 2. selection blocks: a likelihood-ratio test at 0.1 % (`n_eff ln(J0 / J1) > chi2_0.999(p)`), a
//!    reduction of J of at least [`MIN_SELECTION_REDUCTION`] of its part above the noise (J less
//!    what the recording's noise alone leaves, [`super::noise::selection_noise`]: a real effect
//!    in a noisy recording removes little of J but much of what is structured in it), and a
//!    better body-channel NRMSE.
//!
//! Findings are added greedily: in each round every remaining candidate is refitted on top of
//! the findings so far (in parallel threads) and the one with the lowest selection cost among
//! those that pass is kept; the rounds stop when none passes. A candidate whose refit did not
//! even lower the estimation BIC is not tried again. Once none passes, each finding is checked
//! again with the others in ([`recheck`]): switched off and the rest refitted, the model with it
//! must still pass the same rule. The validation data only measure each finding's gain
//! afterwards.
//!
//! A named effect must also hold against the unnamed: when what the named effects leave is
//! structured and the generic correction ([`super::correct`]) is kept on top of them, each named
//! finding is taken out, the correction fitted again from what is left, and the finding refitted
//! on top of that ([`against_correction`]): a finding the correction makes redundant (a friction
//! that was a digressive damper curve's low-speed shape) is dropped; one the correction cannot
//! stand in for (a lag through a compliant mount, a second effect beside the first) stays.

use crate::model::Params;

use super::compare::{Comparison, Data, Sensors};
use super::fit::{FitResult, Spec};
use super::library::{Context, Effect};
use super::rank::Ranked;
use super::split::Part;
use super::stats::{autocorrelation_time, chi2_999};

/// Required BIC improvement on the estimation blocks.
pub const BIC_MARGIN: f64 = 10.0;
/// Required reduction of the selection blocks' cost, as a share of its part above the noise.
pub const MIN_SELECTION_REDUCTION: f64 = 0.1;
/// Levenberg-Marquardt iterations per candidate refit.
pub const REFIT_ITERATIONS: usize = 12;

/// A finding is confirmed by the validation data when it removes at least this share of the
/// body channel's validation NRMSE (diagnosis.md, `confirmed`).
pub const CONFIRMING_GAIN: f64 = 0.05;

/// A kept effect.
#[derive(Debug, Clone, PartialEq)]
pub struct Finding {
    pub effect: &'static str,
    /// Index into the library.
    pub index: usize,
    pub parameters: Vec<(&'static str, f64)>,
    pub evidence: String,
    /// 1 - NRMSE(body, with) / NRMSE(body, without), on the validation data, through the
    /// calibrated sensors.
    pub validation_gain: f64,
    /// The same for the models alone (perfect sensors: as their parameter files run in an FMU).
    pub validation_gain_model: f64,
}

impl Finding {
    /// Whether the validation data confirm it ([`CONFIRMING_GAIN`]). An unconfirmed finding
    /// stays in the model as it was chosen: the validation data decide nothing.
    pub fn confirmed(&self) -> bool {
        self.validation_gain >= CONFIRMING_GAIN
    }
}

/// The share of the body channel's validation NRMSE that the model `with` removes from the model
/// `without`, through their sensors and for the models alone: (`validation_gain`,
/// `validation_gain_model`). NaN for a model that cannot be simulated alone.
pub fn validation_gains(data: &Data, without: &Comparison, with: &Comparison) -> (f64, f64) {
    let gain = 1.0 - with.body_validation_nrmse() / without.body_validation_nrmse();
    let model = match (without.alone(data), with.alone(data)) {
        (Ok(a), Ok(b)) => 1.0 - b.body_validation_nrmse() / a.body_validation_nrmse(),
        _ => f64::NAN,
    };
    (gain, model)
}

/// One candidate refit and its verdict, for the report.
#[derive(Debug, Clone, PartialEq)]
pub struct Trial {
    pub round: usize,
    pub effect: &'static str,
    pub parameters: Vec<(&'static str, f64)>,
    /// Sum of squared NRMSE on the estimation blocks, before and after.
    pub fit_cost: [f64; 2],
    pub delta_bic: f64,
    /// Sum of squared NRMSE on the selection blocks, before and after.
    pub selection_cost: [f64; 2],
    pub body_nrmse: [f64; 2],
    pub likelihood_ratio: f64,
    pub accepted: bool,
    pub verdict: String,
}

impl Trial {
    /// A candidate whose refit could not be simulated: no figures after, `verdict` says why.
    pub fn not_simulated(round: usize, effect: &'static str, verdict: &str) -> Self {
        Self {
            round,
            effect,
            parameters: vec![],
            fit_cost: [f64::NAN; 2],
            delta_bic: f64::NAN,
            selection_cost: [f64::NAN; 2],
            body_nrmse: [f64::NAN; 2],
            likelihood_ratio: f64::NAN,
            accepted: false,
            verdict: verdict.into(),
        }
    }
}

/// A model during the greedy search: parameters, sensors, its free variables and fixed values.
#[derive(Debug, Clone)]
pub struct State {
    pub params: Params,
    pub sensors: Sensors,
    pub specs: Vec<Spec>,
    pub fixed: Vec<(&'static str, f64)>,
    pub comparison: Comparison,
}

impl State {
    /// The model a refit leads to: `params` and `sensors` as the refit of `specs` (with `fixed`
    /// held) ended at `x`, seen through its sensors, its free variables restarted at `x`.
    pub fn of_refit(
        data: &Data,
        params: Params,
        sensors: Sensors,
        specs: &[Spec],
        x: &[f64],
        fixed: Vec<(&'static str, f64)>,
    ) -> Result<Self, crate::model::ModelError> {
        Ok(Self {
            comparison: Comparison::new(&params, &sensors, data)?,
            params,
            sensors,
            specs: super::calibrate::restarted(specs, x),
            fixed,
        })
    }

    /// Everything of this model refitted together on the whole fit data (the final model's
    /// fit, [`super::calibrate::ITERATIONS`]); `None` where it cannot be simulated.
    pub fn final_fit(&self, data: &Data) -> Option<(Params, Sensors, FitResult)> {
        super::calibrate::run(
            data,
            Part::Fit,
            &self.params,
            &self.sensors,
            self.fixed.clone(),
            self.specs.clone(),
            super::calibrate::ITERATIONS,
        )
    }
}

/// The model parameters among `specs` with their fitted values `x` (sensor variables left out).
pub fn fitted_values(specs: &[Spec], x: &[f64]) -> Vec<(&'static str, f64)> {
    specs
        .iter()
        .zip(x)
        .filter_map(|(s, &v)| match s.target {
            super::fit::Target::Param(n) => Some((n, v)),
            _ => None,
        })
        .collect()
}

/// The findings, the trials and the model they lead to (fitted on the estimation blocks).
#[derive(Clone)]
pub struct Outcome {
    pub findings: Vec<Finding>,
    pub trials: Vec<Trial>,
    pub last: State,
    /// Set when the search stopped in its first round for a better calibration than it was
    /// given (a candidate's refit that ended with its effect switched off, much better than
    /// the model it started from): the search is to start again from it, ranked anew.
    pub restart: Option<State>,
}

/// A refitted candidate to judge: its name, its fitted parameters, its model and its number of
/// extra free parameters.
pub struct Candidate<'a> {
    pub effect: &'static str,
    pub parameters: Vec<(&'static str, f64)>,
    pub comparison: &'a Comparison,
    pub free: usize,
}

/// The significance rule (module documentation) for `candidate` against `current` (whose cost
/// on the selection blocks the noise alone would leave at `noise_floor`): the trial's figures and
/// verdict (accepted or the reasons not).
pub fn judge(
    data: &Data,
    round: usize,
    current: &Comparison,
    noise_floor: f64,
    candidate: Candidate,
) -> Trial {
    let Candidate {
        effect,
        parameters,
        comparison: candidate,
        free,
    } = candidate;
    let rec = data.rec;
    let estimation = data.split.indices(Part::Estimation);
    let selection = data.split.indices(Part::Selection);
    let j0 = current.cost_over(rec, &estimation);
    let v0 = current.cost_over(rec, &selection);
    let b0 = current.body_nrmse_over(rec, &selection);
    let j1 = candidate.cost_over(rec, &estimation);
    let v1 = candidate.cost_over(rec, &selection);
    let b1 = candidate.body_nrmse_over(rec, &selection);
    let n_fit = effective_samples(data, candidate, &estimation);
    let n_sel = effective_samples(data, candidate, &selection);
    let delta_bic = n_fit * (j1 / j0).ln() + free as f64 * n_fit.ln();
    let lr = n_sel * (v0 / v1).ln();
    let mut reasons = Vec::new();
    if delta_bic >= -BIC_MARGIN {
        reasons.push(format!(
            "estimation-block BIC change {delta_bic:.1} > -{BIC_MARGIN}"
        ));
    }
    if lr <= chi2_999(free) {
        reasons.push(format!(
            "selection-block likelihood ratio {lr:.1} <= {:.2}",
            chi2_999(free)
        ));
    }
    let structured = (v0 - noise_floor).max(0.0);
    if v0 - v1 < MIN_SELECTION_REDUCTION * structured || v1 >= v0 {
        reasons.push(if structured > 0.0 {
            format!(
                "selection-block cost reduced by {:.1} % of its {:.4} above the noise (< {:.0} %)",
                100.0 * (v0 - v1) / structured,
                structured,
                100.0 * MIN_SELECTION_REDUCTION
            )
        } else {
            format!(
                "selection-block cost {v0:.4} already at the noise ({noise_floor:.4}); changed by {:+.1e}",
                v1 - v0
            )
        });
    }
    if b1 >= b0 {
        reasons.push("body-channel NRMSE on the selection blocks not reduced".into());
    }
    Trial {
        round,
        effect,
        parameters,
        fit_cost: [j0, j1],
        delta_bic,
        selection_cost: [v0, v1],
        body_nrmse: [b0, b1],
        likelihood_ratio: lr,
        accepted: reasons.is_empty(),
        verdict: if reasons.is_empty() {
            "passes".into()
        } else {
            reasons.join("; ")
        },
    }
}

struct Refit {
    index: usize,
    values: Vec<(&'static str, f64)>,
    state: State,
    free: usize,
}

/// `current` refitted on the estimation blocks with `effect_specs` free beside its own and
/// `effect_fixed` switched on; the state and the fitted values of `effect_specs`.
fn refit_with(
    data: &Data,
    effect_specs: &[Spec],
    effect_fixed: Vec<(&'static str, f64)>,
    current: &State,
) -> Option<(State, Vec<(&'static str, f64)>)> {
    let mut specs = effect_specs.to_vec();
    specs.extend(current.specs.iter().cloned());
    let mut fixed = current.fixed.clone();
    fixed.extend(effect_fixed.iter().copied());
    let (params, sensors, result) = super::calibrate::run(
        data,
        Part::Estimation,
        &current.params,
        &current.sensors,
        fixed.clone(),
        specs.clone(),
        REFIT_ITERATIONS,
    )?;
    let state = State::of_refit(data, params, sensors, &specs, &result.x, fixed).ok()?;
    let mut values = effect_fixed;
    values.extend(fitted_values(effect_specs, &result.x));
    Some((state, values))
}

fn refit(
    data: &Data,
    effect: &dyn Effect,
    ranked: &Ranked,
    current: &State,
    index: usize,
) -> Option<Refit> {
    let effect_specs = effect.parameters(
        &ranked.term,
        ranked.coefficient,
        &current.params,
        data.rec.dt(),
    );
    let free = effect_specs.len().max(1);
    let (state, values) = refit_with(data, &effect_specs, effect.fixed(), current)?;
    Some(Refit {
        index,
        values,
        state,
        free,
    })
}

/// `r`, a refit of `effect` from the model `base`, judged against it ([`judge`]) and refused if
/// the effect finds its values implausible.
fn judge_refit(
    data: &Data,
    round: usize,
    base: &Comparison,
    floor: f64,
    effect: &dyn Effect,
    r: &Refit,
    ctx: &Context,
) -> Trial {
    let mut trial = judge(
        data,
        round,
        base,
        floor,
        Candidate {
            effect: effect.name(),
            parameters: r.values.clone(),
            comparison: &r.state.comparison,
            free: r.free,
        },
    );
    if trial.accepted {
        if let Some(why) = effect.implausible(&r.values, ctx) {
            trial.accepted = false;
            trial.verdict = why;
        }
    }
    trial
}

/// The finding of `effect` (library index `index`) kept from the refit `r` of the model `base`.
fn finding(
    data: &Data,
    effect: &dyn Effect,
    index: usize,
    r: &Refit,
    base: &Comparison,
    ctx: &Context,
) -> Finding {
    let (validation_gain, validation_gain_model) =
        validation_gains(data, base, &r.state.comparison);
    Finding {
        effect: effect.name(),
        index,
        evidence: effect.evidence(&r.values, ctx),
        parameters: r.values.clone(),
        validation_gain,
        validation_gain_model,
    }
}

/// Effective number of independent samples of the body-channel residual over `indices`.
pub fn effective_samples(data: &Data, c: &Comparison, indices: &[usize]) -> f64 {
    let r = c.residual(data.rec, c.body);
    let x: Vec<f64> = indices.iter().map(|&k| r[k]).collect();
    indices.len() as f64 / autocorrelation_time(&x)
}

/// The search starts again from a candidate's refit that ended with its effect off when that is
/// better than the refitted current model by this share of the estimation cost ...
pub const RESTART_GAIN: f64 = 0.01;
/// ... at most this many times in one search.
pub const MAX_RESTARTS: usize = 2;

/// Whether the fitted `values` of `effect` switch it off ([`Effect::off`]: a friction or a tire
/// damping of 0, a bump stop without stiffness).
fn ends_off(effect: &dyn Effect, values: &[(&'static str, f64)]) -> bool {
    let off = effect.off();
    !off.is_empty()
        && off.iter().all(|(name, v)| {
            values
                .iter()
                .find(|(n, _)| n == name)
                .is_some_and(|(_, x)| (x - v).abs() <= 1e-12 * v.abs().max(1.0))
        })
}

/// `state` as the model without `effect` (whose parameters there are `values`): the effect's
/// parameters no longer free and its off values fixed, the rest as it is (not refitted). For a
/// refit whose fitted values switch the effect off, that is the same model.
fn switched_off(effect: &dyn Effect, values: &[(&'static str, f64)], state: &State) -> State {
    let names: Vec<&str> = values.iter().map(|(n, _)| *n).collect();
    let off = effect.off();
    let mut fixed: Vec<(&'static str, f64)> = state
        .fixed
        .iter()
        .filter(|(n, _)| !off.iter().any(|(o, _)| o == n))
        .copied()
        .collect();
    fixed.extend(off);
    State {
        specs: state
            .specs
            .iter()
            .filter(|s| !matches!(s.target, super::fit::Target::Param(n) if names.contains(&n)))
            .cloned()
            .collect(),
        fixed,
        ..state.clone()
    }
}

/// The generic correction fitted on top of a state (its trial in round `round`), with the
/// state it leads to when kept; `None` where it does not apply (a residual at the noise, no
/// term supported).
pub type Unnamed<'r> = &'r (dyn Fn(&State, usize) -> Option<(Trial, Option<State>)> + Sync);

/// Runs the greedy confirmation from `start` (calibrated on the estimation blocks).
pub fn confirm(
    data: &Data,
    library: &[Box<dyn Effect>],
    ranking: &[Ranked],
    start: State,
    may_restart: bool,
) -> Outcome {
    let rec = data.rec;
    let estimation = data.split.indices(Part::Estimation);
    let selection = data.split.indices(Part::Selection);
    let mut current = start;
    let mut findings = Vec::new();
    let mut trials = Vec::new();
    let mut remaining: Vec<&Ranked> = ranking.iter().collect();
    for round in 1..=library.len() {
        if remaining.is_empty() {
            break;
        }
        // The current model refitted as the candidates are, from the same start and with the
        // same iterations (the null candidate): a candidate is judged against that, so that what
        // a refit of a calibration that had not converged gains is not credited to an effect.
        let (null, mut refits) = rayon::join(
            || refit_with(data, &[], vec![], &current),
            || {
                super::fit::par_map(remaining.len(), |i| {
                    let r = remaining[i];
                    refit(data, library[r.effect].as_ref(), r, &current, i)
                })
            },
        );
        let cost = |s: &State| s.comparison.cost_over(rec, &estimation);
        if let Some((null, _)) = null {
            if cost(&null) < cost(&current) {
                current = null;
            }
        }
        // A candidate whose refit ends with its effect switched off (its parameter at 0) found a
        // better calibration, not the effect. Before any finding, when that model (without the
        // effect) is much better than the refitted current one, the search starts again from it:
        // the other candidates' refits started from a worse place, their ranking from its
        // residual.
        let off: Vec<(usize, State)> = refits
            .iter()
            .enumerate()
            .filter_map(|(i, r)| {
                let r = r.as_ref()?;
                let effect = library[remaining[i].effect].as_ref();
                ends_off(effect, &r.values).then(|| (i, switched_off(effect, &r.values, &r.state)))
            })
            .collect();
        if let Some((i, better)) = off
            .iter()
            .filter(|(_, s)| cost(s) < (1.0 - RESTART_GAIN) * cost(&current))
            .min_by(|a, b| cost(&a.1).total_cmp(&cost(&b.1)))
        {
            if may_restart && findings.is_empty() {
                trials.push(Trial::not_simulated(
                    round,
                    library[remaining[*i].effect].name(),
                    "the refit ends with the effect switched off at a much better calibration: the search starts again from it",
                ));
                return Outcome {
                    findings,
                    trials,
                    last: current,
                    restart: Some(better.clone()),
                };
            }
        }
        for (i, _) in &off {
            refits[*i] = None;
        }
        let cur = &current.comparison;
        // Each candidate judged on the residual of the model it is added to (a friction's two
        // sides, a bump stop's share of the samples, the evidence).
        let ctx = &super::locate::context(rec, cur, &data.split);
        let (_, floor) = super::noise::selection_noise(data, cur);
        let j0 = cur.cost_over(rec, &estimation);
        let v0 = cur.cost_over(rec, &selection);
        let b0 = cur.body_nrmse_over(rec, &selection);
        let mut best: Option<(f64, Refit)> = None;
        for (i, r) in refits.into_iter().enumerate() {
            let effect = library[remaining[i].effect].as_ref();
            let Some(r) = r else {
                let why = if off.iter().any(|(j, _)| *j == i) {
                    "the refit ends with the effect switched off: a better calibration, not the effect"
                } else {
                    "the refit could not be simulated"
                };
                trials.push(Trial {
                    fit_cost: [j0, f64::NAN],
                    selection_cost: [v0, f64::NAN],
                    body_nrmse: [b0, f64::NAN],
                    ..Trial::not_simulated(round, effect.name(), why)
                });
                continue;
            };
            let mut trial = judge_refit(data, round, cur, floor, effect, &r, ctx);
            let (accepted, v1) = (trial.accepted, trial.selection_cost[1]);
            trial.accepted = false;
            trials.push(trial);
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
        let effect = library[chosen].as_ref();
        if let Some(t) = trials
            .iter_mut()
            .rev()
            .find(|t| t.round == round && t.effect == effect.name())
        {
            t.accepted = true;
            t.verdict = "kept".into();
        }
        findings.push(finding(data, effect, chosen, &r, &current.comparison, ctx));
        current = r.state;
        remaining.retain(|c| c.effect != chosen && !hopeless.contains(&c.effect));
    }
    let round = trials.iter().map(|t| t.round).max().unwrap_or(0) + 1;
    (current, findings) = recheck(data, library, current, findings, &mut trials, (round, 2));
    Outcome {
        findings,
        trials,
        last: current,
        restart: None,
    }
}

/// The named findings of `outcome` held against the generic correction kept on top of them
/// (module documentation): each taken out of `outcome.last`, the correction fitted again from
/// what is left (`unnamed`), and the finding refitted on top of that and judged against it.
/// Returns the findings that fail (the correction stands in for them), by index, and the
/// trials of the checks.
pub fn against_correction(
    data: &Data,
    library: &[Box<dyn Effect>],
    outcome: &Outcome,
    unnamed: Unnamed,
    round: usize,
) -> (Vec<usize>, Vec<Trial>) {
    let last = &outcome.last;
    let checks = super::fit::par_map(outcome.findings.len(), |i| {
        let f = &outcome.findings[i];
        let effect = library.get(f.index)?.as_ref();
        let reduced = without(data, effect, f, last)?;
        let (_, corrected) = unnamed(&reduced, round)?;
        let corrected = corrected?;
        let names: Vec<&str> = f.parameters.iter().map(|(n, _)| *n).collect();
        let effect_specs: Vec<Spec> = last
            .specs
            .iter()
            .filter(|s| matches!(s.target, super::fit::Target::Param(n) if names.contains(&n)))
            .cloned()
            .collect();
        let (with, values) = refit_with(data, &effect_specs, effect.fixed(), &corrected)?;
        let (_, floor) = super::noise::selection_noise(data, &corrected.comparison);
        let mut trial = judge(
            data,
            round,
            &corrected.comparison,
            floor,
            Candidate {
                effect: f.effect,
                parameters: values,
                comparison: &with.comparison,
                free: effect_specs.len().max(1),
            },
        );
        trial.verdict = format!(
            "on top of the generic correction fitted without it: {}",
            if trial.accepted {
                "still passes".to_string()
            } else {
                format!(
                    "{}; the correction stands in for it: dropped",
                    trial.verdict
                )
            }
        );
        Some(trial)
    });
    let mut dropped = Vec::new();
    let mut trials = Vec::new();
    for (i, trial) in checks.into_iter().enumerate() {
        // A finding whose check could not be made (the correction does not even apply without
        // it) stays.
        let Some(trial) = trial else {
            continue;
        };
        if !trial.accepted {
            dropped.push(i);
        }
        trials.push(trial);
    }
    (dropped, trials)
}

/// `state` without the findings `dropped` of `findings` (each switched off, the rest
/// refitted), or `None` if that cannot be simulated.
pub fn without_all(
    data: &Data,
    library: &[Box<dyn Effect>],
    findings: &[Finding],
    dropped: &[usize],
    state: &State,
) -> Option<State> {
    let mut state = state.clone();
    for &i in dropped {
        let f = &findings[i];
        state = without(data, library.get(f.index)?.as_ref(), f, &state)?;
    }
    Some(state)
}

/// `state` with the finding `f` (of `effect`) switched off and the rest refitted on the
/// estimation blocks; `None` if that cannot be simulated.
fn without(data: &Data, effect: &dyn Effect, f: &Finding, state: &State) -> Option<State> {
    let State { specs, fixed, .. } = switched_off(effect, &f.parameters, state);
    let (params, sensors, result) = super::calibrate::run(
        data,
        Part::Estimation,
        &state.params,
        &state.sensors,
        fixed.clone(),
        specs.clone(),
        REFIT_ITERATIONS,
    )?;
    State::of_refit(data, params, sensors, &specs, &result.x, fixed).ok()
}

/// Every kept finding checked again once the others are in (diagnosis.md: several effects at
/// once): each is switched off and the rest refitted; the model with it must still pass the
/// significance rule against that one. The finding that fails by most (the least selection cost
/// it buys) is dropped and the rest checked again, until all pass or fewer than `at_least`
/// are left (2 after the greedy search, where a lone finding has just passed against the model
/// without it; 1 after the model it was found on has changed). A generic correction among them
/// (no library effect) is not checked and stays. Returns the model and the findings left; the
/// trials of the checks are appended to `trials`.
pub fn recheck(
    data: &Data,
    library: &[Box<dyn Effect>],
    mut current: State,
    mut findings: Vec<Finding>,
    trials: &mut Vec<Trial>,
    (round, at_least): (usize, usize),
) -> (State, Vec<Finding>) {
    while findings.len() >= at_least.max(1) {
        let reduced = super::fit::par_map(findings.len(), |i| {
            let effect = library.get(findings[i].index)?;
            without(data, effect.as_ref(), &findings[i], &current)
        });
        let mut weakest: Option<(f64, usize, State)> = None;
        for (i, reduced) in reduced.into_iter().enumerate() {
            let f = &findings[i];
            let (Some(reduced), Some(effect)) = (reduced, library.get(f.index)) else {
                continue;
            };
            let (_, floor) = super::noise::selection_noise(data, &reduced.comparison);
            let effect = effect.as_ref();
            let free = f
                .parameters
                .iter()
                .filter(|(n, _)| !effect.fixed().iter().any(|(m, _)| m == n))
                .count()
                .max(1);
            let mut trial = judge(
                data,
                round,
                &reduced.comparison,
                floor,
                Candidate {
                    effect: f.effect,
                    parameters: f.parameters.clone(),
                    comparison: &current.comparison,
                    free,
                },
            );
            trial.verdict = format!(
                "checked again with the other findings in: {}",
                if trial.accepted {
                    "still passes"
                } else {
                    trial.verdict.as_str()
                }
            );
            let gain = trial.selection_cost[0] - trial.selection_cost[1];
            let failed = !trial.accepted;
            trials.push(trial);
            if failed && weakest.as_ref().is_none_or(|(g, _, _)| gain < *g) {
                weakest = Some((gain, i, reduced));
            }
        }
        let Some((_, i, reduced)) = weakest else {
            break;
        };
        // Only the weakest goes; the others are checked again without it.
        let dropped = findings.remove(i).effect;
        if let Some(t) = trials
            .iter_mut()
            .rev()
            .find(|t| t.round == round && t.effect == dropped)
        {
            t.verdict.push_str("; dropped");
        }
        current = reduced;
    }
    (current, findings)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnosis::compare::Sensors;
    use crate::diagnosis::split::Split;
    use crate::diagnosis::synthetic::Setup;

    #[test]
    fn the_chi_square_points_leave_a_thousandth_above_them() {
        // P(X > x) for X ~ chi-square(p), integrated here from the density (Simpson's rule), an
        // independent check of the table.
        fn tail(p: usize, x: f64) -> f64 {
            let k = p as f64 / 2.0;
            // ln Gamma(k) for k a multiple of 1/2.
            let ln_gamma = if p.is_multiple_of(2) {
                (1..(p / 2)).map(|i| (i as f64).ln()).sum::<f64>()
            } else {
                let mut g = 0.5 * std::f64::consts::PI.ln();
                let mut a = 0.5;
                while a < k - 1e-9 {
                    g += a.ln();
                    a += 1.0;
                }
                g
            };
            let density = |t: f64| ((k - 1.0) * t.ln() - 0.5 * t - k * 2f64.ln() - ln_gamma).exp();
            let (hi, n) = (x + 200.0, 200_000);
            let h = (hi - x) / n as f64;
            let mut sum = density(x) + density(hi);
            for i in 1..n {
                sum += density(x + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
            }
            sum * h / 3.0
        }
        for p in 1..=8 {
            let q = tail(p, chi2_999(p));
            assert!((q - 1e-3).abs() < 2e-5, "p {p}: {q}");
        }
    }

    /// A car with strut friction `friction`, recorded: (the recording, the true parameters).
    fn friction_case(friction: f64, seed: u64) -> (crate::diagnosis::recording::Recording, Params) {
        let truth = Params {
            friction_force: friction,
            solver_step: 0.002,
            ..Params::plausible()
        };
        (
            Setup::car(truth.clone(), 30.0, 100.0, 0.02, seed).record(),
            truth,
        )
    }

    #[test]
    fn an_effect_that_is_there_passes_and_one_that_is_not_fails() {
        let (rec, truth) = friction_case(60.0, 41);
        let data = Data {
            rec: &rec,
            other: None,
            split: Split::new(&rec, 0.3).unwrap(),
        };
        let n = rec.channels.len();
        let without = Params {
            friction_force: 0.0,
            ..truth.clone()
        };
        let cmp = |p: &Params| Comparison::new(p, &Sensors::identity(n), &data).unwrap();
        let (current, with) = (cmp(&without), cmp(&truth));
        let (_, floor) = crate::diagnosis::noise::selection_noise(&data, &current);
        let judged = |current: &Comparison, candidate: &Comparison| {
            judge(
                &data,
                1,
                current,
                floor,
                Candidate {
                    effect: "strut_friction",
                    parameters: vec![("friction.force", 60.0)],
                    comparison: candidate,
                    free: 1,
                },
            )
        };
        let real = judged(&current, &with);
        assert!(real.accepted, "{real:?}");
        assert!(real.delta_bic < -BIC_MARGIN && real.likelihood_ratio > chi2_999(1));
        // The same friction on a car that has none makes both blocks worse.
        let (rec, clean) = friction_case(0.0, 42);
        let data = Data {
            rec: &rec,
            other: None,
            split: Split::new(&rec, 0.3).unwrap(),
        };
        let cmp = |p: &Params| Comparison::new(p, &Sensors::identity(n), &data).unwrap();
        let spurious = Params {
            friction_force: 60.0,
            ..clean.clone()
        };
        let (current, candidate) = (cmp(&clean), cmp(&spurious));
        let (_, floor) = crate::diagnosis::noise::selection_noise(&data, &current);
        let trial = judge(
            &data,
            1,
            &current,
            floor,
            Candidate {
                effect: "strut_friction",
                parameters: vec![("friction.force", 60.0)],
                comparison: &candidate,
                free: 1,
            },
        );
        assert!(!trial.accepted, "{trial:?}");
        assert!(trial.verdict.contains("BIC") && trial.verdict.contains("likelihood ratio"));
        // A change that gains less than its degrees of freedom buy by chance: a candidate equal
        // to the current model with 8 parameters fails the likelihood-ratio test.
        let same = judge(
            &data,
            1,
            &current,
            floor,
            Candidate {
                effect: "generic_correction",
                parameters: vec![],
                comparison: &current,
                free: 8,
            },
        );
        assert!(
            !same.accepted && same.likelihood_ratio.abs() < 1e-9,
            "{same:?}"
        );
    }

    #[test]
    fn a_finding_is_confirmed_from_a_twentieth_of_the_body_error() {
        let f = |gain: f64| Finding {
            effect: "strut_friction",
            index: 0,
            parameters: vec![],
            evidence: String::new(),
            validation_gain: gain,
            validation_gain_model: gain,
        };
        assert!(f(0.05).confirmed() && f(0.4).confirmed());
        assert!(!f(0.049).confirmed() && !f(-0.2).confirmed() && !f(f64::NAN).confirmed());
    }
}
