//! The one FMU instance both FMI layers adapt: mode, interface, parameters and held inputs (a
//! [`Params`] until initialization, then inside a [`Model`]), start and stop time, and the log.
//!
//! Every method here is version-neutral and returns an [`Outcome`]; the `extern "C"` layers only
//! convert arguments and call one method through the guard, which has already checked the mode
//! against the function's row of the allowed-state table.

use std::borrow::Cow;

use crate::model::integrator::substep_count;
use crate::model::{Inputs, Model, ModelError, Params, State};
use crate::variables::{
    by_vr, input_value, show, Causality, Input, Slot, VarType, Variability, Variable, VARIABLES,
};

use super::jacobian::{self, Known, Unknown};
use super::state::Snapshot;
use super::{refuse, Base, Category, Failure, Guarded, Log, Outcome, Status};

/// Number of continuous states (`[wheel_pos, wheel_vel, body_pos, body_vel,
/// actuator_applied_force]`).
pub const N_STATES: usize = crate::model::forces::N_STATES;
/// Number of event indicators: all forces are continuous in the state.
pub const N_EVENT_INDICATORS: usize = 0;
/// Most RK4 substeps one `DoStep` takes (the core's limit for one communication step): a
/// longer step is refused, so that no call of a legal communication step size (h = 1e10 s,
/// 1e300 s) hangs the importer.
pub use crate::model::integrator::MAX_SUBSTEPS_PER_STEP;

pub use qcar_fmi_plumbing::{Interface, Mode, Modes, Version};

/// The quarter car inside an instance.
#[derive(Debug, Clone, PartialEq)]
pub enum Core {
    /// Before `ExitInitializationMode`: the parameters and inputs set so far (validated when the
    /// model is initialized); the time is the start time.
    Setup { params: Params, inputs: Inputs },
    /// After initialization: parameters, equilibrium, state, inputs and time.
    Running(Model),
}

impl Core {
    fn start() -> Self {
        Core::Setup {
            params: Params::plausible(),
            inputs: Inputs::default(),
        }
    }
}

/// Two communication points the same up to the rounding of a sum of steps (1e-9 relative).
pub fn same_time(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * b.abs().max(1.0)
}

/// One FMU instance (see the module documentation).
pub struct Instance {
    /// Live mark, version, interface, mode and log (the plumbing's guard checks them).
    pub(crate) base: Base,
    core: Core,
    start_time: f64,
    stop_time: Option<f64>,
    /// FMI 3 Co-Simulation: the importer uses Event Mode (`eventModeUsed`).
    event_mode_used: bool,
}

impl Instance {
    pub fn new(version: Version, interface: Interface, log: Log) -> Self {
        Self {
            base: Base::new(Self::LIVE, version, interface, log),
            core: Core::start(),
            start_time: 0.0,
            stop_time: None,
            event_mode_used: false,
        }
    }

    /// FMI 3 Co-Simulation: `eventModeUsed` of `fmi3InstantiateCoSimulation`.
    pub fn with_event_mode(mut self, used: bool) -> Self {
        self.event_mode_used = used && self.base.interface() == Interface::CoSimulation;
        self
    }

    pub fn version(&self) -> Version {
        self.base.version()
    }

    pub fn interface(&self) -> Interface {
        self.base.interface()
    }

    pub fn mode(&self) -> Mode {
        self.base.mode
    }

    /// The running model, if initialized.
    pub fn model(&self) -> Option<&Model> {
        match &self.core {
            Core::Running(m) => Some(m),
            Core::Setup { .. } => None,
        }
    }

    fn model_mut(&mut self) -> Result<&mut Model, Failure> {
        match &mut self.core {
            Core::Running(m) => Ok(m),
            Core::Setup { .. } => Err(Failure::Failed(
                "internal error: the model is not initialized".into(),
            )),
        }
    }

    fn params(&self) -> &Params {
        match &self.core {
            Core::Setup { params, .. } => params,
            Core::Running(m) => m.params(),
        }
    }

    fn inputs(&self) -> &Inputs {
        match &self.core {
            Core::Setup { inputs, .. } => inputs,
            Core::Running(m) => m.inputs(),
        }
    }

    /// The simulation time: the start time before initialization.
    pub fn time(&self) -> f64 {
        match &self.core {
            Core::Setup { .. } => self.start_time,
            Core::Running(m) => m.time(),
        }
    }

    /// The model the getters read: the running one or, before initialization, a provisional one
    /// initialized from the current parameters and inputs.
    fn view(&self) -> Result<Cow<'_, Model>, Failure> {
        match &self.core {
            Core::Running(m) => Ok(Cow::Borrowed(m)),
            Core::Setup { params, inputs } => {
                Model::initialize(params.clone(), self.start_time, *inputs)
                    .map(Cow::Owned)
                    .map_err(|e| {
                        Failure::Refused(format!(
                            "cannot evaluate the model with the parameters set so far: {e}"
                        ))
                    })
            }
        }
    }

    // ----- life cycle -----

    /// Back to `Instantiated` with the start values, as if just instantiated (the log and its
    /// categories are kept).
    pub fn reset(&mut self) -> Outcome {
        self.core = Core::start();
        self.start_time = 0.0;
        self.stop_time = None;
        self.base.mode = Mode::Instantiated;
        Ok(Status::Ok)
    }

    /// Start and stop time (FMI 2 `SetupExperiment`, FMI 3 `EnterInitializationMode`).
    pub fn setup_experiment(&mut self, start_time: f64, stop_time: Option<f64>) -> Outcome {
        if !start_time.is_finite() {
            return refuse(format!("start time {start_time} is not finite"));
        }
        if let Some(stop) = stop_time {
            if stop.is_nan() || stop < start_time {
                return refuse(format!(
                    "stop time {stop} is before the start time {start_time}"
                ));
            }
        }
        self.start_time = start_time;
        self.stop_time = stop_time;
        Ok(Status::Ok)
    }

    pub fn enter_initialization_mode(&mut self) -> Outcome {
        self.base.mode = Mode::InitializationMode;
        Ok(Status::Ok)
    }

    /// Initializes the model (static equilibrium for the parameters, state at the road height).
    /// A non-physical set or a missing equilibrium fails the instance.
    pub fn exit_initialization_mode(&mut self) -> Outcome {
        let Core::Setup { params, inputs } = &self.core else {
            return Err(Failure::Failed(
                "internal error: the model is already initialized".into(),
            ));
        };
        let model = Model::initialize(params.clone(), self.start_time, *inputs)
            .map_err(|e| Failure::Failed(e.to_string()))?;
        if self.base.log.enabled(Category::Events) {
            let eq = model.equilibrium();
            self.base.log.event(&format!(
                "initialized at t = {} s: static suspension compression s0 = {:.6} m, tire compression D0 = {:.6} m",
                self.start_time, eq.s0, eq.d0
            ));
        }
        self.core = Core::Running(model);
        self.base.mode = match self.base.interface() {
            Interface::ModelExchange => Mode::EventMode,
            Interface::CoSimulation if self.event_mode_used => Mode::EventMode,
            Interface::CoSimulation => Mode::StepMode,
        };
        Ok(Status::Ok)
    }

    pub fn terminate(&mut self) -> Outcome {
        self.base.mode = Mode::Terminated;
        Ok(Status::Ok)
    }

    pub fn enter_event_mode(&mut self) -> Outcome {
        if self.base.interface() == Interface::CoSimulation && !self.event_mode_used {
            return refuse(
                "Event Mode is not used by this Co-Simulation instance (eventModeUsed = false)",
            );
        }
        self.base.mode = Mode::EventMode;
        Ok(Status::Ok)
    }

    pub fn enter_continuous_time_mode(&mut self) -> Outcome {
        self.base.mode = Mode::ContinuousTimeMode;
        Ok(Status::Ok)
    }

    pub fn enter_step_mode(&mut self) -> Outcome {
        self.base.mode = Mode::StepMode;
        Ok(Status::Ok)
    }

    // ----- variables -----

    fn type_name(&self, ty: VarType) -> &'static str {
        match (ty, self.base.version()) {
            (VarType::Real, Version::Fmi2) => "Real",
            (VarType::Real, Version::Fmi3) => "Float64",
            (VarType::Integer, Version::Fmi2) => "Integer",
            (VarType::Integer, Version::Fmi3) => "Int32",
            (VarType::Boolean, _) => "Boolean",
        }
    }

    /// The variable with value reference `vr`, which must be of type `ty` (`None`: a type this
    /// FMU has no variables of, named `type_name`).
    fn variable(
        &self,
        vr: u32,
        ty: Option<VarType>,
        type_name: &str,
    ) -> Result<&'static Variable, Failure> {
        let v =
            by_vr(vr).ok_or_else(|| Failure::Refused(format!("unknown value reference {vr}")))?;
        if Some(v.ty) != ty {
            return refuse(format!(
                "value reference {vr} ({}) is a {} variable, not {type_name}",
                v.name,
                self.type_name(v.ty)
            ));
        }
        Ok(v)
    }

    /// Refuses every value reference of a getter or setter for a type this FMU has no variables
    /// of (FMI 3 Float32, Int8, ..., String, Binary, Clock; FMI 2 String). No references is OK.
    pub fn no_such_type(&self, vrs: &[u32], type_name: &str) -> Outcome {
        for &vr in vrs {
            self.variable(vr, None, type_name)?;
        }
        Ok(Status::Ok)
    }

    /// Reads the variables `vrs` of type `ty`, handing each value to `put(index, value)`
    /// (Integers and Booleans as their codes). All references are checked before any is read, and
    /// every value is checked to be finite before any is handed out: a value that is not (an
    /// output or derivative the model cannot evaluate at the current state, inputs and
    /// parameters) refuses the call with a message naming the variable; nothing is written.
    pub fn get(&self, vrs: &[u32], ty: VarType, mut put: impl FnMut(usize, f64)) -> Outcome {
        let type_name = self.type_name(ty);
        // Check every reference first (nothing is written on error), without allocating.
        let mut computed = false;
        for &vr in vrs {
            let v = self.variable(vr, Some(ty), type_name)?;
            computed |= matches!(
                v.slot,
                Slot::Output(_) | Slot::Derivative(_) | Slot::State(_)
            );
        }
        let view = if computed { Some(self.view()?) } else { None };
        let outputs = view.as_ref().map(|m| m.outputs().values());
        let derivatives = view.as_ref().map(|m| m.derivatives());
        let states = view.as_ref().map(|m| *m.state());
        let value = |v: &Variable| match v.slot {
            Slot::Time => self.time(),
            Slot::Param(p) => p.get(self.params()),
            Slot::Input(input) => input_value(self.inputs(), input),
            Slot::Output(k) => outputs.map_or(f64::NAN, |o| o[k]),
            Slot::Derivative(k) => derivatives.map_or(f64::NAN, |d| d[k]),
            Slot::State(k) => states.map_or(f64::NAN, |x| x[k]),
        };
        for &vr in vrs {
            let v = self.variable(vr, Some(ty), type_name)?;
            let x = value(v);
            if !x.is_finite() {
                return refuse(not_finite(v, x, self.time()));
            }
        }
        for (i, &vr) in vrs.iter().enumerate() {
            put(i, value(self.variable(vr, Some(ty), type_name)?));
        }
        Ok(Status::Ok)
    }

    /// Sets the variables `vrs` of type `ty` to `value(index)` (Integers and Booleans as codes).
    ///
    /// Inputs may be set in every mode the table allows; fixed parameters only before
    /// `ExitInitializationMode`; tunable parameters also later, except in Continuous-Time Mode
    /// (then validated at once, `s0`/`D0` kept). Outputs, locals and the time are not settable.
    /// NaN, infinite values and values outside the declared `min`/`max` are refused at once; the
    /// rules between parameters (`payload.mass >= -0.5 m2`) are checked when the model is
    /// initialized, or at once for a running model. All or nothing: on any error no value is
    /// applied.
    pub fn set(&mut self, vrs: &[u32], ty: VarType, value: impl Fn(usize) -> f64) -> Outcome {
        let type_name = self.type_name(ty);
        let running = matches!(self.core, Core::Running(_));
        let mut params = self.params().clone();
        let mut inputs = *self.inputs();
        let mut params_changed = false;
        for (i, &vr) in vrs.iter().enumerate() {
            let v = self.variable(vr, Some(ty), type_name)?;
            let x = value(i);
            let what = || format!("{} (value reference {vr})", v.name);
            match (v.causality, v.slot) {
                (Causality::Input, Slot::Input(_)) => {}
                (Causality::Parameter, Slot::Param(_)) => {
                    if v.variability == Variability::Fixed && running {
                        return refuse(format!(
                            "{} is a fixed parameter: it can only be set before ExitInitializationMode",
                            what()
                        ));
                    }
                    if self.base.mode == Mode::ContinuousTimeMode {
                        return refuse(format!(
                            "{} is a tunable parameter: it can only be changed in Event Mode, not in Continuous-Time Mode",
                            what()
                        ));
                    }
                }
                (causality, _) => {
                    return refuse(format!(
                        "{} has causality {causality:?}: it cannot be set",
                        what()
                    ));
                }
            }
            // The declared range of the variable table: NaN, infinities and values outside
            // min/max are refused here, before anything is applied.
            v.check_range(x).map_err(|e| {
                Failure::Refused(format!("{e} (value reference {vr}); not applied"))
            })?;
            match v.slot {
                Slot::Input(input) => set_input(&mut inputs, input, x),
                Slot::Param(p) => {
                    p.set(&mut params, x)
                        .map_err(|e| Failure::Refused(format!("{}: {e}", what())))?;
                    params_changed = true;
                }
                _ => unreachable!("only inputs and parameters get here"),
            }
        }
        match &mut self.core {
            Core::Setup {
                params: p,
                inputs: u,
            } => {
                *p = params;
                *u = inputs;
            }
            Core::Running(model) => {
                if params_changed {
                    model
                        .set_params(params)
                        .map_err(|e| Failure::Refused(format!("{e}; not applied")))?;
                }
                model
                    .set_inputs(inputs)
                    .map_err(|e| Failure::Refused(e.to_string()))?;
            }
        }
        Ok(Status::Ok)
    }

    // ----- Co-Simulation -----

    /// One communication step from `t` (the point given, never an accumulated time) over `h`
    /// with the held inputs. Divergence fails the instance; the core's one-time warning is logged.
    pub fn do_step(&mut self, t: f64, h: f64) -> Outcome {
        if !t.is_finite() {
            return refuse(format!("currentCommunicationPoint {t} is not finite"));
        }
        if !(h > 0.0 && h.is_finite()) {
            return refuse(format!("communicationStepSize {h} must be finite and > 0"));
        }
        if !(t + h).is_finite() {
            return refuse(format!(
                "the step from t = {t} s over h = {h} s ends at a time that is not finite"
            ));
        }
        // substep_count's n = ceil(h / step - 1e-6) <= MAX exactly when this ratio is at most
        // MAX + 1e-6 (also for a ratio that overflows to infinity). The substep is solver.step,
        // or shorter where the parameters' stiffness needs it (model::stiffness).
        let (step, solver_step) = match self.model() {
            Some(m) => (m.prepared().substep(), m.params().solver_step),
            None => (self.params().solver_step, self.params().solver_step),
        };
        let ratio = h / step;
        if ratio.is_nan() || ratio > MAX_SUBSTEPS_PER_STEP as f64 + 1e-6 {
            let why = if step < solver_step {
                format!(
                    "RK4 substeps of {} s (shorter than solver.step = {} s: the stiffness of {} needs them)",
                    show(step),
                    show(solver_step),
                    self.model()
                        .map(|m| crate::model::stiffness::stiffness(m.params(), m.equilibrium()).element)
                        .unwrap_or("the model")
                )
            } else {
                format!("RK4 substeps of solver.step = {} s", show(step))
            };
            return refuse(format!(
                "communicationStepSize {} s needs {} {why}; one doStep takes at most {} (about a quarter of a second of CPU): take shorter communication steps",
                show(h),
                show(ratio.ceil()),
                show(MAX_SUBSTEPS_PER_STEP as f64)
            ));
        }
        debug_assert!(substep_count(h, step) <= MAX_SUBSTEPS_PER_STEP);
        if let Some(stop) = self.stop_time {
            if t + h > stop + 1e-9 * stop.abs().max(1.0) {
                return refuse(format!(
                    "the step from t = {t} s over h = {h} s ends beyond the stop time {stop} s"
                ));
            }
        }
        // FMI 3.0 (fmi3DoStep): "At the first call of fmi3DoStep, currentCommunicationPoint must
        // be equal to the argument startTime of fmi3EnterInitializationMode". The first call is
        // the one from the start time itself (nothing stepped from it, or a state restored there).
        let at_start = self.model().is_some_and(|m| m.time() == self.start_time);
        if self.version() == Version::Fmi3 && at_start && !same_time(t, self.start_time) {
            return refuse(format!(
                "the first fmi3DoStep's currentCommunicationPoint {t} s must be the start time {} s",
                self.start_time
            ));
        }
        let model = self.model_mut()?;
        model.set_time(t);
        model.do_step(h).map_err(model_failure)?;
        Ok(self.take_warning())
    }

    /// Logs the core's pending warning, if any.
    fn take_warning(&mut self) -> Status {
        let warning = match &mut self.core {
            Core::Running(m) => m.take_warning(),
            Core::Setup { .. } => None,
        };
        match warning {
            Some(w) => {
                self.base.log.warning(&w);
                Status::Warning
            }
            None => Status::Ok,
        }
    }

    // ----- Model Exchange -----

    pub fn set_time(&mut self, t: f64) -> Outcome {
        if !t.is_finite() {
            return refuse(format!("time {t} is not finite"));
        }
        self.model_mut()?.set_time(t);
        Ok(Status::Ok)
    }

    fn check_n_states(n: usize) -> Result<(), Failure> {
        if n != N_STATES {
            return refuse(format!(
                "this FMU has {N_STATES} continuous states, not {n}"
            ));
        }
        Ok(())
    }

    /// `[wheel_pos, wheel_vel, body_pos, body_vel, actuator_applied_force]`; non-finite values
    /// are refused.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> Outcome {
        Self::check_n_states(x.len())?;
        let state: State = std::array::from_fn(|i| x[i]);
        self.model_mut()?
            .set_state(state)
            .map_err(|e| Failure::Refused(e.to_string()))?;
        Ok(Status::Ok)
    }

    /// The continuous states; refused (nothing written) if one is not finite.
    pub fn continuous_states(&self, out: &mut [f64]) -> Outcome {
        Self::check_n_states(out.len())?;
        let x = *self.view()?.state();
        self.finite_vector(&x, state_variable)?;
        out.copy_from_slice(&x);
        Ok(Status::Ok)
    }

    /// The state derivatives; refused (nothing written) if one is not finite, e.g. at a state set
    /// far outside the physical range.
    pub fn derivatives(&self, out: &mut [f64]) -> Outcome {
        Self::check_n_states(out.len())?;
        let der = self.view()?.derivatives();
        self.finite_vector(&der, derivative_variable)?;
        out.copy_from_slice(&der);
        Ok(Status::Ok)
    }

    /// Refuses a vector of values to be returned if one is not finite, naming its variable.
    fn finite_vector(
        &self,
        values: &[f64],
        variable: impl Fn(usize) -> &'static Variable,
    ) -> Result<(), Failure> {
        match values.iter().position(|x| !x.is_finite()) {
            Some(i) => refuse(not_finite(variable(i), values[i], self.time())),
            None => Ok(()),
        }
    }

    /// Nominal values of the states: 1 (the modelDescription declares no other nominal).
    pub fn nominals(&self, out: &mut [f64]) -> Outcome {
        Self::check_n_states(out.len())?;
        out.fill(1.0);
        Ok(Status::Ok)
    }

    pub fn event_indicators(&self, out: &[f64]) -> Outcome {
        if out.len() != N_EVENT_INDICATORS {
            return refuse(format!(
                "this FMU has no event indicators, {} were asked for",
                out.len()
            ));
        }
        Ok(Status::Ok)
    }

    /// After an accepted integrator step: a non-finite state or a displacement beyond 1 m fails
    /// the instance; the cubic tanh's range warning is raised once, as in Co-Simulation.
    pub fn completed_integrator_step(&mut self) -> Outcome {
        let model = self.model_mut()?;
        model.completed_integrator_step().map_err(model_failure)?;
        if let Some(message) = model.take_warning() {
            self.base.log.warning(&message);
            return Ok(Status::Warning);
        }
        Ok(Status::Ok)
    }

    // ----- directional derivatives -----

    fn jacobian_args(
        unknowns: &[u32],
        knowns: &[u32],
    ) -> Result<(Vec<Unknown>, Vec<Known>), Failure> {
        let u = unknowns
            .iter()
            .map(|&vr| jacobian::unknown(vr))
            .collect::<Result<Vec<_>, _>>()
            .map_err(Failure::Refused)?;
        let k = knowns
            .iter()
            .map(|&vr| jacobian::known(vr))
            .collect::<Result<Vec<_>, _>>()
            .map_err(Failure::Refused)?;
        Ok((u, k))
    }

    /// `out = J seed` with `J = d unknowns / d knowns` (unknowns: state derivatives and outputs;
    /// knowns: states and inputs), exact by forward-mode dual numbers.
    pub fn directional_derivative(
        &self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Outcome {
        let (u, k) = Self::jacobian_args(unknowns, knowns)?;
        if seed.len() != k.len() || out.len() != u.len() {
            return refuse(format!(
                "{} seeds for {} knowns, {} sensitivities for {} unknowns",
                seed.len(),
                k.len(),
                out.len(),
                u.len()
            ));
        }
        check_seed(seed)?;
        let model = self.view()?;
        let mut values = vec![0.0; out.len()];
        jacobian::directional(&model, &k, seed, &u, &mut values);
        finite_sensitivities(&values, unknowns, "directional derivative of", self.time())?;
        out.copy_from_slice(&values);
        Ok(Status::Ok)
    }

    /// `out = seed^T J` (FMI 3 adjoint derivatives), one forward evaluation per known.
    pub fn adjoint_derivative(
        &self,
        unknowns: &[u32],
        knowns: &[u32],
        seed: &[f64],
        out: &mut [f64],
    ) -> Outcome {
        let (u, k) = Self::jacobian_args(unknowns, knowns)?;
        if seed.len() != u.len() || out.len() != k.len() {
            return refuse(format!(
                "{} seeds for {} unknowns, {} sensitivities for {} knowns",
                seed.len(),
                u.len(),
                out.len(),
                k.len()
            ));
        }
        check_seed(seed)?;
        let model = self.view()?;
        let mut values = vec![0.0; out.len()];
        jacobian::adjoint(&model, &u, seed, &k, &mut values);
        finite_sensitivities(
            &values,
            knowns,
            "adjoint derivative with respect to",
            self.time(),
        )?;
        out.copy_from_slice(&values);
        Ok(Status::Ok)
    }

    // ----- FMU state -----

    pub fn snapshot(&self) -> Snapshot {
        Snapshot::new(self.base.mode, self.core.clone(), self.start_time)
    }

    /// Restores a snapshot taken from any instance of this FMU (or deserialized). The
    /// instance keeps its own stop time.
    pub fn restore(&mut self, s: &Snapshot) -> Outcome {
        let fits = match s.mode() {
            Mode::StepMode => self.base.interface() == Interface::CoSimulation,
            Mode::ContinuousTimeMode => self.base.interface() == Interface::ModelExchange,
            Mode::EventMode => {
                self.base.interface() == Interface::ModelExchange || self.event_mode_used
            }
            _ => true,
        };
        if !fits {
            return refuse(format!(
                "the FMU state was taken in {}, which a {} instance does not have",
                s.mode().name(self.base.version()),
                self.base.interface().name()
            ));
        }
        self.base.mode = s.mode();
        self.core = s.core().clone();
        self.start_time = s.start_time();
        Ok(Status::Ok)
    }
}

/// A model error during a step: divergence fails the instance, anything else refuses the call.
impl Guarded for Instance {
    const LIVE: [u64; 2] = [
        u64::from_le_bytes(*b"QCARfmi2"),
        u64::from_le_bytes(*b"QCARfmi3"),
    ];

    fn base(&self) -> &Base {
        &self.base
    }

    fn base_mut(&mut self) -> &mut Base {
        &mut self.base
    }
}

fn model_failure(e: ModelError) -> Failure {
    match e {
        ModelError::BadInput(_) => Failure::Refused(e.to_string()),
        _ => Failure::Failed(e.to_string()),
    }
}

/// The variable of continuous state `i` (the one whose derivative is `der(...)` `i`).
fn state_variable(i: usize) -> &'static Variable {
    crate::model_description::state_of(derivative_variable(i)).expect("a derivative has a state")
}

/// The variable `der(...)` of continuous state `i`.
fn derivative_variable(i: usize) -> &'static Variable {
    VARIABLES
        .iter()
        .find(|v| v.slot == Slot::Derivative(i))
        .expect("every derivative is in the table")
}

/// Directional and adjoint derivatives take finite seeds only.
fn check_seed(seed: &[f64]) -> Result<(), Failure> {
    match seed.iter().position(|x| !x.is_finite()) {
        Some(i) => refuse(format!("seed {i} = {} is not finite", seed[i])),
        None => Ok(()),
    }
}

/// Refuses sensitivities that are not finite (a seed too large, or a state where the model has no
/// finite derivative), naming the variable of the first one.
fn finite_sensitivities(values: &[f64], vrs: &[u32], what: &str, t: f64) -> Result<(), Failure> {
    match values.iter().position(|x| !x.is_finite()) {
        Some(i) => {
            let name = by_vr(vrs[i]).map_or("?", |v| v.name);
            refuse(format!(
                "the {what} {name} (value reference {}) = {} is not finite at t = {t} s: \
                 the seed is too large or the model has no finite derivative at the current state, inputs and parameters",
                vrs[i], values[i]
            ))
        }
        None => Ok(()),
    }
}

/// The refusal of a getter whose value is not finite.
fn not_finite(v: &Variable, x: f64, t: f64) -> String {
    format!(
        "{} (value reference {}) = {x} is not finite at t = {t} s: the model cannot be evaluated \
         at the current state, inputs and parameters",
        v.name, v.vr
    )
}

fn set_input(u: &mut Inputs, input: Input, x: f64) {
    match input {
        Input::RoadHeight => u.road_height = x,
        Input::RoadVelocity => u.road_velocity = x,
        Input::ActuatorForce => u.actuator_force = x,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi::state::Snapshot;
    use crate::fmi::{guard, Call};

    type Messages = std::rc::Rc<std::cell::RefCell<Vec<(Status, &'static str, String)>>>;

    fn instance(version: Version, interface: Interface) -> (Instance, Messages) {
        let (log, messages) = Log::capture(version, false);
        (Instance::new(version, interface, log), messages)
    }

    fn last_message(m: &Messages) -> String {
        m.borrow().last().map(|x| x.2.clone()).unwrap_or_default()
    }

    fn refused(outcome: Outcome) -> String {
        match outcome {
            Err(Failure::Refused(m)) => m,
            other => panic!("expected a refusal, got {other:?}"),
        }
    }

    fn get1(inst: &Instance, vr: u32) -> f64 {
        let mut x = f64::NAN;
        inst.get(&[vr], VarType::Real, |_, v| x = v).unwrap();
        x
    }

    fn running_cs() -> (Instance, Messages) {
        let (mut inst, m) = instance(Version::Fmi2, Interface::CoSimulation);
        inst.enter_initialization_mode().unwrap();
        inst.exit_initialization_mode().unwrap();
        assert_eq!(inst.mode(), Mode::StepMode);
        (inst, m)
    }

    #[test]
    fn getters_before_initialization_use_a_provisional_model() {
        let (mut inst, _) = instance(Version::Fmi3, Interface::CoSimulation);
        assert_eq!(get1(&inst, 100), 27.5);
        inst.set(&[20], VarType::Real, |_| 0.01).unwrap();
        // body_pos at the equilibrium follows the road; accelerations vanish there.
        assert_eq!(get1(&inst, 3), 0.01);
        assert!(get1(&inst, 1).abs() < 1e-9);
        // A value outside its declared range is refused at once and not applied.
        let msg = refused(inst.set(&[100], VarType::Real, |_| -1.0));
        assert!(
            msg.contains("m1") && msg.contains("minimum 0.01 kg"),
            "{msg}"
        );
        assert_eq!(get1(&inst, 100), 27.5);
        // A rule between parameters is accepted until the model is evaluated (the importer may
        // set m2 after payload.mass), but then outputs cannot be computed.
        inst.set(&[126], VarType::Real, |_| -200.0).unwrap();
        assert_eq!(get1(&inst, 126), -200.0);
        let msg = refused(inst.get(&[1], VarType::Real, |_, _| ()));
        assert!(msg.contains("payload.mass"), "{msg}");
        inst.enter_initialization_mode().unwrap();
        match inst.exit_initialization_mode() {
            Err(Failure::Failed(m)) => assert!(m.contains("payload.mass"), "{m}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn value_references_and_types_are_checked() {
        let (mut inst, _) = running_cs();
        let msg = refused(inst.get(&[3, 999], VarType::Real, |_, _| ()));
        assert!(msg.contains("999"), "{msg}");
        let msg = refused(inst.get(&[114], VarType::Real, |_, _| ()));
        assert!(msg.contains("114") && msg.contains("Integer"), "{msg}");
        let mut mode = -1.0;
        inst.get(&[114], VarType::Integer, |_, x| mode = x).unwrap();
        assert_eq!(mode, 0.0);
        let msg = refused(inst.set(&[3], VarType::Real, |_| 0.1));
        assert!(
            msg.contains("body_pos") && msg.contains("cannot be set"),
            "{msg}"
        );
        let msg = refused(inst.set(&[0], VarType::Real, |_| 0.1));
        assert!(msg.contains("time"), "{msg}");
        let msg = refused(inst.set(&[114], VarType::Integer, |_| 2.0));
        assert!(msg.contains("fixed"), "{msg}");
        inst.get(&[], VarType::Boolean, |_, _| ()).unwrap();
        inst.no_such_type(&[], "String").unwrap();
        let msg = refused(inst.no_such_type(&[3], "Float32"));
        assert!(msg.contains("Real") && msg.contains("Float32"), "{msg}");
    }

    #[test]
    fn nan_inputs_and_parameters_are_refused_and_not_applied() {
        let (mut inst, _) = running_cs();
        inst.set(&[20, 22], VarType::Real, |i| [0.01, 5.0][i])
            .unwrap();
        // All or nothing: the finite first value is not applied either.
        let msg = refused(inst.set(&[20, 21], VarType::Real, |i| [0.02, f64::NAN][i]));
        assert!(msg.contains("road_velocity") && msg.contains("21"), "{msg}");
        assert_eq!(get1(&inst, 20), 0.01);
        let msg = refused(inst.set(&[102], VarType::Real, |_| f64::INFINITY));
        assert!(msg.contains("spring.c1"), "{msg}");
        // A tunable parameter that makes the set non-physical is refused by the core.
        let msg = refused(inst.set(&[113], VarType::Real, |_| -1.0));
        assert!(msg.contains("sigma_dz"), "{msg}");
        assert_eq!(get1(&inst, 113), 0.01);
        // Fixed parameters after initialization are refused.
        let msg = refused(inst.set(&[100], VarType::Real, |_| 30.0));
        assert!(msg.contains("fixed"), "{msg}");
    }

    #[test]
    fn a_tunable_parameter_takes_effect_at_the_next_step() {
        let run = |change: bool| {
            let (mut inst, _) = running_cs();
            let h = 0.01;
            let mut out = Vec::new();
            for k in 0..60 {
                if change && k == 30 {
                    inst.set(&[116], VarType::Real, |_| 0.5).unwrap();
                }
                inst.set(&[20], VarType::Real, |_| if k >= 5 { 0.02 } else { 0.0 })
                    .unwrap();
                inst.do_step(k as f64 * h, h).unwrap();
                out.push(get1(&inst, 3));
            }
            out
        };
        let (a, b) = (run(false), run(true));
        assert_eq!(a[..30], b[..30]);
        assert_ne!(a[30], b[30]);
    }

    #[test]
    fn reset_gives_bit_identical_reruns() {
        let (mut inst, _) = running_cs();
        let run = |inst: &mut Instance| {
            inst.set(&[102], VarType::Real, |_| 42_000.0).unwrap();
            inst.enter_initialization_mode().unwrap();
            inst.exit_initialization_mode().unwrap();
            (0..200)
                .map(|k| {
                    let t = k as f64 * 0.001;
                    inst.set(&[20], VarType::Real, |_| 0.01 * (40.0 * t).sin())
                        .unwrap();
                    inst.do_step(t, 0.001).unwrap();
                    get1(inst, 1).to_bits()
                })
                .collect::<Vec<_>>()
        };
        inst.reset().unwrap();
        let first = run(&mut inst);
        inst.reset().unwrap();
        assert_eq!(get1(&inst, 102), 50_000.0);
        assert_eq!(inst.mode(), Mode::Instantiated);
        let second = run(&mut inst);
        assert_eq!(first, second);
    }

    #[test]
    fn snapshots_continue_the_trajectory_exactly() {
        let (mut inst, _) = running_cs();
        let step = |inst: &mut Instance, k: usize| {
            let t = k as f64 * 0.002;
            inst.set(&[20], VarType::Real, |_| 0.02 * (25.0 * t).sin())
                .unwrap();
            inst.do_step(t, 0.002).unwrap();
            get1(inst, 1)
        };
        (0..100).for_each(|k| {
            step(&mut inst, k);
        });
        let snap = inst.snapshot();
        let reference: Vec<f64> = (100..200).map(|k| step(&mut inst, k)).collect();
        // In this instance, and in a fresh one from the serialized bytes.
        inst.restore(&snap).unwrap();
        let again: Vec<f64> = (100..200).map(|k| step(&mut inst, k)).collect();
        assert_eq!(reference, again);
        let (mut fresh, _) = instance(Version::Fmi3, Interface::CoSimulation);
        fresh
            .restore(&Snapshot::deserialize(&snap.serialize()).unwrap())
            .unwrap();
        assert_eq!(fresh.mode(), Mode::StepMode);
        let restored: Vec<f64> = (100..200).map(|k| step(&mut fresh, k)).collect();
        assert_eq!(reference, restored);
        // A Co-Simulation state does not fit a Model Exchange instance.
        let (mut me, _) = instance(Version::Fmi3, Interface::ModelExchange);
        assert!(refused(me.restore(&snap)).contains("Step Mode"));
    }

    #[test]
    fn model_exchange_states_derivatives_and_divergence() {
        let (mut inst, _) = instance(Version::Fmi3, Interface::ModelExchange);
        inst.enter_initialization_mode().unwrap();
        inst.exit_initialization_mode().unwrap();
        assert_eq!(inst.mode(), Mode::EventMode);
        inst.enter_continuous_time_mode().unwrap();
        let x = [0.01, 0.2, -0.003, 0.1, 7.0, 0.001];
        inst.set_continuous_states(&x).unwrap();
        let mut back = [0.0; 6];
        inst.continuous_states(&mut back).unwrap();
        assert_eq!(back, x);
        let mut der = [0.0; 6];
        inst.derivatives(&mut der).unwrap();
        assert_eq!(der, inst.model().unwrap().derivatives());
        let mut by_vr = [0.0; 6];
        inst.get(&[30, 31, 32, 33, 34, 35], VarType::Real, |i, v| {
            by_vr[i] = v
        })
        .unwrap();
        assert_eq!(by_vr, der);
        // Without lag and with a rigid mount those states are unused: their derivatives are 0.
        assert_eq!((der[4], der[5]), (0.0, 0.0));
        assert!(refused(inst.derivatives(&mut [0.0; 5])).contains('6'));
        inst.event_indicators(&[]).unwrap();
        assert!(
            refused(inst.set_continuous_states(&[f64::NAN, 0.0, 0.0, 0.0, 0.0, 0.0]))
                .contains("finite")
        );
        assert_eq!(inst.completed_integrator_step(), Ok(Status::Ok));
        inst.set_continuous_states(&[2.0, 0.0, 0.0, 0.0, 0.0, 0.0])
            .unwrap();
        match inst.completed_integrator_step() {
            Err(Failure::Failed(m)) => assert!(m.contains("diverged"), "{m}"),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn the_cubic_warning_is_logged_once_in_both_interfaces() {
        let setup = |inst: &mut Instance| {
            inst.set(&[114], VarType::Integer, |_| 1.0).unwrap();
            inst.enter_initialization_mode().unwrap();
            inst.exit_initialization_mode().unwrap();
        };
        let (mut cs, cs_log) = instance(Version::Fmi2, Interface::CoSimulation);
        setup(&mut cs);
        let statuses: Vec<Status> = (0..100)
            .map(|k| {
                cs.set(&[20], VarType::Real, |_| 0.08).unwrap();
                cs.do_step(k as f64 * 0.001, 0.001).unwrap()
            })
            .collect();
        assert_eq!(
            statuses.iter().filter(|s| **s == Status::Warning).count(),
            1
        );
        assert!(last_message(&cs_log).contains("cubic"));

        let (mut me, me_log) = instance(Version::Fmi3, Interface::ModelExchange);
        setup(&mut me);
        me.enter_continuous_time_mode().unwrap();
        me.set_continuous_states(&[0.05, 0.0, 0.0, 0.0, 0.0, 0.0])
            .unwrap();
        assert_eq!(me.completed_integrator_step(), Ok(Status::Warning));
        assert_eq!(me.completed_integrator_step(), Ok(Status::Ok));
        assert_eq!(me_log.borrow().len(), 1);
        assert!(me.model().unwrap().cubic_range_warned());
    }

    #[test]
    fn the_guard_checks_mode_and_interface_and_catches_panics() {
        let (inst, messages) = instance(Version::Fmi2, Interface::CoSimulation);
        let ptr = Box::into_raw(Box::new(inst));
        let c = ptr.cast::<std::ffi::c_void>();
        const STEP: Call =
            Call::new("fmi2DoStep", Version::Fmi2, Modes::of(&[Mode::StepMode])).cs();
        const ME: Call = Call::new("fmi2SetTime", Version::Fmi2, Modes::ANY).me();
        const ANY: Call = Call::new("fmi2Reset", Version::Fmi2, Modes::ANY);
        const ANY3: Call = Call::new("fmi3Reset", Version::Fmi3, Modes::ANY);
        unsafe {
            assert_eq!(guard(c, &STEP, |_| Ok(Status::Ok)), Status::Error);
            let msg = last_message(&messages);
            assert!(
                msg.contains("fmi2DoStep") && msg.contains("Instantiated"),
                "{msg}"
            );
            assert_eq!(guard(c, &ME, |_| Ok(Status::Ok)), Status::Error);
            assert!(last_message(&messages).contains("Model Exchange"));
            // An FMI 3 function given an FMI 2 instance, and NULL: refused without logging.
            let n = messages.borrow().len();
            assert_eq!(guard(c, &ANY3, |_| Ok(Status::Ok)), Status::Error);
            assert_eq!(
                guard(std::ptr::null_mut(), &ANY, |_| Ok(Status::Ok)),
                Status::Error
            );
            assert_eq!(messages.borrow().len(), n);
            // A panic becomes Error and the Error mode; Reset recovers.
            assert_eq!(guard(c, &ANY, |_| panic!("boom")), Status::Error);
            assert!(last_message(&messages).contains("boom"));
            assert_eq!((*ptr).mode(), Mode::Error);
            assert_eq!(guard(c, &ANY, Instance::reset), Status::Ok);
            assert_eq!((*ptr).mode(), Mode::Instantiated);
            drop(Box::from_raw(ptr));
        }
    }
}
