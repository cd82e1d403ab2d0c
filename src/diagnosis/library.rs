//! The open library of candidate effects (docs/model.md, "Optional physics";
//! docs/guide/diagnose.md, "The effect library"). Each effect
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
    /// Suspension-force residual over `range` \[N\].
    pub susp_residual: Vec<f64>,
    /// Tire-force residual over `range` \[N\], if wheel_accel is recorded.
    pub tire_residual: Option<Vec<f64>>,
    /// Total tire force estimated from the measured accelerations over the whole recording
    /// (`m1 (a1 + g) + M2 (a2 + g)`, biases removed), if wheel_accel is recorded.
    pub tire_force_estimate: Option<Vec<f64>>,
    /// Sampling interval \[s\].
    pub dt: f64,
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
#[derive(Debug, Clone, PartialEq, Default)]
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
    /// The free parameters of the refit for the chosen `term` and its regression coefficient,
    /// on the model `p` and a recording sampled every `dt` seconds.
    fn parameters(&self, term: &Term, coefficient: f64, p: &Params, dt: f64) -> Vec<Spec>;
    /// Parameters switched on at fixed values.
    fn fixed(&self) -> Vec<(&'static str, f64)> {
        vec![]
    }
    /// The values that switch the effect off again.
    fn off(&self) -> Vec<(&'static str, f64)>;
    /// The name of the main parameter (diagnosis.md), if any.
    fn main_parameter(&self) -> Option<&'static str>;
    /// One sentence a vehicle engineer can check, for the fitted parameter values.
    fn evidence(&self, values: &[(&'static str, f64)], ctx: &Context) -> String;
    /// Whether fitted values still describe this effect physically (a bump stop the strut
    /// rests on is a progressive spring, a mount at its stiffest is rigid); the reason if not.
    fn implausible(&self, _values: &[(&'static str, f64)], _ctx: &Context) -> Option<String> {
        None
    }
}

/// Most a strut's dry friction may be, as a share of the body's weight: a car's strut has 1 to
/// 4 %, a truck's leaf spring up to a tenth; beyond a fifth the suspension is seized.
pub const FRICTION_MAX_SHARE: f64 = 0.2;

/// Most of the fit samples a bump stop may act on: beyond, it is part of the spring's law.
pub const BUMP_STOP_MAX_SHARE: f64 = 0.1;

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
    fn off(&self) -> Vec<(&'static str, f64)> {
        vec![("friction.force", 0.0)]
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
    fn parameters(&self, _term: &Term, coefficient: f64, p: &Params, _dt: f64) -> Vec<Spec> {
        // Dry friction up to a share of the body's weight; the integrator takes the substeps
        // its stiffness needs (model::stiffness), so no step size caps it.
        let weight = p.sprung_mass() * p.gravity;
        let upper = FRICTION_MAX_SHARE * weight;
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
    /// Coulomb friction is one force level both ways (a seal's friction does not know the
    /// stroke's direction); a step in the residual that differs by side is a damper curve whose
    /// compression and rebound valves differ from the model's, not friction.
    fn implausible(&self, _values: &[(&'static str, f64)], ctx: &Context) -> Option<String> {
        let (compression, rebound) = friction_by_side(ctx)?;
        let (lo, hi) = (compression.min(rebound), compression.max(rebound));
        if lo <= 0.0 || hi > FRICTION_MAX_ASYMMETRY * lo {
            return Some(format!(
                "the step in the residual force differs by side ({compression:.0} N in compression, {rebound:.0} N in rebound): a damper curve, not Coulomb friction"
            ));
        }
        None
    }
}

/// Most a friction's two sides may differ (ratio of the larger step to the smaller).
pub const FRICTION_MAX_ASYMMETRY: f64 = 2.0;

/// The residual suspension force's step at zero velocity, fitted separately for compression and
/// rebound (`tanh(sdot / v_eps)` on each side), beside terms in `sdot` and `sdot |sdot|` that
/// take up a smooth change of the damper curve: (compression step, rebound step) \[N\], each
/// positive for a force against the motion.
pub fn friction_by_side(ctx: &Context) -> Option<(f64, f64)> {
    let v_eps = ctx.params.friction_v_eps;
    let v = |k: usize| ctx.sim.compression_rate[k];
    let step = |k: usize| (v(k) / v_eps).tanh();
    let side =
        |k: usize, compression: bool, x: f64| if (v(k) > 0.0) == compression { x } else { 0.0 };
    let columns = vec![
        ctx.over(|k| side(k, true, step(k))),
        ctx.over(|k| side(k, false, step(k))),
        ctx.over(|k| side(k, true, v(k))),
        ctx.over(|k| side(k, false, v(k))),
        ctx.over(|k| side(k, true, v(k) * v(k))),
        ctx.over(|k| side(k, false, -v(k) * v(k))),
    ];
    let (beta, _, _) =
        super::stats::least_squares(&ctx.susp_residual, &columns, ctx.range.len() as f64)?;
    Some((beta[0], beta[1]))
}

/// Compression bump stop `kb max(0, d - gap)`.
pub struct BumpStop;

impl Effect for BumpStop {
    fn name(&self) -> &'static str {
        "bump_stop"
    }
    fn off(&self) -> Vec<(&'static str, f64)> {
        vec![("bump_stop.stiffness", 0.0)]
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
    fn parameters(&self, term: &Term, coefficient: f64, p: &Params, _dt: f64) -> Vec<Spec> {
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
    fn implausible(&self, values: &[(&'static str, f64)], ctx: &Context) -> Option<String> {
        let gap = value(values, "bump_stop.gap");
        let n = ctx.range.len().max(1);
        let touched = ctx
            .range
            .clone()
            .filter(|&k| ctx.compression(k) > gap)
            .count();
        let share = touched as f64 / n as f64;
        (share > BUMP_STOP_MAX_SHARE).then(|| {
            format!(
                "a bump stop at {:.1} mm acts on {:.0} % of the samples (more than {:.0} %): a progressive spring, not a bump stop",
                1e3 * gap,
                100.0 * share,
                100.0 * BUMP_STOP_MAX_SHARE
            )
        })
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
    fn off(&self) -> Vec<(&'static str, f64)> {
        vec![("tire.lift_off", 0.0)]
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
    fn parameters(&self, _term: &Term, _coefficient: f64, _p: &Params, _dt: f64) -> Vec<Spec> {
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
    fn off(&self) -> Vec<(&'static str, f64)> {
        vec![("tire.damping", 0.0)]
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
    fn parameters(&self, _term: &Term, coefficient: f64, p: &Params, _dt: f64) -> Vec<Spec> {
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

/// The stiffest top mount the library fits has its corner frequency `km / (2 pi c)` at this
/// many times the sampling rate.
pub const MOUNT_CORNER_OVER_RATE: f64 = 2.0;

/// A compliant damper top mount (`top_mount.stiffness`, the damping `top_mount.damping` at 0).
pub struct TopMount;

impl TopMount {
    /// The damper's local slope `dFd / dsdot` of the model (eq. 5's derivative with its position
    /// factor), at sample k.
    fn slope(ctx: &Context, k: usize) -> f64 {
        let p = ctx.params;
        let v = ctx.sim.compression_rate[k];
        let d = ctx.compression(k);
        let shape = p.x5 + p.x6 * (d / (3.0 * p.sigma_dz)).tanh();
        let linear = if v >= 0.0 { p.x2 } else { p.x3 };
        p.k2 * shape * (linear + 2.0 * p.x4 * v.abs())
    }
}

impl Effect for TopMount {
    fn name(&self) -> &'static str {
        "top_mount"
    }
    fn off(&self) -> Vec<(&'static str, f64)> {
        vec![("top_mount.stiffness", 0.0)]
    }
    fn signature(&self) -> &'static str {
        "the damper's force lags its velocity, as through a compliant mount: a less damped wheel hop and a stiffer wheel-to-body path above km / (2 pi c)"
    }
    fn terms(&self, ctx: &Context) -> Vec<Term> {
        let p = ctx.params;
        if !(p.x2 > 0.0 && p.x3 > 0.0 && p.x5 > p.x6.abs() && p.k2 > 0.0) {
            return vec![];
        }
        // Through a mount of stiffness km the damper's force is, to first order in 1/km,
        // Fd - (dFd/dsdot) (dFd/dt) / km: the term per unit 1/km.
        let f = &ctx.sim.damper_force;
        let n = f.len();
        let rate = |k: usize| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            (f[b] - f[a]) / ((b - a).max(1) as f64 * ctx.dt)
        };
        vec![Term {
            label: "-(dFd/dsdot) dFd/dt".into(),
            susp: ctx.over(|k| -Self::slope(ctx, k) * rate(k)),
            tire: ctx.zeros(),
            variant: None,
        }]
    }
    fn parameters(&self, _term: &Term, coefficient: f64, p: &Params, dt: f64) -> Vec<Spec> {
        // From a suspension ten times softer to a mount whose corner frequency km / (2 pi c) is
        // twice the sampling rate: stiffer, the recording cannot tell it from a rigid one.
        let damping = p.k2 * (p.x5 - p.x6.abs()) * p.x2.min(p.x3);
        let stiffest = MOUNT_CORNER_OVER_RATE * 2.0 * std::f64::consts::PI * damping / dt;
        let softest = (0.1 * p.k1 * p.c1).min(0.1 * stiffest);
        let start = if coefficient > 0.0 {
            (1.0 / coefficient).clamp(2.0 * softest, 0.5 * stiffest)
        } else {
            0.2 * stiffest
        };
        vec![Spec::param(
            "top_mount.stiffness",
            start,
            softest,
            stiffest,
            Transform::Log,
        )]
    }
    fn main_parameter(&self) -> Option<&'static str> {
        Some("top_mount.stiffness")
    }
    fn implausible(&self, values: &[(&'static str, f64)], ctx: &Context) -> Option<String> {
        let km = value(values, "top_mount.stiffness");
        let stiffest = self.parameters(&Term::default(), 0.0, ctx.params, ctx.dt)[0].upper;
        (km >= 0.99 * stiffest).then(|| {
            format!(
                "the mount's stiffness ends at its stiffest ({:.0} kN/m): a rigid mount",
                1e-3 * km
            )
        })
    }
    fn evidence(&self, values: &[(&'static str, f64)], _ctx: &Context) -> String {
        format!(
            "the damper's force lags the suspension velocity as through a top mount of {:.0} kN/m in series with the damper: the wheel hop is damped less than the damper alone explains (check: the damper's upper mount rubber)",
            1e-3 * value(values, "top_mount.stiffness")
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
        Box::new(TopMount),
    ]
}
