//! The FMI 2.0 Co-Simulation C API: thin `extern "C"` adapters of [`Instance`]. Every common and
//! Co-Simulation function of the standard is exported; those the FMU does not support return
//! `fmi2Error` (or `fmi2Discard` where the standard says so) with a log message.
//!
//! Capabilities (as the modelDescription declares): variable communication step size, no input
//! interpolation, output derivative order 0, no asynchronous steps, no FMU state, no directional
//! derivatives, Rust's allocator (`canNotUseMemoryManagementFunctions`), many instances per
//! process.

#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]

use std::ffi::{c_char, c_void};
use std::ptr;

use fmi_sys::fmi2::*;

use qcar_controller::variables::INSTANTIATION_TOKEN;

use crate::Mode::{self, *};
use crate::{
    check_token, free_instance, guard, put, refuse, set_debug_logging, shield, slice, slice_mut,
    text, Call, Failure, Instance, Log, Modes, Status, Version,
};

const ANY: &[Mode] = &[
    Instantiated,
    InitializationMode,
    StepMode,
    Terminated,
    Error,
];
const GETTERS: &[Mode] = &[InitializationMode, StepMode, Terminated, Error];
const SETTERS: &[Mode] = &[Instantiated, InitializationMode, StepMode];
const STATUS: &[Mode] = &[StepMode, Terminated, Error];

const fn call(name: &'static str, modes: &[Mode]) -> Call {
    Call::new(name, Version::Fmi2, Modes::of(modes))
}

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
    guard(c, &call("fmi2SetDebugLogging", ANY), |inst| {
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
        let (logger, environment) = functions.as_ref().map_or((None, ptr::null_mut()), |f| {
            (f.logger, f.componentEnvironment)
        });
        let log = Log::fmi2(logger, environment, &name, loggingOn != 0);
        if fmuType != fmi2Type_fmi2CoSimulation {
            log.error(&format!(
                "fmi2Instantiate: fmuType {fmuType} is not supported: the SkyhookController is a Co-Simulation FMU only"
            ));
            return ptr::null_mut();
        }
        if let Err(message) = check_token(text(fmuGUID).as_deref(), INSTANTIATION_TOKEN, "fmuGUID")
        {
            log.error(&format!("fmi2Instantiate: {message}"));
            return ptr::null_mut();
        }
        let inst = Instance::new(Version::Fmi2, log);
        inst.base
            .log
            .event(&format!("fmi2Instantiate: '{name}' for Co-Simulation"));
        Box::into_raw(Box::new(inst)).cast::<c_void>()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    free_instance::<Instance>(c, Version::Fmi2)
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    _toleranceDefined: fmi2Boolean,
    _tolerance: fmi2Real,
    startTime: fmi2Real,
    _stopTimeDefined: fmi2Boolean,
    _stopTime: fmi2Real,
) -> fmi2Status {
    guard(c, &call("fmi2SetupExperiment", &[Instantiated]), |inst| {
        inst.set_start_time(startTime)
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    guard(
        c,
        &call("fmi2EnterInitializationMode", &[Instantiated]),
        |inst| inst.enter_initialization_mode(),
    )
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    guard(
        c,
        &call("fmi2ExitInitializationMode", &[InitializationMode]),
        |inst| inst.exit_initialization_mode(),
    )
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    guard(c, &call("fmi2Terminate", &[StepMode]), |inst| {
        inst.terminate()
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    guard(c, &call("fmi2Reset", ANY), |inst| inst.reset()).fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    guard(c, &call("fmi2GetReal", GETTERS), |inst| {
        inst.get(slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?)
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    guard(c, &call("fmi2SetReal", SETTERS), |inst| {
        inst.set(slice(vr, nvr, "vr")?, slice(value, nvr, "value")?)
    })
    .fmi2()
}

/// Getters and setters of the types this FMU has no variables of.
macro_rules! no_such_type {
    ($($name:ident, $modes:expr, $values:ty, $slice:ident, $type_name:literal;)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            nvr: usize,
            value: $values,
        ) -> fmi2Status {
            guard(c, &call(stringify!($name), $modes), |inst| {
                let vrs = slice(vr, nvr, "vr")?;
                $slice(value, nvr, "value")?;
                inst.no_such_type(vrs, $type_name)
            })
            .fmi2()
        }
    )*};
}

no_such_type! {
    fmi2GetInteger, GETTERS, *mut fmi2Integer, slice_mut, "Integer";
    fmi2GetBoolean, GETTERS, *mut fmi2Boolean, slice_mut, "Boolean";
    fmi2GetString, GETTERS, *mut fmi2String, slice_mut, "String";
    fmi2SetInteger, SETTERS, *const fmi2Integer, slice, "Integer";
    fmi2SetBoolean, SETTERS, *const fmi2Boolean, slice, "Boolean";
    fmi2SetString, SETTERS, *const fmi2String, slice, "String";
}

const NO_STATE: &str = "FMU states are not supported (canGetAndSetFMUstate = false): the \
                        controller has no state beyond its inputs and parameters";

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(
    c: fmi2Component,
    _FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    guard(c, &call("fmi2GetFMUstate", ANY), |_| refuse(NO_STATE)).fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, _FMUstate: fmi2FMUstate) -> fmi2Status {
    guard(c, &call("fmi2SetFMUstate", ANY), |_| refuse(NO_STATE)).fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    _FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    guard(c, &call("fmi2FreeFMUstate", ANY), |_| refuse(NO_STATE)).fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    _FMUstate: fmi2FMUstate,
    _size: *mut usize,
) -> fmi2Status {
    guard(c, &call("fmi2SerializedFMUstateSize", ANY), |_| {
        refuse(NO_STATE)
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    _FMUstate: fmi2FMUstate,
    _serializedState: *mut fmi2Byte,
    _size: usize,
) -> fmi2Status {
    guard(c, &call("fmi2SerializeFMUstate", ANY), |_| refuse(NO_STATE)).fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    _serializedState: *const fmi2Byte,
    _size: usize,
    _FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    guard(c, &call("fmi2DeSerializeFMUstate", ANY), |_| {
        refuse(NO_STATE)
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    _vUnknown_ref: *const fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    guard(c, &call("fmi2GetDirectionalDerivative", GETTERS), |_| {
        refuse("directional derivatives are not provided (providesDirectionalDerivative = false)")
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *const fmi2Real,
) -> fmi2Status {
    let modes = &[Instantiated, InitializationMode, StepMode];
    guard(c, &call("fmi2SetRealInputDerivatives", modes), |_| {
        let _ = (slice(vr, nvr, "vr")?, slice(order, nvr, "order")?, slice(value, nvr, "value")?);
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
    guard(c, &call("fmi2GetRealOutputDerivatives", STATUS), |_| {
        let _ = (
            slice(vr, nvr, "vr")?,
            slice(order, nvr, "order")?,
            slice_mut(value, nvr, "value")?,
        );
        if nvr == 0 {
            return Ok(Status::Ok);
        }
        refuse("output derivatives are not provided (maxOutputDerivativeOrder = 0)")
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
    guard(c, &call("fmi2DoStep", &[StepMode]), |inst| {
        inst.do_step(currentCommunicationPoint, communicationStepSize)
    })
    .fmi2()
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    guard(c, &call("fmi2CancelStep", &[StepMode]), |_| {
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
    guard(c, &call("fmi2GetStatus", STATUS), |_| {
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
    guard(c, &call("fmi2GetRealStatus", STATUS), |inst| {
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
    guard(c, &call("fmi2GetIntegerStatus", STATUS), |_| {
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
    guard(c, &call("fmi2GetBooleanStatus", STATUS), |_| {
        if s == fmi2StatusKind_fmi2Terminated {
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
    guard(c, &call("fmi2GetStringStatus", STATUS), |_| {
        slice_mut(value, 1, "value")?;
        Err(Failure::Discard(format!(
            "status kind {s} has no String value"
        )))
    })
    .fmi2()
}

// Every export has exactly the official header's function type (checked at compile time).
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
const _: fmi2SetRealInputDerivativesTYPE = Some(fmi2SetRealInputDerivatives);
const _: fmi2GetRealOutputDerivativesTYPE = Some(fmi2GetRealOutputDerivatives);
const _: fmi2DoStepTYPE = Some(fmi2DoStep);
const _: fmi2CancelStepTYPE = Some(fmi2CancelStep);
const _: fmi2GetStatusTYPE = Some(fmi2GetStatus);
const _: fmi2GetRealStatusTYPE = Some(fmi2GetRealStatus);
const _: fmi2GetIntegerStatusTYPE = Some(fmi2GetIntegerStatus);
const _: fmi2GetBooleanStatusTYPE = Some(fmi2GetBooleanStatus);
const _: fmi2GetStringStatusTYPE = Some(fmi2GetStringStatus);
