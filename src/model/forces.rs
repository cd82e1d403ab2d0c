//! Element forces and the equations of motion (model.md, eqs. 4 to 8 in the up-positive frame).
//!
//! Everything here is generic over the scalar so that the same code gives values (`f64`) and exact
//! directional derivatives (`num_dual::Dual64`, forward-mode automatic differentiation) for the
//! FMI Jacobian calls: one set of equations, never a second hand-derived copy.

use num_dual::DualNum;

use super::params::{Params, TanhMode};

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
    /// `road_height` q [m].
    pub road_height: T,
    /// `road_velocity` qdot [m/s] (feeds tire damping only).
    pub road_velocity: T,
    /// `actuator_force` u [N], the actuator's command: the applied force pushing body and wheel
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
    /// Static suspension compression s0 [m].
    pub s0: f64,
    /// Static tire compression D0 [m].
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
    /// Total suspension force Fsusp = Fs + Fd + Ff + Fb + Fa.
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

/// `T(u)` of eq. 5 in the selected mode.
fn position_shape<T: Scalar>(u: T, mode: TanhMode) -> T {
    match mode {
        TanhMode::Exact => tanh(u),
        TanhMode::Cubic => u - u * u * u / 3.0,
    }
}

/// Evaluates all forces and both accelerations for state `x` and inputs `u`.
pub fn evaluate<T: Scalar>(
    p: &Params,
    eq: &Equilibrium,
    x: &State<T>,
    u: &Inputs<T>,
) -> Evaluation<T> {
    let [z1, v1, z2, v2, lagged, mount] = *x;
    let d = z1 - z2;
    let s = d + eq.s0;
    let sdot = v1 - v2;

    let spring = (s * p.c1 + s * s * s * p.c2) * p.k1;

    let tanh_argument = d / (3.0 * p.sigma_dz);
    let (damper, mount_rate) = if p.top_mount_stiffness > 0.0 {
        through_mount(p, d, sdot, mount)
    } else {
        let linear = if sdot.re() >= 0.0 { p.x2 } else { p.x3 };
        let force = (sdot * linear + sdot * sdot.abs() * p.x4 + p.x1)
            * (position_shape(tanh_argument, p.tanh_mode) * p.x6 + p.x5)
            * p.k2;
        (force, T::zero())
    };

    // Skipped when off: a tanh per evaluation is a third of the base model's cost.
    let friction = if p.friction_force != 0.0 {
        tanh(sdot / p.friction_v_eps) * p.friction_force
    } else {
        T::zero()
    };
    let excess = d - p.bump_stop_gap;
    let bump_stop = if excess.re() > 0.0 {
        excess * p.bump_stop_stiffness
    } else {
        T::zero()
    };
    let actuator = if p.actuator_lag > 0.0 {
        lagged
    } else {
        u.actuator_force * p.actuator_gain
    };
    let deflection = u.road_height - z1;
    let (susp_correction, tire_correction) = if p.correction.is_zero() {
        (T::zero(), T::zero())
    } else {
        let c = &p.correction;
        (
            d * d * (d * c.susp_d3 + c.susp_d2)
                + sdot * sdot.abs() * c.susp_v2
                + sdot * sdot * sdot * c.susp_v3
                + d * sdot * c.susp_dv,
            deflection * deflection * (deflection * c.tire_d3 + c.tire_d2),
        )
    };
    let suspension = spring + damper + friction + bump_stop + actuator + susp_correction;

    let tire_compression = deflection + eq.d0;
    let dd = tire_compression;
    let tire_rate = u.road_velocity - v1;
    let mut tire = (dd * p.c3 + dd * dd * p.c4 + dd * dd * dd * p.c5) * p.k3
        + tire_rate * p.tire_damping
        + tire_correction;
    if p.tire_lift_off && tire.re() < 0.0 {
        tire = T::zero();
    }

    let sprung = p.sprung_mass();
    let body_accel = suspension / sprung - p.gravity;
    let wheel_accel = (tire - suspension) / p.m1 - p.gravity;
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

/// The state derivative `[v1, z1'', v2, z2'', Fa']` with `lag Fa' = gain u - Fa` (0 without lag).
pub fn derivatives<T: Scalar>(
    p: &Params,
    eq: &Equilibrium,
    x: &State<T>,
    u: &Inputs<T>,
) -> State<T> {
    let e = evaluate(p, eq, x, u);
    state_derivative(p, x, u, &e)
}

/// The state derivative from an evaluation already made at `x`, `u`.
pub fn state_derivative<T: Scalar>(
    p: &Params,
    x: &State<T>,
    u: &Inputs<T>,
    e: &Evaluation<T>,
) -> State<T> {
    let actuator_rate = if p.actuator_lag > 0.0 {
        (u.actuator_force * p.actuator_gain - x[ACTUATOR_FORCE]) / p.actuator_lag
    } else {
        T::zero()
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
fn through_mount<T: Scalar>(p: &Params, d: T, sdot: T, mount: T) -> (T, T) {
    let (km, cm) = (p.top_mount_stiffness, p.top_mount_damping);
    let scale = (position_shape(d / (3.0 * p.sigma_dz), p.tanh_mode) * p.x6 + p.x5) * p.k2;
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

/// Every output of model.md, in `Outputs::NAMES` order, for any scalar: the one reading of state
/// and evaluation that the simulation's outputs, the linearization and the FMI Jacobian share.
pub fn output_values<T: Scalar>(x: &State<T>, e: &Evaluation<T>) -> [T; 12] {
    let [z1, v1, z2, v2, _, _] = *x;
    [
        e.body_accel,
        e.wheel_accel,
        z2,
        z1,
        v2,
        v1,
        z2 - z1,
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
