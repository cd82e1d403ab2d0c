//! Bounded nonlinear least squares of model parameters and sensor nuisances against the
//! recording: Levenberg-Marquardt (Marquardt's diagonal scaling) in transformed variables (the
//! logarithm for positive physical parameters, a scaled value otherwise), with box bounds by an
//! active set and projection, forward-difference Jacobians whose model columns are simulated in
//! parallel threads and whose sensor columns reuse one simulation, and damped steps of which the
//! one that would follow a rejection is simulated beside the current one on an idle thread (the
//! fit takes the steps a fit trying them in turn takes). Standard errors come from the
//! Jacobian at the optimum, inflated for the residuals' autocorrelation; the collinearity
//! analysis of the same Jacobian names what the data cannot tell apart.
//!
//! The residuals are every recorded channel over the chosen fit samples, each channel's offset
//! profiled out, normalized by the channel's measured rms and the square root of the sample
//! count, so the cost is the sum over channels of the squared NRMSE.

use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::{DMatrix, DVector, SymmetricEigen};

use crate::model::Params;
use crate::variables::set_parameter;

use super::compare::{predict_channel_at, simulate, Sensors, SimRun};
use super::recording::Recording;
use super::stats::{autocorrelation_time, rms};

/// What a free variable of a fit acts on.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// A model parameter by its FMI name.
    Param(&'static str),
    /// The gain of recorded channel `i`.
    Gain(usize),
    /// The delay \[s\] of recorded channel `i` against the road.
    Delay(usize),
}

/// How a variable is transformed for the optimizer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Transform {
    /// `u = ln(x)`: for positive physical parameters (a relative step is natural).
    Log,
    /// `u = x / scale`.
    Linear(f64),
}

/// A soft prior on a free variable: normal in its transformed variable (log-normal for a
/// [`Transform::Log`] one), around `centre` with the standard deviation `sd` in transformed units
/// (for a log-scaled parameter, `ln(1 + tolerance)`: 0.26 for a tolerance of 30 %). The fit
/// minimizes the data's cost plus the prior's penalty weighted by the residual variance, as a
/// posterior would: strong evidence overrules it, a direction the data cannot see keeps it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prior {
    /// The prior's centre, in the variable's own units.
    pub centre: f64,
    /// Its standard deviation in transformed units.
    pub sd: f64,
}

/// One free variable: target, start value, bounds, transform and an optional soft prior.
#[derive(Debug, Clone, PartialEq)]
pub struct Spec {
    pub target: Target,
    pub initial: f64,
    pub lower: f64,
    pub upper: f64,
    pub transform: Transform,
    pub prior: Option<Prior>,
}

impl Spec {
    pub fn param(name: &'static str, initial: f64, lower: f64, upper: f64, t: Transform) -> Self {
        Self {
            target: Target::Param(name),
            initial,
            lower,
            upper,
            transform: t,
            prior: None,
        }
    }

    /// The same variable with a soft prior around `centre` of `sd` in transformed units.
    pub fn with_prior(self, centre: f64, sd: f64) -> Self {
        Self {
            prior: Some(Prior { centre, sd }),
            ..self
        }
    }

    /// The prior's tolerance as a share of its centre (`e^sd - 1` on a log scale), NaN without
    /// a prior.
    pub fn prior_tolerance(&self) -> f64 {
        self.prior.map_or(f64::NAN, |p| match self.transform {
            Transform::Log => p.sd.exp_m1(),
            Transform::Linear(scale) => p.sd * scale / p.centre.abs().max(f64::MIN_POSITIVE),
        })
    }

    /// How many of its prior's standard deviations `x` lies from the prior's centre (0 without
    /// a prior).
    pub fn prior_z(&self, x: f64) -> f64 {
        self.prior
            .map_or(0.0, |p| (self.to_u(x) - self.to_u(p.centre)) / p.sd)
    }

    fn to_u(&self, x: f64) -> f64 {
        match self.transform {
            Transform::Log => x.max(f64::MIN_POSITIVE).ln(),
            Transform::Linear(s) => x / s,
        }
    }

    fn to_x(&self, u: f64) -> f64 {
        match self.transform {
            Transform::Log => u.exp(),
            Transform::Linear(s) => u * s,
        }
    }

    /// `dx / du` at `x` (standard errors from the transformed covariance).
    fn dx_du(&self, x: f64) -> f64 {
        match self.transform {
            Transform::Log => x,
            Transform::Linear(s) => s,
        }
    }

    /// The parameter's name in the report: its FMI name, or `CHANNEL.gain` / `CHANNEL.delay_s`.
    pub fn name(&self, rec: &Recording) -> String {
        match &self.target {
            Target::Param(n) => (*n).to_string(),
            Target::Gain(i) => format!("{}.gain", rec.channels[*i].0.name()),
            Target::Delay(i) => format!("{}.delay_s", rec.channels[*i].0.name()),
        }
    }

    fn is_sensor(&self) -> bool {
        !matches!(self.target, Target::Param(_))
    }
}

/// `base` with `fixed` and the parameter specs at `x` applied; `None` if not physical.
pub fn apply(
    base: &Params,
    fixed: &[(&'static str, f64)],
    specs: &[Spec],
    x: &[f64],
) -> Option<Params> {
    let mut p = base.clone();
    for (name, v) in fixed {
        set_parameter(&mut p, name, *v).ok()?;
    }
    for (s, v) in specs.iter().zip(x) {
        if let Target::Param(name) = s.target {
            set_parameter(&mut p, name, *v).ok()?;
        }
    }
    p.validate().ok()?;
    Some(p)
}

/// `sensors` with the sensor specs at `x` applied.
pub fn apply_sensors(sensors: &Sensors, specs: &[Spec], x: &[f64]) -> Sensors {
    let mut out = sensors.clone();
    for (s, v) in specs.iter().zip(x) {
        match s.target {
            Target::Gain(i) => out.gain[i] = *v,
            Target::Delay(i) => out.delay_s[i] = *v,
            Target::Param(_) => {}
        }
    }
    out
}

/// A least-squares problem on the fit recording.
pub struct Problem<'a> {
    pub rec: &'a Recording,
    /// The samples whose residuals enter the cost (ascending).
    pub indices: Vec<usize>,
    pub base: Params,
    /// Sensors the sensor specs start from (and that stay for the channels not fitted).
    pub sensors: Sensors,
    pub fixed: Vec<(&'static str, f64)>,
    pub specs: Vec<Spec>,
    weights: Vec<f64>,
    end: usize,
}

impl<'a> Problem<'a> {
    pub fn new(
        rec: &'a Recording,
        indices: Vec<usize>,
        base: Params,
        sensors: Sensors,
        fixed: Vec<(&'static str, f64)>,
        specs: Vec<Spec>,
    ) -> Self {
        let norm = (indices.len().max(1) as f64).sqrt();
        let weights = rec
            .channels
            .iter()
            .map(|(_, m)| {
                let values: Vec<f64> = indices.iter().map(|&k| m[k]).collect();
                1.0 / (rms(&values).max(1e-300) * norm)
            })
            .collect();
        let last = indices.last().map_or(2, |k| k + 1);
        // A band-limited channel's prediction is filtered over the extent its recorded channel
        // was (to the filters' restart, or the end): a shorter series would end its filter on
        // the fit's last samples.
        let end = if rec.bands.iter().any(Option::is_some) {
            match rec.filter_restart {
                Some(b) if last <= b => b,
                _ => rec.len(),
            }
        } else {
            last
        };
        Self {
            rec,
            indices,
            base,
            sensors,
            fixed,
            specs,
            weights,
            end,
        }
    }

    pub fn params(&self, x: &[f64]) -> Option<Params> {
        apply(&self.base, &self.fixed, &self.specs, x)
    }

    pub fn sensors_at(&self, x: &[f64]) -> Sensors {
        apply_sensors(&self.sensors, &self.specs, x)
    }

    fn simulate(&self, x: &[f64]) -> Option<SimRun> {
        simulate(&self.params(x)?, self.rec, self.end).ok()
    }

    /// Channel `i` as its sensor would record `sim`, at the fit's samples only.
    fn prediction(&self, sim: &SimRun, sensors: &Sensors, i: usize) -> Vec<f64> {
        predict_channel_at(self.rec, sim, sensors, i, self.indices.iter().copied())
    }

    /// Residual of channel `i` from its prediction at the fit's samples, offset profiled,
    /// weighted.
    fn channel_residuals(&self, pred: &[f64], i: usize, out: &mut Vec<f64>) {
        let m = &self.rec.channels[i].1;
        let n = self.indices.len().max(1) as f64;
        let samples = || self.indices.iter().zip(pred);
        let offset = samples().map(|(&k, p)| m[k] - p).sum::<f64>() / n;
        let w = self.weights[i];
        out.extend(samples().map(|(&k, p)| (m[k] - p - offset) * w));
    }

    fn residuals_of(&self, sim: &SimRun, sensors: &Sensors) -> Vec<f64> {
        let channels = self.rec.channels.len();
        let mut out = Vec::with_capacity(self.indices.len() * channels);
        for i in 0..channels {
            self.channel_residuals(&self.prediction(sim, sensors, i), i, &mut out);
        }
        out
    }

    /// Weighted residuals at `x`; `None` where the model cannot be simulated.
    pub fn residuals(&self, x: &[f64]) -> Option<Vec<f64>> {
        let sim = self.simulate(x)?;
        Some(self.residuals_of(&sim, &self.sensors_at(x)))
    }

    /// Residuals with only channel `i`'s sensor changed (the others kept from `base`).
    fn with_sensor(&self, sim: &SimRun, sensors: &Sensors, i: usize, base: &[f64]) -> Vec<f64> {
        let n = self.indices.len();
        let mut out = base.to_vec();
        let pred = self.prediction(sim, sensors, i);
        let mut column = Vec::with_capacity(n);
        self.channel_residuals(&pred, i, &mut column);
        out[i * n..(i + 1) * n].copy_from_slice(&column);
        out
    }
}

/// Which bound an estimate ended at.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    Lower,
    Upper,
}

/// The result of a fit.
#[derive(Debug, Clone)]
pub struct FitResult {
    pub x: Vec<f64>,
    /// Sum of squared weighted residuals (sum over channels of the squared NRMSE), the priors'
    /// penalty not included.
    pub cost: f64,
    /// The priors' penalty at `x`: the sum of each prior's `z^2` (0 without priors).
    pub prior_penalty: f64,
    pub iterations: usize,
    /// Simulations of the fit as tried in turn (steps simulated early and not needed are not
    /// counted).
    pub evaluations: usize,
    /// Damped steps simulated that did not lower the cost.
    pub rejected: usize,
    /// Damped steps simulated ahead, beside the step tried before them, by an idle thread of the
    /// pool (0 when none was idle: then each is simulated after its predecessor, if needed).
    pub ahead: usize,
    /// Standard errors of `x` (NaN where the information matrix is singular).
    pub sd: Vec<f64>,
    /// The bound each estimate ended at, if any.
    pub at_bound: Vec<Option<Bound>>,
    /// Jacobian of the weighted residuals in the transformed variables at the optimum.
    pub jacobian: DMatrix<f64>,
    /// Each variable's prior information on the scale of the weighted residuals (`sigma2 /
    /// sd^2`, 0 without a prior): the rows a prior adds below [`FitResult::jacobian`].
    pub prior_information: Vec<f64>,
    /// Residual variance per sample times the autocorrelation time (the covariance's factor).
    pub sigma2: f64,
}

impl FitResult {
    /// The Jacobian with a row below it per prior (`sqrt(prior_information)` on its variable's
    /// column): the information of data and priors together, for the collinearity analysis (a
    /// direction a prior holds is not one the fit leaves free).
    pub fn information_jacobian(&self) -> DMatrix<f64> {
        let priors: Vec<(usize, f64)> = self
            .prior_information
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, p)| *p > 0.0)
            .collect();
        let (rows, m) = self.jacobian.shape();
        let mut out = self.jacobian.clone().resize(rows + priors.len(), m, 0.0);
        for (k, (j, p)) in priors.into_iter().enumerate() {
            out[(rows + k, j)] = p.sqrt();
        }
        out
    }
}

fn cost_of(r: &[f64]) -> f64 {
    r.iter().map(|v| v * v).sum()
}

/// `f` over `0..n` on rayon's work-stealing pool, results in order. Nested calls (a candidate's
/// refit inside the round's parallel refits, its Jacobian columns inside that) share the pool, so
/// a thread whose own work is done takes columns of a longer fit instead of idling.
pub fn par_map<T: Send, F: Fn(usize) -> T + Sync + Send>(n: usize, f: F) -> Vec<T> {
    use rayon::prelude::*;
    (0..n).into_par_iter().map(f).collect()
}

/// Step of the forward differences in the transformed variables.
const DIFFERENCE_STEP: f64 = 1e-4;

/// The Jacobian in transformed variables at `u` (residuals `r` there): model columns by new
/// simulations (in parallel), sensor columns from the one simulation `sim`.
fn jacobian(problem: &Problem, u: &[f64], r: &[f64], sim: &SimRun) -> Option<DMatrix<f64>> {
    let specs = &problem.specs;
    let m = specs.len();
    let x: Vec<f64> = specs.iter().zip(u).map(|(s, &v)| s.to_x(v)).collect();
    let step = |j: usize| {
        let s = &specs[j];
        let upper = s.to_u(s.upper);
        if u[j] + DIFFERENCE_STEP > upper {
            -DIFFERENCE_STEP
        } else {
            DIFFERENCE_STEP
        }
    };
    let moved = |j: usize, h: f64| {
        let mut xp = x.clone();
        xp[j] = specs[j].to_x(u[j] + h);
        xp
    };
    let model: Vec<usize> = (0..m).filter(|&j| !specs[j].is_sensor()).collect();
    let columns = par_map(model.len(), |c| {
        let j = model[c];
        let h = step(j);
        problem.residuals(&moved(j, h)).map(|rp| (j, h, rp))
    });
    let mut jac = DMatrix::<f64>::zeros(r.len(), m);
    for column in columns {
        let (j, h, rp) = column?;
        for (i, (a, b)) in rp.iter().zip(r).enumerate() {
            jac[(i, j)] = (a - b) / h;
        }
    }
    for j in (0..m).filter(|&j| specs[j].is_sensor()) {
        let h = step(j);
        let xp = moved(j, h);
        let (Target::Gain(i) | Target::Delay(i)) = specs[j].target else {
            unreachable!()
        };
        let rp = problem.with_sensor(sim, &problem.sensors_at(&xp), i, r);
        for (row, (a, b)) in rp.iter().zip(r).enumerate() {
            jac[(row, j)] = (a - b) / h;
        }
    }
    Some(jac)
}

/// Levenberg-Marquardt on `problem` from its specs' initial values, at most `max_iterations`,
/// ended by [`STEP_TOLERANCE`] (or a relative cost gain below 1e-9).
pub fn fit(problem: &Problem, max_iterations: usize) -> Option<FitResult> {
    fit_to(problem, max_iterations, STEP_TOLERANCE)
}

/// The soft priors of `specs` in transformed units: (centre, precision `1 / sd^2`) per
/// variable, `None` where it has none.
fn priors_of(specs: &[Spec]) -> Vec<Option<(f64, f64)>> {
    specs
        .iter()
        .map(|s| {
            s.prior
                .map(|p| (s.to_u(p.centre), 1.0 / (p.sd * p.sd).max(1e-300)))
        })
        .collect()
}

/// The priors' penalty `sum ((u - centre) / sd)^2` at `u` (transformed units).
fn penalty_at(priors: &[Option<(f64, f64)>], u: &[f64]) -> f64 {
    priors
        .iter()
        .zip(u)
        .map(|(p, &v)| p.map_or(0.0, |(c, precision)| precision * (v - c) * (v - c)))
        .sum()
}

/// Times the effective sample count of a fit with priors is estimated again from the residual
/// of the fit it led to.
const REWEIGHTS: usize = 2;

/// [`fit`] ended by a step below `step_tolerance` standard errors.
///
/// With soft priors ([`Prior`]) the fit minimizes `n ln(cost) + penalty`, n the residual's
/// effective sample count (its degrees of freedom over its autocorrelation time,
/// [`residual_variance`]): the posterior of the parameters with the data's noise level profiled
/// out, estimated from the residual itself. Its Gauss-Newton step is that of `cost + w penalty`
/// with `w = cost / n`, the residual variance per independent sample where the fit stands, so the
/// priors weigh more while the model fits badly and less as it improves. n is taken at the start
/// and estimated again, at most [`REWEIGHTS`] times, when the fit it led to has a residual whose
/// autocorrelation leaves it more than a factor 2 away. Without priors this is least squares.
fn fit_to(problem: &Problem, max_iterations: usize, step_tolerance: f64) -> Option<FitResult> {
    let specs = &problem.specs;
    let m = specs.len();
    let channels = problem.rec.channels.len();
    let lo: Vec<f64> = specs.iter().map(|s| s.to_u(s.lower)).collect();
    let hi: Vec<f64> = specs.iter().map(|s| s.to_u(s.upper)).collect();
    let clamp = |u: &mut [f64]| {
        for j in 0..m {
            u[j] = u[j].clamp(lo[j], hi[j]);
        }
    };
    let to_x = |u: &[f64]| -> Vec<f64> { specs.iter().zip(u).map(|(s, &v)| s.to_x(v)).collect() };
    let priors = priors_of(specs);
    let has_priors = priors.iter().any(Option::is_some);
    let mut u: Vec<f64> = specs.iter().map(|s| s.to_u(s.initial)).collect();
    clamp(&mut u);
    let mut sim = problem.simulate(&to_x(&u))?;
    let mut r = problem.residuals_of(&sim, &problem.sensors_at(&to_x(&u)));
    let mut cost = cost_of(&r);
    let mut effective = if has_priors {
        cost / residual_variance(&r, channels, m).max(f64::MIN_POSITIVE)
    } else {
        0.0
    };
    let objective_of = |cost: f64, effective: f64, u: &[f64]| {
        if has_priors {
            effective * cost.max(f64::MIN_POSITIVE).ln() + penalty_at(&priors, u)
        } else {
            cost
        }
    };
    let mut reweights = 0;
    let mut objective = objective_of(cost, effective, &u);
    let mut evaluations = 1;
    let mut rejected = 0;
    let mut ahead = 0;
    let mut lambda = 1e-3;
    let mut iterations = 0;
    let mut jac = DMatrix::<f64>::zeros(r.len(), m);
    let mut fresh = false;
    let mut last_step_within_error = false;
    // At a converged fit whose residual's effective sample count has moved far from the one the
    // objective counts: the count estimated again, and the fit goes on from there.
    let mut reweighted = |r: &[f64], u: &[f64], effective: &mut f64, objective: &mut f64| {
        if !has_priors || reweights >= REWEIGHTS {
            return false;
        }
        let cost = cost_of(r);
        let now = cost / residual_variance(r, channels, m).max(f64::MIN_POSITIVE);
        if (0.5..=2.0).contains(&(now / effective.max(1e-300))) {
            return false;
        }
        reweights += 1;
        *effective = now;
        *objective = objective_of(cost, now, u);
        true
    };
    while iterations < max_iterations && m > 0 {
        iterations += 1;
        jac = jacobian(problem, &u, &r, &sim)?;
        fresh = true;
        evaluations += specs.iter().filter(|s| !s.is_sensor()).count();
        let mut jtj = jac.transpose() * &jac;
        let mut g = jac.transpose() * DVector::from_column_slice(&r);
        // The priors weighed by the residual variance per independent sample here.
        let weight = if has_priors { cost / effective } else { 0.0 };
        for (j, p) in priors.iter().enumerate() {
            if let Some((c, precision)) = p {
                jtj[(j, j)] += weight * precision;
                g[j] += weight * precision * (u[j] - c);
            }
        }
        // Active set: a variable at a bound whose descent direction leaves the box stays there.
        let free: Vec<usize> = (0..m)
            .filter(|&j| {
                let at_lo = u[j] <= lo[j] + 1e-12 && g[j] > 0.0;
                let at_hi = u[j] >= hi[j] - 1e-12 && g[j] < 0.0;
                !(at_lo || at_hi)
            })
            .collect();
        if free.is_empty() {
            break;
        }
        // Converged when the undamped Gauss-Newton step, the way to the optimum of the local
        // quadratic, is within a small share of every standard error: trial steps would only
        // re-simulate the same fit. A variable the residuals do not depend on here (a bump stop
        // the travel never reaches) has no step and no error, and is left out of the test.
        let informed: Vec<usize> = free
            .iter()
            .copied()
            .filter(|&j| jtj[(j, j)] > NO_INFORMATION)
            .collect();
        let inverse = free_inverse(&jtj, &informed);
        if let Some(inverse) = &inverse {
            let sigma2 = residual_variance(&r, channels, m);
            let gauss_newton: Vec<f64> = (0..informed.len())
                .map(|p| {
                    -(0..informed.len())
                        .map(|q| inverse[(p, q)] * g[informed[q]])
                        .sum::<f64>()
                })
                .collect();
            if within_error(inverse, sigma2, &gauss_newton, step_tolerance) {
                if reweighted(&r, &u, &mut effective, &mut objective) {
                    continue;
                }
                break;
            }
        }
        // The damped steps of this iteration, tried in turn until one lowers the objective.
        // The step after a rejection depends on the damping only, so it is known before the
        // rejection and simulated beside the current one whenever a thread of the pool is
        // idle: the fit takes the same steps as one tried strictly in turn.
        let evaluate = |un: &[f64]| -> Option<(SimRun, Vec<f64>, f64, f64)> {
            let xn = to_x(un);
            let sn = problem.simulate(&xn)?;
            let rn = problem.residuals_of(&sn, &problem.sensors_at(&xn));
            let cn = cost_of(&rn);
            let on = objective_of(cn, effective, un);
            (on < objective).then_some((sn, rn, cn, on))
        };
        let damped = |lambda: f64, attempt: usize| {
            damped_step(&u, &jtj, &g, &free, (&lo, &hi), lambda, attempt)
        };
        let mut improved = false;
        let mut converged = false;
        let mut next = damped(lambda, 0);
        let mut known = None;
        loop {
            let current = match next {
                Step::Trial(current) => current,
                Step::Negligible => {
                    converged = true;
                    break;
                }
                Step::Exhausted => break,
            };
            let following = damped(current.lambda * 4.0, current.attempt + 1);
            let (outcome, speculated) = match known.take() {
                Some(outcome) => (outcome, None),
                None => {
                    let (accepted, done) = (AtomicBool::new(false), AtomicBool::new(false));
                    let (outcome, speculated) = rayon::join(
                        || {
                            let outcome = evaluate(&current.u);
                            accepted.store(outcome.is_some(), Ordering::Release);
                            done.store(true, Ordering::Release);
                            outcome
                        },
                        // Not stolen by an idle thread, this runs after the current step on the
                        // same thread, and only if that step was rejected.
                        || match &following {
                            Step::Trial(t) if !accepted.load(Ordering::Acquire) => {
                                let beside = !done.load(Ordering::Acquire);
                                Some((evaluate(&t.u), beside))
                            }
                            _ => None,
                        },
                    );
                    ahead += usize::from(speculated.as_ref().is_some_and(|s| s.1));
                    (outcome, speculated.map(|s| s.0))
                }
            };
            evaluations += 1;
            let Some((sn, rn, cn, on)) = outcome else {
                rejected += 1;
                next = following;
                known = speculated;
                continue;
            };
            // The objective's relative gain: the cost's, or per effective sample with priors
            // (about the relative gain of the cost).
            let relative = if has_priors {
                (objective - on) / effective.max(1e-300)
            } else {
                (objective - on) / objective.max(1e-300)
            };
            let sigma2 = residual_variance(&rn, channels, m);
            let taken: Vec<f64> = informed.iter().map(|&j| current.u[j] - u[j]).collect();
            let small = inverse
                .as_ref()
                .is_some_and(|inverse| within_error(inverse, sigma2, &taken, step_tolerance));
            u = current.u;
            r = rn;
            sim = sn;
            cost = cn;
            objective = on;
            fresh = false;
            lambda = (current.lambda / 3.0).max(1e-9);
            improved = true;
            converged = relative < 1e-9 || current.step < 1e-7 || small;
            last_step_within_error = small;
            break;
        }
        if !improved || converged {
            if reweighted(&r, &u, &mut effective, &mut objective) {
                continue;
            }
            break;
        }
    }
    // After a step within a small fraction of the standard errors the last Jacobian stands for
    // the optimum's (it is one such step away): a new one would change no standard error.
    if !fresh && !last_step_within_error && m > 0 {
        jac = jacobian(problem, &u, &r, &sim)?;
        evaluations += specs.iter().filter(|s| !s.is_sensor()).count();
    }
    let x = to_x(&u);
    let at_bound = (0..m)
        .map(|j| {
            let tol = 1e-6 * (hi[j] - lo[j]).max(1e-12);
            if u[j] <= lo[j] + tol {
                Some(Bound::Lower)
            } else if u[j] >= hi[j] - tol {
                Some(Bound::Upper)
            } else {
                None
            }
        })
        .collect();
    let sigma2 = residual_variance(&r, channels, m);
    // The priors' information on the scale of the weighted residuals (a posterior's precision
    // is the data's `J^T J / sigma2` plus the prior's `1 / sd^2`).
    let prior_information: Vec<f64> = priors
        .iter()
        .map(|p| p.map_or(0.0, |(_, precision)| sigma2 * precision))
        .collect();
    let covariance = covariance_with(&jac, sigma2, &prior_information);
    let sd = (0..m)
        .map(|j| {
            covariance.as_ref().map_or(f64::NAN, |c| {
                c[(j, j)].max(0.0).sqrt() * specs[j].dx_du(x[j])
            })
        })
        .collect();
    Some(FitResult {
        x,
        cost,
        prior_penalty: penalty_at(&priors, &u),
        iterations,
        evaluations,
        rejected,
        ahead,
        sd,
        at_bound,
        jacobian: jac,
        prior_information,
        sigma2,
    })
}

/// A damped Gauss-Newton step from `u`, one of at most [`ATTEMPTS`] per iteration.
struct Trial {
    /// The point it leads to, inside the bounds.
    u: Vec<f64>,
    /// Its largest move in any variable.
    step: f64,
    /// Its damping.
    lambda: f64,
    /// Which of the iteration's attempts it is.
    attempt: usize,
}

/// What an iteration tries next.
enum Step {
    Trial(Trial),
    /// A step too small to change the fit: converged.
    Negligible,
    /// No attempt left.
    Exhausted,
}

/// Attempts per iteration (a damping whose system is not positive definite counts as one).
const ATTEMPTS: usize = 10;

/// The damped step from `u` (information `jtj`, gradient `g`, free variables `free`, bounds
/// `(lo, hi)`) at damping `lambda` as attempt `attempt`: the damping grows tenfold, one attempt
/// each, while the damped system is not positive definite.
fn damped_step(
    u: &[f64],
    jtj: &DMatrix<f64>,
    g: &DVector<f64>,
    free: &[usize],
    (lo, hi): (&[f64], &[f64]),
    mut lambda: f64,
    mut attempt: usize,
) -> Step {
    let k = free.len();
    while attempt < ATTEMPTS {
        let mut a = DMatrix::<f64>::zeros(k, k);
        let mut b = DVector::<f64>::zeros(k);
        for (p, &i) in free.iter().enumerate() {
            b[p] = -g[i];
            for (q, &j) in free.iter().enumerate() {
                a[(p, q)] = jtj[(i, j)];
            }
            a[(p, p)] += lambda * jtj[(i, i)].max(NO_INFORMATION);
        }
        let Some(delta) = a.cholesky().map(|c| c.solve(&b)) else {
            lambda *= 10.0;
            attempt += 1;
            continue;
        };
        let mut un = u.to_vec();
        for (p, &i) in free.iter().enumerate() {
            un[i] += delta[p];
        }
        for (j, v) in un.iter_mut().enumerate() {
            *v = v.clamp(lo[j], hi[j]);
        }
        let step = un
            .iter()
            .zip(u)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        if step < 1e-10 {
            return Step::Negligible;
        }
        return Step::Trial(Trial {
            u: un,
            step,
            lambda,
            attempt,
        });
    }
    Step::Exhausted
}

/// The covariance's factor of weighted residuals `r` (channel blocks of equal length) after a
/// fit of `m` variables: the residual variance per degree of freedom times the autocorrelation
/// time of the body channel's residual (the first block), since neighbouring samples are not
/// independent.
fn residual_variance(r: &[f64], channels: usize, m: usize) -> f64 {
    let n = r.len();
    let per_channel = n / channels.max(1);
    let tau = autocorrelation_time(&r[..per_channel.min(n)]);
    let dof = n.saturating_sub(m).max(1) as f64;
    cost_of(r) / dof * tau
}

/// A step smaller than this share of the standard error of every free variable the residuals
/// depend on (`NO_INFORMATION`) ends a fit: it moves no estimate by a visible share of its
/// uncertainty, nor the cost by a share that any test of the diagnosis could see. Without it, a
/// fit crawls on for iterations that each gain 1e-7 of its cost (a Jacobian of forward
/// differences is not exact).
pub const STEP_TOLERANCE: f64 = 0.05;

/// The information `J^T J` of a variable below which the residuals are taken not to depend on it
/// (a zero Jacobian column; also the floor of the damping's scale).
const NO_INFORMATION: f64 = 1e-12;

/// The inverse of the information matrix `jtj` restricted to the free variables `free`;
/// `None` when that matrix is singular.
fn free_inverse(jtj: &DMatrix<f64>, free: &[usize]) -> Option<DMatrix<f64>> {
    let k = free.len();
    let information = DMatrix::from_fn(k, k, |p, q| jtj[(free[p], free[q])]);
    information.cholesky().map(|c| c.inverse())
}

/// Whether `step` (one value per free variable) moves every free variable by at most
/// `tolerance` of its standard error, from the inverse information matrix `inverse` of the free
/// variables and the residual variance `sigma2`.
fn within_error(inverse: &DMatrix<f64>, sigma2: f64, step: &[f64], tolerance: f64) -> bool {
    step.iter().enumerate().all(|(p, delta)| {
        let sd = (inverse[(p, p)].max(0.0) * sigma2).sqrt();
        sd.is_finite() && delta.abs() <= tolerance * sd
    })
}

/// `sigma2 (J^T J + diag(prior_information))^-1`, or `None` if singular.
pub fn covariance_with(
    jac: &DMatrix<f64>,
    sigma2: f64,
    prior_information: &[f64],
) -> Option<DMatrix<f64>> {
    let mut jtj = jac.transpose() * jac;
    for (j, p) in prior_information.iter().enumerate() {
        jtj[(j, j)] += p;
    }
    let inv = jtj.try_inverse()?;
    if inv.iter().any(|v| !v.is_finite()) {
        return None;
    }
    Some(inv * sigma2)
}

/// A direction in parameter space the data barely constrain.
#[derive(Debug, Clone, PartialEq)]
pub struct Collinear {
    /// Collinearity index `1 / sqrt(lambda_min)` of the column-normalized information matrix
    /// (Brun, Reichert and Kuensch 2001): how much a combination of the parameters can change
    /// with the fit changing as much as one parameter alone changing by one unit.
    pub index: f64,
    /// Standard deviation along the direction, in transformed units (log: relative).
    pub sd: f64,
    /// The parameters taking part (index, component of the unit direction), largest first.
    pub members: Vec<(usize, f64)>,
}

/// Smallest component of the near-null direction for a parameter to be named in it.
const MEMBER_COMPONENT: f64 = 0.2;

/// The weakest direction of the Jacobian: the eigenvector of the smallest eigenvalue of the
/// column-normalized information matrix.
pub fn weakest_direction(jac: &DMatrix<f64>, sigma2: f64) -> Option<Collinear> {
    let m = jac.ncols();
    if m < 2 {
        return None;
    }
    let norms: Vec<f64> = (0..m).map(|j| jac.column(j).norm()).collect();
    if norms.iter().any(|n| *n <= 0.0 || !n.is_finite()) {
        // A parameter with no effect at all is its own null direction.
        let j = norms.iter().position(|n| *n <= 0.0 || !n.is_finite())?;
        return Some(Collinear {
            index: f64::INFINITY,
            sd: f64::INFINITY,
            members: vec![(j, 1.0)],
        });
    }
    let normalized = DMatrix::from_fn(jac.nrows(), m, |i, j| jac[(i, j)] / norms[j]);
    let s = normalized.transpose() * &normalized;
    let eigen = SymmetricEigen::new(s);
    let (k, lambda) = eigen
        .eigenvalues
        .iter()
        .copied()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let v = eigen.eigenvectors.column(k);
    // The same direction in unnormalized transformed units: w_j = v_j / norm_j, then unit length.
    let w: Vec<f64> = (0..m).map(|j| v[j] / norms[j]).collect();
    let wn = w.iter().map(|x| x * x).sum::<f64>().sqrt();
    let information = {
        let jw = jac * DVector::from_iterator(m, w.iter().map(|x| x / wn));
        jw.norm_squared()
    };
    let mut members: Vec<(usize, f64)> = (0..m)
        .map(|j| (j, v[j]))
        .filter(|(_, c)| c.abs() >= MEMBER_COMPONENT)
        .collect();
    members.sort_by(|a, b| b.1.abs().total_cmp(&a.1.abs()));
    Some(Collinear {
        index: 1.0 / lambda.max(1e-300).sqrt(),
        sd: (sigma2 / information.max(1e-300)).sqrt(),
        members,
    })
}

/// The collinearity index of the weakest direction left when column `j` of the Jacobian is
/// held out (see [`Collinear::index`]); infinite when what is left is still singular.
pub fn collinearity_without(jac: &DMatrix<f64>, j: usize) -> f64 {
    if jac.ncols() < 3 || j >= jac.ncols() {
        return 0.0;
    }
    let rest = jac.clone().remove_column(j);
    weakest_direction(&rest, 1.0).map_or(0.0, |w| w.index)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnosis::calibrate::plan;
    use crate::diagnosis::compare::Sensors;
    use crate::diagnosis::split::{Part, Split};
    use crate::diagnosis::synthetic::Setup;

    /// The plausible set at a 2 ms solver step (fast tests).
    fn fast_base() -> Params {
        Params {
            solver_step: 0.002,
            ..Params::plausible()
        }
    }

    /// The fit of `specs` of [`fast_base`] to the fit part of `rec`, sensors starting ideal.
    fn problem_on_fit<'a>(rec: &'a Recording, split: &Split, specs: Vec<Spec>) -> Problem<'a> {
        Problem::new(
            rec,
            split.indices(Part::Fit),
            fast_base(),
            Sensors::identity(rec.channels.len()),
            vec![],
            specs,
        )
    }

    #[test]
    fn collinear_columns_are_found_and_named() {
        // Columns 0 and 2 are the same direction up to scale; column 1 is independent.
        let jac = DMatrix::from_fn(200, 3, |i, j| {
            let t = i as f64 * 0.05;
            match j {
                0 => t.sin(),
                1 => (3.0 * t).cos(),
                _ => -2.0 * t.sin() + 1e-9 * t,
            }
        });
        let c = weakest_direction(&jac, 1e-6).unwrap();
        assert!(c.index > 1e4, "{c:?}");
        let names: Vec<usize> = c.members.iter().map(|m| m.0).collect();
        assert!(
            names.contains(&0) && names.contains(&2) && !names.contains(&1),
            "{c:?}"
        );
        // Orthogonal columns: index 1.
        let jac = DMatrix::from_fn(200, 2, |i, j| {
            let t = i as f64 * 0.05;
            if j == 0 {
                t.sin()
            } else {
                t.cos()
            }
        });
        let c = weakest_direction(&jac, 1e-6).unwrap();
        assert!(c.index < 1.2, "{c:?}");
    }

    #[test]
    fn a_fit_ended_within_its_errors_is_the_converged_fit_and_cheaper() {
        use crate::diagnosis::recording::Channel;
        let truth = Params {
            k2: 0.8,
            k3: 0.95,
            payload_mass: 35.0,
            ..fast_base()
        };
        let mut setup = Setup::car(truth, 30.0, 100.0, 0.02, 7);
        setup.channels = vec![
            (Channel::BodyAccel, 1.04, 0.003, 0.05),
            (Channel::WheelAccel, 0.97, 0.001, -0.1),
            (Channel::SuspTravel, 1.0, 0.0, 0.0),
        ];
        let rec = setup.record();
        let split = Split::new(&rec, 0.3).unwrap();
        let specs = plan(&rec, &fast_base(), &[], &Default::default())
            .unwrap()
            .specs;
        let problem = problem_on_fit(&rec, &split, specs);
        let ended = fit(&problem, 30).unwrap();
        // The reference runs on until the cost stops moving (a relative gain below 1e-9).
        let converged = fit_to(&problem, 30, 0.0).unwrap();
        let names: Vec<String> = problem.specs.iter().map(|s| s.name(&rec)).collect();
        let summary = format!("{names:?}\n{ended:?}\n{converged:?}");
        assert!(ended.evaluations < converged.evaluations, "{summary}");
        for (j, name) in names.iter().enumerate() {
            let (a, b, sd) = (ended.x[j], converged.x[j], converged.sd[j]);
            assert!(sd.is_finite() && sd > 0.0, "{name}: {summary}");
            assert!(
                (a - b).abs() <= 0.2 * sd,
                "{name}: {a} against {b} (sd {sd})"
            );
            assert!((ended.sd[j] / sd - 1.0).abs() < 0.05, "{name}: {summary}");
        }
        assert!(ended.cost <= converged.cost * (1.0 + 1e-4), "{summary}");
    }

    #[test]
    fn a_variable_the_residuals_do_not_depend_on_neither_moves_nor_keeps_the_fit_going() {
        let truth = Params {
            k2: 0.85,
            payload_mass: 20.0,
            ..fast_base()
        };
        let rec = Setup::car(truth, 30.0, 100.0, 0.02, 11).record();
        let split = Split::new(&rec, 0.3).unwrap();
        let base = fast_base();
        assert_eq!(
            base.bump_stop_stiffness, 0.0,
            "the stop must exert no force"
        );
        let specs = plan(&rec, &base, &[], &Default::default()).unwrap().specs;
        let problem = |specs: Vec<Spec>| problem_on_fit(&rec, &split, specs);
        let reference = fit(&problem(specs.clone()), 30).unwrap();
        // The gap of a stop without stiffness: a Jacobian column of exact zeros.
        let gap = Spec::param("bump_stop.gap", 0.05, 0.0, 0.3, Transform::Linear(0.002));
        let mut with_gap = vec![gap];
        with_gap.extend(specs.iter().cloned());
        let dead = fit(&problem(with_gap), 30).unwrap();
        let summary = format!("{reference:?}\n{dead:?}");
        assert_eq!(dead.x[0], 0.05, "{summary}");
        // It ends as the fit without it does: the dead variable costs its own Jacobian column
        // (one simulation per Jacobian), no further iterations or trial steps.
        assert!(dead.iterations <= reference.iterations, "{summary}");
        assert!(
            dead.evaluations <= reference.evaluations + dead.iterations + 1,
            "{summary}"
        );
        for (j, sd) in reference.sd.iter().enumerate() {
            let (a, b) = (dead.x[j + 1], reference.x[j]);
            assert!((a - b).abs() <= 0.1 * sd, "{j}: {a} against {b}: {summary}");
        }
    }

    #[test]
    fn steps_simulated_beside_a_rejected_one_leave_the_fit_as_if_tried_in_turn() {
        // A fit that rejects damped steps: strut friction the model lacks, far from the start.
        let truth = Params {
            friction_force: 80.0,
            k2: 0.7,
            payload_mass: 40.0,
            ..fast_base()
        };
        let rec = Setup::car(truth, 30.0, 100.0, 0.02, 3).record();
        let split = Split::new(&rec, 0.3).unwrap();
        let mut specs = plan(&rec, &fast_base(), &[], &Default::default())
            .unwrap()
            .specs;
        specs.push(Spec::param(
            "friction.force",
            5.0,
            0.0,
            500.0,
            Transform::Log,
        ));
        let problem = problem_on_fit(&rec, &split, specs);
        let on_threads = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| fit(&problem, 30).unwrap())
        };
        // One thread never takes the next step early: the steps are tried strictly in turn.
        let (in_turn, beside) = (on_threads(1), on_threads(2));
        let brief = |f: &FitResult| {
            format!(
                "x {:?} cost {} iterations {} evaluations {} rejected {} ahead {}",
                f.x, f.cost, f.iterations, f.evaluations, f.rejected, f.ahead
            )
        };
        let summary = format!("{}\n{}", brief(&in_turn), brief(&beside));
        assert!(in_turn.rejected > 0, "no step was rejected: {summary}");
        // With a thread idle the steps were simulated ahead, beside the one tried before them;
        // with one thread never.
        assert_eq!(in_turn.ahead, 0, "{summary}");
        assert!(beside.ahead > 0, "no step was simulated ahead: {summary}");
        assert_eq!(in_turn.x, beside.x, "{summary}");
        assert_eq!(in_turn.cost, beside.cost, "{summary}");
        assert_eq!(in_turn.evaluations, beside.evaluations, "{summary}");
        assert_eq!(in_turn.rejected, beside.rejected, "{summary}");
        for (a, b) in in_turn.sd.iter().zip(&beside.sd) {
            assert!(a == b || (a.is_nan() && b.is_nan()), "{summary}");
        }
    }

    #[test]
    fn transforms_round_trip_and_scale_standard_errors() {
        let s = Spec::param("spring.c1", 5e4, 5e3, 5e5, Transform::Log);
        assert!((s.to_x(s.to_u(7e4)) - 7e4).abs() < 1e-6);
        assert_eq!(s.dx_du(7e4), 7e4);
        let s = Spec::param("payload.mass", 0.0, -100.0, 500.0, Transform::Linear(25.0));
        assert_eq!(s.to_u(50.0), 2.0);
        assert_eq!(s.dx_du(3.0), 25.0);
    }
}
