//! Calibration before the search for physics (docs/guide/diagnose.md, "1. Calibration first"): a
//! tester's model is only roughly right, sensors have gains and delays, actuators their own gain
//! and lag. Estimated on the fit data, jointly, by [`super::fit`]:
//!
//! - the wear factors `degradation.k1..k3` and the signed `payload.mass`, always;
//! - `actuator.gain` and `actuator.lag` when an actuator force is recorded;
//! - any baseline parameter named with `--calibrate`;
//! - the gain and the delay of every recorded channel against the road, within the prior of its
//!   kind of sensor ([`super::priors`]: an encoder's gain is 1, an accelerometer's within 10 %).
//!
//! What the recording cannot tell apart is found twice: structurally before the fit (a
//! parameter named in `--calibrate` that a wear factor scales exactly, `m2` beside the payload),
//! and numerically after it, from the collinearity of the Jacobian at the optimum (a direction
//! along which the fit barely changes). In both cases one member of the group is held at its
//! baseline value, the one an engineer trusts most (the body mass first), and the group is named
//! in `not_identifiable`. Every estimate that ends at a bound is flagged.

use crate::model::Params;
use crate::variables::{by_name, Slot, VarType};

use super::compare::{Data, Sensors};
use super::error::DiagnosisError;
use super::fit::{
    apply_sensors, fit, weakest_direction, Bound, FitResult, Prior, Problem, Spec, Target,
    Transform,
};
use super::priors::{priors, Overrides, SensorPrior};
use super::recording::Recording;
use super::split::Part;

/// Iterations of the calibration's Levenberg-Marquardt.
pub const ITERATIONS: usize = 30;
/// A direction whose collinearity index exceeds this is not identifiable.
pub const MAX_COLLINEARITY: f64 = 40.0;
/// ... or whose standard deviation exceeds this (transformed units: 1 is a factor e on a
/// positive parameter).
pub const MAX_DIRECTION_SD: f64 = 0.5;
/// At most this many parameters are held for non-identifiability.
const MAX_HELD: usize = 6;

/// An estimate of the calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    pub name: String,
    pub value: f64,
    pub sd: f64,
    pub at_bound: Option<Bound>,
    pub lower: f64,
    pub upper: f64,
    /// The manual's soft prior on it, if it has one.
    pub prior: Option<PriorOf>,
}

/// An estimate's prior: the manual's value, its tolerance, and how many of the prior's standard
/// deviations the estimate lies from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PriorOf {
    pub value: f64,
    pub tolerance: f64,
    pub z: f64,
}

impl PriorOf {
    /// More than [`FLAGGED_TOLERANCES`] tolerances from the manual (diagnosis.md:
    /// `beyond_tolerance`).
    pub fn beyond_tolerance(&self) -> bool {
        self.z.abs() > FLAGGED_TOLERANCES
    }
}

/// An estimate further than this many tolerances from the manual's value is flagged.
pub const FLAGGED_TOLERANCES: f64 = 2.0;

impl Estimate {
    /// The estimate of `spec` at the fit's `j`-th value of `r`.
    pub fn of(rec: &Recording, spec: &Spec, r: &FitResult, j: usize) -> Self {
        let x = r.x[j];
        Self {
            name: spec.name(rec),
            value: x,
            sd: r.sd[j],
            at_bound: r.at_bound[j],
            lower: spec.lower,
            upper: spec.upper,
            prior: spec.prior.map(|p| PriorOf {
                value: p.centre,
                tolerance: spec.prior_tolerance(),
                z: spec.prior_z(x),
            }),
        }
    }

    /// Every estimate of a fit of `specs`.
    pub fn all(rec: &Recording, specs: &[Spec], r: &FitResult) -> Vec<Self> {
        specs
            .iter()
            .enumerate()
            .map(|(j, s)| Self::of(rec, s, r, j))
            .collect()
    }
}

/// A parameter held at its baseline value because the recording cannot tell it apart.
#[derive(Debug, Clone, PartialEq)]
pub struct Held {
    pub name: String,
    pub value: f64,
}

/// The calibrated model and sensors.
#[derive(Debug, Clone)]
pub struct Calibration {
    pub params: Params,
    pub sensors: Sensors,
    /// Model parameters first, then the sensors, in plan order.
    pub estimates: Vec<Estimate>,
    /// Groups of parameters the recording cannot tell apart, in words.
    pub not_identifiable: Vec<String>,
    pub held: Vec<Held>,
    /// The free variables (with the calibrated values as their start), for later refits.
    pub specs: Vec<Spec>,
    /// Each channel's sensor prior, in the recording's order.
    pub priors: Vec<SensorPrior>,
    pub fit: FitResult,
    /// Set when the wear-only calibration said the baseline is off and the base rates were
    /// calibrated too ([`escalate`]).
    pub escalated: Option<Escalation>,
    /// The channels whose gain, fixed by its prior, is calibrated after all within
    /// [`SUSPECT_GAIN`] because a structured residual said so ([`super::suspect`]).
    pub suspect: Vec<usize>,
}

/// A gain fixed by its prior (an encoder's) is checked within this share of 1.
pub const SUSPECT_GAIN: f64 = 0.03;

/// The free gain of channel `i`, suspected of reading off, within [`SUSPECT_GAIN`] of 1.
pub fn suspect_spec(i: usize) -> Spec {
    Spec {
        target: Target::Gain(i),
        initial: 1.0,
        lower: 1.0 - SUSPECT_GAIN,
        upper: 1.0 + SUSPECT_GAIN,
        transform: Transform::Linear(0.01),
        prior: None,
    }
}

/// Model parameters whose physical value is positive: fitted on a log scale.
const POSITIVE: [&str; 12] = [
    "m1",
    "m2",
    "spring.c1",
    "tire.c3",
    "damper.x2",
    "damper.x3",
    "damper.sigma_dz",
    "friction.v_eps",
    "degradation.k1",
    "degradation.k2",
    "degradation.k3",
    "actuator.lag",
];

/// Which parameters to hold first when a group is not identifiable: the body mass (weighed
/// easily, and the scale of every force), then the wheel mass, then the wear factors.
const HOLD_FIRST: [&str; 8] = [
    "payload.mass",
    "m2",
    "m1",
    "degradation.k1",
    "degradation.k3",
    "degradation.k2",
    "actuator.lag",
    "actuator.gain",
];

fn value_of(p: &Params, name: &str) -> f64 {
    match by_name(name).map(|v| v.slot) {
        Some(Slot::Param(param)) => param.get(p),
        _ => f64::NAN,
    }
}

/// The name as the `&'static str` of the variable table, if it is a Real parameter one may
/// calibrate.
fn calibratable(name: &str) -> Result<&'static str, String> {
    let v = by_name(name).ok_or_else(|| format!("unknown parameter '{name}'"))?;
    if !matches!(v.slot, Slot::Param(_)) {
        return Err(format!("'{name}' is not a parameter"));
    }
    if v.ty != VarType::Real || matches!(name, "solver.step" | "gravity") {
        return Err(format!(
            "'{name}' cannot be calibrated (a switch or a numerical setting, not a physical value)"
        ));
    }
    Ok(v.name)
}

/// The vehicle's own scales, from its parameters: every start, scale and bound of the
/// calibration comes from them, so a 2 kg rig and a 4 t truck are calibrated alike.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scales {
    /// The body's weight `M2 g` \[N\].
    pub weight: f64,
    /// The worn suspension rate `k1 c1` [N/m].
    pub rate: f64,
    /// The spring's static deflection `M2 g / (k1 c1)` \[m\].
    pub length: f64,
    /// The body mode's angular frequency `sqrt(k1 c1 / M2)` [rad/s].
    pub omega: f64,
    /// The body mode's critical damping `2 sqrt(k1 c1 M2)` [N s/m].
    pub critical: f64,
    /// The sprung mass \[kg\].
    pub mass: f64,
}

impl Scales {
    pub fn of(p: &Params) -> Self {
        let mass = p.sprung_mass().max(f64::MIN_POSITIVE);
        let weight = mass * p.gravity.abs().max(f64::MIN_POSITIVE);
        // A spring of no rate (a rig held by its actuator) scales by a body mode of 1 Hz.
        let rate = if p.k1 * p.c1 > 0.0 {
            p.k1 * p.c1
        } else {
            mass * (2.0 * std::f64::consts::PI).powi(2)
        };
        let omega = (rate / mass).sqrt();
        Self {
            weight,
            rate,
            length: weight / rate,
            omega,
            critical: 2.0 * (rate * mass).sqrt(),
            mass,
        }
    }

    /// The typical magnitude of a quantity of `unit` (a variable's unit) for this vehicle.
    pub fn typical(&self, unit: Option<&str>) -> f64 {
        let velocity = self.length * self.omega;
        match unit {
            Some("N/m") => self.rate,
            Some("N/m2") => self.rate / self.length,
            Some("N/m3") => self.rate / (self.length * self.length),
            Some("N.s/m") => self.critical,
            Some("N.s/m2") => self.critical / self.length,
            Some("N.s2/m2") => self.critical / velocity,
            Some("N.s3/m3") => self.critical / (velocity * velocity),
            Some("N") => self.weight,
            Some("kg") => self.mass,
            Some("m") => self.length,
            Some("m/s") => velocity,
            Some("s") => 1.0 / self.omega,
            _ => 1.0,
        }
    }
}

/// The manual's tolerance on a mass (diagnosis.md: the sd of a log-normal prior).
pub const MASS_TOLERANCE: f64 = 0.15;
/// ... on a spring's or a tire's rate.
pub const RATE_TOLERANCE: f64 = 0.30;
/// ... on a damper's coefficients.
pub const DAMPER_TOLERANCE: f64 = 0.40;

/// The manual's tolerance on base parameter `name` when the tool calibrates it, if it is one of
/// the base parameters the contract gives a prior (masses, spring and tire rates, damper
/// coefficients).
pub fn default_tolerance(name: &str) -> Option<f64> {
    match name {
        "m1" | "m2" => Some(MASS_TOLERANCE),
        "spring.c1" | "spring.c2" | "tire.c3" | "tire.c4" | "tire.c5" => Some(RATE_TOLERANCE),
        "damper.x1" | "damper.x2" | "damper.x3" | "damper.x4" => Some(DAMPER_TOLERANCE),
        _ => None,
    }
}

/// How far a calibrated parameter may move from the manual (`--calibrate NAME=TOL|free`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Tolerance {
    /// A bare `NAME`: the kind's prior ([`default_tolerance`]), none for other parameters.
    Default,
    /// A prior of this tolerance (0.2: 20 %).
    Within(f64),
    /// No prior, only the bounds.
    Free,
}

/// A parameter named in `--calibrate` with its tolerance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Named {
    pub name: &'static str,
    pub tolerance: Tolerance,
}

impl Named {
    /// `NAME`, `NAME=TOL` (0.2 or 20%) or `NAME=free`.
    pub fn parse(arg: &str) -> Result<Self, String> {
        let (name, value) = match arg.split_once('=') {
            Some((n, v)) => (n.trim(), Some(v.trim())),
            None => (arg.trim(), None),
        };
        let name = calibratable(name)?;
        let tolerance = match value {
            None => Tolerance::Default,
            Some("free") => Tolerance::Free,
            Some(v) => {
                let (number, scale) = match v.strip_suffix('%') {
                    Some(n) => (n.trim(), 0.01),
                    None => (v, 1.0),
                };
                match number.parse::<f64>().ok().map(|t| t * scale) {
                    Some(t) if t.is_finite() && t > 0.0 && t <= 10.0 => Tolerance::Within(t),
                    _ => {
                        return Err(format!(
                            "{arg}: '{v}' is not free or a tolerance between 0 and 10 (e.g. 0.3 or 30%)"
                        ))
                    }
                }
            }
        };
        Ok(Self { name, tolerance })
    }

    /// The prior's tolerance, if it has a prior.
    pub fn prior_tolerance(&self) -> Option<f64> {
        match self.tolerance {
            Tolerance::Default => default_tolerance(self.name),
            Tolerance::Within(t) => Some(t),
            Tolerance::Free => None,
        }
    }
}

/// Every `--calibrate` argument parsed, each name once (the last of a repeated one wins).
pub fn named(calibrate: &[String]) -> Result<Vec<Named>, DiagnosisError> {
    let mut out: Vec<Named> = Vec::new();
    for arg in calibrate {
        let n =
            Named::parse(arg).map_err(|e| DiagnosisError::Input(format!("--calibrate: {e}")))?;
        match out.iter_mut().find(|o| o.name == n.name) {
            Some(o) => *o = n,
            None => out.push(n),
        }
    }
    Ok(out)
}

/// A spec for parameter `named` started at its baseline value: log scale for positive ones, else
/// a linear scale of its magnitude (of the vehicle's typical value of its unit if it is 0) within
/// ten of those and its declared minimum. A parameter with a prior (the manual's tolerance) gets
/// it around the baseline's value, normal in the log for a positive one, and bounds of a factor
/// [`PRIOR_SPAN`] (the prior, not the bounds, says what is plausible: a rig's damper may be ten
/// times its manual's); without one, a factor 10 (a damper's slopes also from a hundredth of the
/// body mode's critical damping to three times it).
fn calibrate_spec(named: Named, base: &Params) -> Spec {
    let name = named.name;
    let x0 = value_of(base, name);
    let scales = Scales::of(base);
    let tolerance = named.prior_tolerance();
    if POSITIVE.contains(&name) && x0 > 0.0 {
        let span = if tolerance.is_some() {
            PRIOR_SPAN
        } else {
            10.0
        };
        let (mut lower, mut upper) = (x0 / span, x0 * span);
        if matches!(name, "damper.x2" | "damper.x3") {
            lower = lower.min(0.01 * scales.critical);
            upper = upper.max(3.0 * scales.critical);
        }
        let spec = Spec::param(name, x0, lower, upper, Transform::Log);
        return match tolerance {
            Some(t) => spec.with_prior(x0, t.ln_1p()),
            None => spec,
        };
    }
    let variable = by_name(name);
    let typical = scales.typical(variable.and_then(|v| v.unit));
    let scale = if x0 != 0.0 { x0.abs() } else { typical };
    let min = variable.and_then(|v| v.min).unwrap_or(f64::NEG_INFINITY);
    let spec = Spec::param(
        name,
        x0,
        (x0 - 10.0 * scale).max(min),
        x0 + 10.0 * scale,
        Transform::Linear(scale),
    );
    // A linear parameter's prior is its tolerance of its own magnitude: none for a 0.
    match tolerance {
        Some(t) if x0 != 0.0 => spec.with_prior(x0, t * x0.abs() / scale),
        _ => spec,
    }
}

/// The bounds of a calibrated positive parameter with a prior span this factor either way.
pub const PRIOR_SPAN: f64 = 30.0;

/// The signed payload from its baseline value, from -0.45 to 2 times `m2`.
pub fn payload_spec(base: &Params) -> Spec {
    let m2 = base.m2;
    Spec::param(
        "payload.mass",
        base.payload_mass,
        -0.45 * m2,
        2.0 * m2,
        Transform::Linear(0.1 * m2),
    )
}

/// The wear factors on a log scale, bounded to [0.1, 3].
pub fn wear_spec(name: &'static str, value: f64) -> Spec {
    Spec::param(name, value.clamp(0.1, 3.0), 0.1, 3.0, Transform::Log)
}

/// The free variables before any numerical analysis and the structural groups the recording
/// cannot tell apart.
pub struct Plan {
    pub specs: Vec<Spec>,
    pub not_identifiable: Vec<String>,
    pub held: Vec<Held>,
    /// Each channel's sensor prior, in the recording's order.
    pub priors: Vec<SensorPrior>,
}

/// Builds the calibration's free variables for `rec` and `base` (see the module documentation):
/// the wear, the payload, the actuator, the parameters named in `calibrate` and each channel's
/// sensor within its prior (`sensors` overriding the kinds' priors).
pub fn plan(
    rec: &Recording,
    base: &Params,
    calibrate: &[String],
    sensors: &Overrides,
) -> Result<Plan, DiagnosisError> {
    let sensor_priors = priors(rec, sensors)?;
    let mut named = named(calibrate)?;
    let mut not_identifiable = Vec::new();
    let mut held = Vec::new();
    let mut hold = |name: &'static str, why: String, held: &mut Vec<Held>| {
        not_identifiable.push(why);
        held.push(Held {
            name: name.to_string(),
            value: value_of(base, name),
        });
    };
    let is_named = |named: &[Named], n: &str| named.iter().any(|m| m.name == n);
    // Exact confounding: a wear factor scales what --calibrate frees.
    let mut wear: Vec<&'static str> = vec!["degradation.k1", "degradation.k2", "degradation.k3"];
    for (k, scaled) in CONFOUNDED {
        let freed: Vec<&str> = scaled
            .iter()
            .copied()
            .filter(|s| is_named(&named, s))
            .collect();
        if !freed.is_empty() {
            wear.retain(|w| *w != k);
            hold(
                k,
                format!(
                    "{k} with {} ({k} scales {}: held at {})",
                    freed.join(", "),
                    scaled.join(", "),
                    value_of(base, k)
                ),
                &mut held,
            );
        }
    }
    // The sprung mass is estimated as the payload: `m2` named asks for that.
    let body_named = is_named(&named, "m2") || is_named(&named, "payload.mass");
    if is_named(&named, "m2") {
        named.retain(|n| n.name != "m2");
        hold(
            "m2",
            "m2 with payload.mass (only the sprung mass m2 + payload.mass acts: m2 held, the payload estimated)".into(),
            &mut held,
        );
    }
    named.retain(|n| {
        !matches!(
            n.name,
            "degradation.k1"
                | "degradation.k2"
                | "degradation.k3"
                | "payload.mass"
                | "actuator.gain"
                | "actuator.lag"
        )
    });
    // The vehicle's scale (diagnosis.md): with the wheel mass and a rate of the spring, the tire
    // and the damper all free (each itself or through its wear factor), every mass and force
    // multiplied together leaves every acceleration and travel unchanged. The sprung mass keeps
    // the manual's value unless the engineer names the body's mass.
    let free = |n: &str| is_named(&named, n) || wear.contains(&n);
    let scale_free = free("m1")
        && SCALE_FAMILY
            .iter()
            .all(|members| members.iter().any(|n| free(n)));
    let payload_free = !scale_free || body_named;
    if !payload_free {
        let members: Vec<&str> = std::iter::once("m1")
            .chain(
                SCALE_FAMILY
                    .iter()
                    .filter_map(|members| members.iter().copied().find(|n| free(n))),
            )
            .collect();
        hold(
            "payload.mass",
            format!(
                "payload.mass with {} (the vehicle's scale: every mass and force multiplied together leaves the motion unchanged): payload.mass held at {}",
                members.join(", "),
                super::stats::round6(base.payload_mass)
            ),
            &mut held,
        );
    }
    let mut specs: Vec<Spec> = wear
        .iter()
        .map(|&k| wear_spec(k, value_of(base, k)))
        .collect();
    if payload_free {
        specs.push(payload_spec(base));
    }
    if rec.has_actuator {
        let g0 = base.actuator_gain;
        let span = 50.0 * g0.abs().max(1.0);
        specs.push(Spec::param(
            "actuator.gain",
            g0,
            -span,
            span,
            Transform::Linear(g0.abs().max(1.0)),
        ));
        let lower = (0.5 * base.solver_step).max(2e-4);
        specs.push(Spec::param(
            "actuator.lag",
            base.actuator_lag.max(0.005),
            lower,
            0.5,
            Transform::Log,
        ));
    }
    specs.extend(named.iter().map(|&n| calibrate_spec(n, base)));
    for (i, prior) in sensor_priors.iter().enumerate() {
        specs.extend(prior.specs(i, rec.rate_hz));
    }
    Ok(Plan {
        specs,
        not_identifiable,
        held,
        priors: sensor_priors,
    })
}

/// The wear factors and the rates each scales exactly.
const CONFOUNDED: [(&str, &[&str]); 3] = [
    ("degradation.k1", &["spring.c1", "spring.c2"]),
    (
        "degradation.k2",
        &["damper.x1", "damper.x2", "damper.x3", "damper.x4"],
    ),
    ("degradation.k3", &["tire.c3", "tire.c4", "tire.c5"]),
];

/// The spring's, the damper's and the tire's rates (each through itself or its wear factor):
/// with the wheel mass, the members of the vehicle's scale a recording cannot see.
const SCALE_FAMILY: [&[&str]; 3] = [
    &["spring.c1", "degradation.k1"],
    &["damper.x2", "damper.x3", "degradation.k2"],
    &["tire.c3", "degradation.k3"],
];

/// A fit of `specs` (plus `fixed`) on the fit samples `part`; returns the parameters, the
/// sensors and the fit.
pub fn run(
    data: &Data,
    part: Part,
    base: &Params,
    sensors: &Sensors,
    fixed: Vec<(&'static str, f64)>,
    specs: Vec<Spec>,
    iterations: usize,
) -> Option<(Params, Sensors, FitResult)> {
    let problem = Problem::new(
        data.rec,
        data.split.indices(part),
        base.clone(),
        sensors.clone(),
        fixed,
        specs,
    );
    let result = fit(&problem, iterations)?;
    let params = problem.params(&result.x)?;
    let sensors = apply_sensors(&problem.sensors, &problem.specs, &result.x);
    Some((params, sensors, result))
}

/// `specs` started at the values `x` (a fit's result), clamped into their bounds.
pub fn restarted(specs: &[Spec], x: &[f64]) -> Vec<Spec> {
    specs
        .iter()
        .zip(x)
        .map(|(s, &v)| Spec {
            initial: v.clamp(s.lower, s.upper),
            ..s.clone()
        })
        .collect()
}

fn hold_rank(name: &str) -> usize {
    // Model parameters in the order above, then the rest, then the sensors (not variables).
    HOLD_FIRST
        .iter()
        .position(|n| *n == name)
        .unwrap_or(HOLD_FIRST.len() + usize::from(by_name(name).is_none()))
}

/// Which parameter (a column of `jac`) to hold for the weak direction `weak`, `ranks` the
/// columns' [`hold_rank`]: the most trusted whose holding resolves the direction (leaves a tenth
/// of its collinearity index, or an identifiable rest), else the most trusted of its named
/// members. A near-null direction's components say little about which member to hold: the
/// scale of a rig whose every mass, rate and gain is free spreads over all of them, and the
/// body mass's share may fall below a member's.
fn to_hold(
    jac: &nalgebra::DMatrix<f64>,
    weak: &super::fit::Collinear,
    ranks: &[usize],
) -> Option<usize> {
    let mut ranked: Vec<usize> = (0..ranks.len()).collect();
    ranked.sort_by_key(|&j| ranks[j]);
    let resolving = (weak.index > MAX_COLLINEARITY)
        .then(|| {
            ranked.iter().copied().find(|&j| {
                super::fit::collinearity_without(jac, j) <= MAX_COLLINEARITY.max(0.1 * weak.index)
            })
        })
        .flatten();
    resolving.or_else(|| {
        weak.members
            .iter()
            .map(|(j, _)| *j)
            .min_by_key(|j| ranks[*j])
    })
}

/// Calibrates `base` on the fit samples `part` of `data` (see the module documentation), the
/// sensors starting ideal.
pub fn calibrate(
    data: &Data,
    part: Part,
    base: &Params,
    calibrate: &[String],
    sensors: &Overrides,
) -> Result<Calibration, DiagnosisError> {
    calibrate_from(data, part, base, calibrate, sensors, None)
}

/// Where a calibration after another starts: the sensors as that one left them, and the
/// engineer's baseline, whose values the bounds of the calibrated parameters reach as well as
/// the start's (a rate the wear-only fit bent far from the manual may be the manual's after all)
/// and whose values the priors stay centred on.
pub struct After<'a> {
    pub sensors: &'a Sensors,
    pub baseline: &'a Params,
    /// Effects' parameters fitted beside the calibration (found before it), started where they
    /// are.
    pub effects: &'a [Spec],
    /// Channels whose fixed gains the one before found suspect: calibrated here too.
    pub suspect: &'a [usize],
}

/// [`calibrate`] from where another calibration left off ([`After`]).
pub fn calibrate_from(
    data: &Data,
    part: Part,
    base: &Params,
    calibrate: &[String],
    sensors: &Overrides,
    after: Option<After>,
) -> Result<Calibration, DiagnosisError> {
    let rec = data.rec;
    let Plan {
        mut specs,
        mut not_identifiable,
        mut held,
        priors,
    } = plan(rec, base, calibrate, sensors)?;
    let suspect = after.as_ref().map_or(vec![], |a| a.suspect.to_vec());
    if let Some(after) = after {
        let named = named(calibrate)?;
        for s in &mut specs {
            let value = match s.target {
                Target::Gain(i) => after.sensors.gain[i],
                Target::Delay(i) => after.sensors.delay_s[i],
                Target::Param(name) => {
                    // The manual's prior stays the manual's, wherever this calibration starts (its
                    // standard deviation in this spec's own transformed units).
                    if let Some(&n) = named.iter().find(|n| n.name == name) {
                        let reference = calibrate_spec(n, after.baseline);
                        s.lower = s.lower.min(reference.lower);
                        s.upper = s.upper.max(reference.upper);
                        s.prior = reference.prior.map(|p| Prior {
                            sd: match (s.transform, reference.transform) {
                                (Transform::Linear(own), Transform::Linear(theirs)) => {
                                    p.sd * theirs / own
                                }
                                _ => p.sd,
                            },
                            ..p
                        });
                    }
                    continue;
                }
            };
            s.initial = value.clamp(s.lower, s.upper);
        }
        specs.splice(0..0, after.effects.iter().cloned());
        specs.extend(after.suspect.iter().map(|&i| Spec {
            initial: after.sensors.gain[i],
            ..suspect_spec(i)
        }));
    }

    let failed = || {
        let foreign = foreign_nonlinear(base);
        let hint = if foreign.is_empty() {
            String::new()
        } else {
            format!(
                "; the baseline's {} dominate this vehicle's rates (another vehicle's, kept from the defaults?): give them in the baseline file, 0 for a linear element",
                foreign.join(", ")
            )
        };
        DiagnosisError::Model(format!(
            "{}: calibrating the model failed (it cannot be simulated with the recorded road){hint}",
            rec.file
        ))
    };
    let sensors0 = Sensors::identity(rec.channels.len());
    let mut fixed: Vec<(&'static str, f64)> = Vec::new();
    let (mut params, mut sensors, mut result) = run(
        data,
        part,
        base,
        &sensors0,
        fixed.clone(),
        specs.clone(),
        ITERATIONS,
    )
    .ok_or_else(failed)?;
    // Numerical identifiability: hold one member of each direction neither the recording nor a
    // prior constrains.
    for _ in 0..MAX_HELD {
        let information = result.information_jacobian();
        let Some(weak) = weakest_direction(&information, result.sigma2) else {
            break;
        };
        if weak.index <= MAX_COLLINEARITY && weak.sd <= MAX_DIRECTION_SD {
            break;
        }
        let names: Vec<String> = weak
            .members
            .iter()
            .map(|(j, _)| specs[*j].name(rec))
            .collect();
        let ranks: Vec<usize> = specs.iter().map(|s| hold_rank(&s.name(rec))).collect();
        let Some(j) = to_hold(&information, &weak, &ranks) else {
            break;
        };
        let name = specs[j].name(rec);
        let value = match specs[j].target {
            Target::Param(n) => value_of(base, n),
            Target::Gain(_) => 1.0,
            Target::Delay(_) => 0.0,
        };
        let others: Vec<String> = names.iter().filter(|n| **n != name).cloned().collect();
        not_identifiable.push(format!(
            "{name} with {} (collinearity index {:.0}, standard deviation along the combination {:.2}): {name} held at {}",
            if others.is_empty() { "the rest of the model".to_string() } else { others.join(", ") },
            weak.index,
            weak.sd,
            super::stats::round6(value)
        ));
        held.push(Held {
            name: name.clone(),
            value,
        });
        if let Target::Param(n) = specs[j].target {
            fixed.push((n, value));
        }
        let x: Vec<f64> = result
            .x
            .iter()
            .enumerate()
            .filter(|(k, _)| *k != j)
            .map(|(_, v)| *v)
            .collect();
        specs.remove(j);
        let start = restarted(&specs, &x);
        let sensors_start = match held.last() {
            Some(h) if by_name(&h.name).is_none() => {
                let mut s = sensors.clone();
                if let Some(i) = rec
                    .channels
                    .iter()
                    .position(|(c, _)| h.name.starts_with(c.name()))
                {
                    if h.name.ends_with(".gain") {
                        s.gain[i] = 1.0;
                    } else {
                        s.delay_s[i] = 0.0;
                    }
                }
                s
            }
            _ => sensors.clone(),
        };
        let (p, s, r) = run(
            data,
            part,
            base,
            &sensors_start,
            fixed.clone(),
            start,
            ITERATIONS,
        )
        .ok_or_else(failed)?;
        params = p;
        sensors = s;
        result = r;
    }
    let estimates = Estimate::all(rec, &specs, &result);
    let specs = restarted(&specs, &result.x);
    Ok(Calibration {
        params,
        sensors,
        estimates,
        not_identifiable,
        held,
        specs,
        priors,
        fit: result,
        escalated: None,
        suspect,
    })
}

/// The base rates the tool calibrates itself when the manual looks off (diagnosis.md,
/// "Escalation"): the wheel mass and the spring's, the damper's and the tire's rates, and any
/// nonlinear coefficient of another vehicle's ([`foreign_nonlinear`]). The sprung mass is
/// calibrated through the payload and the actuator whenever its command is recorded, as always.
pub const ESCALATED: [&str; 5] = ["m1", "spring.c1", "damper.x2", "damper.x3", "tire.c3"];
/// A wear factor above this is a part better than new: not wear, a manual that is off.
pub const MAX_PHYSICAL_WEAR: f64 = 1.2;
/// A wear factor below this is a part that no longer works (the wear law reaches 0.4 for a tire
/// at 400 000 km, a damper 0.66): not wear either.
pub const MIN_PHYSICAL_WEAR: f64 = 0.3;
/// A payload below this share of `m2` (a body a third lighter than its manual says) is a wrong
/// manual, not a lighter load.
pub const MIN_PHYSICAL_PAYLOAD_SHARE: f64 = -0.3;

/// A nonlinear term whose part of its element's rate at the vehicle's own scale exceeds this
/// share of the linear rate belongs to another vehicle (a car's tire law left in a rig's manual).
pub const FOREIGN_NONLINEAR_SHARE: f64 = 0.5;

/// The nonlinear coefficients of `base` that dominate their element at its own scale, which an
/// escalated calibration frees beside the rates: the tire's `tire.c4` (`2 c4 D0` against `c3` at
/// the static compression), the damper's `damper.x4` (`x4 v` against its slopes at the body
/// mode's velocity), the spring's `spring.c2` (`3 c2 s0^2` against `c1` at the static deflection).
pub fn foreign_nonlinear(base: &Params) -> Vec<&'static str> {
    let Ok(eq) = crate::model::static_equilibrium(base) else {
        return vec![];
    };
    let scales = Scales::of(base);
    let velocity = scales.length * scales.omega;
    let terms = [
        ("tire.c4", (2.0 * base.c4 * eq.d0).abs(), base.c3.abs()),
        (
            "damper.x4",
            (base.x4 * velocity).abs(),
            base.x2.abs().min(base.x3.abs()),
        ),
        (
            "spring.c2",
            (3.0 * base.c2 * eq.s0 * eq.s0).abs(),
            base.c1.abs(),
        ),
    ];
    terms
        .iter()
        .filter(|(_, part, linear)| *part > FOREIGN_NONLINEAR_SHARE * linear)
        .map(|(name, _, _)| *name)
        .collect()
}

/// Why and how the calibration went beyond the wear: the base rates it calibrated itself.
#[derive(Debug, Clone, PartialEq)]
pub struct Escalation {
    /// What the wear-only calibration said of the baseline, one reason each.
    pub reasons: Vec<String>,
    /// The base parameters calibrated besides the engineer's `--calibrate`.
    pub parameters: Vec<&'static str>,
}

/// Why the calibration `c` says the baseline is off, one reason per estimate: a wear factor
/// outside [[`MIN_PHYSICAL_WEAR`], [`MAX_PHYSICAL_WEAR`]] or at a bound, a payload below
/// [`MIN_PHYSICAL_PAYLOAD_SHARE`] of the body or at a bound, a calibrated parameter at a bound
/// (an actuator lag at its lower bound is a lag of zero, not a sign). Empty if none.
pub fn escalation_reasons(c: &Calibration) -> Vec<String> {
    reasons_of(&c.estimates, c.params.m2)
}

/// [`escalation_reasons`] of the estimates `estimates` of a model whose body mass is `m2`.
pub fn reasons_of(estimates: &[Estimate], m2: f64) -> Vec<String> {
    estimates
        .iter()
        .filter(|e| by_name(&e.name).is_some())
        .filter_map(|e| {
            let bound = match e.at_bound {
                Some(Bound::Lower) => Some(("lower", e.lower)),
                Some(Bound::Upper) => Some(("upper", e.upper)),
                None => None,
            };
            if e.name.starts_with("degradation.") && e.value > MAX_PHYSICAL_WEAR {
                return Some(format!(
                    "{} = {:.3}: above {MAX_PHYSICAL_WEAR}, a part better than new",
                    e.name, e.value
                ));
            }
            if e.name.starts_with("degradation.") && e.value < MIN_PHYSICAL_WEAR {
                return Some(format!(
                    "{} = {:.3}: below {MIN_PHYSICAL_WEAR}, a part that no longer works",
                    e.name, e.value
                ));
            }
            if e.name == "payload.mass" && e.value < MIN_PHYSICAL_PAYLOAD_SHARE * m2 {
                return Some(format!(
                    "payload.mass = {} kg: a body {:.0} % lighter than the baseline's m2",
                    super::stats::round6(e.value),
                    -100.0 * e.value / m2
                ));
            }
            if e.name == "actuator.lag" && e.at_bound == Some(Bound::Lower) {
                return None;
            }
            bound.map(|(side, value)| {
                format!(
                    "{} at its {side} bound {}",
                    e.name,
                    super::stats::round6(value)
                )
            })
        })
        .collect()
}

/// The start of an escalated calibration: the model `p` (calibrated from `base`) with its wear
/// folded into the rates the factors scale and the factors back at the baseline's, so that the
/// escalated fit starts where the one before ended; the payload back at the baseline's (the body
/// mass is weighed: it is what the scale is held at when nothing else sets it).
pub fn folded(base: &Params, p: &Params) -> Params {
    let mut p = p.clone();
    let ratio = |k: f64, k0: f64| if k0 != 0.0 { k / k0 } else { 1.0 };
    let (f1, f2, f3) = (
        ratio(p.k1, base.k1),
        ratio(p.k2, base.k2),
        ratio(p.k3, base.k3),
    );
    p.c1 *= f1;
    p.c2 *= f1;
    for x in [&mut p.x1, &mut p.x2, &mut p.x3, &mut p.x4] {
        *x *= f2;
    }
    for c in [&mut p.c3, &mut p.c4, &mut p.c5] {
        *c *= f3;
    }
    p.k1 = base.k1;
    p.k2 = base.k2;
    p.k3 = base.k3;
    p.payload_mass = base.payload_mass;
    p
}

/// What an escalation calibrates: the [`ESCALATED`] base parameters the engineer did not name and
/// any nonlinear coefficient of another vehicle's in the model `start` ([`foreign_nonlinear`]);
/// with the engineer's names first, the `--calibrate` list of the escalated calibration.
pub fn escalated_names(requested: &[String], start: &Params) -> (Vec<&'static str>, Vec<String>) {
    let named: Vec<&str> = requested
        .iter()
        .map(|n| n.split_once('=').map_or(n.as_str(), |(n, _)| n).trim())
        .collect();
    let mut parameters: Vec<&'static str> = ESCALATED
        .iter()
        .copied()
        .filter(|n| !named.contains(n))
        .collect();
    parameters.extend(
        foreign_nonlinear(start)
            .into_iter()
            .filter(|n| !named.contains(n)),
    );
    // Another vehicle's nonlinear term has no prior: its value is not this vehicle's manual.
    let foreign = foreign_nonlinear(start);
    let mut names: Vec<String> = requested.to_vec();
    names.extend(parameters.iter().map(|n| {
        if foreign.contains(n) {
            format!("{n}=free")
        } else {
            n.to_string()
        }
    }));
    (parameters, names)
}

/// The escalated calibration of `base` on the fit data when the wear-only one, `first`, says
/// the baseline is off ([`escalation_reasons`]) and some base rate is not yet calibrated: the
/// base parameters calibrated within the manual's tolerances (soft priors around the
/// baseline's values), the vehicle's scale held ([`plan`]). `None` when there is no reason.
pub fn escalate(
    data: &Data,
    base: &Params,
    requested: &[String],
    sensors: &Overrides,
    first: &Calibration,
) -> Result<Option<Calibration>, DiagnosisError> {
    let reasons = escalation_reasons(first);
    let start = folded(base, &first.params);
    let (parameters, names) = escalated_names(requested, &start);
    if reasons.is_empty() || parameters.is_empty() {
        return Ok(None);
    }
    let mut escalated = calibrate_from(
        data,
        Part::Fit,
        &start,
        &names,
        sensors,
        Some(After {
            sensors: &first.sensors,
            baseline: base,
            effects: &[],
            suspect: &[],
        }),
    )?;
    escalated.escalated = Some(Escalation {
        reasons,
        parameters,
    });
    Ok(Some(escalated))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnosis::recording::Channel;
    use crate::diagnosis::split::Split;
    use crate::diagnosis::synthetic::Setup;

    fn estimate<'a>(c: &'a Calibration, name: &str) -> &'a Estimate {
        c.estimates
            .iter()
            .find(|e| e.name == name)
            .unwrap_or_else(|| panic!("no estimate {name}: {:?}", c.estimates))
    }

    fn baseline() -> Params {
        Params {
            solver_step: 0.002,
            ..Params::plausible()
        }
    }

    #[test]
    fn the_most_trusted_parameter_that_resolves_a_weak_direction_is_held() {
        // Columns u, v and v + u / 10 (nearly): the near-null direction c2 - c1 - c0 / 10 names
        // c1 and c2 (c0's component is below the naming share), yet holding the most trusted
        // c0 leaves an identifiable pair; in the second Jacobian c0 is orthogonal to the
        // direction and holding it resolves nothing.
        let n = 200;
        let u = |k: usize| ((k as f64) * 0.37).sin();
        let v = |k: usize| ((k as f64) * 0.11).cos();
        let z = |k: usize| ((k as f64) * 1.3).sin() * 1e-7;
        let involved = nalgebra::DMatrix::from_fn(n, 3, |k, j| match j {
            0 => u(k),
            1 => v(k),
            _ => v(k) + 0.1 * u(k) + z(k),
        });
        let ranks = [0, 5, 6];
        let weak = crate::diagnosis::fit::weakest_direction(&involved, 1.0).unwrap();
        assert!(weak.index > MAX_COLLINEARITY, "{weak:?}");
        assert!(weak.members.iter().all(|(j, _)| *j != 0), "{weak:?}");
        assert_eq!(to_hold(&involved, &weak, &ranks), Some(0));
        let apart = nalgebra::DMatrix::from_fn(n, 3, |k, j| match j {
            0 => u(k),
            1 => v(k),
            _ => v(k) + z(k),
        });
        let weak = crate::diagnosis::fit::weakest_direction(&apart, 1.0).unwrap();
        assert_eq!(to_hold(&apart, &weak, &ranks), Some(1));
    }

    #[test]
    fn wear_payload_and_sensor_nuisances_are_recovered_together() {
        let truth = Params {
            k2: 0.83,
            payload_mass: -40.0,
            ..Params::plausible()
        };
        let mut setup = Setup::car(truth, 40.0, 100.0, 0.02, 3);
        setup.channels = vec![
            (Channel::BodyAccel, 1.06, 0.004, 0.05),
            (Channel::WheelAccel, 0.95, 0.002, -0.1),
            (Channel::SuspTravel, 1.0, 0.0, 0.0),
        ];
        let rec = setup.record();
        let data = Data {
            rec: &rec,
            other: None,
            split: Split::new(&rec, 0.3).unwrap(),
        };
        let c = calibrate(&data, Part::Fit, &baseline(), &[], &Overrides::default()).unwrap();
        let summary = format!("{:#?}\n{:?}", c.estimates, c.not_identifiable);
        assert!((c.params.k2 - 0.83).abs() < 0.03, "{summary}");
        assert!((c.params.payload_mass + 40.0).abs() < 5.0, "{summary}");
        assert!((c.sensors.gain[0] - 1.06).abs() < 0.015, "{summary}");
        assert!((c.sensors.gain[1] - 0.95).abs() < 0.015, "{summary}");
        assert!((c.sensors.delay_s[0] - 0.004).abs() < 0.001, "{summary}");
        assert!((c.sensors.delay_s[1] - 0.002).abs() < 0.001, "{summary}");
        // Standard errors are finite, and the payload's covers its error at a few sigma.
        let payload = estimate(&c, "payload.mass");
        assert!(payload.sd.is_finite() && payload.sd > 0.0, "{summary}");
        assert!(payload.at_bound.is_none());
    }

    #[test]
    fn an_actuator_gain_of_either_sign_and_its_lag_are_recovered() {
        let truth = Params {
            actuator_gain: -2.5,
            actuator_lag: 0.02,
            ..Params::plausible()
        };
        let mut setup = Setup::car(truth, 30.0, 100.0, 0.02, 4);
        setup.actuator_rms = 60.0;
        let rec = setup.record();
        let data = Data {
            rec: &rec,
            other: None,
            split: Split::new(&rec, 0.3).unwrap(),
        };
        let c = calibrate(&data, Part::Fit, &baseline(), &[], &Overrides::default()).unwrap();
        let summary = format!("{:#?}\n{:?}", c.estimates, c.not_identifiable);
        assert!((c.params.actuator_gain + 2.5).abs() < 0.1, "{summary}");
        assert!((c.params.actuator_lag - 0.02).abs() < 0.003, "{summary}");
    }

    #[test]
    fn a_parameter_a_wear_factor_scales_is_named_and_the_factor_held() {
        let rec = Setup::car(Params::plausible(), 20.0, 100.0, 0.02, 5).record();
        let p = plan(
            &rec,
            &Params::plausible(),
            &["tire.c3".into(), "m2".into()],
            &Overrides::default(),
        )
        .unwrap();
        let names: Vec<String> = p.specs.iter().map(|s| s.name(&rec)).collect();
        assert!(names.contains(&"tire.c3".to_string()));
        assert!(!names.contains(&"degradation.k3".to_string()), "{names:?}");
        assert!(!names.contains(&"m2".to_string()), "{names:?}");
        assert!(p
            .not_identifiable
            .iter()
            .any(|n| n.starts_with("degradation.k3 with tire.c3")));
        assert!(p
            .not_identifiable
            .iter()
            .any(|n| n.starts_with("m2 with payload.mass")));
        let e = plan(
            &rec,
            &Params::plausible(),
            &["solver.step".into()],
            &Overrides::default(),
        )
        .err()
        .unwrap();
        assert!(e.to_string().contains("solver.step"), "{e}");
        let e = plan(
            &rec,
            &Params::plausible(),
            &["spring.c9".into()],
            &Overrides::default(),
        )
        .err()
        .unwrap();
        assert!(
            e.to_string().contains("unknown parameter 'spring.c9'"),
            "{e}"
        );
    }

    #[test]
    fn an_unobservable_scale_is_named_and_the_body_mass_held() {
        // A rig-like system driven by an actuator of unknown gain: scaling every mass,
        // stiffness, damping and the gain together leaves the motion unchanged.
        let truth = Params {
            m1: 1.2,
            m2: 2.5,
            c1: 900.0,
            c2: 0.0,
            c3: 4000.0,
            c4: 0.0,
            x2: 15.0,
            x3: 15.0,
            x4: 0.0,
            x6: 0.0,
            actuator_gain: -4.0,
            actuator_lag: 0.01,
            solver_step: 0.001,
            ..Params::plausible()
        };
        let mut setup = Setup::car(truth.clone(), 30.0, 200.0, 0.01, 6);
        setup.channels = vec![
            (Channel::BodyPos, 1.0, 0.0, 0.0),
            (Channel::WheelPos, 1.0, 0.0, 0.0),
        ];
        setup.road_rms = 0.002;
        setup.actuator_rms = 1.0;
        let rec = setup.record();
        let data = Data {
            rec: &rec,
            other: None,
            split: Split::new(&rec, 0.3).unwrap(),
        };
        let manual = Params {
            m1: 0.8,
            c1: 500.0,
            c3: 6000.0,
            x2: 30.0,
            x3: 30.0,
            actuator_gain: 1.0,
            actuator_lag: 0.0,
            ..truth.clone()
        };
        let names: Vec<String> = ["m1", "spring.c1", "tire.c3", "damper.x2", "damper.x3"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let c = calibrate(&data, Part::Fit, &manual, &names, &Overrides::default()).unwrap();
        let summary = format!("{:#?}\n{:#?}", c.estimates, c.not_identifiable);
        assert!(c.held.iter().any(|h| h.name == "payload.mass"), "{summary}");
        assert!(
            c.not_identifiable
                .iter()
                .any(|n| n.starts_with("payload.mass with")),
            "{summary}"
        );
        // With the body mass held at the (true) manual value, the rest is found.
        for (name, truth) in [
            ("m1", 1.2),
            ("spring.c1", 900.0),
            ("tire.c3", 4000.0),
            ("damper.x2", 15.0),
            ("actuator.gain", -4.0),
        ] {
            let e = estimate(&c, name);
            assert!(
                (e.value - truth).abs() < 0.05 * truth.abs(),
                "{name}: {summary}"
            );
        }
    }

    #[test]
    fn a_car_tire_law_in_a_rig_manual_is_foreign_and_a_car_keeps_its_own() {
        // The plausible car's own nonlinear terms are a small part of its rates.
        assert!(foreign_nonlinear(&Params::plausible()).is_empty());
        // A rig's manual that names its masses, rates and damper and leaves the car's tire law
        // (c4 = 1e6 N/m2) and quadratic damper (x4 = -300 N s2/m2) in place.
        let rig = Params {
            m1: 1.2,
            m2: 2.6,
            c1: 1100.0,
            c3: 6000.0,
            x2: 12.0,
            x3: 12.0,
            ..Params::plausible()
        };
        assert_eq!(foreign_nonlinear(&rig), ["tire.c4", "damper.x4"]);
    }

    /// An estimate of `name` at `value`, at `at_bound` if given, without a prior.
    fn estimated(name: &str, value: f64, at_bound: Option<Bound>) -> Estimate {
        Estimate {
            name: name.into(),
            value,
            sd: 0.01,
            at_bound,
            lower: 0.1,
            upper: 3.0,
            prior: None,
        }
    }

    #[test]
    fn each_escalation_trigger_fires_on_its_side_of_its_threshold() {
        // The thresholds as the contract states them, written out: moving a constant fails here.
        let m2 = 250.0;
        let reasons = |name: &str, value: f64, at_bound: Option<Bound>| {
            reasons_of(&[estimated(name, value, at_bound)], m2)
        };
        // A wear factor above 1.2 is a part better than new, below 0.3 one that no longer works.
        assert!(reasons("degradation.k2", 1.21, None)[0].contains("above 1.2"));
        assert!(reasons("degradation.k1", 1.19, None).is_empty());
        assert!(reasons("degradation.k3", 0.29, None)[0].contains("below 0.3"));
        assert!(reasons("degradation.k3", 0.31, None).is_empty());
        // A payload below -0.3 m2 (-75 kg on a 250 kg body) is a wrong manual.
        assert!(reasons("payload.mass", -76.0, None)[0].contains("30 % lighter"));
        assert!(reasons("payload.mass", -74.0, None).is_empty());
        // Any model parameter at a bound, either side.
        assert!(reasons("m1", 20.0, Some(Bound::Upper))[0].contains("at its upper bound 3"));
        assert!(reasons("payload.mass", 10.0, Some(Bound::Lower))[0].contains("lower bound 0.1"));
        assert!(reasons("degradation.k2", 1.0, Some(Bound::Lower))[0].contains("lower bound"));
        // An actuator lag at its lower bound is a lag of zero; at its upper one it is a sign.
        assert!(reasons("actuator.lag", 2e-4, Some(Bound::Lower)).is_empty());
        assert!(!reasons("actuator.lag", 0.5, Some(Bound::Upper)).is_empty());
        // A sensor's gain at its bound is the sensor's matter (flagged, not an escalation).
        assert!(reasons("body_accel.gain", 1.1, Some(Bound::Upper)).is_empty());
    }

    #[test]
    fn the_manuals_tolerances_are_priors_a_name_can_change() {
        let rec = Setup::car(Params::plausible(), 20.0, 100.0, 0.02, 5).record();
        let base = Params::plausible();
        let spec_of = |args: &[&str], name: &str| {
            let args: Vec<String> = args.iter().map(|a| a.to_string()).collect();
            let p = plan(&rec, &base, &args, &Overrides::default()).unwrap();
            p.specs
                .into_iter()
                .find(|s| s.name(&rec) == name)
                .unwrap_or_else(|| panic!("no {name}"))
        };
        // Masses 15 %, spring and tire rates 30 %, dampers 40 %: the sd of ln(value / manual).
        for (name, tolerance) in [
            ("m1", 0.15),
            ("spring.c1", 0.30),
            ("tire.c3", 0.30),
            ("damper.x2", 0.40),
        ] {
            let s = spec_of(&[name], name);
            let p = s.prior.unwrap_or_else(|| panic!("{name}: no prior"));
            assert_eq!(p.centre, value_of(&base, name), "{name}");
            assert!((p.sd - (1.0f64 + tolerance).ln()).abs() < 1e-12, "{name}");
            assert!((s.prior_tolerance() - tolerance).abs() < 1e-12, "{name}");
            // Priors, not bounds: 30 times either way.
            assert!(
                (s.upper / value_of(&base, name) - 30.0).abs() < 1e-9,
                "{name}"
            );
        }
        // NAME=TOL and NAME=free change one; the last of a repeated name wins.
        let s = spec_of(&["tire.c3=20%"], "tire.c3");
        assert!((s.prior_tolerance() - 0.2).abs() < 1e-12);
        let s = spec_of(&["tire.c3=0.5", "tire.c3=free"], "tire.c3");
        assert_eq!(s.prior, None);
        assert!((s.upper / base.c3 - 10.0).abs() < 1e-9);
        let s = spec_of(&["spring.c1=free", "spring.c1=0.1"], "spring.c1");
        assert!((s.prior_tolerance() - 0.1).abs() < 1e-12);
        // A parameter the contract gives no prior has none unless a tolerance is named.
        assert_eq!(spec_of(&["damper.sigma_dz"], "damper.sigma_dz").prior, None);
        let s = spec_of(&["damper.sigma_dz=0.5"], "damper.sigma_dz");
        assert!((s.prior_tolerance() - 0.5).abs() < 1e-12);
        // Beyond two tolerances is flagged: 1.3^2 = 1.69 times the manual's rate is at z = 2.
        let s = spec_of(&["spring.c1"], "spring.c1");
        assert!((s.prior_z(1.69 * base.c1) - 2.0).abs() < 1e-9);
        for (factor, beyond) in [(1.7, true), (1.68, false), (1.0 / 1.7, true), (0.6, false)] {
            let prior = PriorOf {
                value: base.c1,
                tolerance: 0.3,
                z: s.prior_z(factor * base.c1),
            };
            assert_eq!(prior.beyond_tolerance(), beyond, "{factor}");
        }
        for bad in ["m1=0", "m1=-0.2", "m1=lots", "m1=11"] {
            let e = plan(&rec, &base, &[bad.to_string()], &Overrides::default())
                .err()
                .unwrap()
                .to_string();
            assert!(
                e.starts_with("--calibrate: m1=") && e.contains("tolerance"),
                "{e}"
            );
        }
    }

    #[test]
    fn the_vehicles_scale_is_held_when_masses_and_rates_are_all_free() {
        let rec = Setup::car(Params::plausible(), 20.0, 100.0, 0.02, 5).record();
        let base = Params::plausible();
        let planned = |args: &[&str]| {
            let args: Vec<String> = args.iter().map(|a| a.to_string()).collect();
            plan(&rec, &base, &args, &Overrides::default()).unwrap()
        };
        let free = |p: &Plan| -> Vec<String> { p.specs.iter().map(|s| s.name(&rec)).collect() };
        // The wheel mass with the wear factors (each scales its rate): the scale is free, so the
        // sprung mass keeps the manual's value.
        let p = planned(&["m1"]);
        assert!(
            !free(&p).contains(&"payload.mass".to_string()),
            "{:?}",
            free(&p)
        );
        assert!(p
            .held
            .iter()
            .any(|h| h.name == "payload.mass" && h.value == 0.0));
        assert!(p
            .not_identifiable
            .iter()
            .any(|n| n.starts_with("payload.mass with m1, spring.c1")
                || n.starts_with("payload.mass with m1, degradation.k1")));
        // The wheel mass fixed: the wear factors alone leave the scale seen, the payload free.
        assert!(free(&planned(&[])).contains(&"payload.mass".to_string()));
        assert!(free(&planned(&["spring.c1", "tire.c3"])).contains(&"payload.mass".to_string()));
        // The body's mass named by the engineer: free after all.
        assert!(free(&planned(&["m1", "payload.mass"])).contains(&"payload.mass".to_string()));
        assert!(free(&planned(&["m1", "m2"])).contains(&"payload.mass".to_string()));
    }

    #[test]
    fn an_estimate_at_its_bound_is_flagged_and_a_parameters_escalates() {
        // An actuator 70 times stronger than the manual's gain of 1 (its range is 50 times) and a
        // body accelerometer reading 15 % high (its prior is 10 %): both end at their bounds.
        let truth = Params {
            actuator_gain: 70.0,
            ..baseline()
        };
        let mut setup = Setup::car(truth, 30.0, 100.0, 0.02, 8);
        setup.actuator_rms = 1.0;
        setup.channels[0].1 = 1.15;
        let rec = setup.record();
        let data = Data {
            rec: &rec,
            other: None,
            split: Split::new(&rec, 0.3).unwrap(),
        };
        let c = calibrate(&data, Part::Fit, &baseline(), &[], &Overrides::default()).unwrap();
        let summary = format!("{:#?}", c.estimates);
        let gain = estimate(&c, "actuator.gain");
        assert_eq!(gain.at_bound, Some(Bound::Upper), "{summary}");
        assert_eq!(gain.value, 50.0, "{summary}");
        let sensor = estimate(&c, "body_accel.gain");
        assert_eq!(sensor.at_bound, Some(Bound::Upper), "{summary}");
        assert!((sensor.value - 1.1).abs() < 1e-9, "{summary}");
        // The parameter's bound says the baseline is off; the sensor's does not.
        let reasons = escalation_reasons(&c);
        assert_eq!(
            reasons,
            ["actuator.gain at its upper bound 50"],
            "{summary}"
        );
    }
}
