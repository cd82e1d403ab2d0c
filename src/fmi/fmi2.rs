//! The FMI 2.0 C API (Co-Simulation and Model Exchange): thin `extern "C"` adapters of
//! [`Instance`]. Every function the standard defines is exported; those the FMU does not support
//! return `fmi2Error` (or `fmi2Discard` where the standard says so) with a log message.
//!
//! Capabilities (as the modelDescription declares): variable communication step size, no input
//! interpolation, output derivative order 0, no asynchronous steps, FMU state get/set and
//! serialization, directional derivatives, Rust's allocator (`canNotUseMemoryManagementFunctions`),
//! many instances per process, no event indicators, 4 continuous states.

#![allow(non_snake_case)]
// The exported functions dereference the importer's pointers: their safety contract is the FMI
// standard's.
#![allow(clippy::missing_safety_doc)]

use std::ffi::{c_char, c_void};
use std::ptr;

use fmi_sys::fmi2::*;

use super::shared::{
    deserialize_fmu_state, free_fmu_state, get_boolean, get_fmu_state, get_integer, get_real,
    no_variables_of, serialize_fmu_state, set_boolean, set_integer, set_real, snapshot,
};
use super::state::SERIALIZED_SIZE;
use super::{
    check_token, free_instance, guard, put, refuse, set_debug_logging, shield, slice, slice_mut,
    text, Failure, Instance, Interface, Log,
};
use super::{Status, Version};
use crate::variables::INSTANTIATION_TOKEN;

/// The allowed-state table: one row per function.
mod table {
    use crate::fmi::instance::Mode::{self, *};
    use crate::fmi::{Call, Modes, Version::Fmi2};

    const fn call(name: &'static str, modes: &[Mode]) -> Call {
        Call::new(name, Fmi2, Modes::of(modes))
    }

    const GETTERS: &[Mode] = &[
        InitializationMode,
        EventMode,
        ContinuousTimeMode,
        StepMode,
        Terminated,
        Error,
    ];
    const SETTERS: &[Mode] = &[
        Instantiated,
        InitializationMode,
        EventMode,
        ContinuousTimeMode,
        StepMode,
    ];

    pub const SET_DEBUG_LOGGING: Call = Call::new("fmi2SetDebugLogging", Fmi2, Modes::ANY);
    pub const SETUP_EXPERIMENT: Call = call("fmi2SetupExperiment", &[Instantiated]);
    pub const ENTER_INITIALIZATION_MODE: Call =
        call("fmi2EnterInitializationMode", &[Instantiated]);
    pub const EXIT_INITIALIZATION_MODE: Call =
        call("fmi2ExitInitializationMode", &[InitializationMode]);
    pub const TERMINATE: Call = call("fmi2Terminate", &[EventMode, ContinuousTimeMode, StepMode]);
    pub const RESET: Call = Call::new("fmi2Reset", Fmi2, Modes::ANY);
    pub const GET_REAL: Call = call("fmi2GetReal", GETTERS);
    pub const GET_INTEGER: Call = call("fmi2GetInteger", GETTERS);
    pub const GET_BOOLEAN: Call = call("fmi2GetBoolean", GETTERS);
    pub const GET_STRING: Call = call("fmi2GetString", GETTERS);
    pub const SET_REAL: Call = call("fmi2SetReal", SETTERS);
    pub const SET_INTEGER: Call = call("fmi2SetInteger", SETTERS);
    pub const SET_BOOLEAN: Call = call("fmi2SetBoolean", SETTERS);
    pub const SET_STRING: Call = call("fmi2SetString", SETTERS);
    pub const GET_FMU_STATE: Call = Call::new("fmi2GetFMUstate", Fmi2, Modes::ANY);
    pub const SET_FMU_STATE: Call = Call::new("fmi2SetFMUstate", Fmi2, Modes::ANY);
    pub const FREE_FMU_STATE: Call = Call::new("fmi2FreeFMUstate", Fmi2, Modes::ANY);
    pub const SERIALIZED_FMU_STATE_SIZE: Call =
        Call::new("fmi2SerializedFMUstateSize", Fmi2, Modes::ANY);
    pub const SERIALIZE_FMU_STATE: Call = Call::new("fmi2SerializeFMUstate", Fmi2, Modes::ANY);
    pub const DESERIALIZE_FMU_STATE: Call = Call::new("fmi2DeSerializeFMUstate", Fmi2, Modes::ANY);
    pub const GET_DIRECTIONAL_DERIVATIVE: Call = call("fmi2GetDirectionalDerivative", GETTERS);
    // Model Exchange
    pub const ENTER_EVENT_MODE: Call =
        call("fmi2EnterEventMode", &[EventMode, ContinuousTimeMode]).me();
    pub const NEW_DISCRETE_STATES: Call = call("fmi2NewDiscreteStates", &[EventMode]).me();
    pub const ENTER_CONTINUOUS_TIME_MODE: Call =
        call("fmi2EnterContinuousTimeMode", &[EventMode]).me();
    pub const COMPLETED_INTEGRATOR_STEP: Call =
        call("fmi2CompletedIntegratorStep", &[ContinuousTimeMode]).me();
    pub const SET_TIME: Call = call("fmi2SetTime", &[EventMode, ContinuousTimeMode]).me();
    pub const SET_CONTINUOUS_STATES: Call =
        call("fmi2SetContinuousStates", &[ContinuousTimeMode]).me();
    const MODEL_GETTERS: &[Mode] = &[
        InitializationMode,
        EventMode,
        ContinuousTimeMode,
        Terminated,
        Error,
    ];
    pub const GET_DERIVATIVES: Call = call("fmi2GetDerivatives", MODEL_GETTERS).me();
    pub const GET_EVENT_INDICATORS: Call = call("fmi2GetEventIndicators", MODEL_GETTERS).me();
    pub const GET_CONTINUOUS_STATES: Call = call("fmi2GetContinuousStates", MODEL_GETTERS).me();
    pub const GET_NOMINALS_OF_CONTINUOUS_STATES: Call = call(
        "fmi2GetNominalsOfContinuousStates",
        &[
            Instantiated,
            InitializationMode,
            EventMode,
            ContinuousTimeMode,
            Terminated,
            Error,
        ],
    )
    .me();
    // Co-Simulation
    pub const SET_REAL_INPUT_DERIVATIVES: Call = call(
        "fmi2SetRealInputDerivatives",
        &[Instantiated, InitializationMode, StepMode],
    )
    .cs();
    pub const GET_REAL_OUTPUT_DERIVATIVES: Call = call(
        "fmi2GetRealOutputDerivatives",
        &[StepMode, Terminated, Error],
    )
    .cs();
    pub const DO_STEP: Call = call("fmi2DoStep", &[StepMode]).cs();
    pub const CANCEL_STEP: Call = call("fmi2CancelStep", &[StepMode]).cs();
    const STATUS: &[Mode] = &[StepMode, Terminated, Error];
    pub const GET_STATUS: Call = call("fmi2GetStatus", STATUS).cs();
    pub const GET_REAL_STATUS: Call = call("fmi2GetRealStatus", STATUS).cs();
    pub const GET_INTEGER_STATUS: Call = call("fmi2GetIntegerStatus", STATUS).cs();
    pub const GET_BOOLEAN_STATUS: Call = call("fmi2GetBooleanStatus", STATUS).cs();
    pub const GET_STRING_STATUS: Call = call("fmi2GetStringStatus", STATUS).cs();
}

// ---------------------------------------------------------------------------------------------
// Inquire platform and version, logging, instantiation
// ---------------------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    fmi2TypesPlatform.as_ptr().cast()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetVersion() -> *const c_char {
    fmi2Version.as_ptr().cast()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    guard(c, &table::SET_DEBUG_LOGGING, |inst| {
        set_debug_logging(&mut inst.base.log, loggingOn != 0, nCategories, categories)
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    _fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    shield(ptr::null_mut(), || {
        let name = text(instanceName).unwrap_or_default();
        // A NULL callback struct or logger: no logging. allocateMemory/freeMemory are not used
        // (canNotUseMemoryManagementFunctions = true), stepFinished neither (no async steps).
        let (logger, environment) = functions.as_ref().map_or((None, ptr::null_mut()), |f| {
            (f.logger, f.componentEnvironment)
        });
        let log = Log::fmi2(logger, environment, &name, loggingOn != 0);
        let interface = if fmuType == fmi2Type_fmi2ModelExchange {
            Interface::ModelExchange
        } else if fmuType == fmi2Type_fmi2CoSimulation {
            Interface::CoSimulation
        } else {
            log.error(&format!("fmi2Instantiate: unknown fmuType {fmuType}"));
            return ptr::null_mut();
        };
        if let Err(message) = check_token(text(fmuGUID).as_deref(), INSTANTIATION_TOKEN, "fmuGUID")
        {
            log.error(&format!("fmi2Instantiate: {message}"));
            return ptr::null_mut();
        }
        let inst = Instance::new(Version::Fmi2, interface, log);
        inst.base.log.event(&format!(
            "fmi2Instantiate: '{name}' for {}",
            interface.name()
        ));
        Box::into_raw(Box::new(inst)).cast::<c_void>()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    free_instance::<Instance>(c, Version::Fmi2)
}

// ---------------------------------------------------------------------------------------------
// Initialization, termination, reset
// ---------------------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    _toleranceDefined: fmi2Boolean,
    _tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    guard(c, &table::SETUP_EXPERIMENT, |inst| {
        inst.setup_experiment(startTime, (stopTimeDefined != 0).then_some(stopTime))
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    guard(
        c,
        &table::ENTER_INITIALIZATION_MODE,
        Instance::enter_initialization_mode,
    )
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    guard(
        c,
        &table::EXIT_INITIALIZATION_MODE,
        Instance::exit_initialization_mode,
    )
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    guard(c, &table::TERMINATE, Instance::terminate).fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    guard(c, &table::RESET, Instance::reset).fmi2()
}

// ---------------------------------------------------------------------------------------------
// Getting and setting variables
// ---------------------------------------------------------------------------------------------

/// Typed getters and setters, one per row: `$body` (from `shared`) gets the value references
/// and the values array (`$slice`: `slice` for a setter's input, `slice_mut` for a getter's
/// output) as slices, inside `guard`.
macro_rules! accessors {
    ($($name:ident, $call:ident, $values:ty, $slice:ident, $body:expr;)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            nvr: usize,
            value: $values,
        ) -> fmi2Status {
            guard(c, &table::$call, |inst| {
                let (vrs, values) = (slice(vr, nvr, "vr")?, $slice(value, nvr, "value")?);
                $body(inst, vrs, values)
            })
            .fmi2()
        }
    )*};
}

accessors! {
    fmi2GetReal, GET_REAL, *mut fmi2Real, slice_mut, get_real;
    fmi2GetInteger, GET_INTEGER, *mut fmi2Integer, slice_mut, get_integer;
    fmi2GetBoolean, GET_BOOLEAN, *mut fmi2Boolean, slice_mut, get_boolean;
    fmi2GetString, GET_STRING, *mut fmi2String, slice_mut, no_variables_of("String");
    fmi2SetReal, SET_REAL, *const fmi2Real, slice, set_real;
    fmi2SetInteger, SET_INTEGER, *const fmi2Integer, slice, set_integer;
    fmi2SetBoolean, SET_BOOLEAN, *const fmi2Boolean, slice, set_boolean;
    fmi2SetString, SET_STRING, *const fmi2String, slice, no_variables_of("String");
}

// ---------------------------------------------------------------------------------------------
// FMU state
// ---------------------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    guard(c, &table::GET_FMU_STATE, |inst| {
        get_fmu_state(inst, FMUstate)
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    guard(c, &table::SET_FMU_STATE, |inst| {
        inst.restore(snapshot(FMUstate)?)
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    guard(c, &table::FREE_FMU_STATE, |_| free_fmu_state(FMUstate)).fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    guard(c, &table::SERIALIZED_FMU_STATE_SIZE, |_| {
        snapshot(FMUstate)?;
        put(size, SERIALIZED_SIZE, "size")?;
        Ok(Status::Ok)
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    guard(c, &table::SERIALIZE_FMU_STATE, |_| {
        serialize_fmu_state(FMUstate, serializedState.cast(), size)
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    guard(c, &table::DESERIALIZE_FMU_STATE, |_| {
        deserialize_fmu_state(serializedState.cast(), size, FMUstate)
    })
    .fmi2()
}

// ---------------------------------------------------------------------------------------------
// Directional derivatives
// ---------------------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    vUnknown_ref: *const fmi2ValueReference,
    nUnknown: usize,
    vKnown_ref: *const fmi2ValueReference,
    nKnown: usize,
    dvKnown: *const fmi2Real,
    dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    guard(c, &table::GET_DIRECTIONAL_DERIVATIVE, |inst| {
        let unknowns = slice(vUnknown_ref, nUnknown, "vUnknown_ref")?;
        let knowns = slice(vKnown_ref, nKnown, "vKnown_ref")?;
        let seed = slice(dvKnown, nKnown, "dvKnown")?;
        let out = slice_mut(dvUnknown, nUnknown, "dvUnknown")?;
        inst.directional_derivative(unknowns, knowns, seed, out)
    })
    .fmi2()
}

// ---------------------------------------------------------------------------------------------
// Model Exchange
// ---------------------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterEventMode(c: fmi2Component) -> fmi2Status {
    guard(c, &table::ENTER_EVENT_MODE, Instance::enter_event_mode).fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2NewDiscreteStates(
    c: fmi2Component,
    fmi2eventInfo: *mut fmi2EventInfo,
) -> fmi2Status {
    guard(c, &table::NEW_DISCRETE_STATES, |_| {
        // No discrete states, no time events: the event iteration ends at once.
        put(fmi2eventInfo, fmi2EventInfo::default(), "eventInfo")?;
        Ok(Status::Ok)
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: fmi2Component) -> fmi2Status {
    guard(
        c,
        &table::ENTER_CONTINUOUS_TIME_MODE,
        Instance::enter_continuous_time_mode,
    )
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
    c: fmi2Component,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
    enterEventMode: *mut fmi2Boolean,
    terminateSimulation: *mut fmi2Boolean,
) -> fmi2Status {
    guard(c, &table::COMPLETED_INTEGRATOR_STEP, |inst| {
        put(enterEventMode, 0, "enterEventMode")?;
        put(terminateSimulation, 0, "terminateSimulation")?;
        inst.completed_integrator_step()
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetTime(c: fmi2Component, time: fmi2Real) -> fmi2Status {
    guard(c, &table::SET_TIME, |inst| inst.set_time(time)).fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetContinuousStates(
    c: fmi2Component,
    x: *const fmi2Real,
    nx: usize,
) -> fmi2Status {
    guard(c, &table::SET_CONTINUOUS_STATES, |inst| {
        inst.set_continuous_states(slice(x, nx, "x")?)
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDerivatives(
    c: fmi2Component,
    derivatives: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    guard(c, &table::GET_DERIVATIVES, |inst| {
        inst.derivatives(slice_mut(derivatives, nx, "derivatives")?)
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetEventIndicators(
    c: fmi2Component,
    eventIndicators: *mut fmi2Real,
    ni: usize,
) -> fmi2Status {
    guard(c, &table::GET_EVENT_INDICATORS, |inst| {
        inst.event_indicators(slice_mut(eventIndicators, ni, "eventIndicators")?)
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetContinuousStates(
    c: fmi2Component,
    x: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    guard(c, &table::GET_CONTINUOUS_STATES, |inst| {
        inst.continuous_states(slice_mut(x, nx, "x")?)
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(
    c: fmi2Component,
    x_nominal: *mut fmi2Real,
    nx: usize,
) -> fmi2Status {
    guard(c, &table::GET_NOMINALS_OF_CONTINUOUS_STATES, |inst| {
        inst.nominals(slice_mut(x_nominal, nx, "x_nominal")?)
    })
    .fmi2()
}

// ---------------------------------------------------------------------------------------------
// Co-Simulation
// ---------------------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *const fmi2Real,
) -> fmi2Status {
    guard(c, &table::SET_REAL_INPUT_DERIVATIVES, |_| {
        let (_, _, _) = (slice(vr, nvr, "vr")?, slice(order, nvr, "order")?, slice(value, nvr, "value")?);
        if nvr == 0 {
            return Ok(Status::Ok);
        }
        refuse("input derivatives are not supported (canInterpolateInputs = false): inputs are held over each step")
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *mut fmi2Real,
) -> fmi2Status {
    guard(c, &table::GET_REAL_OUTPUT_DERIVATIVES, |_| {
        let (_, _, _) = (
            slice(vr, nvr, "vr")?,
            slice(order, nvr, "order")?,
            slice_mut(value, nvr, "value")?,
        );
        if nvr == 0 {
            return Ok(Status::Ok);
        }
        refuse("output derivatives are not provided (MaxOutputDerivativeOrder = 0)")
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    guard(c, &table::DO_STEP, |inst| {
        inst.do_step(currentCommunicationPoint, communicationStepSize)
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    guard(c, &table::CANCEL_STEP, |_| {
        refuse("no step to cancel: fmi2DoStep always completes before it returns (canRunAsynchronuously = false)")
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    guard(c, &table::GET_STATUS, |_| {
        slice_mut(value, 1, "value")?;
        Err(Failure::Discard(format!(
            "status kind {s} is not available: fmi2DoStep never returns fmi2Pending (canRunAsynchronuously = false)"
        )))
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    guard(c, &table::GET_REAL_STATUS, |inst| {
        if s == fmi2StatusKind_fmi2LastSuccessfulTime {
            put(value, inst.time(), "value")?;
            return Ok(Status::Ok);
        }
        Err(Failure::Discard(format!(
            "status kind {s} has no Real value"
        )))
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    guard(c, &table::GET_INTEGER_STATUS, |_| {
        slice_mut(value, 1, "value")?;
        Err(Failure::Discard(format!(
            "status kind {s} has no Integer value"
        )))
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    guard(c, &table::GET_BOOLEAN_STATUS, |_| {
        if s == fmi2StatusKind_fmi2Terminated {
            // The FMU never asks to terminate the simulation.
            put(value, 0, "value")?;
            return Ok(Status::Ok);
        }
        Err(Failure::Discard(format!(
            "status kind {s} has no Boolean value"
        )))
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    guard(c, &table::GET_STRING_STATUS, |_| {
        slice_mut(value, 1, "value")?;
        Err(Failure::Discard(format!(
            "status kind {s} has no String value"
        )))
    })
    .fmi2()
}

// ---------------------------------------------------------------------------------------------
// Every export has exactly the official header's function type (checked at compile time).
// ---------------------------------------------------------------------------------------------

const _: fmi2GetTypesPlatformTYPE = Some(fmi2GetTypesPlatform);
const _: fmi2GetVersionTYPE = Some(fmi2GetVersion);
const _: fmi2SetDebugLoggingTYPE = Some(fmi2SetDebugLogging);
const _: fmi2InstantiateTYPE = Some(fmi2Instantiate);
const _: fmi2FreeInstanceTYPE = Some(fmi2FreeInstance);
const _: fmi2SetupExperimentTYPE = Some(fmi2SetupExperiment);
const _: fmi2EnterInitializationModeTYPE = Some(fmi2EnterInitializationMode);
const _: fmi2ExitInitializationModeTYPE = Some(fmi2ExitInitializationMode);
const _: fmi2TerminateTYPE = Some(fmi2Terminate);
const _: fmi2ResetTYPE = Some(fmi2Reset);
const _: fmi2GetRealTYPE = Some(fmi2GetReal);
const _: fmi2GetIntegerTYPE = Some(fmi2GetInteger);
const _: fmi2GetBooleanTYPE = Some(fmi2GetBoolean);
const _: fmi2GetStringTYPE = Some(fmi2GetString);
const _: fmi2SetRealTYPE = Some(fmi2SetReal);
const _: fmi2SetIntegerTYPE = Some(fmi2SetInteger);
const _: fmi2SetBooleanTYPE = Some(fmi2SetBoolean);
const _: fmi2SetStringTYPE = Some(fmi2SetString);
const _: fmi2GetFMUstateTYPE = Some(fmi2GetFMUstate);
const _: fmi2SetFMUstateTYPE = Some(fmi2SetFMUstate);
const _: fmi2FreeFMUstateTYPE = Some(fmi2FreeFMUstate);
const _: fmi2SerializedFMUstateSizeTYPE = Some(fmi2SerializedFMUstateSize);
const _: fmi2SerializeFMUstateTYPE = Some(fmi2SerializeFMUstate);
const _: fmi2DeSerializeFMUstateTYPE = Some(fmi2DeSerializeFMUstate);
const _: fmi2GetDirectionalDerivativeTYPE = Some(fmi2GetDirectionalDerivative);
const _: fmi2EnterEventModeTYPE = Some(fmi2EnterEventMode);
const _: fmi2NewDiscreteStatesTYPE = Some(fmi2NewDiscreteStates);
const _: fmi2EnterContinuousTimeModeTYPE = Some(fmi2EnterContinuousTimeMode);
const _: fmi2CompletedIntegratorStepTYPE = Some(fmi2CompletedIntegratorStep);
const _: fmi2SetTimeTYPE = Some(fmi2SetTime);
const _: fmi2SetContinuousStatesTYPE = Some(fmi2SetContinuousStates);
const _: fmi2GetDerivativesTYPE = Some(fmi2GetDerivatives);
const _: fmi2GetEventIndicatorsTYPE = Some(fmi2GetEventIndicators);
const _: fmi2GetContinuousStatesTYPE = Some(fmi2GetContinuousStates);
const _: fmi2GetNominalsOfContinuousStatesTYPE = Some(fmi2GetNominalsOfContinuousStates);
const _: fmi2SetRealInputDerivativesTYPE = Some(fmi2SetRealInputDerivatives);
const _: fmi2GetRealOutputDerivativesTYPE = Some(fmi2GetRealOutputDerivatives);
const _: fmi2DoStepTYPE = Some(fmi2DoStep);
const _: fmi2CancelStepTYPE = Some(fmi2CancelStep);
const _: fmi2GetStatusTYPE = Some(fmi2GetStatus);
const _: fmi2GetRealStatusTYPE = Some(fmi2GetRealStatus);
const _: fmi2GetIntegerStatusTYPE = Some(fmi2GetIntegerStatus);
const _: fmi2GetBooleanStatusTYPE = Some(fmi2GetBooleanStatus);
const _: fmi2GetStringStatusTYPE = Some(fmi2GetStringStatus);
