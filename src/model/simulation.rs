//! A running quarter car (parameters, equilibrium, state, held inputs) and the one simulation loop
//! that the CLI, the FMU's step, the tests and the benchmarks share.

use super::equilibrium::static_equilibrium;
use super::forces::{
    evaluate_from, evaluate_prepared, output_values, state_derivative_prepared,
    static_mount_deflection, strut_forces, AnyEffects, BaseModel, Effects, Equilibrium, Evaluation,
    Inputs, Prepared, State, ACTUATOR_FORCE, MOUNT_DEFLECTION,
};
use super::integrator::{
    advance_as, advance_in, check_state, substep_count, Interval, MAX_SUBSTEPS_PER_STEP,
};
use super::params::{Params, TanhMode};
use super::stiffness::check_stiffness;
use super::ModelError;
use crate::variables::{input_value, input_variable, Input};

/// Every output of model.md at one instant (SI units). `repr(C)`: twelve `f64` in
/// [`Outputs::NAMES`] order, so that a trajectory's rows are one row-major (samples, 12) table
/// (the Python module hands that memory to numpy as it is).
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct Outputs {
    pub body_accel: f64,
    pub wheel_accel: f64,
    pub body_pos: f64,
    pub wheel_pos: f64,
    pub body_vel: f64,
    pub wheel_vel: f64,
    pub susp_travel: f64,
    pub tire_compression: f64,
    pub spring_force: f64,
    pub damper_force: f64,
    pub tire_force: f64,
    pub susp_force: f64,
}

impl Outputs {
    /// Output names in model.md order: the CSV columns after `time`.
    pub const NAMES: [&'static str; 12] = [
        "body_accel",
        "wheel_accel",
        "body_pos",
        "wheel_pos",
        "body_vel",
        "wheel_vel",
        "susp_travel",
        "tire_compression",
        "spring_force",
        "damper_force",
        "tire_force",
        "susp_force",
    ];

    pub fn values(&self) -> [f64; 12] {
        [
            self.body_accel,
            self.wheel_accel,
            self.body_pos,
            self.wheel_pos,
            self.body_vel,
            self.wheel_vel,
            self.susp_travel,
            self.tire_compression,
            self.spring_force,
            self.damper_force,
            self.tire_force,
            self.susp_force,
        ]
    }

    /// The outputs at state `x` from the evaluation `e` there.
    pub fn from_evaluation(x: &State, e: &Evaluation) -> Self {
        let [body_accel, wheel_accel, body_pos, wheel_pos, body_vel, wheel_vel, susp_travel, tire_compression, spring_force, damper_force, tire_force, susp_force] =
            output_values(x, e);
        Self {
            body_accel,
            wheel_accel,
            body_pos,
            wheel_pos,
            body_vel,
            wheel_vel,
            susp_travel,
            tire_compression,
            spring_force,
            damper_force,
            tire_force,
            susp_force,
        }
    }
}

/// The quarter car after initialization: what an FMU instance simulates.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// The parameters and the equilibrium, with what the equations need of them precomputed.
    prepared: Prepared,
    state: State,
    inputs: Inputs,
    time: f64,
    /// Set once the cubic tanh has been evaluated outside `|u| < 1` (warn once per instance).
    cubic_range_warned: bool,
    pending_warning: Option<String>,
}

impl Model {
    /// Initializes at time `t0` with `inputs` held: static equilibrium for the parameters (with the
    /// degradation factors then in force), state `z1 = z2 = road_height`, velocities 0, applied
    /// actuator force `gain * u(t0)`, the top mount at its static compression.
    pub fn initialize(params: Params, t0: f64, inputs: Inputs) -> Result<Self, ModelError> {
        check_inputs(&inputs)?;
        let equilibrium = static_equilibrium(&params)?;
        check_stiffness(&params, &equilibrium)?;
        let q = inputs.road_height;
        let applied = params.actuator_gain * inputs.actuator_force;
        let mount = static_mount_deflection(&params);
        Ok(Self {
            prepared: Prepared::new(params, equilibrium),
            state: [q, 0.0, q, 0.0, applied, mount],
            inputs,
            time: t0,
            cubic_range_warned: false,
            pending_warning: None,
        })
    }

    /// Rebuilds a model from saved parts (FMU state restore). Validates like [`Model::initialize`].
    pub fn restore(
        params: Params,
        equilibrium: Equilibrium,
        state: State,
        inputs: Inputs,
        time: f64,
        cubic_range_warned: bool,
    ) -> Result<Self, ModelError> {
        params.validate()?;
        check_stiffness(&params, &equilibrium)?;
        check_inputs(&inputs)?;
        check_state(&state, time, inputs.road_height)?;
        Ok(Self {
            prepared: Prepared::new(params, equilibrium),
            state,
            inputs,
            time,
            cubic_range_warned,
            pending_warning: None,
        })
    }

    pub fn params(&self) -> &Params {
        self.prepared.params()
    }

    /// Replaces the parameters mid-run (tunable parameters). `s0`, `D0` are kept: the body sags
    /// or rises, as a real car whose springs age. When `actuator.lag` is switched on from 0, the
    /// lag state (unused until then) starts at the force applied so far, `gain * u`; when a top
    /// mount is switched on, its compression starts where it carries the damper's force so far.
    pub fn set_params(&mut self, params: Params) -> Result<(), ModelError> {
        params.validate()?;
        check_stiffness(&params, self.equilibrium())?;
        let old = self.params();
        let (old_lag, old_gain, old_mount) =
            (old.actuator_lag, old.actuator_gain, old.top_mount_stiffness);
        if old_lag == 0.0 && params.actuator_lag > 0.0 {
            self.state[ACTUATOR_FORCE] = old_gain * self.inputs.actuator_force;
        }
        if old_mount == 0.0 && params.top_mount_stiffness > 0.0 {
            self.state[MOUNT_DEFLECTION] = self.evaluation().damper / params.top_mount_stiffness;
        }
        self.prepared = Prepared::new(params, *self.equilibrium());
        Ok(())
    }

    pub fn equilibrium(&self) -> &Equilibrium {
        self.prepared.equilibrium()
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    /// Sets the continuous state (Model Exchange). Non-finite values are refused.
    pub fn set_state(&mut self, state: State) -> Result<(), ModelError> {
        if state.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::BadInput(format!(
                "continuous states {state:?} are not finite"
            )));
        }
        self.state = state;
        Ok(())
    }

    pub fn inputs(&self) -> &Inputs {
        &self.inputs
    }

    /// Holds new inputs from now on. Non-finite values are refused.
    pub fn set_inputs(&mut self, inputs: Inputs) -> Result<(), ModelError> {
        check_inputs(&inputs)?;
        self.inputs = inputs;
        Ok(())
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn set_time(&mut self, time: f64) {
        self.time = time;
    }

    pub fn cubic_range_warned(&self) -> bool {
        self.cubic_range_warned
    }

    /// A warning raised since the last call (logged once by the FMU), if any.
    pub fn take_warning(&mut self) -> Option<String> {
        self.pending_warning.take()
    }

    /// All forces at the current state and held inputs.
    #[inline]
    pub fn evaluation(&self) -> Evaluation {
        evaluate_prepared(&self.prepared, &self.state, &self.inputs)
    }

    /// The state derivative at the current state and held inputs (Model Exchange).
    pub fn derivatives(&self) -> State {
        let e = self.evaluation();
        state_derivative_prepared(&self.prepared, &self.state, &self.inputs, &e)
    }

    /// The parameters prepared for the equations, with the equilibrium.
    pub fn prepared(&self) -> &Prepared {
        &self.prepared
    }

    /// The outputs at the current state and held inputs.
    #[inline]
    pub fn outputs(&self) -> Outputs {
        Outputs::from_evaluation(&self.state, &self.evaluation())
    }

    /// One communication step of length `h` from the current time with the held inputs.
    pub fn do_step(&mut self, h: f64) -> Result<(), ModelError> {
        let held = self.inputs;
        self.advance_with(h, &|_| held)
    }

    /// One communication step of length `h` with inputs given as a function of time, evaluated at
    /// the integrator's stages (smooth roads in tests; the held input is the constant function).
    /// On error the state is left at the start of the step.
    pub fn advance_with(
        &mut self,
        h: f64,
        input: &impl Fn(f64) -> Inputs,
    ) -> Result<(), ModelError> {
        self.advance_observed(h, input, |_| {})
    }

    /// [`Model::advance_with`], with `observe` shown the state at the end of each RK4 substep
    /// (the equal substeps of model.md's "Numerics", the last one landing on `t + h`): a caller
    /// that needs the trajectory between communication points (a sensor's delay) keeps them.
    pub fn advance_observed(
        &mut self,
        h: f64,
        input: &impl Fn(f64) -> Inputs,
        observe: impl FnMut(&State),
    ) -> Result<(), ModelError> {
        // Which equations run is decided once per step, not at every stage.
        if self.prepared.is_base_model() {
            self.advance_observed_as::<BaseModel>(h, input, observe)
        } else {
            self.advance_observed_as::<AnyEffects>(h, input, observe)
        }
    }

    /// [`Model::advance_observed`] with the optional effects `E` may include
    /// ([`BaseModel`] only when [`Prepared::is_base_model`] holds).
    #[inline(always)]
    fn advance_observed_as<E: Effects>(
        &mut self,
        h: f64,
        input: &impl Fn(f64) -> Inputs,
        mut observe: impl FnMut(&State),
    ) -> Result<(), ModelError> {
        check_step_size(h)?;
        check_substeps(h, self.prepared.substep())?;
        let prepared = &self.prepared;
        let p = prepared.params();
        let watch_cubic = !self.cubic_range_warned && p.tanh_mode == TanhMode::Cubic;
        let mut out_of_range = None;
        let (next, _) = advance_as::<E>(prepared, &self.state, None, self.time, h, input, |x| {
            if watch_cubic && out_of_range.is_none() {
                out_of_range = cubic_range_excess(p, x);
            }
            observe(x);
        })?;
        if let Some(u) = out_of_range {
            self.raise_cubic_warning(u, self.time + h);
        }
        self.state = next;
        self.time += h;
        self.inputs = input(self.time);
        Ok(())
    }
}

impl Model {
    /// After an integrator step taken by the importer (Model Exchange): fails on a diverged
    /// state and raises the cubic tanh's range warning once, exactly as [`Model::do_step`] does.
    /// It checks the state (finite, displacements, velocities and the actuator state within their
    /// limits) and that the state derivatives are finite.
    pub fn completed_integrator_step(&mut self) -> Result<(), ModelError> {
        check_state(&self.state, self.time, self.inputs.road_height)?;
        let der = self.derivatives();
        if der.iter().any(|d| !d.is_finite()) {
            return Err(ModelError::Diverged(format!(
                "the state derivatives are not finite at t = {} s: {der:?} (state {:?})",
                self.time, self.state
            )));
        }
        if !self.cubic_range_warned {
            if let Some(u) = cubic_range_excess(self.params(), &self.state) {
                self.raise_cubic_warning(u, self.time);
            }
        }
        Ok(())
    }

    fn raise_cubic_warning(&mut self, u: f64, t: f64) {
        self.cubic_range_warned = true;
        self.pending_warning = Some(format!(
            "damper.tanh_mode = 1: the cubic u - u^3/3 is evaluated at |u| = {u:.3} > 1 near t = {t:.4} s, \
             outside its valid range (it changes sign at |u| = sqrt(3)); use damper.tanh_mode = 0"
        ));
    }
}

/// `|u|` of the damper's position term when the cubic tanh is in use and `|u| > 1`.
fn cubic_range_excess(p: &Params, x: &State) -> Option<f64> {
    let u = ((x[0] - x[2]) / (3.0 * p.sigma_dz)).abs();
    (p.tanh_mode == TanhMode::Cubic && u > 1.0).then_some(u)
}

/// Inputs must be finite and within their declared ranges (the variable table's `min`/`max`).
fn check_inputs(u: &Inputs) -> Result<(), ModelError> {
    crate::variables::check_inputs(u).map_err(|e| ModelError::BadInput(format!("input {e}")))
}

/// Inputs sampled at increasing times: one communication step per sample interval, each sample
/// held over its interval, as an FMI importer would drive the FMU.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct InputSeries {
    pub time: Vec<f64>,
    pub inputs: Vec<Inputs>,
}

impl InputSeries {
    /// At least one sample, and as many times as inputs.
    pub fn check(&self) -> Result<(), ModelError> {
        if self.time.is_empty() || self.time.len() != self.inputs.len() {
            return Err(ModelError::BadInput(format!(
                "input series needs at least one sample and as many times as inputs ({} times, {} inputs)",
                self.time.len(),
                self.inputs.len()
            )));
        }
        Ok(())
    }
}

/// The result of [`simulate`]: one row per input sample.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    pub time: Vec<f64>,
    pub outputs: Vec<Outputs>,
}

/// Simulates `params` over `series`: initializes at the first sample, then one communication step
/// per sample interval with that sample held. Row k holds the state at `time[k]` and the input held
/// over the step that reached it (row 0: the initial input), as outputs read after a step.
pub fn simulate(params: &Params, series: &InputSeries) -> Result<Trajectory, ModelError> {
    series.check()?;
    let (time, inputs) = (&series.time, &series.inputs);
    let model = Model::initialize(params.clone(), time[0], inputs[0])?;
    let mut out = Trajectory {
        time: Vec::with_capacity(time.len()),
        outputs: Vec::with_capacity(time.len()),
    };
    out.time.push(time[0]);
    out.outputs.push(model.outputs());
    if model.prepared.is_base_model() {
        simulate_as::<BaseModel>(&model, series, &mut out)?;
    } else {
        simulate_as::<AnyEffects>(&model, series, &mut out)?;
    }
    Ok(out)
}

/// The loop of [`simulate`] with the optional effects `E` may include, chosen once per run.
fn simulate_as<E: Effects>(
    model: &Model,
    series: &InputSeries,
    out: &mut Trajectory,
) -> Result<(), ModelError> {
    // The series is checked in one pass before the loop; the steps before the first refused
    // sample run as before, so a divergence there is still the error reported.
    let solver_step = model.prepared.substep();
    let scan = SeriesScan::of(series, solver_step);
    // The common case, sample intervals no longer than solver.step, runs a loop that knows n = 1.
    if scan.one_substep {
        step_series::<E>(model, series, scan.steps, |_| 1, out)?;
    } else {
        // Counted again only when the interval changes.
        let mut counted = (f64::NAN, 1);
        let substeps = |length: f64| {
            if length != counted.0 {
                counted = (length, substep_count(length, solver_step));
            }
            counted.1
        };
        step_series::<E>(model, series, scan.steps, substeps, out)?;
    }
    if let Some(e) = scan.refused {
        return Err(e);
    }
    out.time.extend_from_slice(&series.time[1..]);
    Ok(())
}

/// The first `steps` communication steps of `series` from the model's state, one output row
/// each, `substeps` the substep count of an interval's length.
#[inline(always)]
fn step_series<E: Effects>(
    model: &Model,
    series: &InputSeries,
    steps: usize,
    mut substeps: impl FnMut(f64) -> usize,
    out: &mut Trajectory,
) -> Result<(), ModelError> {
    let prepared = &model.prepared;
    // The cubic tanh's range warning is not watched: `simulate` returns no warnings.
    let mut state = model.state;
    // The strut forces at the state after a step serve both its outputs and the next step's
    // first stage: they depend on the state alone.
    let mut strut = strut_forces::<f64, E>(prepared, &state);
    for (interval, &held) in series.time.windows(2).zip(&series.inputs).take(steps) {
        let length = interval[1] - interval[0];
        let step = Interval {
            start: interval[0],
            length,
            substeps: substeps(length),
        };
        (state, strut) = advance_in::<E>(prepared, &state, &strut, step, &|_| held, |_| {})?;
        let e = evaluate_from::<f64, E>(prepared, &state, &held, &strut);
        out.outputs.push(Outputs::from_evaluation(&state, &e));
    }
    Ok(())
}

/// One pass over an input series before it is simulated.
struct SeriesScan {
    /// The steps that run: up to the first refused one.
    steps: usize,
    /// Why that step is refused (its held input out of range, or its size not finite and > 0).
    refused: Option<ModelError>,
    /// Every interval takes one RK4 substep.
    one_substep: bool,
}

impl SeriesScan {
    fn of(series: &InputSeries, solver_step: f64) -> Self {
        let (time, inputs) = (&series.time, &series.inputs);
        let ranges = InputRanges::from_table();
        let samples = || {
            time.iter()
                .zip(&time[1..])
                .map(|(t0, t1)| t1 - t0)
                .zip(inputs)
        };
        // Below this an interval is one substep: h / solver_step - 1e-6 stays below 1 with a
        // margin of half the tolerance over the rounding ([`substep_count`]).
        let one_substep_limit = solver_step * (1.0 + 0.5e-6);
        // Above this an interval needs more than MAX_SUBSTEPS_PER_STEP substeps (the same
        // tolerance as the FMUs' DoStep): refused before it runs.
        let substeps_limit = longest_interval(solver_step);
        // The quick tests are `&`-ed booleans with no early exit: straight-line code, no chain
        // through a floating-point maximum. The messages only if some sample fails.
        let (mut all_admitted, mut one_substep) = (true, true);
        for (length, held) in samples() {
            all_admitted &= ranges.admit(held) & (length > 0.0) & (length <= substeps_limit);
            one_substep &= length <= one_substep_limit;
        }
        if !all_admitted {
            for (k, (length, held)) in samples().enumerate() {
                let checked = check_inputs(held)
                    .and_then(|()| check_step_size(length))
                    .and_then(|()| check_substeps(length, solver_step));
                if let Err(e) = checked {
                    return Self {
                        steps: k,
                        refused: Some(e),
                        one_substep,
                    };
                }
            }
        }
        Self {
            steps: time.len() - 1,
            refused: None,
            one_substep,
        }
    }
}

/// The first of `inputs` that [`crate::variables::check_inputs`] refuses, with its message: one
/// branch-free pass over all of them, the messages only when one fails (a caller's own series,
/// checked before it is simulated).
pub fn first_refused_input(inputs: &[Inputs]) -> Option<(usize, String)> {
    let ranges = InputRanges::from_table();
    if inputs.iter().fold(true, |all, u| all & ranges.admit(u)) {
        return None;
    }
    inputs
        .iter()
        .enumerate()
        .find_map(|(k, u)| crate::variables::check_inputs(u).err().map(|e| (k, e)))
}

/// The inputs' declared ranges, read from the variable table once per series so that a sample's
/// test is a few comparisons; a refused sample gets [`check_inputs`]'s message.
struct InputRanges {
    low: [f64; 3],
    high: [f64; 3],
}

impl InputRanges {
    fn from_table() -> Self {
        let variables = Input::ALL.map(input_variable);
        // Finite bounds where none is declared: the two comparisons then also refuse NaN and
        // the infinities.
        Self {
            low: variables.map(|v| v.min.unwrap_or(f64::MIN)),
            high: variables.map(|v| v.max.unwrap_or(f64::MAX)),
        }
    }

    /// What [`check_inputs`] accepts: finite and within the declared range.
    #[inline(always)]
    fn admit(&self, u: &Inputs) -> bool {
        let mut admitted = true;
        for (i, input) in Input::ALL.into_iter().enumerate() {
            let x = input_value(u, input);
            admitted &= (x >= self.low[i]) & (x <= self.high[i]);
        }
        admitted
    }
}

/// A communication step's length must be finite and > 0.
fn check_step_size(h: f64) -> Result<(), ModelError> {
    if h > 0.0 && h.is_finite() {
        Ok(())
    } else {
        Err(ModelError::BadInput(format!(
            "communication step size {h} must be finite and > 0"
        )))
    }
}

/// The longest sample interval that takes at most [`MAX_SUBSTEPS_PER_STEP`] RK4 substeps of
/// `substep` ([`substep_count`]'s rounding included).
pub fn longest_interval(substep: f64) -> f64 {
    substep * (MAX_SUBSTEPS_PER_STEP as f64 + 1e-6)
}

/// Refuses a sample interval of `length` that needs more than [`MAX_SUBSTEPS_PER_STEP`] RK4
/// substeps of `substep`.
pub fn check_substeps(length: f64, substep: f64) -> Result<(), ModelError> {
    if length <= longest_interval(substep) {
        return Ok(());
    }
    Err(ModelError::BadInput(format!(
        "a sample interval of {length} s needs {:.0} RK4 substeps of {substep} s, more than the {MAX_SUBSTEPS_PER_STEP} one step may take: resample the series",
        (length / substep).ceil()
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `simulate` as an importer drives the model: hold a sample, step to the next time, read
    /// the outputs. The fast loop of `simulate` must give the same rows and the same error.
    fn stepped(params: &Params, series: &InputSeries) -> Result<Trajectory, ModelError> {
        let (time, inputs) = (&series.time, &series.inputs);
        let mut model = Model::initialize(params.clone(), time[0], inputs[0])?;
        let mut out = Trajectory {
            time: vec![time[0]],
            outputs: vec![model.outputs()],
        };
        for k in 0..time.len() - 1 {
            model.set_inputs(inputs[k])?;
            model.set_time(time[k]);
            model.do_step(time[k + 1] - time[k])?;
            out.time.push(time[k + 1]);
            out.outputs.push(model.outputs());
        }
        Ok(out)
    }

    fn road_series(time: Vec<f64>) -> InputSeries {
        let inputs = time
            .iter()
            .map(|&t| Inputs::road(0.02 * (7.0 * t).sin() * (2.3 * t).cos()))
            .collect();
        InputSeries { time, inputs }
    }

    #[test]
    fn simulate_gives_the_rows_and_errors_of_a_step_by_step_run() {
        let uniform = road_series((0..400).map(|k| k as f64 * 1e-3).collect());
        // Intervals of 1 to 4 solver steps: the loop that counts substeps.
        let uneven = road_series(
            (0..200)
                .map(|k| (k * k % 7) as f64 * 1e-4 + k as f64 * 2.5e-3)
                .collect(),
        );
        let mut bad_input = uniform.clone();
        bad_input.inputs[150].road_velocity = f64::NAN;
        let mut bad_time = uneven.clone();
        bad_time.time[120] = bad_time.time[119];
        // A 1 MN actuator lifts the body off the road: diverged before the refused sample.
        let mut diverging = uniform.clone();
        for u in &mut diverging.inputs {
            u.actuator_force = 1e6;
        }
        diverging.inputs[390].road_height = f64::INFINITY;
        let mut friction = Params::plausible();
        friction.friction_force = 40.0;
        for params in [Params::plausible(), friction] {
            for series in [&uniform, &uneven, &bad_input, &bad_time, &diverging] {
                assert_eq!(simulate(&params, series), stepped(&params, series));
            }
        }
        assert!(simulate(&Params::plausible(), &uniform).is_ok());
        let errors = [&bad_input, &bad_time, &diverging]
            .map(|s| simulate(&Params::plausible(), s).unwrap_err().to_string());
        assert!(errors[0].contains("road_velocity"), "{}", errors[0]);
        assert!(errors[1].contains("step size 0"), "{}", errors[1]);
        assert!(errors[2].contains("diverged"), "{}", errors[2]);
    }

    #[test]
    fn an_interval_of_more_substeps_than_one_step_may_take_is_refused_where_it_is() {
        // At the limit (10^6 substeps of solver.step) the interval runs; past it, the series is
        // refused at that sample, by the fast loop and by a step-by-step run alike.
        let params = Params::plausible();
        let step = params.solver_step;
        let at_limit = MAX_SUBSTEPS_PER_STEP as f64 * step;
        let fits = road_series(vec![0.0, 0.01, 0.01 + at_limit]);
        let past = road_series(vec![0.0, 0.01, 0.02, 0.02 + 1.001 * at_limit, 1e12]);
        assert!(simulate(&params, &fits).is_ok());
        let refused = simulate(&params, &past);
        assert_eq!(refused, stepped(&params, &past));
        let message = refused.unwrap_err().to_string();
        assert!(
            message.contains("substeps") && message.contains("1000000"),
            "{message}"
        );
        assert_eq!(longest_interval(step), step * (1e6 + 1e-6));
    }

    #[test]
    fn input_ranges_admit_what_check_inputs_accepts() {
        let ranges = InputRanges::from_table();
        for (i, input) in Input::ALL.into_iter().enumerate() {
            let v = input_variable(input);
            let mut values = vec![
                0.0,
                f64::NAN,
                f64::INFINITY,
                f64::NEG_INFINITY,
                1e300,
                -1e300,
            ];
            for bound in [v.min, v.max].into_iter().flatten() {
                values.extend([bound, bound.next_up(), bound.next_down()]);
            }
            for x in values {
                let mut u = [0.0; 3];
                u[i] = x;
                let u = Inputs {
                    road_height: u[0],
                    road_velocity: u[1],
                    actuator_force: u[2],
                };
                assert_eq!(
                    ranges.admit(&u),
                    check_inputs(&u).is_ok(),
                    "{} = {x}",
                    v.name
                );
            }
        }
    }
}
