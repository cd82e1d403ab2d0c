//! Fuzzing the FMI 2.0 and 3.0 C APIs with property tests: random sequences of FMI calls, legal
//! and illegal orders, through the real exported `extern "C"` functions (called through the
//! rlib, as `tests/fmi_abi.rs` does), both interfaces, random value references (the table's,
//! unknown ones, wrong types) and values (huge, tiny, subnormal, NaN, infinities, negative, every
//! declared min/max and the next number beyond it, scaled start values). After every call:
//!
//! - no panic reached the guard (the logger never sees "panic"), no call took 1 s or more;
//! - an Error status came with an Error message through the logger;
//! - every value returned with an OK or Warning status is finite (GetReal/GetFloat64, continuous
//!   states, derivatives, nominals, directional and adjoint derivatives, last successful time);
//! - the instance's mode is the one the standard's state machine gives: the test keeps its own
//!   copy of the allowed-state tables of FMI 2.0 (sections 3.2.3 and 4.2.4) and of the FMI 3.0
//!   state machines (Model Exchange and Co-Simulation), written here independently of `src/fmi`. A call the standard does not allow in the
//!   current state must return Error and leave the mode alone; in particular after an Error that
//!   failed the instance it accepts only getters, the FMU state functions and Reset. Where the
//!   standard's tables leave room (FMI 3 getters in Instantiated, ...) any status is accepted.
//!   Which Errors fail the instance is the standard's too ([`fails_instance`]), decided from the
//!   call and the arguments the test generated, never from the FMU's messages;
//! - a DoStep the standard's text makes illegal ([`StepRule`]: a step of 0 or less or not a
//!   number, one past the stop time the test set up, FMI 3's first step from another point than
//!   the start time, more substeps than the FMU declares one call may take) returns Error. What is legal is decided from what the importer knows: the
//!   communication time the test's own calls advanced (the start time, each accepted step, a time
//!   set, a state restored), the stop time it set and `solver.step` as its getter reads; never
//!   from the instance's own time or substep;
//! - a refused set changes nothing: after a setter (values, continuous states, time) returns
//!   Error, every variable of the table, and the continuous states and derivatives where the
//!   mode allows reading them, read back bit for bit as before the call.
//!
//! A coverage test runs the same generator and checks that it reaches every mode, successful
//! steps and integrator steps, refused calls and failed instances, so the properties are not
//! vacuous.
//!
//! `cargo test` runs 256 cases per property (proptest's default). A campaign:
//!
//! ```text
//! PROPTEST_CASES=10000 cargo test --release --test fuzz_fmi
//! ```
#![cfg(all(target_os = "linux", target_arch = "x86_64"))]

use std::collections::BTreeSet;
use std::ffi::{c_void, CString};
use std::ptr;
use std::time::{Duration, Instant};

use fmi_sys::fmi2 as f2;
use proptest::prelude::*;
use proptest::sample::select;
use proptest::strategy::ValueTree;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use qcar::fmi::fmi2::*;
use qcar::fmi::fmi3::*;
use qcar::fmi::instance::MAX_SUBSTEPS_PER_STEP;
use qcar::fmi::{Instance, Mode};
use qcar::variables::{start_value, VarType, INSTANTIATION_TOKEN, VARIABLES};
use qcar_fmi_plumbing::harness::{fmi3_logger, Message, Recorder};

fn config() -> Config {
    // PROPTEST_CASES (default 256) sets the number of cases; no regression files in the tree:
    // a failure prints the minimal call sequence.
    Config {
        failure_persistence: None,
        ..Config::default()
    }
}

/// The longest an FMI call may take.
const MAX_CALL: Duration = Duration::from_secs(1);
/// FMI 2 and FMI 3 use the same codes for OK, Warning, Discard and Error.
const OK: u32 = 0;
const WARNING: u32 = 1;
const ERROR: u32 = 3;

// ---------------------------------------------------------------------------------------------
// The calls
// ---------------------------------------------------------------------------------------------

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Version {
    Fmi2,
    Fmi3,
}

/// One FMI call (or, for `SerializeRoundTrip`, the serialize / deserialize / set / free chain).
#[derive(Debug, Clone)]
enum Op {
    /// FMI 2 `SetupExperiment` (FMI 3 has none: skipped).
    Setup {
        start: f64,
        stop: Option<f64>,
    },
    EnterInit {
        start: f64,
        stop: Option<f64>,
    },
    ExitInit,
    Terminate,
    Reset,
    SetReal(Vec<(u32, f64)>),
    GetReal(Vec<u32>),
    SetInt(u32, i32),
    GetInt(u32),
    SetBool(u32, bool),
    GetBool(u32),
    /// `t: None` is the instance's current time (the usual next communication point).
    DoStep {
        t: Option<f64>,
        h: f64,
    },
    EnterEvent,
    EnterContinuousTime,
    /// FMI 3 `EnterStepMode` (FMI 2: skipped).
    EnterStep,
    /// FMI 2 `NewDiscreteStates`, FMI 3 `UpdateDiscreteStates`.
    DiscreteStates,
    CompletedIntegratorStep,
    SetTime(Option<f64>),
    /// The states and how many the call claims (5 is right).
    SetStates([f64; 6], usize),
    GetStates(usize),
    GetDerivatives(usize),
    GetNominals(usize),
    Derivative {
        unknowns: Vec<u32>,
        knowns: Vec<u32>,
        seed: Vec<f64>,
        /// FMI 3 `GetAdjointDerivative` (FMI 2: the directional one).
        adjoint: bool,
    },
    GetFmuState,
    SetFmuState,
    FreeFmuState,
    SerializeRoundTrip,
    /// FMI 2 Co-Simulation `GetRealStatus(fmi2LastSuccessfulTime)` (FMI 3: skipped).
    GetRealStatus,
    /// FMI 3 `GetFloat64` with `nValues != nValueReferences` (FMI 2: skipped): always an error.
    LengthMismatch(Vec<u32>),
}

/// What the state machine tables are indexed by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Setup,
    EnterInit,
    ExitInit,
    Terminate,
    Reset,
    Get,
    Set,
    DoStep,
    EnterEvent,
    EnterContinuousTime,
    EnterStep,
    DiscreteStates,
    CompletedIntegratorStep,
    SetTime,
    SetStates,
    GetStatesOrDerivatives,
    GetNominals,
    Derivative,
    FmuState,
    SetFmuState,
    GetRealStatus,
}

/// Whether the standard allows `kind` in `mode` (`true` also where its tables leave room).
fn allowed(v: Version, me: bool, kind: Kind, mode: Mode) -> bool {
    use Mode::*;
    let cs = !me;
    let any = true;
    match v {
        // FMI 2.0: Model Exchange table of section 3.2.3, Co-Simulation table of section 4.2.4.
        Version::Fmi2 => match kind {
            Kind::Setup | Kind::EnterInit => mode == Instantiated,
            Kind::ExitInit => mode == InitializationMode,
            Kind::Terminate if me => matches!(mode, EventMode | ContinuousTimeMode),
            Kind::Terminate => mode == StepMode,
            Kind::Reset | Kind::FmuState | Kind::SetFmuState => any,
            Kind::Get | Kind::Derivative => mode != Instantiated,
            Kind::Set if me => matches!(
                mode,
                Instantiated | InitializationMode | EventMode | ContinuousTimeMode
            ),
            Kind::Set => matches!(mode, Instantiated | InitializationMode | StepMode),
            Kind::DoStep => cs && mode == StepMode,
            Kind::EnterEvent | Kind::SetTime => {
                me && matches!(mode, EventMode | ContinuousTimeMode)
            }
            Kind::EnterContinuousTime | Kind::DiscreteStates => me && mode == EventMode,
            Kind::CompletedIntegratorStep | Kind::SetStates => me && mode == ContinuousTimeMode,
            Kind::GetStatesOrDerivatives => me && mode != Instantiated,
            Kind::GetNominals => me,
            Kind::GetRealStatus => cs && matches!(mode, StepMode | Terminated | Error),
            Kind::EnterStep => unreachable!("no FMI 2 call"),
        },
        // FMI 3.0: its Model Exchange and Co-Simulation state machines (no Configuration, Clock or
        // Intermediate Update modes: this FMU has no structural parameters, clocks or
        // intermediate updates).
        Version::Fmi3 => match kind {
            Kind::EnterInit => mode == Instantiated,
            Kind::ExitInit => mode == InitializationMode,
            Kind::Terminate => matches!(mode, EventMode | ContinuousTimeMode | StepMode),
            Kind::Reset | Kind::FmuState | Kind::SetFmuState => any,
            // Getting in Instantiated is left open here.
            Kind::Get => any,
            Kind::Set => !matches!(mode, Terminated | Error),
            Kind::DoStep => cs && mode == StepMode,
            // From Step Mode only with eventModeUsed (refused otherwise); Event Mode left open.
            Kind::EnterEvent => {
                !matches!(mode, Instantiated | InitializationMode | Terminated | Error)
            }
            Kind::EnterContinuousTime => me && mode == EventMode,
            Kind::EnterStep => cs && mode == EventMode,
            Kind::DiscreteStates => mode == EventMode,
            Kind::CompletedIntegratorStep | Kind::SetStates => me && mode == ContinuousTimeMode,
            Kind::SetTime => me && matches!(mode, EventMode | ContinuousTimeMode),
            Kind::GetStatesOrDerivatives => me && mode != Instantiated,
            Kind::GetNominals => me,
            Kind::Derivative => mode != Instantiated,
            Kind::Setup | Kind::GetRealStatus => unreachable!("no FMI 3 call"),
        },
    }
}

/// Whether an Error of `op`, called where the state machine allows it, fails the instance.
///
/// The standards: FMI 2.0 section 2.1.3 and FMI 3.0 section 2.2.3 (Status Returned by Functions):
/// after `fmi2Error` / `fmi3Error` "the simulation cannot be continued" with the instance; it can
/// continue only from an FMU state saved before (SetFMUState) or after Reset, and FreeInstance is
/// allowed (the error state of FMI 2.0's tables, sections 3.2.3 and 4.2.4, also allows the getters
/// and the FMU state functions). FMI 3.0 adds: "When detecting illegal arguments or a function
/// call not allowed in the current state according to the respective state machine, the FMU must
/// return fmi3Error". Refusing illegal arguments while keeping the mode is more lenient than
/// "cannot be continued", and it is what this FMU does with every setter, getter and FMU state
/// function (each checks all its arguments before it applies anything) and with the arguments
/// below; an Error of any other call fails the instance.
fn fails_instance(op: &Op, step: &StepContext) -> bool {
    match op {
        Op::Setup { start, stop } => legal_experiment(*start, *stop),
        // FMI 2's EnterInitializationMode has no arguments (its experiment is SetupExperiment's).
        Op::EnterInit { start, stop } => !step.v3 || legal_experiment(*start, *stop),
        // A step whose substeps may exceed the FMU's declared per-call limit (the stiffness
        // decides) is refused as an illegal argument, like one that surely does.
        Op::DoStep { t, h } => step.rule(t.unwrap_or(step.time), *h) == StepRule::Legal,
        // Co-Simulation without eventModeUsed has no Event Mode to enter, and Event Mode is
        // entered from Continuous-Time or Step Mode (from Event Mode itself the table above only
        // leaves room): refused.
        Op::EnterEvent => {
            (step.me || step.event_mode_used)
                && matches!(step.mode, Mode::ContinuousTimeMode | Mode::StepMode)
        }
        Op::ExitInit
        | Op::Terminate
        | Op::Reset
        | Op::EnterContinuousTime
        | Op::EnterStep
        | Op::DiscreteStates
        | Op::CompletedIntegratorStep => true,
        Op::SetReal(_)
        | Op::GetReal(_)
        | Op::SetInt(..)
        | Op::GetInt(_)
        | Op::SetBool(..)
        | Op::GetBool(_)
        | Op::SetTime(_)
        | Op::SetStates(..)
        | Op::GetStates(_)
        | Op::GetDerivatives(_)
        | Op::GetNominals(_)
        | Op::Derivative { .. }
        | Op::GetFmuState
        | Op::SetFmuState
        | Op::FreeFmuState
        | Op::SerializeRoundTrip
        | Op::GetRealStatus
        | Op::LengthMismatch(_) => false,
    }
}

/// A finite start time and a stop time (if any) not before it.
fn legal_experiment(start: f64, stop: Option<f64>) -> bool {
    start.is_finite() && stop.is_none_or(|stop| stop >= start)
}

/// The declared minimum of `solver.step` (its `min` in modelDescription.xml).
fn least_solver_step() -> f64 {
    VARIABLES
        .iter()
        .find(|v| v.name == "solver.step")
        .and_then(|v| v.min)
        .expect("solver.step declares a minimum")
}

/// What the standard and the FMU's declared limit make of a DoStep's arguments.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum StepRule {
    /// Within every rule: an Error fails the instance.
    Legal,
    /// Against the standard's text: FMI 3.0 4.2.1, "`communicationStepSize` must be > 0.0", a
    /// communication point and an end that are numbers, and FMI 2.0 4.2.2 / FMI 3.0 2.3.4 on
    /// `stopTime`: "if the environment tries to compute past stopTime the FMU has to return
    /// fmi2Error" (FMI 3.0: "can", and this FMU does). Or more substeps than the FMU declares one
    /// call may take at the declared minimum `solver.step`. The FMU must return Error.
    Illegal,
    /// Within the standard, but whether its substeps stay within the per-call limit depends on
    /// the parameters' stiffness (substeps between the declared minimum `solver.step` and the
    /// one set): OK, or Error as a refused argument.
    Room,
}

/// What decides whether a call's arguments are legal, besides the arguments: what the importer
/// knows (the communication time it advanced, the stop time and `solver.step` it set).
struct StepContext {
    v3: bool,
    /// The mode the standard's state machine says the instance is in.
    mode: Mode,
    me: bool,
    event_mode_used: bool,
    /// The communication time by the calls the test made (the start time, each accepted step's
    /// end, a time set, a state restored): the default communication point.
    time: f64,
    /// The stop time the test set up, if any.
    stop: Option<f64>,
    /// The start time the test set up (FMI 3's first DoStep must start there).
    start: f64,
    /// `solver.step` as the importer reads it (fmi2GetReal / fmi3GetFloat64), if it can.
    solver_step: Option<f64>,
}

impl StepContext {
    /// A finite point, a finite positive step ending at a finite time not beyond the stop time
    /// (the standard), within the per-call limit the FMU declares: `MAX_SUBSTEPS_PER_STEP` RK4
    /// substeps, each at least the declared minimum of `solver.step` and at most the one set.
    fn rule(&self, t: f64, h: f64) -> StepRule {
        let within_stop = self
            .stop
            .is_none_or(|stop| t + h <= stop + 1e-9 * stop.abs().max(1.0));
        let standard =
            t.is_finite() && h > 0.0 && h.is_finite() && (t + h).is_finite() && within_stop;
        // FMI 3.0 4.2.1: "At the first call of fmi3DoStep, currentCommunicationPoint must be
        // equal to the argument startTime" (the first from the start time: nothing stepped from
        // it, or a state restored there; equal up to 1e-9 relative).
        let first = self.v3 && self.time == self.start;
        let from_start = (t - self.start).abs() <= 1e-9 * self.start.abs().max(1.0);
        if !standard || (first && !from_start) {
            return StepRule::Illegal;
        }
        let limit = MAX_SUBSTEPS_PER_STEP as f64 + 1e-6;
        // A substep is never shorter than the least solver.step nor longer than the one set.
        if h / least_solver_step() <= limit {
            return StepRule::Legal;
        }
        match self.solver_step {
            Some(s) if h / s > limit => StepRule::Illegal,
            _ => StepRule::Room,
        }
    }
}

/// Everything an importer can read back: each variable by value reference (`None` where its
/// getter refuses), and the continuous states and derivatives where the mode allows them.
#[derive(Debug, PartialEq)]
struct Readback {
    values: Vec<(u32, Option<u64>)>,
    states: Option<Vec<u64>>,
    derivatives: Option<Vec<u64>>,
}

// ---------------------------------------------------------------------------------------------
// The harness: one instance, its messages, the reference mode and one saved FMU state
// ---------------------------------------------------------------------------------------------

/// What a run reached (for the coverage test).
#[derive(Debug, Default)]
struct Coverage {
    modes: BTreeSet<String>,
    ok_steps: usize,
    ok_integrator_steps: usize,
    ok_outputs_after_step: usize,
    refused: usize,
    failed: usize,
    forbidden: usize,
    refused_sets: usize,
}

struct Harness {
    version: Version,
    me: bool,
    event_mode_used: bool,
    c: *mut c_void,
    messages: Recorder,
    /// The mode the standard's state machine says the instance is in.
    mode: Mode,
    saved: *mut c_void,
    saved_mode: Mode,
    /// The stop time of the last accepted SetupExperiment / EnterInitializationMode.
    stop: Option<f64>,
    /// The communication time as the test's own calls set it (never read from the instance).
    clock: f64,
    /// The clock when the saved FMU state was taken.
    saved_clock: f64,
    /// The start time the test's calls set (SetupExperiment / EnterInitializationMode), and
    /// the one when the saved state was taken.
    start: f64,
    saved_start: f64,
    /// Whether an Error of the call being made fails the instance ([`fails_instance`]).
    fails_on_error: bool,
    /// Whether an Error of the call being made may either fail the instance or refuse the call
    /// (a DoStep in the standard's room, [`StepRule::Room`]: refused for its substeps, or
    /// diverged); then the instance's mode says which.
    either_on_error: bool,
    coverage: Coverage,
    /// Every call so far, for failure messages.
    trace: Vec<String>,
}

impl Harness {
    fn new(version: Version, me: bool, event_mode_used: bool, logging: bool) -> Self {
        let messages = Recorder::default();
        let env = messages.environment();
        let token = CString::new(INSTANTIATION_TOKEN).unwrap();
        let c = unsafe {
            match version {
                Version::Fmi2 => {
                    let callbacks = messages.fmi2_callbacks();
                    let kind = if me {
                        f2::fmi2Type_fmi2ModelExchange
                    } else {
                        f2::fmi2Type_fmi2CoSimulation
                    };
                    fmi2Instantiate(
                        c"fuzz".as_ptr(),
                        kind,
                        token.as_ptr(),
                        ptr::null(),
                        &callbacks,
                        0,
                        i32::from(logging),
                    )
                }
                Version::Fmi3 if me => fmi3InstantiateModelExchange(
                    c"fuzz".as_ptr(),
                    token.as_ptr(),
                    ptr::null(),
                    false,
                    logging,
                    env,
                    fmi3_logger(),
                ),
                Version::Fmi3 => fmi3InstantiateCoSimulation(
                    c"fuzz".as_ptr(),
                    token.as_ptr(),
                    ptr::null(),
                    false,
                    logging,
                    event_mode_used,
                    false,
                    ptr::null(),
                    0,
                    env,
                    fmi3_logger(),
                    None,
                ),
            }
        };
        assert!(!c.is_null(), "instantiation failed");
        Self {
            version,
            me,
            event_mode_used: event_mode_used && !me && version == Version::Fmi3,
            c,
            messages,
            mode: Mode::Instantiated,
            saved: ptr::null_mut(),
            saved_mode: Mode::Instantiated,
            clock: 0.0,
            saved_clock: 0.0,
            start: 0.0,
            saved_start: 0.0,
            stop: None,
            fails_on_error: false,
            either_on_error: false,
            coverage: Coverage::default(),
            trace: Vec::new(),
        }
    }

    fn instance(&self) -> &Instance {
        // SAFETY: `c` is a live instance of this library until `drop`.
        unsafe { &*(self.c as *const Instance) }
    }

    fn context(&self) -> String {
        let messages = self.messages.lock().unwrap();
        let tail: Vec<_> = messages.iter().rev().take(4).collect();
        format!(
            "{:?} {}, calls: {:?}, last messages: {tail:?}",
            self.version,
            if self.me { "ME" } else { "CS" },
            self.trace
        )
    }

    /// Makes one call and checks the properties that hold for every call; returns its status.
    fn call(
        &mut self,
        name: &str,
        kind: Kind,
        f: impl FnOnce(*mut c_void) -> u32,
    ) -> Result<u32, TestCaseError> {
        self.trace.push(name.to_string());
        let before = self.messages.count();
        let start = Instant::now();
        let status = f(self.c);
        let took = start.elapsed();
        let new: Vec<Message> = self.messages.since(before);
        prop_assert!(took < MAX_CALL, "{name} took {took:?}; {}", self.context());
        prop_assert!(
            new.iter()
                .all(|(_, _, m)| !m.contains("panic") && !m.starts_with("BAD FORMAT")),
            "{name}: {new:?}; {}",
            self.context()
        );
        prop_assert!(
            status <= ERROR,
            "{name} returned {status}; {}",
            self.context()
        );
        if status == ERROR {
            prop_assert!(
                new.iter()
                    .any(|(s, _, m)| *s == ERROR && !m.trim().is_empty()),
                "{name} returned Error without an error message; {}",
                self.context()
            );
        }
        let legal = allowed(self.version, self.me, kind, self.mode);
        if !legal {
            self.coverage.forbidden += 1;
            prop_assert_eq!(
                status,
                ERROR,
                "{} is not allowed in {:?}; {}",
                name,
                self.mode,
                self.context()
            );
        }
        let failed = status == ERROR
            && legal
            && (self.fails_on_error
                || (self.either_on_error && self.instance().mode() == Mode::Error));
        let next = if status == OK || status == WARNING {
            match kind {
                Kind::EnterInit => Mode::InitializationMode,
                Kind::ExitInit if self.me || self.event_mode_used => Mode::EventMode,
                Kind::ExitInit => Mode::StepMode,
                Kind::Terminate => Mode::Terminated,
                Kind::Reset => Mode::Instantiated,
                Kind::EnterEvent => Mode::EventMode,
                Kind::EnterContinuousTime => Mode::ContinuousTimeMode,
                Kind::EnterStep => Mode::StepMode,
                Kind::SetFmuState => self.saved_mode,
                _ => self.mode,
            }
        } else if failed {
            self.coverage.failed += 1;
            Mode::Error
        } else {
            self.coverage.refused += 1;
            self.mode
        };
        prop_assert_eq!(
            self.instance().mode(),
            next,
            "after {} ({}) from {:?}; {}",
            name,
            status,
            self.mode,
            self.context()
        );
        self.mode = next;
        self.coverage.modes.insert(format!("{next:?}"));
        Ok(status)
    }

    fn finite(&self, name: &str, status: u32, values: &[f64]) -> Result<(), TestCaseError> {
        if status == OK || status == WARNING {
            prop_assert!(
                values.iter().all(|x| x.is_finite()),
                "{name} returned {values:?} with status {status}; {}",
                self.context()
            );
        }
        Ok(())
    }

    fn step_context(&self) -> StepContext {
        StepContext {
            v3: self.version == Version::Fmi3,
            mode: self.mode,
            me: self.me,
            event_mode_used: self.event_mode_used,
            time: self.clock,
            stop: self.stop,
            start: self.start,
            solver_step: self.solver_step(),
        }
    }

    /// `solver.step` read through the getter, as an importer reads it (not a call of the
    /// sequence: a getter changes nothing); `None` where the getter refuses.
    fn solver_step(&self) -> Option<f64> {
        // Only where a DoStep may be legal (and a getter is allowed in both versions).
        if self.mode != Mode::StepMode {
            return None;
        }
        let vr = VARIABLES.iter().find(|v| v.name == "solver.step")?.vr;
        let mut x = f64::NAN;
        let status = unsafe {
            if self.version == Version::Fmi3 {
                fmi3GetFloat64(self.c, &vr, 1, &mut x, 1)
            } else {
                fmi2GetReal(self.c, &vr, 1, &mut x)
            }
        };
        (status == OK && x.is_finite() && x > 0.0).then_some(x)
    }

    fn run(&mut self, op: &Op) -> Result<(), TestCaseError> {
        let context = self.step_context();
        self.fails_on_error = fails_instance(op, &context);
        self.either_on_error = matches!(op, Op::DoStep { t, h }
            if context.rule(t.unwrap_or(context.time), *h) == StepRule::Room);
        let setter = matches!(
            op,
            Op::SetReal(_) | Op::SetInt(..) | Op::SetBool(..) | Op::SetStates(..) | Op::SetTime(_)
        );
        let before = setter.then(|| self.read_back());
        let (mode, errors) = (self.mode, self.coverage.refused);
        self.apply(op)?;
        if let Some(before) = before {
            // A refused set: the status was Error and the mode stayed.
            if self.coverage.refused > errors && self.mode == mode {
                self.coverage.refused_sets += 1;
                let after = self.read_back();
                prop_assert_eq!(
                    &after,
                    &before,
                    "a refused set changed what reads back; {}",
                    self.context()
                );
            }
        }
        Ok(())
    }

    /// Reads every variable one by one with its type's getter, then the continuous states and
    /// derivatives, straight through the exports (not a call of the sequence: getters change
    /// nothing, and a refused one is recorded as `None`).
    fn read_back(&self) -> Readback {
        let v3 = self.version == Version::Fmi3;
        let c = self.c;
        let get = |vr: u32, ty: VarType| -> Option<u64> {
            let (status, bits) = unsafe {
                match (ty, v3) {
                    (VarType::Real, _) => {
                        let mut x = f64::NAN;
                        let s = if v3 {
                            fmi3GetFloat64(c, &vr, 1, &mut x, 1)
                        } else {
                            fmi2GetReal(c, &vr, 1, &mut x)
                        };
                        (s, x.to_bits())
                    }
                    (VarType::Integer, true) => {
                        let mut x = 0;
                        (fmi3GetInt32(c, &vr, 1, &mut x, 1), x as u64)
                    }
                    (VarType::Integer, false) => {
                        let mut x = 0;
                        (fmi2GetInteger(c, &vr, 1, &mut x), x as u64)
                    }
                    (VarType::Boolean, true) => {
                        let mut x = false;
                        (fmi3GetBoolean(c, &vr, 1, &mut x, 1), u64::from(x))
                    }
                    (VarType::Boolean, false) => {
                        let mut x = 0;
                        (fmi2GetBoolean(c, &vr, 1, &mut x), x as u64)
                    }
                }
            };
            (status == OK || status == WARNING).then_some(bits)
        };
        let values = VARIABLES.iter().map(|v| (v.vr, get(v.vr, v.ty))).collect();
        let readable = allowed(
            self.version,
            self.me,
            Kind::GetStatesOrDerivatives,
            self.mode,
        );
        let vector = |derivatives: bool| -> Option<Vec<u64>> {
            let mut x = [f64::NAN; 6];
            let status = unsafe {
                match (derivatives, v3) {
                    (false, true) => fmi3GetContinuousStates(c, x.as_mut_ptr(), 6),
                    (false, false) => fmi2GetContinuousStates(c, x.as_mut_ptr(), 6),
                    (true, true) => fmi3GetContinuousStateDerivatives(c, x.as_mut_ptr(), 6),
                    (true, false) => fmi2GetDerivatives(c, x.as_mut_ptr(), 6),
                }
            };
            (status == OK).then(|| x.iter().map(|v| v.to_bits()).collect())
        };
        Readback {
            values,
            states: readable.then(|| vector(false)).flatten(),
            derivatives: readable.then(|| vector(true)).flatten(),
        }
    }

    fn apply(&mut self, op: &Op) -> Result<(), TestCaseError> {
        let v3 = self.version == Version::Fmi3;
        match op {
            Op::Setup { start, stop } => {
                if !v3 {
                    let (defined, stop_time) = (i32::from(stop.is_some()), stop.unwrap_or(0.0));
                    let status = self.call("SetupExperiment", Kind::Setup, |c| unsafe {
                        fmi2SetupExperiment(c, 0, 0.0, *start, defined, stop_time)
                    })?;
                    if status == OK {
                        self.stop = *stop;
                        self.clock = *start;
                        self.start = *start;
                    }
                }
            }
            Op::EnterInit { start, stop } => {
                let (defined, stop_time) = (stop.is_some(), stop.unwrap_or(0.0));
                let status = self.call("EnterInitializationMode", Kind::EnterInit, |c| unsafe {
                    if v3 {
                        fmi3EnterInitializationMode(c, false, 0.0, *start, defined, stop_time)
                    } else {
                        fmi2EnterInitializationMode(c)
                    }
                })?;
                // FMI 2 takes the stop time from SetupExperiment.
                if v3 && status == OK {
                    self.stop = *stop;
                    self.clock = *start;
                    self.start = *start;
                }
            }
            Op::ExitInit => {
                self.call("ExitInitializationMode", Kind::ExitInit, |c| unsafe {
                    if v3 {
                        fmi3ExitInitializationMode(c)
                    } else {
                        fmi2ExitInitializationMode(c)
                    }
                })?;
            }
            Op::Terminate => {
                self.call("Terminate", Kind::Terminate, |c| unsafe {
                    if v3 {
                        fmi3Terminate(c)
                    } else {
                        fmi2Terminate(c)
                    }
                })?;
            }
            Op::Reset => {
                let status = self.call("Reset", Kind::Reset, |c| unsafe {
                    if v3 {
                        fmi3Reset(c)
                    } else {
                        fmi2Reset(c)
                    }
                })?;
                if status == OK {
                    self.stop = None;
                    self.clock = 0.0;
                    self.start = 0.0;
                }
            }
            Op::SetReal(pairs) => {
                let vrs: Vec<u32> = pairs.iter().map(|p| p.0).collect();
                let xs: Vec<f64> = pairs.iter().map(|p| p.1).collect();
                let n = vrs.len();
                self.call(&format!("SetReal {pairs:?}"), Kind::Set, |c| unsafe {
                    if v3 {
                        fmi3SetFloat64(c, vrs.as_ptr(), n, xs.as_ptr(), n)
                    } else {
                        fmi2SetReal(c, vrs.as_ptr(), n, xs.as_ptr())
                    }
                })?;
            }
            Op::GetReal(vrs) => {
                let n = vrs.len();
                let mut xs = vec![f64::NAN; n];
                let status = self.call(&format!("GetReal {vrs:?}"), Kind::Get, |c| unsafe {
                    if v3 {
                        fmi3GetFloat64(c, vrs.as_ptr(), n, xs.as_mut_ptr(), n)
                    } else {
                        fmi2GetReal(c, vrs.as_ptr(), n, xs.as_mut_ptr())
                    }
                })?;
                self.finite("GetReal", status, &xs)?;
                let outputs = vrs.iter().any(|vr| (1..=12).contains(vr));
                if status == OK && outputs && self.mode == Mode::StepMode {
                    self.coverage.ok_outputs_after_step += 1;
                }
            }
            Op::SetInt(vr, x) => {
                self.call(&format!("SetInteger {vr} {x}"), Kind::Set, |c| unsafe {
                    if v3 {
                        fmi3SetInt32(c, vr, 1, x, 1)
                    } else {
                        fmi2SetInteger(c, vr, 1, x)
                    }
                })?;
            }
            Op::GetInt(vr) => {
                let mut x = 0;
                self.call(&format!("GetInteger {vr}"), Kind::Get, |c| unsafe {
                    if v3 {
                        fmi3GetInt32(c, vr, 1, &mut x, 1)
                    } else {
                        fmi2GetInteger(c, vr, 1, &mut x)
                    }
                })?;
            }
            Op::SetBool(vr, b) => {
                self.call(&format!("SetBoolean {vr} {b}"), Kind::Set, |c| unsafe {
                    if v3 {
                        fmi3SetBoolean(c, vr, 1, b, 1)
                    } else {
                        fmi2SetBoolean(c, vr, 1, &i32::from(*b))
                    }
                })?;
            }
            Op::GetBool(vr) => {
                self.call(&format!("GetBoolean {vr}"), Kind::Get, |c| unsafe {
                    if v3 {
                        let mut b = false;
                        fmi3GetBoolean(c, vr, 1, &mut b, 1)
                    } else {
                        let mut b = 0;
                        fmi2GetBoolean(c, vr, 1, &mut b)
                    }
                })?;
            }
            Op::DoStep { t, h } => {
                let t = t.unwrap_or(self.clock);
                let rule = self.step_context().rule(t, *h);
                let mut last = f64::NAN;
                let status = self.call(
                    &format!("DoStep t = {t} h = {h}"),
                    Kind::DoStep,
                    |c| unsafe {
                        if v3 {
                            let (mut a, mut b, mut e) = (true, true, true);
                            fmi3DoStep(c, t, *h, true, &mut a, &mut b, &mut e, &mut last)
                        } else {
                            fmi2DoStep(c, t, *h, 1)
                        }
                    },
                )?;
                if v3 {
                    self.finite("DoStep lastSuccessfulTime", status, &[last])?;
                }
                if rule == StepRule::Illegal {
                    prop_assert_eq!(
                        status,
                        ERROR,
                        "DoStep t = {} h = {} is illegal (stop time {:?}); {}",
                        t,
                        h,
                        self.stop,
                        self.context()
                    );
                }
                if status == OK || status == WARNING {
                    self.coverage.ok_steps += 1;
                    self.clock = t + h;
                }
            }
            Op::EnterEvent => {
                self.call("EnterEventMode", Kind::EnterEvent, |c| unsafe {
                    if v3 {
                        fmi3EnterEventMode(c)
                    } else {
                        fmi2EnterEventMode(c)
                    }
                })?;
            }
            Op::EnterContinuousTime => {
                self.call(
                    "EnterContinuousTimeMode",
                    Kind::EnterContinuousTime,
                    |c| unsafe {
                        if v3 {
                            fmi3EnterContinuousTimeMode(c)
                        } else {
                            fmi2EnterContinuousTimeMode(c)
                        }
                    },
                )?;
            }
            Op::EnterStep => {
                if v3 {
                    self.call("EnterStepMode", Kind::EnterStep, |c| unsafe {
                        fmi3EnterStepMode(c)
                    })?;
                }
            }
            Op::DiscreteStates => {
                self.call("DiscreteStates", Kind::DiscreteStates, |c| unsafe {
                    if v3 {
                        let mut flags = [true; 5];
                        let mut next = 0.0;
                        let [a, b, d, e, g] = &mut flags;
                        fmi3UpdateDiscreteStates(c, a, b, d, e, g, &mut next)
                    } else {
                        let mut info = f2::fmi2EventInfo::default();
                        fmi2NewDiscreteStates(c, &mut info)
                    }
                })?;
            }
            Op::CompletedIntegratorStep => {
                let status = self.call(
                    "CompletedIntegratorStep",
                    Kind::CompletedIntegratorStep,
                    |c| unsafe {
                        if v3 {
                            let (mut a, mut b) = (true, true);
                            fmi3CompletedIntegratorStep(c, true, &mut a, &mut b)
                        } else {
                            let (mut a, mut b) = (1, 1);
                            fmi2CompletedIntegratorStep(c, 1, &mut a, &mut b)
                        }
                    },
                )?;
                if status == OK || status == WARNING {
                    self.coverage.ok_integrator_steps += 1;
                }
            }
            Op::SetTime(t) => {
                let t = t.unwrap_or(self.clock + 1e-3);
                let status = self.call(&format!("SetTime {t}"), Kind::SetTime, |c| unsafe {
                    if v3 {
                        fmi3SetTime(c, t)
                    } else {
                        fmi2SetTime(c, t)
                    }
                })?;
                if status == OK {
                    self.clock = t;
                }
            }
            Op::SetStates(x, n) => {
                let mut buffer = vec![0.0; (*n).max(6)];
                buffer[..6].copy_from_slice(x);
                self.call(
                    &format!("SetContinuousStates {x:?} n = {n}"),
                    Kind::SetStates,
                    |c| unsafe {
                        if v3 {
                            fmi3SetContinuousStates(c, buffer.as_ptr(), *n)
                        } else {
                            fmi2SetContinuousStates(c, buffer.as_ptr(), *n)
                        }
                    },
                )?;
            }
            Op::GetStates(n) | Op::GetDerivatives(n) | Op::GetNominals(n) => {
                let mut out = vec![f64::NAN; *n];
                let (name, kind) = match op {
                    Op::GetStates(_) => ("GetContinuousStates", Kind::GetStatesOrDerivatives),
                    Op::GetDerivatives(_) => ("GetDerivatives", Kind::GetStatesOrDerivatives),
                    _ => ("GetNominals", Kind::GetNominals),
                };
                let status = self.call(&format!("{name} n = {n}"), kind, |c| unsafe {
                    let p = out.as_mut_ptr();
                    match (op, v3) {
                        (Op::GetStates(_), true) => fmi3GetContinuousStates(c, p, *n),
                        (Op::GetStates(_), false) => fmi2GetContinuousStates(c, p, *n),
                        (Op::GetDerivatives(_), true) => {
                            fmi3GetContinuousStateDerivatives(c, p, *n)
                        }
                        (Op::GetDerivatives(_), false) => fmi2GetDerivatives(c, p, *n),
                        (_, true) => fmi3GetNominalsOfContinuousStates(c, p, *n),
                        (_, false) => fmi2GetNominalsOfContinuousStates(c, p, *n),
                    }
                })?;
                self.finite(name, status, &out)?;
            }
            Op::Derivative {
                unknowns,
                knowns,
                seed,
                adjoint,
            } => {
                let adjoint = *adjoint && v3;
                let (n_seed, n_out) = if adjoint {
                    (unknowns.len(), knowns.len())
                } else {
                    (knowns.len(), unknowns.len())
                };
                let seed: Vec<f64> = (0..n_seed)
                    .map(|i| seed.get(i).copied().unwrap_or(1.0))
                    .collect();
                let mut out = vec![f64::NAN; n_out];
                let name = format!(
                    "{} unknowns {unknowns:?} knowns {knowns:?} seed {seed:?}",
                    if adjoint {
                        "GetAdjointDerivative"
                    } else {
                        "GetDirectionalDerivative"
                    }
                );
                let status = self.call(&name, Kind::Derivative, |c| unsafe {
                    let (u, nu, k, nk) = (
                        unknowns.as_ptr(),
                        unknowns.len(),
                        knowns.as_ptr(),
                        knowns.len(),
                    );
                    if adjoint {
                        fmi3GetAdjointDerivative(
                            c,
                            u,
                            nu,
                            k,
                            nk,
                            seed.as_ptr(),
                            n_seed,
                            out.as_mut_ptr(),
                            n_out,
                        )
                    } else if v3 {
                        fmi3GetDirectionalDerivative(
                            c,
                            u,
                            nu,
                            k,
                            nk,
                            seed.as_ptr(),
                            n_seed,
                            out.as_mut_ptr(),
                            n_out,
                        )
                    } else {
                        fmi2GetDirectionalDerivative(
                            c,
                            u,
                            nu,
                            k,
                            nk,
                            seed.as_ptr(),
                            out.as_mut_ptr(),
                        )
                    }
                })?;
                self.finite("derivative", status, &out)?;
            }
            Op::GetFmuState => {
                let mode = self.mode;
                let mut slot = self.saved;
                let status = self.call("GetFMUState", Kind::FmuState, |c| unsafe {
                    if v3 {
                        fmi3GetFMUState(c, &mut slot)
                    } else {
                        fmi2GetFMUstate(c, &mut slot)
                    }
                })?;
                if status == OK {
                    prop_assert!(!slot.is_null());
                    self.saved = slot;
                    self.saved_mode = mode;
                    self.saved_clock = self.clock;
                    self.saved_start = self.start;
                }
            }
            Op::SetFmuState => {
                let slot = self.saved;
                let status = self.call("SetFMUState", Kind::SetFmuState, |c| unsafe {
                    if v3 {
                        fmi3SetFMUState(c, slot)
                    } else {
                        fmi2SetFMUstate(c, slot)
                    }
                })?;
                if status == OK {
                    self.clock = self.saved_clock;
                    self.start = self.saved_start;
                }
            }
            Op::FreeFmuState => {
                let mut slot = self.saved;
                let status = self.call("FreeFMUState", Kind::FmuState, |c| unsafe {
                    if v3 {
                        fmi3FreeFMUState(c, &mut slot)
                    } else {
                        fmi2FreeFMUstate(c, &mut slot)
                    }
                })?;
                if status == OK {
                    prop_assert!(slot.is_null());
                    self.saved = slot;
                }
            }
            Op::SerializeRoundTrip => self.serialize_round_trip()?,
            Op::GetRealStatus => {
                if !v3 {
                    let mut t = f64::NAN;
                    let status = self.call("GetRealStatus", Kind::GetRealStatus, |c| unsafe {
                        fmi2GetRealStatus(c, f2::fmi2StatusKind_fmi2LastSuccessfulTime, &mut t)
                    })?;
                    self.finite("GetRealStatus", status, &[t])?;
                }
            }
            Op::LengthMismatch(vrs) => {
                if v3 {
                    let n = vrs.len();
                    let mut xs = vec![f64::NAN; n + 1];
                    let status = self.call(
                        &format!("GetFloat64 nValues = {} for {vrs:?}", n + 1),
                        Kind::Get,
                        |c| unsafe { fmi3GetFloat64(c, vrs.as_ptr(), n, xs.as_mut_ptr(), n + 1) },
                    )?;
                    prop_assert_eq!(status, ERROR, "{}", self.context());
                }
            }
        }
        Ok(())
    }

    /// Serializes the saved FMU state, deserializes it into a new one, sets and frees that.
    fn serialize_round_trip(&mut self) -> Result<(), TestCaseError> {
        if self.saved.is_null() {
            return Ok(());
        }
        let v3 = self.version == Version::Fmi3;
        let saved = self.saved;
        let mut size = 0usize;
        let status = self.call("SerializedFMUStateSize", Kind::FmuState, |c| unsafe {
            if v3 {
                fmi3SerializedFMUStateSize(c, saved, &mut size)
            } else {
                fmi2SerializedFMUstateSize(c, saved, &mut size)
            }
        })?;
        if status != OK {
            return Ok(());
        }
        let mut bytes = vec![0u8; size];
        let status = self.call("SerializeFMUState", Kind::FmuState, |c| unsafe {
            if v3 {
                fmi3SerializeFMUState(c, saved, bytes.as_mut_ptr(), size)
            } else {
                fmi2SerializeFMUstate(c, saved, bytes.as_mut_ptr().cast(), size)
            }
        })?;
        prop_assert_eq!(status, OK, "{}", self.context());
        let mut fresh: *mut c_void = ptr::null_mut();
        let status = self.call("DeserializeFMUState", Kind::FmuState, |c| unsafe {
            if v3 {
                fmi3DeserializeFMUState(c, bytes.as_ptr(), size, &mut fresh)
            } else {
                fmi2DeSerializeFMUstate(c, bytes.as_ptr().cast(), size, &mut fresh)
            }
        })?;
        if status != OK {
            return Ok(());
        }
        let status = self.call(
            "SetFMUState (deserialized)",
            Kind::SetFmuState,
            |c| unsafe {
                if v3 {
                    fmi3SetFMUState(c, fresh)
                } else {
                    fmi2SetFMUstate(c, fresh)
                }
            },
        )?;
        if status == OK {
            self.clock = self.saved_clock;
            self.start = self.saved_start;
        }
        let status = self.call("FreeFMUState (deserialized)", Kind::FmuState, |c| unsafe {
            if v3 {
                fmi3FreeFMUState(c, &mut fresh)
            } else {
                fmi2FreeFMUstate(c, &mut fresh)
            }
        })?;
        prop_assert_eq!(status, OK, "{}", self.context());
        Ok(())
    }
}

impl Drop for Harness {
    fn drop(&mut self) {
        unsafe {
            match self.version {
                Version::Fmi2 => {
                    fmi2FreeFMUstate(self.c, &mut self.saved);
                    fmi2FreeInstance(self.c);
                }
                Version::Fmi3 => {
                    fmi3FreeFMUState(self.c, &mut self.saved);
                    fmi3FreeInstance(self.c);
                }
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The generator
// ---------------------------------------------------------------------------------------------

/// Numbers that break arithmetic.
const SPECIAL: &[f64] = &[
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    2.0,
    1e-3,
    1e-9,
    1e160,
    -1e160,
    1e300,
    -1e300,
    f64::MAX,
    f64::MIN,
    f64::MIN_POSITIVE,
    5e-324,
    -5e-324,
    f64::EPSILON,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
];

/// Every declared min and max of the table, and the numbers just beyond and inside them.
fn bounds() -> Vec<f64> {
    VARIABLES
        .iter()
        .flat_map(|v| v.min.into_iter().chain(v.max))
        .flat_map(|b| [b, b.next_up(), b.next_down()])
        .collect()
}

fn value() -> impl Strategy<Value = f64> {
    let starts: Vec<f64> = VARIABLES.iter().filter_map(start_value).collect();
    prop_oneof![
        3 => select(SPECIAL),
        3 => select(bounds()),
        3 => (select(starts), -3.0..3.0f64).prop_map(|(s, k)| s * k),
        3 => (-1.0..1.0f64, -6i32..7).prop_map(|(x, e)| x * 10f64.powi(e)),
        1 => any::<f64>(),
    ]
}

/// Mostly the table's value references, some unknown ones.
fn vr() -> impl Strategy<Value = u32> {
    let vrs: Vec<u32> = VARIABLES.iter().map(|v| v.vr).collect();
    prop_oneof![
        10 => select(vrs),
        1 => select(vec![15u32, 19, 23, 29, 36, 99, 138, 9999, u32::MAX]),
    ]
}

/// Communication step sizes: typical, long, zero, negative, non-finite and hang-provoking ones.
fn step() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => select(vec![1e-3, 1e-4, 2e-3, 0.01, 0.05]),
        2 => select(vec![0.1, 0.5, 1.0]),
        2 => select(vec![0.0, -1e-3, 1e10, 1e300, f64::MAX, 5e-324, f64::NAN, f64::INFINITY, 1000.0, 1000.001]),
        1 => value(),
    ]
}

fn time() -> impl Strategy<Value = Option<f64>> {
    prop_oneof![4 => Just(None), 1 => value().prop_map(Some)]
}

fn states() -> impl Strategy<Value = [f64; 6]> {
    let small = prop_oneof![2 => -0.05..0.05f64, 1 => value()];
    proptest::array::uniform6(small)
}

fn count() -> impl Strategy<Value = usize> {
    prop_oneof![8 => Just(6usize), 1 => select(vec![0usize, 5, 7])]
}

fn op() -> impl Strategy<Value = Op> {
    let unknown = prop_oneof![4 => select(vec![1u32, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 30, 31, 32, 33, 34, 35]), 1 => vr()];
    let known = prop_oneof![4 => select(vec![3u32, 4, 5, 6, 13, 14, 20, 21, 22]), 1 => vr()];
    prop_oneof![
        2 => (value(), proptest::option::of(value())).prop_map(|(start, stop)| Op::Setup { start, stop }),
        3 => (prop_oneof![3 => Just(0.0), 1 => value()], proptest::option::weighted(0.2, value()))
            .prop_map(|(start, stop)| Op::EnterInit { start, stop }),
        3 => Just(Op::ExitInit),
        1 => Just(Op::Terminate),
        1 => Just(Op::Reset),
        8 => proptest::collection::vec((vr(), value()), 0..4).prop_map(Op::SetReal),
        6 => proptest::collection::vec(vr(), 0..6).prop_map(Op::GetReal),
        1 => (vr(), select(vec![0, 1, 2, -1, i32::MAX, i32::MIN])).prop_map(|(v, x)| Op::SetInt(v, x)),
        1 => vr().prop_map(Op::GetInt),
        1 => (vr(), any::<bool>()).prop_map(|(v, b)| Op::SetBool(v, b)),
        1 => vr().prop_map(Op::GetBool),
        8 => (time(), step()).prop_map(|(t, h)| Op::DoStep { t, h }),
        2 => Just(Op::EnterEvent),
        3 => Just(Op::EnterContinuousTime),
        2 => Just(Op::EnterStep),
        1 => Just(Op::DiscreteStates),
        6 => Just(Op::CompletedIntegratorStep),
        2 => time().prop_map(Op::SetTime),
        5 => (states(), count()).prop_map(|(x, n)| Op::SetStates(x, n)),
        2 => count().prop_map(Op::GetStates),
        3 => count().prop_map(Op::GetDerivatives),
        1 => count().prop_map(Op::GetNominals),
        3 => (
            proptest::collection::vec(unknown, 0..4),
            proptest::collection::vec(known, 0..4),
            proptest::collection::vec(value(), 0..4),
            any::<bool>(),
        )
            .prop_map(|(unknowns, knowns, seed, adjoint)| Op::Derivative { unknowns, knowns, seed, adjoint }),
        2 => Just(Op::GetFmuState),
        2 => Just(Op::SetFmuState),
        1 => Just(Op::FreeFmuState),
        1 => Just(Op::SerializeRoundTrip),
        1 => Just(Op::GetRealStatus),
        1 => proptest::collection::vec(vr(), 0..3).prop_map(Op::LengthMismatch),
    ]
}

/// One instance's life: interface, `eventModeUsed` (FMI 3 Co-Simulation), logging, and the calls
/// (half of the cases start with a legal initialization; in a third of them the calls the
/// standard forbids in the reference mode are skipped, so the deep states are reached often).
#[derive(Debug, Clone)]
struct Case {
    me: bool,
    event_mode_used: bool,
    logging: bool,
    legal_only: bool,
    ops: Vec<Op>,
}

/// The state machine row of an operation in `version` (`None`: no such call there).
fn kind(version: Version, op: &Op) -> Option<Kind> {
    let v3 = version == Version::Fmi3;
    Some(match op {
        Op::Setup { .. } if v3 => return None,
        Op::Setup { .. } => Kind::Setup,
        Op::EnterInit { .. } => Kind::EnterInit,
        Op::ExitInit => Kind::ExitInit,
        Op::Terminate => Kind::Terminate,
        Op::Reset => Kind::Reset,
        Op::SetReal(_) | Op::SetInt(..) | Op::SetBool(..) => Kind::Set,
        Op::GetReal(_) | Op::GetInt(_) | Op::GetBool(_) => Kind::Get,
        Op::LengthMismatch(_) if v3 => Kind::Get,
        Op::LengthMismatch(_) => return None,
        Op::DoStep { .. } => Kind::DoStep,
        Op::EnterEvent => Kind::EnterEvent,
        Op::EnterContinuousTime => Kind::EnterContinuousTime,
        Op::EnterStep if v3 => Kind::EnterStep,
        Op::EnterStep => return None,
        Op::DiscreteStates => Kind::DiscreteStates,
        Op::CompletedIntegratorStep => Kind::CompletedIntegratorStep,
        Op::SetTime(_) => Kind::SetTime,
        Op::SetStates(..) => Kind::SetStates,
        Op::GetStates(_) | Op::GetDerivatives(_) => Kind::GetStatesOrDerivatives,
        Op::GetNominals(_) => Kind::GetNominals,
        Op::Derivative { .. } => Kind::Derivative,
        Op::GetFmuState | Op::FreeFmuState | Op::SerializeRoundTrip => Kind::FmuState,
        Op::SetFmuState => Kind::SetFmuState,
        Op::GetRealStatus if v3 => return None,
        Op::GetRealStatus => Kind::GetRealStatus,
    })
}

fn case() -> impl Strategy<Value = Case> {
    (
        any::<bool>(),
        proptest::bool::weighted(0.2),
        proptest::bool::weighted(0.2),
        any::<bool>(),
        proptest::bool::weighted(1.0 / 3.0),
        proptest::collection::vec(op(), 1..60),
    )
        .prop_map(
            |(me, event_mode_used, logging, preamble, legal_only, mut ops)| {
                if preamble {
                    let mut start = vec![
                        Op::EnterInit {
                            start: 0.0,
                            stop: None,
                        },
                        Op::ExitInit,
                    ];
                    if me {
                        start.push(Op::EnterContinuousTime);
                    }
                    start.append(&mut ops);
                    ops = start;
                }
                Case {
                    me,
                    event_mode_used,
                    logging,
                    legal_only,
                    ops,
                }
            },
        )
}

fn run(version: Version, case: &Case) -> Result<Coverage, TestCaseError> {
    let mut h = Harness::new(version, case.me, case.event_mode_used, case.logging);
    h.coverage.modes.insert(format!("{:?}", Mode::Instantiated));
    for op in &case.ops {
        let Some(kind) = kind(version, op) else {
            continue;
        };
        if case.legal_only && !allowed(version, case.me, kind, h.mode) {
            continue;
        }
        h.run(op)?;
    }
    Ok(std::mem::take(&mut h.coverage))
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn fuzz_fmi2_call_sequences(case in case()) {
        run(Version::Fmi2, &case)?;
    }

    #[test]
    fn fuzz_fmi3_call_sequences(case in case()) {
        run(Version::Fmi3, &case)?;
    }
}

/// The generator reaches what the properties are about: every mode, successful steps (CS) and
/// integrator steps (ME), outputs read after steps, refusals, failed instances and calls the
/// standard forbids, in both versions.
#[test]
fn the_fuzzer_reaches_every_mode_and_every_outcome() {
    for version in [Version::Fmi2, Version::Fmi3] {
        let mut runner = TestRunner::deterministic();
        let mut total = Coverage::default();
        for _ in 0..300 {
            let case = case().new_tree(&mut runner).unwrap().current();
            let c = run(version, &case).unwrap_or_else(|e| panic!("{e}"));
            total.modes.extend(c.modes);
            total.ok_steps += c.ok_steps;
            total.ok_integrator_steps += c.ok_integrator_steps;
            total.ok_outputs_after_step += c.ok_outputs_after_step;
            total.refused += c.refused;
            total.failed += c.failed;
            total.forbidden += c.forbidden;
            total.refused_sets += c.refused_sets;
        }
        let modes: Vec<String> = Mode::ALL.iter().map(|m| format!("{m:?}")).collect();
        for m in &modes {
            assert!(
                total.modes.contains(m),
                "{version:?} never reached {m}: {total:?}"
            );
        }
        eprintln!("{version:?}, 300 cases: {total:?}");
        assert!(
            total.ok_steps > 80
                && total.ok_integrator_steps > 50
                && total.ok_outputs_after_step > 25
                && total.refused > 1000
                && total.failed > 10
                && total.forbidden > 1000
                && total.refused_sets > 200,
            "{version:?}: {total:?}"
        );
    }
}
