//! Element forces and the equations of motion (model.md, eqs. 4 to 8 in the up-positive frame).
//!
//! Everything here is generic over the scalar so that the same code gives values (`f64`) and exact
//! directional derivatives (`num_dual::Dual64`, forward-mode automatic differentiation) for the
//! FMI Jacobian calls: one set of equations, never a second hand-derived copy.

use num_dual::DualNum;

use super::params::{Correction, Params, TanhMode, KNEE_VELOCITY};

/// Scalars the equations are written over: `f64` and dual numbers.
pub trait Scalar: DualNum<Primitive = f64> + Copy {}
impl<T: DualNum<Primitive = f64> + Copy> Scalar for T {}

/// Continuous state `[z1, v1, z2, v2, Fa, u]`: wheel position and velocity, body position and
/// velocity, from the static equilibrium, up positive; the applied actuator force of the
/// actuator's first-order lag (unused, derivative 0, while `actuator.lag` = 0); the compression
/// of the damper's top mount (unused while `top_mount.stiffness` = 0, a rigid mount).
pub type State<T = f64> = [T; N_STATES];

/// Number of continuous states.
pub const N_STATES: usize = 6;

/// Index of each state in [`State`].
pub const WHEEL_POS: usize = 0;
pub const WHEEL_VEL: usize = 1;
pub const BODY_POS: usize = 2;
pub const BODY_VEL: usize = 3;
pub const ACTUATOR_FORCE: usize = 4;
pub const MOUNT_DEFLECTION: usize = 5;

/// The model inputs of model.md at one instant.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Inputs<T = f64> {
    /// `road_height` q \[m\].
    pub road_height: T,
    /// `road_velocity` qdot [m/s] (feeds tire damping only).
    pub road_velocity: T,
    /// `actuator_force` u \[N\], the actuator's command: the applied force pushing body and wheel
    /// apart is `actuator.gain * u` (through `actuator.lag`).
    pub actuator_force: T,
}

impl Inputs<f64> {
    pub fn road(road_height: f64) -> Self {
        Self {
            road_height,
            ..Self::default()
        }
    }

    pub fn lift<T: Scalar>(self) -> Inputs<T> {
        Inputs {
            road_height: T::from(self.road_height),
            road_velocity: T::from(self.road_velocity),
            actuator_force: T::from(self.actuator_force),
        }
    }
}

/// Static compressions found at initialization (model.md "Static equilibrium").
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Equilibrium {
    /// Static suspension compression s0 \[m\].
    pub s0: f64,
    /// Static tire compression D0 \[m\].
    pub d0: f64,
}

/// Every force and kinematic quantity at one instant; the outputs of model.md are read from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation<T = f64> {
    /// Spring force Fs (eq. 4).
    pub spring: T,
    /// Damper force Fd (eq. 5).
    pub damper: T,
    /// Strut friction Ff.
    pub friction: T,
    /// Bump stop Fb.
    pub bump_stop: T,
    /// Applied actuator force Fa (the lag state, or `gain * u` without lag).
    pub actuator: T,
    /// The generic correction's suspension and tire forces.
    pub correction: T,
    /// Rate of the top mount's compression `u' = sdot - v_damper` (0 without a mount).
    pub mount_rate: T,
    /// Total suspension force Fsusp = Fs + Fd + Ff + Fb + Fa + Fc (the correction's suspension
    /// terms).
    pub suspension: T,
    /// Total tire force, clamped at 0 with lift-off.
    pub tire: T,
    /// Tire compression D (total).
    pub tire_compression: T,
    /// Wheel acceleration z1''.
    pub wheel_accel: T,
    /// Body acceleration z2''.
    pub body_accel: T,
    /// Argument of the damper's position term, d / (3 sigma_dz).
    pub tanh_argument: T,
}

/// `tanh(x)` for values and dual numbers alike, written through `exp(-2|x|)`: a dual number's own
/// tanh (sinh / cosh) overflows to NaN beyond |x| of about 710, where tanh is plainly +-1 with a
/// zero derivative (friction at a fast suspension stroke).
#[inline(always)]
pub fn tanh<T: Scalar>(x: T) -> T {
    let e = if x.re() >= 0.0 {
        (-x * 2.0).exp()
    } else {
        (x * 2.0).exp()
    };
    let magnitude = (T::one() - e) / (T::one() + e);
    if x.re() >= 0.0 {
        magnitude
    } else {
        -magnitude
    }
}

/// The generic correction's valve terms: a compression-side slope and a knee on each side
/// (digressive valves that blow off near [`KNEE_VELOCITY`]), each 0 on the side it does not act.
#[inline(always)]
fn valve_terms<T: Scalar>(sdot: T, c: &Correction) -> T {
    if c.susp_vc == 0.0 && c.susp_kc == 0.0 && c.susp_kr == 0.0 {
        return T::zero();
    }
    if sdot.re() >= 0.0 {
        sdot * c.susp_vc + tanh(sdot * (1.0 / KNEE_VELOCITY)) * c.susp_kc
    } else {
        tanh(sdot * (1.0 / KNEE_VELOCITY)) * c.susp_kr
    }
}

/// `T(u)` of eq. 5 in the selected mode.
#[inline(always)]
fn position_shape<T: Scalar>(u: T, mode: TanhMode) -> T {
    match mode {
        TanhMode::Exact => tanh(u),
        TanhMode::Cubic => u - u * u * u / 3.0,
    }
}

/// A parameter set and its static equilibrium made ready for evaluation: the reciprocals the
/// equations divide by and which optional effects are on, computed once per simulation (or per
/// parameter change) rather than at every evaluation. [`evaluate_prepared`] is the one set of
/// equations; [`evaluate`] prepares and calls it.
#[derive(Debug, Clone, PartialEq)]
pub struct Prepared {
    params: Params,
    equilibrium: Equilibrium,
    inv_m1: f64,
    inv_sprung_mass: f64,
    inv_three_sigma: f64,
    inv_friction_v_eps: f64,
    inv_actuator_lag: f64,
    has_friction: bool,
    has_bump_stop: bool,
    has_lag: bool,
    has_mount: bool,
    has_correction: bool,
    has_tire_damping: bool,
    /// Every optional effect off and the exact tanh: the default case, which runs as
    /// [`BaseModel`].
    base_model: bool,
    /// The longest RK4 substep: `solver.step`, or less where the stiffness needs it
    /// ([`super::stiffness`]).
    substep: f64,
}

impl Prepared {
    pub fn new(params: Params, equilibrium: Equilibrium) -> Self {
        let has_friction = params.friction_force != 0.0;
        let has_lag = params.actuator_lag > 0.0;
        // The reciprocals of effects that are off are never read.
        let recip_if = |on: bool, x: f64| if on { 1.0 / x } else { 0.0 };
        let has_bump_stop = params.bump_stop_stiffness != 0.0;
        let has_mount = params.top_mount_stiffness > 0.0;
        let has_correction = !params.correction.is_zero();
        let has_tire_damping = params.tire_damping != 0.0;
        let base_model = !(has_friction
            || has_bump_stop
            || has_lag
            || has_mount
            || has_correction
            || has_tire_damping
            || params.tire_lift_off)
            && params.tanh_mode == TanhMode::Exact;
        Self {
            substep: super::stiffness::substep_limit(&params, &equilibrium),
            inv_m1: 1.0 / params.m1,
            inv_sprung_mass: 1.0 / params.sprung_mass(),
            inv_three_sigma: 1.0 / (3.0 * params.sigma_dz),
            inv_friction_v_eps: recip_if(has_friction, params.friction_v_eps),
            inv_actuator_lag: recip_if(has_lag, params.actuator_lag),
            has_friction,
            has_bump_stop,
            has_lag,
            has_mount,
            has_correction,
            has_tire_damping,
            base_model,
            params,
            equilibrium,
        }
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    pub fn equilibrium(&self) -> &Equilibrium {
        &self.equilibrium
    }

    /// Whether the set is the base model only (see [`BaseModel`]).
    pub fn is_base_model(&self) -> bool {
        self.base_model
    }

    /// The longest RK4 substep these parameters admit ([`super::stiffness::substep_limit`]).
    pub fn substep(&self) -> f64 {
        self.substep
    }
}

/// Which optional effects an evaluation includes, as a type the equations are monomorphized
/// for: [`AnyEffects`] reads the prepared flags at run time; [`BaseModel`] is the base model
/// alone, where the compiler drops the code of every optional effect. Both run the same
/// equations ([`evaluate_with`]); callers pick [`BaseModel`] only when
/// [`Prepared::is_base_model`] holds, so both give the same numbers.
pub trait Effects {
    fn friction(k: &Prepared) -> bool;
    fn bump_stop(k: &Prepared) -> bool;
    fn lag(k: &Prepared) -> bool;
    fn mount(k: &Prepared) -> bool;
    fn correction(k: &Prepared) -> bool;
    fn tire_damping(k: &Prepared) -> bool;
    fn lift_off(k: &Prepared) -> bool;
    fn tanh_mode(k: &Prepared) -> TanhMode;
    /// How many states (from the first) can change: the actuator and mount states are constant
    /// in the base model.
    const MOVING_STATES: usize;
}

/// Every effect as the parameters say.
pub struct AnyEffects;

/// The base model: no friction, bump stop, actuator lag, top mount, correction, tire damping or
/// lift-off; exact tanh.
pub struct BaseModel;

impl Effects for AnyEffects {
    fn friction(k: &Prepared) -> bool {
        k.has_friction
    }
    fn bump_stop(k: &Prepared) -> bool {
        k.has_bump_stop
    }
    fn lag(k: &Prepared) -> bool {
        k.has_lag
    }
    fn mount(k: &Prepared) -> bool {
        k.has_mount
    }
    fn correction(k: &Prepared) -> bool {
        k.has_correction
    }
    fn tire_damping(k: &Prepared) -> bool {
        k.has_tire_damping
    }
    fn lift_off(k: &Prepared) -> bool {
        k.params.tire_lift_off
    }
    fn tanh_mode(k: &Prepared) -> TanhMode {
        k.params.tanh_mode
    }
    const MOVING_STATES: usize = N_STATES;
}

impl Effects for BaseModel {
    fn friction(_: &Prepared) -> bool {
        false
    }
    fn bump_stop(_: &Prepared) -> bool {
        false
    }
    fn lag(_: &Prepared) -> bool {
        false
    }
    fn mount(_: &Prepared) -> bool {
        false
    }
    fn correction(_: &Prepared) -> bool {
        false
    }
    fn tire_damping(_: &Prepared) -> bool {
        false
    }
    fn lift_off(_: &Prepared) -> bool {
        false
    }
    fn tanh_mode(_: &Prepared) -> TanhMode {
        TanhMode::Exact
    }
    const MOVING_STATES: usize = 4;
}

/// Evaluates all forces and both accelerations for state `x` and inputs `u`.
pub fn evaluate<T: Scalar>(
    p: &Params,
    eq: &Equilibrium,
    x: &State<T>,
    u: &Inputs<T>,
) -> Evaluation<T> {
    evaluate_prepared(&Prepared::new(p.clone(), *eq), x, u)
}

/// [`evaluate`] on prepared parameters.
#[inline]
pub fn evaluate_prepared<T: Scalar>(k: &Prepared, x: &State<T>, u: &Inputs<T>) -> Evaluation<T> {
    if k.base_model {
        evaluate_with::<T, BaseModel>(k, x, u)
    } else {
        evaluate_with::<T, AnyEffects>(k, x, u)
    }
}

/// The equations of model.md, for values and dual numbers, with the optional effects `E` may
/// include. An effect that is off contributes exactly 0 and is skipped.
// Inlined into each RK4 stage, where the fields a stage does not read are never computed.
#[inline(always)]
pub fn evaluate_with<T: Scalar, E: Effects>(
    k: &Prepared,
    x: &State<T>,
    u: &Inputs<T>,
) -> Evaluation<T> {
    evaluate_from::<T, E>(k, x, u, &strut_forces::<T, E>(k, x))
}

/// The suspension forces that depend on the state alone (spring, damper, friction, bump stop,
/// the correction's suspension part): the part of an evaluation that the outputs after a step
/// and the first RK4 stage of the next step share (same state, other road input).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrutForces<T = f64> {
    spring: T,
    damper: T,
    mount_rate: T,
    friction: T,
    bump_stop: T,
    correction: T,
    tanh_argument: T,
}

/// [`StrutForces`] at state `x`.
#[inline(always)]
pub fn strut_forces<T: Scalar, E: Effects>(k: &Prepared, x: &State<T>) -> StrutForces<T> {
    let (p, eq) = (&k.params, &k.equilibrium);
    let [z1, v1, z2, v2, _, mount] = *x;
    let d = z1 - z2;
    let s = d + eq.s0;
    let sdot = v1 - v2;

    let spring = (s * p.c1 + s * s * s * p.c2) * p.k1;

    let tanh_argument = d * k.inv_three_sigma;
    let (damper, mount_rate) = if E::mount(k) {
        through_mount(k, tanh_argument, sdot, mount)
    } else {
        let linear = if sdot.re() >= 0.0 { p.x2 } else { p.x3 };
        // k2 scales the shape's two coefficients rather than the product: one multiplication
        // less after the tanh, on the longest chain of an RK4 stage.
        let force = (sdot * linear + sdot * sdot.abs() * p.x4 + p.x1)
            * (position_shape(tanh_argument, E::tanh_mode(k)) * (p.x6 * p.k2) + p.x5 * p.k2);
        (force, T::zero())
    };

    // Skipped when off: a tanh per evaluation is a third of the base model's cost.
    let friction = if E::friction(k) {
        tanh(sdot * k.inv_friction_v_eps) * p.friction_force
    } else {
        T::zero()
    };
    let excess = d - p.bump_stop_gap;
    let bump_stop = if E::bump_stop(k) && excess.re() > 0.0 {
        excess * p.bump_stop_stiffness
    } else {
        T::zero()
    };
    let correction = if E::correction(k) {
        let c = &p.correction;
        d * d * (d * c.susp_d3 + c.susp_d2)
            + sdot * sdot.abs() * c.susp_v2
            + sdot * sdot * sdot * c.susp_v3
            + d * sdot * c.susp_dv
            + valve_terms(sdot, c)
    } else {
        T::zero()
    };
    StrutForces {
        spring,
        damper,
        mount_rate,
        friction,
        bump_stop,
        correction,
        tanh_argument,
    }
}

/// The evaluation at state `x` and inputs `u`, `strut` being [`strut_forces`] at `x`.
#[inline(always)]
pub fn evaluate_from<T: Scalar, E: Effects>(
    k: &Prepared,
    x: &State<T>,
    u: &Inputs<T>,
    strut: &StrutForces<T>,
) -> Evaluation<T> {
    let (p, eq) = (&k.params, &k.equilibrium);
    let [z1, v1, _, _, lagged, _] = *x;
    let StrutForces {
        spring,
        damper,
        mount_rate,
        friction,
        bump_stop,
        correction: susp_correction,
        tanh_argument,
    } = *strut;
    let actuator = if E::lag(k) {
        lagged
    } else {
        u.actuator_force * p.actuator_gain
    };
    let deflection = u.road_height - z1;
    let tire_correction = if E::correction(k) {
        let c = &p.correction;
        deflection * deflection * (deflection * c.tire_d3 + c.tire_d2)
    } else {
        T::zero()
    };
    // An effect that is off is not added at all: to the compiler `x + 0.0` is no identity (it
    // turns -0.0 into 0.0), so each zero would stay, one more add on the stage's critical path.
    let mut suspension = spring + damper;
    if E::friction(k) {
        suspension += friction;
    }
    if E::bump_stop(k) {
        suspension += bump_stop;
    }
    suspension += actuator;
    if E::correction(k) {
        suspension += susp_correction;
    }

    let tire_compression = deflection + eq.d0;
    let dd = tire_compression;
    let mut tire = (dd * p.c3 + dd * dd * p.c4 + dd * dd * dd * p.c5) * p.k3;
    if E::correction(k) {
        tire += tire_correction;
    }
    if E::tire_damping(k) {
        tire += (u.road_velocity - v1) * p.tire_damping;
    }
    if E::lift_off(k) && tire.re() < 0.0 {
        tire = T::zero();
    }

    let body_accel = suspension * k.inv_sprung_mass - p.gravity;
    let wheel_accel = (tire - suspension) * k.inv_m1 - p.gravity;
    Evaluation {
        spring,
        damper,
        friction,
        bump_stop,
        actuator,
        correction: susp_correction + tire_correction,
        mount_rate,
        suspension,
        tire,
        tire_compression,
        wheel_accel,
        body_accel,
        tanh_argument,
    }
}

/// The state derivative `[v1, z1'', v2, z2'', Fa', u']` with `lag Fa' = gain u - Fa` (0 without
/// lag).
pub fn derivatives<T: Scalar>(
    p: &Params,
    eq: &Equilibrium,
    x: &State<T>,
    u: &Inputs<T>,
) -> State<T> {
    let k = Prepared::new(p.clone(), *eq);
    derivatives_prepared(&k, x, u)
}

/// [`derivatives`] on prepared parameters.
#[inline]
pub fn derivatives_prepared<T: Scalar>(k: &Prepared, x: &State<T>, u: &Inputs<T>) -> State<T> {
    if k.base_model {
        derivatives_with::<T, BaseModel>(k, x, u)
    } else {
        derivatives_with::<T, AnyEffects>(k, x, u)
    }
}

/// [`derivatives`] with the optional effects `E` may include.
#[inline(always)]
pub fn derivatives_with<T: Scalar, E: Effects>(
    k: &Prepared,
    x: &State<T>,
    u: &Inputs<T>,
) -> State<T> {
    derivatives_from::<T, E>(k, x, u, &strut_forces::<T, E>(k, x))
}

/// [`derivatives_with`], `strut` being [`strut_forces`] at `x`.
#[inline(always)]
pub fn derivatives_from<T: Scalar, E: Effects>(
    k: &Prepared,
    x: &State<T>,
    u: &Inputs<T>,
    strut: &StrutForces<T>,
) -> State<T> {
    evaluate_and_derive::<T, E>(k, x, u, strut).1
}

/// The evaluation at `x`, `u` and the state derivative from it, `strut` being
/// [`strut_forces`] at `x`: for a caller that needs both at one instant.
#[inline(always)]
pub fn evaluate_and_derive<T: Scalar, E: Effects>(
    k: &Prepared,
    x: &State<T>,
    u: &Inputs<T>,
    strut: &StrutForces<T>,
) -> (Evaluation<T>, State<T>) {
    let e = evaluate_from::<T, E>(k, x, u, strut);
    let lag = E::lag(k).then_some(k.inv_actuator_lag);
    let rate = derivative_of(k.params.actuator_gain, lag, x, u, &e);
    (e, rate)
}

/// The state derivative from an evaluation already made at `x`, `u`.
pub fn state_derivative<T: Scalar>(
    p: &Params,
    x: &State<T>,
    u: &Inputs<T>,
    e: &Evaluation<T>,
) -> State<T> {
    let lag = (p.actuator_lag > 0.0).then(|| 1.0 / p.actuator_lag);
    derivative_of(p.actuator_gain, lag, x, u, e)
}

/// [`state_derivative`] on prepared parameters.
#[inline(always)]
pub fn state_derivative_prepared<T: Scalar>(
    k: &Prepared,
    x: &State<T>,
    u: &Inputs<T>,
    e: &Evaluation<T>,
) -> State<T> {
    let lag = k.has_lag.then_some(k.inv_actuator_lag);
    derivative_of(k.params.actuator_gain, lag, x, u, e)
}

/// The state derivative, `inv_lag` the reciprocal of `actuator.lag` when the lag is on.
#[inline]
fn derivative_of<T: Scalar>(
    gain: f64,
    inv_lag: Option<f64>,
    x: &State<T>,
    u: &Inputs<T>,
    e: &Evaluation<T>,
) -> State<T> {
    let actuator_rate = match inv_lag {
        Some(inv_lag) => (u.actuator_force * gain - x[ACTUATOR_FORCE]) * inv_lag,
        None => T::zero(),
    };
    [
        x[WHEEL_VEL],
        e.wheel_accel,
        x[BODY_VEL],
        e.body_accel,
        actuator_rate,
        e.mount_rate,
    ]
}

/// The damper force through a compliant top mount and the mount's compression rate. The mount
/// (stiffness km, damping cm) carries the damper's force to the body through a massless node:
/// `km u + cm u' = Fd(v_d, d)` with the damper's own velocity `v_d = sdot - u'` (the position
/// term keeps the strut's stroke d: the mount's sub-millimetre compression does not move it, and
/// the static equilibrium stays model.md's). So
/// `Fd(v_d) + cm v_d = km u + cm sdot`: eq. 5 plus `cm v_d` is quadratic in `|v_d|` on each side
/// of zero, and inverted in closed form (the cancellation-free root `2R / (B + sqrt(B^2 + 4 A R))`;
/// beyond the peak of a degressive curve the discriminant is held at 0).
fn through_mount<T: Scalar>(k: &Prepared, tanh_argument: T, sdot: T, mount: T) -> (T, T) {
    let p = &k.params;
    let (km, cm) = (p.top_mount_stiffness, p.top_mount_damping);
    let scale = (position_shape(tanh_argument, p.tanh_mode) * p.x6 + p.x5) * p.k2;
    let target = mount * km + sdot * cm;
    let r = target - scale * p.x1;
    let rebound = r.re() < 0.0;
    let slope = if rebound { p.x3 } else { p.x2 };
    let (a, b, rr) = (scale * p.x4, scale * slope + cm, r.abs());
    let disc = b * b + a * rr * 4.0;
    let root = if disc.re() > 0.0 {
        disc.sqrt()
    } else {
        T::zero()
    };
    let w = rr * 2.0 / (b + root);
    let damper_velocity = if rebound { -w } else { w };
    let rate = sdot - damper_velocity;
    (mount * km + rate * cm, rate)
}

/// The top mount's static compression `km u0 = k2 x1 x5`: it carries the static damper force of
/// model.md's equilibrium (0 unless `damper.x1` is).
pub fn static_mount_deflection(p: &Params) -> f64 {
    if p.top_mount_stiffness <= 0.0 {
        return 0.0;
    }
    p.k2 * p.x1 * p.x5 / p.top_mount_stiffness
}

/// Static suspension force at rest (`sdot = 0`, `d = 0`): spring plus the damper's constant term.
pub fn static_suspension_force(p: &Params, s: f64) -> f64 {
    p.k1 * (p.c1 * s + p.c2 * s.powi(3)) + p.k2 * p.x1 * p.x5
}

/// Tire polynomial of eq. 6 with its degradation factor.
pub fn tire_polynomial(p: &Params, d: f64) -> f64 {
    p.k3 * (p.c3 * d + p.c4 * d * d + p.c5 * d.powi(3))
}

/// Where the outputs read from the state alone sit in `Outputs::NAMES`.
pub const KINEMATIC_OUTPUTS: std::ops::Range<usize> = 2..7;

/// The outputs read from the state alone, `Outputs::NAMES[KINEMATIC_OUTPUTS]`: body_pos,
/// wheel_pos, body_vel, wheel_vel, susp_travel (positive in rebound).
#[inline(always)]
pub fn kinematic_outputs<T: Scalar>(x: &State<T>) -> [T; 5] {
    let [z1, v1, z2, v2, _, _] = *x;
    [z2, z1, v2, v1, z2 - z1]
}

/// Every output of model.md, in `Outputs::NAMES` order, for any scalar: the one reading of state
/// and evaluation that the simulation's outputs, the linearization and the FMI Jacobian share.
pub fn output_values<T: Scalar>(x: &State<T>, e: &Evaluation<T>) -> [T; 12] {
    let [body_pos, wheel_pos, body_vel, wheel_vel, susp_travel] = kinematic_outputs(x);
    [
        e.body_accel,
        e.wheel_accel,
        body_pos,
        wheel_pos,
        body_vel,
        wheel_vel,
        susp_travel,
        e.tire_compression,
        e.spring,
        e.damper,
        e.tire,
        e.suspension,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use num_dual::Dual64;

    #[test]
    fn tanh_is_exact_and_finite_for_values_and_dual_numbers() {
        for x in [
            -800.0, -30.0, -1.3, -1e-9, 0.0, 2e-7, 0.4, 5.0, 711.0, 1e300,
        ] {
            let v: f64 = tanh(x);
            assert!((v - f64::tanh(x)).abs() <= 2.0 * f64::EPSILON, "{x}: {v}");
            let d = tanh(Dual64::new(x, 1.0));
            let exact = 1.0 - f64::tanh(x).powi(2);
            assert!(
                d.eps.is_finite() && (d.eps - exact).abs() <= 4.0 * f64::EPSILON,
                "{x}: {d:?}"
            );
        }
    }
}
