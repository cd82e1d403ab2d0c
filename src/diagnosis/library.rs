//! The open library of candidate effects (model.md, "Physics the paper leaves out"). Each effect
//! names itself, describes its signature, gives its regressor terms for the sparse regression of
//! the residual forces ([`super::rank`]) and the parameters it switches on for the refit
//! ([`super::confirm`]), with FMI names, start values and bounds. Adding an effect is adding one
//! `impl Effect` to [`library`].
//!
//! Residual forces (restoring-force analysis, with the states of the calibrated model):
//! - suspension: `R_susp = M2 * (a2_measured - a2_model)`, the suspension force the model misses
//!   (from `M2 (a2 + g) = Fsusp`);
//! - tire: `R_tire = m1 (a1_measured - a1_model) + M2 (a2_measured - a2_model)`, the tire force
//!   it misses (from `m1 a1 + M2 a2 + (m1 + M2) g = Ftire`), when the wheel's acceleration is
//!   recorded (or derived from `wheel_pos`).
//!
//! The payload is not in the library: a body heavier or lighter than the baseline's is
//! calibrated (`payload.mass`, signed), not missing physics. Starts and bounds scale with the
//! car or rig (its weight, its tire's critical damping), so a 2 kg rig and a 250 kg car share
//! one library.

use crate::model::Params;

use super::compare::SimRun;
use super::fit::{Spec, Transform};

/// What the regressors of an effect see: the model's states over the fit segment and the
/// residual forces.
pub struct Context<'a> {
    pub params: &'a Params,
    pub sim: &'a SimRun,
    pub range: std::ops::Range<usize>,
    /// Suspension-force residual over `range` [N].
    pub susp_residual: Vec<f64>,
    /// Tire-force residual over `range` [N], if wheel_accel is recorded.
    pub tire_residual: Option<Vec<f64>>,
    /// Total tire force estimated from the measured accelerations over the whole recording
    /// (`m1 (a1 + g) + M2 (a2 + g)`, biases removed), if wheel_accel is recorded.
    pub tire_force_estimate: Option<Vec<f64>>,
}

impl Context<'_> {
    fn over<F: Fn(usize) -> f64>(&self, f: F) -> Vec<f64> {
        self.range.clone().map(f).collect()
    }

    fn zeros(&self) -> Vec<f64> {
        vec![0.0; self.range.len()]
    }

    /// Dynamic suspension compression `d = z1 - z2 = -susp_travel` at sample k.
    pub fn compression(&self, k: usize) -> f64 {
        -self.sim.susp_travel[k]
    }
}

/// One regressor: the force per unit coefficient added to the suspension and tire residuals.
#[derive(Debug, Clone, PartialEq)]
pub struct Term {
    /// The variant (e.g. the bump stop's gap), for the report.
    pub label: String,
    pub susp: Vec<f64>,
    pub tire: Vec<f64>,
    /// The variant's fixed value (bump stop gap), if any.
    pub variant: Option<f64>,
}

/// A candidate effect of the library.
pub trait Effect: Sync {
    /// The effect's name in diagnosis.json.
    fn name(&self) -> &'static str;
    /// What it looks like in a recording.
    fn signature(&self) -> &'static str;
    /// Regressor terms (several variants when a nonlinear parameter is gridded); empty when the
    /// effect cannot act on this recording.
    fn terms(&self, ctx: &Context) -> Vec<Term>;
    /// The free parameters of the refit for the chosen `term` and its regression coefficient.
    fn parameters(&self, term: &Term, coefficient: f64, p: &Params) -> Vec<Spec>;
    /// Parameters switched on at fixed values.
    fn fixed(&self) -> Vec<(&'static str, f64)> {
        vec![]
    }
    /// The name of the main parameter (diagnosis.md), if any.
    fn main_parameter(&self) -> Option<&'static str>;
    /// One sentence a vehicle engineer can check, for the fitted parameter values.
    fn evidence(&self, values: &[(&'static str, f64)], ctx: &Context) -> String;
}

fn value(values: &[(&'static str, f64)], name: &str) -> f64 {
    values
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, v)| *v)
        .unwrap_or(f64::NAN)
}

/// Dry strut friction `Fc tanh(sdot / v_eps)`.
pub struct StrutFriction;

impl Effect for StrutFriction {
    fn name(&self) -> &'static str {
        "strut_friction"
    }
    fn signature(&self) -> &'static str {
        "a suspension-force step at zero suspension velocity (sticking at reversals), strongest at small amplitudes"
    }
    fn terms(&self, ctx: &Context) -> Vec<Term> {
        let v_eps = ctx.params.friction_v_eps;
        vec![Term {
            label: format!("tanh(sdot / {v_eps} m/s)"),
            susp: ctx.over(|k| (ctx.sim.compression_rate[k] / v_eps).tanh()),
            tire: ctx.zeros(),
            variant: None,
        }]
    }
    fn parameters(&self, _term: &Term, coefficient: f64, p: &Params) -> Vec<Spec> {
        // Dry friction up to 12 % of the body's weight (RK4 at 1 ms stays stable to about 300 N
        // on the car, see model.md).
        let weight = p.sprung_mass() * p.gravity;
        let upper = (0.12 * weight).min(280.0);
        vec![Spec::param(
            "friction.force",
            coefficient.clamp(0.002 * weight, 0.9 * upper),
            0.0,
            upper,
            Transform::Linear(0.01 * weight),
        )]
    }
    fn main_parameter(&self) -> Option<&'static str> {
        Some("friction.force")
    }
    fn evidence(&self, values: &[(&'static str, f64)], _ctx: &Context) -> String {
        format!(
            "the residual suspension force changes sign with the suspension velocity, a dry friction of {:.0} N in the strut (check: push the body down slowly, it sticks before it moves)",
            value(values, "friction.force")
        )
    }
}

/// Compression bump stop `kb max(0, d - gap)`.
pub struct BumpStop;

impl Effect for BumpStop {
    fn name(&self) -> &'static str {
        "bump_stop"
    }
    fn signature(&self) -> &'static str {
        "a stiffening suspension force beyond some compression, only at the largest compressions (few events)"
    }
    fn terms(&self, ctx: &Context) -> Vec<Term> {
        let mut d: Vec<f64> = ctx.range.clone().map(|k| ctx.compression(k)).collect();
        d.sort_by(f64::total_cmp);
        let max = d.last().copied().unwrap_or(0.0);
        if max <= 1e-4 {
            return vec![];
        }
        let quantile = |q: f64| d[((d.len() - 1) as f64 * q).round() as usize];
        let mut gaps: Vec<f64> = [0.9, 0.97, 0.99, 0.997]
            .iter()
            .map(|&q| quantile(q))
            .filter(|g| *g > 0.0 && *g < max)
            .collect();
        gaps.dedup_by(|a, b| (*a - *b).abs() < 1e-5);
        gaps.into_iter()
            .map(|gap| Term {
                label: format!("max(0, d - {:.4} m)", gap),
                susp: ctx.over(|k| (ctx.compression(k) - gap).max(0.0)),
                tire: ctx.zeros(),
                variant: Some(gap),
            })
            .collect()
    }
    fn parameters(&self, term: &Term, coefficient: f64, p: &Params) -> Vec<Spec> {
        let gap = term.variant.unwrap_or(0.05);
        let spring = p.k1 * p.c1;
        let k = coefficient.clamp(0.2 * spring, 100.0 * spring);
        vec![
            Spec::param("bump_stop.gap", gap, 0.0, 0.3, Transform::Linear(0.002)),
            Spec::param(
                "bump_stop.stiffness",
                k,
                0.0,
                400.0 * spring,
                Transform::Linear(k),
            ),
        ]
    }
    fn main_parameter(&self) -> Option<&'static str> {
        Some("bump_stop.gap")
    }
    fn evidence(&self, values: &[(&'static str, f64)], _ctx: &Context) -> String {
        format!(
            "the residual suspension force grows only beyond {:.1} mm of compression, a bump stop of {:.0} kN/m (check: the free travel to the bump stop from the loaded ride height)",
            1e3 * value(values, "bump_stop.gap"),
            1e-3 * value(values, "bump_stop.stiffness")
        )
    }
}

/// Tire lift-off: the total tire force clamped to `>= 0`.
pub struct TireLiftOff;

impl Effect for TireLiftOff {
    fn name(&self) -> &'static str {
        "tire_lift_off"
    }
    fn signature(&self) -> &'static str {
        "the model's tire force goes negative (the tire pulls the wheel down) where the measured accelerations say the tire force is about zero"
    }
    fn terms(&self, ctx: &Context) -> Vec<Term> {
        let model_negative = ctx.range.clone().any(|k| ctx.sim.tire_force[k] < 0.0);
        let measured_negative = ctx
            .tire_force_estimate
            .as_ref()
            .is_some_and(|f| f.iter().any(|&v| v < 0.0));
        if !(model_negative || measured_negative) {
            return vec![];
        }
        vec![Term {
            label: "max(0, -Ftire)".into(),
            susp: ctx.zeros(),
            tire: ctx.over(|k| (-ctx.sim.tire_force[k]).max(0.0)),
            variant: None,
        }]
    }
    fn parameters(&self, _term: &Term, _coefficient: f64, _p: &Params) -> Vec<Spec> {
        vec![]
    }
    fn fixed(&self) -> Vec<(&'static str, f64)> {
        vec![("tire.lift_off", 1.0)]
    }
    fn main_parameter(&self) -> Option<&'static str> {
        None
    }
    fn evidence(&self, _values: &[(&'static str, f64)], ctx: &Context) -> String {
        let samples = ctx
            .range
            .clone()
            .filter(|&k| ctx.sim.tire_force[k] < 0.0)
            .count();
        format!(
            "without lift-off the model's tire pulls the wheel down in {samples} samples of the fit segment; with the wheel free to leave the road the fit improves (check: wheel hop on the largest road inputs)"
        )
    }
}

/// Tire damping `ct * Ddot`.
pub struct TireDamping;

impl Effect for TireDamping {
    fn name(&self) -> &'static str {
        "tire_damping"
    }
    fn signature(&self) -> &'static str {
        "a tire-force residual in phase with the tire compression rate: a better damped wheel hop"
    }
    fn terms(&self, ctx: &Context) -> Vec<Term> {
        vec![Term {
            label: "Ddot".into(),
            susp: ctx.zeros(),
            tire: ctx.over(|k| ctx.sim.tire_rate[k]),
            variant: None,
        }]
    }
    fn parameters(&self, _term: &Term, coefficient: f64, p: &Params) -> Vec<Spec> {
        // In units of the wheel's critical damping on the tire, 2 sqrt(kt m1).
        let critical = 2.0 * (p.k3 * p.c3 * p.m1).max(0.0).sqrt();
        vec![Spec::param(
            "tire.damping",
            coefficient.clamp(0.01 * critical, critical),
            0.0,
            2.0 * critical,
            Transform::Linear(0.05 * critical),
        )]
    }
    fn main_parameter(&self) -> Option<&'static str> {
        Some("tire.damping")
    }
    fn evidence(&self, values: &[(&'static str, f64)], _ctx: &Context) -> String {
        format!(
            "the wheel-hop resonance is damped more than the suspension damper explains: a tire damping of {:.0} N s/m (check: the wheel-hop peak of the wheel acceleration)",
            value(values, "tire.damping")
        )
    }
}

/// Every candidate effect, in library order.
pub fn library() -> Vec<Box<dyn Effect>> {
    vec![
        Box::new(StrutFriction),
        Box::new(BumpStop),
        Box::new(TireLiftOff),
        Box::new(TireDamping),
    ]
}
