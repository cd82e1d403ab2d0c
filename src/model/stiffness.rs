//! How short an RK4 substep the parameters need (model.md "Numerics", extended): a stiff effect
//! (strut friction with a small `friction.v_eps` on a light wheel, a stiff bump stop, a stiff top
//! mount, a short actuator lag) is simulated with as many substeps as its stiffness needs, instead
//! of diverging or being capped.
//!
//! The rule: a communication step `h` takes `n = max(1, ceil(h / step - 1e-6))` substeps with
//! `step = min(solver.step, STABILITY / rate)`, where `rate` [1/s] bounds the modulus of the
//! linearized model's fastest eigenvalue at rest ([`stiffness`]). Where the parameters are not
//! stiff (every named set, the effects at their usual sizes) `step` is `solver.step` and the
//! rule is model.md's own. A set that would need substeps below the least `solver.step`
//! ([`crate::variables::MIN_SOLVER_STEP`], 1 µs) is refused ([`check_stiffness`]), and an FMU's
//! `doStep` that would need more than its cap of substeps is refused with the reason.

use super::forces::Equilibrium;
use super::params::{Params, KNEE_VELOCITY};
use super::ModelError;
use crate::variables::MIN_SOLVER_STEP;

/// RK4's stability region reaches -2.785 on the negative real axis and ±2.83 on the imaginary
/// axis and contains the left half-disk of this radius: a substep keeps `h * rate` within it.
pub const STABILITY: f64 = 2.5;

/// The fastest time scale of a parameter set at rest and the element it comes from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stiffness {
    /// An upper bound on the modulus of the fastest eigenvalue of the model linearized at rest
    /// [1/s].
    pub rate: f64,
    /// What sets it, in words (`strut friction (friction.force / friction.v_eps)`, ...).
    pub element: &'static str,
}

/// The fastest rate of `p` at rest (its static equilibrium `eq`): the largest of
/// - the wheel and body on their springs and dampers: `sum(c_i) / m + sqrt(sum(k_i) / m)` with
///   each damping slope `c_i` (damper, strut friction `Fc / v_eps`, tire damping, the generic
///   correction's velocity slopes) and stiffness `k_i` (spring, bump stop, tire at their static
///   compressions) over the wheel mass and, for the suspension's, over the body mass too (a
///   bound on the eigenvalues of a damped two-mass system);
/// - a top mount's massless node: `km / c`, the mount's stiffness over the damping in series;
/// - the actuator lag: `1 / lag`.
pub fn stiffness(p: &Params, eq: &Equilibrium) -> Stiffness {
    let (m1, m2) = (p.m1.abs(), p.sprung_mass().abs());
    let per_mass = |c: f64| c / m1 + c / m2;
    let correction = &p.correction;
    let damper = (p.k2 * (p.x5.abs() + p.x6.abs()) * p.x2.abs().max(p.x3.abs())).abs()
        + correction.susp_vc.abs()
        + (correction.susp_kc.abs() + correction.susp_kr.abs()) / KNEE_VELOCITY;
    let friction = if p.friction_force != 0.0 {
        p.friction_force.abs() / p.friction_v_eps
    } else {
        0.0
    };
    let spring = (p.k1 * (p.c1 + 3.0 * p.c2 * eq.s0 * eq.s0)).abs() + p.bump_stop_stiffness.abs();
    let d0 = eq.d0;
    let tire = (p.k3 * (p.c3 + 2.0 * p.c4 * d0 + 3.0 * p.c5 * d0 * d0)).abs();
    // Damping rates add; stiffness rates add under the root.
    let damping: [(f64, &'static str); 3] = [
        (per_mass(damper), "the damper (damper.x2, damper.x3)"),
        (
            per_mass(friction),
            "strut friction (friction.force / friction.v_eps)",
        ),
        (p.tire_damping.abs() / m1, "tire damping (tire.damping)"),
    ];
    let springs = per_mass(spring) + tire / m1;
    let oscillation = springs.sqrt();
    let masses = damping.iter().map(|(r, _)| r).sum::<f64>() + oscillation;
    let (mut fastest, mut element) = (
        oscillation,
        "the springs and the tire (spring.c1, bump_stop.stiffness, tire.c3)",
    );
    for &(r, name) in &damping {
        if r > fastest {
            (fastest, element) = (r, name);
        }
    }
    let mut out = Stiffness {
        rate: masses,
        element,
    };
    if p.top_mount_stiffness > 0.0 {
        let series = p.k2 * (p.x5 - p.x6.abs()) * p.x2.min(p.x3) + p.top_mount_damping;
        let mount = if series > 0.0 {
            p.top_mount_stiffness / series
        } else {
            f64::INFINITY
        };
        if mount > out.rate {
            out = Stiffness {
                rate: mount,
                element: "the top mount (top_mount.stiffness over the damping in series)",
            };
        }
    }
    if p.actuator_lag > 0.0 && 1.0 / p.actuator_lag > out.rate {
        out = Stiffness {
            rate: 1.0 / p.actuator_lag,
            element: "the actuator lag (actuator.lag)",
        };
    }
    out
}

/// The longest RK4 substep `p` admits: `solver.step`, or less where its stiffness needs it
/// (`STABILITY / rate`), never below the least `solver.step`.
pub fn substep_limit(p: &Params, eq: &Equilibrium) -> f64 {
    let stable = STABILITY / stiffness(p, eq).rate;
    let limit = if stable.is_finite() {
        p.solver_step.min(stable)
    } else {
        p.solver_step
    };
    limit.max(MIN_SOLVER_STEP)
}

/// Refuses a set so stiff that RK4 would need substeps below the least `solver.step`.
pub fn check_stiffness(p: &Params, eq: &Equilibrium) -> Result<(), ModelError> {
    let s = stiffness(p, eq);
    let stable = STABILITY / s.rate;
    if stable >= MIN_SOLVER_STEP {
        return Ok(());
    }
    Err(ModelError::NonPhysical(format!(
        "{} is too stiff to simulate: a rate of {:.4e} 1/s needs RK4 substeps of {:.3e} s, below the least solver.step {:e} s",
        s.element,
        s.rate,
        stable,
        MIN_SOLVER_STEP
    )))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::static_equilibrium;

    fn limit(p: &Params) -> f64 {
        substep_limit(p, &static_equilibrium(p).unwrap())
    }

    #[test]
    fn stiff_effects_shorten_the_substep_and_nothing_else_does() {
        // The named sets and the effects at their usual sizes keep solver.step.
        for p in [Params::plausible(), Params::paper_table1()] {
            assert_eq!(limit(&p), p.solver_step);
        }
        let usual = Params {
            friction_force: 60.0,
            bump_stop_stiffness: 4e5,
            tire_damping: 150.0,
            top_mount_stiffness: 3e5,
            actuator_lag: 0.01,
            ..Params::plausible()
        };
        assert_eq!(limit(&usual), usual.solver_step);
        // Friction of 1 kN at v_eps = 5 mm/s on a 27.5 kg wheel: a damping slope of 2e5 N s/m,
        // about 8000 1/s; RK4 needs a substep of about 0.3 ms.
        let stiff = Params {
            friction_force: 1000.0,
            ..Params::plausible()
        };
        let eq = static_equilibrium(&stiff).unwrap();
        let s = stiffness(&stiff, &eq);
        assert!(s.element.contains("friction"), "{s:?}");
        let slope = 1000.0 / 0.005 * (1.0 / 27.5 + 1.0 / 250.0);
        assert!(s.rate > slope && s.rate < 1.1 * slope, "{s:?} {slope}");
        assert!((limit(&stiff) - STABILITY / s.rate).abs() < 1e-15);
        // The rate bounds the linearized model's eigenvalues: a plain damper (no friction) this
        // strong makes an overdamped wheel whose fastest root is about c (1/m1 + 1/M2).
        let damped = Params {
            x2: 3e4,
            x3: 3e4,
            x4: 0.0,
            x6: 0.0,
            ..Params::plausible()
        };
        let eq = static_equilibrium(&damped).unwrap();
        let lin = crate::model::linear::linearize(&damped).unwrap();
        let fastest = nalgebra::Matrix4::from_fn(|i, j| lin.a[i][j])
            .complex_eigenvalues()
            .iter()
            .map(|l| l.norm())
            .fold(0.0, f64::max);
        let bound = stiffness(&damped, &eq).rate;
        assert!(
            fastest <= bound && bound < 1.5 * fastest,
            "{fastest} {bound}"
        );
        // A mount RK4 cannot resolve even at the least solver.step is refused, naming it.
        let rigid = Params {
            top_mount_stiffness: 1e12,
            ..Params::plausible()
        };
        let eq = static_equilibrium(&rigid).unwrap();
        let msg = check_stiffness(&rigid, &eq).unwrap_err().to_string();
        assert!(
            msg.contains("top_mount.stiffness") && msg.contains("1e-6"),
            "{msg}"
        );
    }
}
