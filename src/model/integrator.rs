//! Fixed-step classical RK4 with substeps that land exactly on each communication point (model.md
//! "Numerics").

use super::forces::{
    derivatives_from, derivatives_with, evaluate_and_derive, strut_forces, AnyEffects, BaseModel,
    Effects, Equilibrium, Evaluation, Inputs, Prepared, State, StrutForces, ACTUATOR_FORCE,
    BODY_POS, BODY_VEL, MOUNT_DEFLECTION, WHEEL_POS, WHEEL_VEL,
};
use super::params::Params;
use super::ModelError;
use crate::variables::show;

/// Largest displacement of body or wheel relative to the road under the tire \[m\] before a state
/// counts as diverged.
pub const MAX_DISPLACEMENT: f64 = 1.0;
/// Largest vertical speed of body or wheel [m/s] before a state counts as diverged: 1 km/s, three
/// times the speed of sound in air, is no suspension motion whatever the parameters (the wheel
/// hop of a 1 m displacement at 14 Hz is 90 m/s). Also the declared range of `road_velocity`.
pub const MAX_VELOCITY: f64 = 1.0e3;
/// Largest applied actuator force `|Fa|` \[N\] before the actuator state counts as diverged: the
/// largest `|actuator.gain * actuator_force|` the declared ranges allow (1e3 * 1e6 N).
pub const MAX_APPLIED_FORCE: f64 =
    crate::variables::MAX_ACTUATOR_GAIN * crate::variables::MAX_ACTUATOR_COMMAND;

/// Most RK4 substeps one communication step takes: a 1 s step at the declared minimum
/// `solver.step` (1e-6 s), about 0.25 s of CPU on the project's machine. A longer step is refused
/// (by the FMUs' `DoStep`, and for a sample interval of a simulated series), so that no step
/// size (h = 1e10 s, a road file's gap of a day) hangs the caller.
pub const MAX_SUBSTEPS_PER_STEP: usize = 1_000_000;

/// Number of equal substeps for a communication step `h`: `max(1, ceil(h / solver_step - 1e-6))`.
/// The tolerance keeps `h = 0.0010000000000000002` with a 1 ms solver step one substep. The
/// simulation passes [`Prepared::substep`]: `solver.step`, or less where the stiffness needs it.
pub fn substep_count(h: f64, solver_step: f64) -> usize {
    let n = (h / solver_step - 1e-6).ceil();
    if n.is_finite() && n >= 1.0 {
        n as usize
    } else {
        1
    }
}

/// One classical RK4 step of length `dt` from `(t, x)`, inputs evaluated at the stage times.
pub fn rk4_step(
    p: &Params,
    eq: &Equilibrium,
    x: &State,
    t: f64,
    dt: f64,
    input: &impl Fn(f64) -> Inputs,
) -> State {
    rk4_step_prepared(&Prepared::new(p.clone(), *eq), x, t, dt, input)
}

/// [`rk4_step`] on prepared parameters.
#[inline]
pub fn rk4_step_prepared(
    k: &Prepared,
    x: &State,
    t: f64,
    dt: f64,
    input: &impl Fn(f64) -> Inputs,
) -> State {
    if k.is_base_model() {
        rk4_step_with::<BaseModel>(k, x, &strut_forces::<f64, BaseModel>(k, x), t, dt, input)
    } else {
        rk4_step_with::<AnyEffects>(k, x, &strut_forces::<f64, AnyEffects>(k, x), t, dt, input)
    }
}

/// One RK4 step with the optional effects `E` may include, `strut` being the [`StrutForces`] at
/// `x`; the states `E` keeps constant are carried over unchanged (their derivative is 0).
#[inline(always)]
fn rk4_step_with<E: Effects>(
    k: &Prepared,
    x: &State,
    strut: &StrutForces,
    t: f64,
    dt: f64,
    input: &impl Fn(f64) -> Inputs,
) -> State {
    let k1 = derivatives_from::<f64, E>(k, x, &input(t), strut);
    rk4_step_from::<E>(k, x, &k1, t, dt, input)
}

/// [`rk4_step_with`] whose first stage `k1`, the state derivative at `(t, x)`, the caller has.
#[inline(always)]
fn rk4_step_from<E: Effects>(
    k: &Prepared,
    x: &State,
    k1: &State,
    t: f64,
    dt: f64,
    input: &impl Fn(f64) -> Inputs,
) -> State {
    let moving = E::MOVING_STATES;
    let add = |a: &State, k: &State, s: f64| -> State {
        std::array::from_fn(|i| if i < moving { a[i] + s * k[i] } else { a[i] })
    };
    let half = 0.5 * dt;
    let um = input(t + half);
    let u1 = input(t + dt);
    let k2 = derivatives_with::<f64, E>(k, &add(x, k1, half), &um);
    let k3 = derivatives_with::<f64, E>(k, &add(x, &k2, half), &um);
    let k4 = derivatives_with::<f64, E>(k, &add(x, &k3, dt), &u1);
    let sixth = dt / 6.0;
    std::array::from_fn(|i| {
        if i < moving {
            x[i] + sixth * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        } else {
            x[i]
        }
    })
}

/// Checks a state for divergence: non-finite, a displacement beyond [`MAX_DISPLACEMENT`] from the
/// road, a speed beyond [`MAX_VELOCITY`], or an applied actuator force beyond
/// [`MAX_APPLIED_FORCE`].
#[inline]
pub fn check_state(x: &State, t: f64, road_height: f64) -> Result<(), ModelError> {
    // One test on the way of every substep; the message only when it fails.
    // Every state has a bound, and a comparison with NaN or an infinity fails: the bounds alone
    // refuse a non-finite state. `&`, not `&&`: one branch, not seven.
    let within = ((x[WHEEL_POS] - road_height).abs() <= MAX_DISPLACEMENT)
        & ((x[BODY_POS] - road_height).abs() <= MAX_DISPLACEMENT)
        & (x[WHEEL_VEL].abs() <= MAX_VELOCITY)
        & (x[BODY_VEL].abs() <= MAX_VELOCITY)
        & (x[MOUNT_DEFLECTION].abs() <= MAX_DISPLACEMENT)
        & (x[ACTUATOR_FORCE].abs() <= MAX_APPLIED_FORCE);
    if within {
        Ok(())
    } else {
        divergence(x, t, road_height)
    }
}

/// The error [`check_state`] reports (also `Ok` if nothing is wrong).
#[cold]
#[inline(never)]
fn divergence(x: &State, t: f64, road_height: f64) -> Result<(), ModelError> {
    if x.iter().any(|v| !v.is_finite()) {
        return Err(ModelError::Diverged(format!(
            "the state became non-finite at t = {t} s: {x:?}"
        )));
    }
    for (name, i) in [("wheel", WHEEL_POS), ("body", BODY_POS)] {
        let rel = x[i] - road_height;
        if rel.abs() > MAX_DISPLACEMENT {
            return Err(ModelError::Diverged(format!(
                "the {name} moved {} m from the road at t = {t} s (limit {MAX_DISPLACEMENT} m): \
                 the simulation diverged",
                show(rel)
            )));
        }
    }
    for (name, i) in [("wheel_vel", WHEEL_VEL), ("body_vel", BODY_VEL)] {
        if x[i].abs() > MAX_VELOCITY {
            return Err(ModelError::Diverged(format!(
                "{name} = {} m/s at t = {t} s is beyond the physical limit {} m/s: \
                 the simulation diverged",
                show(x[i]),
                show(MAX_VELOCITY)
            )));
        }
    }
    let mount = x[MOUNT_DEFLECTION];
    if mount.abs() > MAX_DISPLACEMENT {
        return Err(ModelError::Diverged(format!(
            "top_mount_deflection = {} m at t = {t} s is beyond {MAX_DISPLACEMENT} m: the simulation diverged",
            show(mount)
        )));
    }
    let fa = x[ACTUATOR_FORCE];
    if fa.abs() > MAX_APPLIED_FORCE {
        return Err(ModelError::Diverged(format!(
            "actuator_applied_force = {} N at t = {t} s is beyond the largest applied force {} N \
             (|actuator.gain * actuator_force| within their declared ranges): the simulation diverged",
            show(fa),
            show(MAX_APPLIED_FORCE)
        )));
    }
    Ok(())
}

/// Advances `x` from `t` over the communication step `h` in equal RK4 substeps of at most
/// `solver.step`, the last one landing exactly on `t + h`. Stops with an error at the first
/// substep whose state diverges. `on_substep` sees each accepted substep's end state (used for the
/// one-time tanh range warning) and may be a no-op.
pub fn advance(
    k: &Prepared,
    x: &State,
    t: f64,
    h: f64,
    input: &impl Fn(f64) -> Inputs,
    on_substep: impl FnMut(&State),
) -> Result<State, ModelError> {
    // Which equations run is decided once per step, not at every stage.
    if k.is_base_model() {
        advance_as::<BaseModel>(k, x, None, t, h, input, on_substep).map(|(x, _)| x)
    } else {
        advance_as::<AnyEffects>(k, x, None, t, h, input, on_substep).map(|(x, _)| x)
    }
}

/// [`advance`] with the optional effects `E` may include ([`BaseModel`] only when
/// [`Prepared::is_base_model`] holds), `strut` the [`StrutForces`] at `x` if the caller has them.
/// Returns the end state and its [`StrutForces`].
#[inline(always)]
pub fn advance_as<E: Effects>(
    k: &Prepared,
    x: &State,
    strut: Option<&StrutForces>,
    t: f64,
    h: f64,
    input: &impl Fn(f64) -> Inputs,
    on_substep: impl FnMut(&State),
) -> Result<(State, StrutForces), ModelError> {
    let strut = match strut {
        Some(f) => *f,
        None => strut_forces::<f64, E>(k, x),
    };
    let step = Interval {
        start: t,
        length: h,
        substeps: substep_count(h, k.substep()),
    };
    advance_in::<E>(k, x, &strut, step, input, on_substep)
}

/// A communication step: from `start`, of length `length`, in `substeps` equal RK4 substeps
/// ([`substep_count`] of the length; a caller stepping many intervals of one length counts once).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Interval {
    pub start: f64,
    pub length: f64,
    pub substeps: usize,
}

impl Interval {
    /// The time of substep node `i` (0 to `substeps`). The first and last nodes are had without
    /// the division: one substep (the common case) has none.
    #[inline(always)]
    fn node_time(&self, i: usize) -> f64 {
        if i == 0 {
            self.start
        } else if i == self.substeps {
            self.start + self.length
        } else {
            self.start + self.length * (i as f64) / (self.substeps as f64)
        }
    }
}

/// [`advance_as`] over `step`, `strut` being the [`StrutForces`] at `x`.
#[inline(always)]
pub fn advance_in<E: Effects>(
    k: &Prepared,
    x: &State,
    strut: &StrutForces,
    step: Interval,
    input: &impl Fn(f64) -> Inputs,
    mut on_substep: impl FnMut(&State),
) -> Result<(State, StrutForces), ModelError> {
    let mut state = *x;
    let mut forces = *strut;
    for i in 0..step.substeps {
        let (t_start, t_end) = (step.node_time(i), step.node_time(i + 1));
        state = rk4_step_with::<E>(k, &state, &forces, t_start, t_end - t_start, input);
        check_state(&state, t_end, input(t_end).road_height)?;
        forces = strut_forces::<f64, E>(k, &state);
        on_substep(&state);
    }
    Ok((state, forces))
}

/// A substep node of [`advance_continuous`]: the state, the inputs, the evaluation there and
/// the state derivative from it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Node {
    pub state: State,
    pub inputs: Inputs,
    pub evaluation: Evaluation,
    pub rate: State,
}

impl Node {
    /// The node at `(x, u)`.
    #[inline(always)]
    pub fn at<E: Effects>(k: &Prepared, x: &State, u: Inputs) -> Self {
        let (evaluation, rate) =
            evaluate_and_derive::<f64, E>(k, x, &u, &strut_forces::<f64, E>(k, x));
        Self {
            state: *x,
            inputs: u,
            evaluation,
            rate,
        }
    }
}

/// [`advance_in`] for inputs that are continuous at the substep nodes (a recorded road
/// interpolated between its samples): the evaluation at a substep's end node, which `on_node`
/// is shown (for outputs, or the rates of an interpolation between nodes), is also the next
/// substep's first stage, so it is made once. `start` is the node the step starts from; returns
/// the end node.
#[inline(always)]
pub fn advance_continuous<E: Effects>(
    k: &Prepared,
    start: &Node,
    step: Interval,
    input: &impl Fn(f64) -> Inputs,
    mut on_node: impl FnMut(&Node),
) -> Result<Node, ModelError> {
    let mut node = *start;
    for i in 0..step.substeps {
        let (t_start, t_end) = (step.node_time(i), step.node_time(i + 1));
        let state = rk4_step_from::<E>(k, &node.state, &node.rate, t_start, t_end - t_start, input);
        let u = input(t_end);
        check_state(&state, t_end, u.road_height)?;
        node = Node::at::<E>(k, &state, u);
        on_node(&node);
    }
    Ok(node)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn substeps_follow_model_md() {
        assert_eq!(substep_count(0.001, 0.001), 1);
        assert_eq!(substep_count(0.0010000000000000002, 0.001), 1);
        assert_eq!(substep_count(0.01, 0.001), 10);
        assert_eq!(substep_count(0.0015, 0.001), 2);
        assert_eq!(substep_count(1e-6, 0.001), 1);
        // A 1 s step at the declared minimum solver.step is 10^6 substeps, not one more.
        assert_eq!(
            substep_count(1.0, crate::variables::MIN_SOLVER_STEP),
            1_000_000
        );
    }

    #[test]
    fn divergence_covers_velocities_the_actuator_and_the_mount() {
        let ok = [0.5, -999.0, -0.5, 999.0, -0.99e9, 0.9];
        check_state(&ok, 0.0, 0.0).unwrap();
        for (i, bad, word) in [
            (0, 1.5, "wheel moved"),
            (2, -1.5, "body moved"),
            (1, 1e160, "wheel_vel"),
            (3, -1.001e3, "body_vel"),
            (4, 2e9, "actuator_applied_force"),
            (5, -1.5, "top_mount_deflection"),
            (3, f64::NAN, "non-finite"),
        ] {
            let mut x = [0.0; 6];
            x[i] = bad;
            let msg = check_state(&x, 0.0, 0.0).unwrap_err().to_string();
            assert!(msg.contains(word) && msg.contains("diverged"), "{msg}");
        }
    }
}
