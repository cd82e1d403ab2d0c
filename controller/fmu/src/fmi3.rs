//! The FMI 3.0 Co-Simulation C API: thin `extern "C"` adapters of [`Instance`]. Every function of
//! the standard is exported (Model Exchange and Scheduled Execution ones too, so that an
//! importer that binds them all finds them); those the FMU does not support return `fmi3Error`
//! with a log message, and the Model Exchange and Scheduled Execution instantiation functions
//! return NULL.
//!
//! Capabilities (as the modelDescription declares): variable communication step size, no event
//! mode, no intermediate update, no early return, no FMU state, no derivatives, no clocks. All
//! variables are scalar Float64.

#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]

use std::ffi::c_void;
use std::ptr;

use fmi_sys::fmi3::*;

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
const GETTERS: &[Mode] = &[
    Instantiated,
    InitializationMode,
    StepMode,
    Terminated,
    Error,
];
const SETTERS: &[Mode] = &[Instantiated, InitializationMode, StepMode];

const fn call(name: &'static str, modes: &[Mode]) -> Call {
    Call::new(name, Version::Fmi3, Modes::of(modes))
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetVersion() -> *const std::ffi::c_char {
    fmi3Version.as_ptr().cast()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(
    instance: fmi3Instance,
    loggingOn: fmi3Boolean,
    nCategories: usize,
    categories: *const fmi3String,
) -> fmi3Status {
    guard(instance, &call("fmi3SetDebugLogging", ANY), |inst| {
        set_debug_logging(&mut inst.base.log, loggingOn, nCategories, categories)
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    eventModeUsed: fmi3Boolean,
    _earlyReturnAllowed: fmi3Boolean,
    _requiredIntermediateVariables: *const fmi3ValueReference,
    _nRequiredIntermediateVariables: usize,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _intermediateUpdate: fmi3IntermediateUpdateCallback,
) -> fmi3Instance {
    shield(ptr::null_mut(), || {
        let name = text(instanceName).unwrap_or_default();
        let log = Log::fmi3(logMessage, instanceEnvironment, loggingOn);
        if let Err(message) = check_token(
            text(instantiationToken).as_deref(),
            INSTANTIATION_TOKEN,
            "instantiationToken",
        ) {
            log.error(&format!("fmi3InstantiateCoSimulation: {message}"));
            return ptr::null_mut();
        }
        if eventModeUsed {
            log.error(
                "fmi3InstantiateCoSimulation: eventModeUsed is true, but this FMU has no event mode (hasEventMode = false)",
            );
            return ptr::null_mut();
        }
        let inst = Instance::new(Version::Fmi3, log);
        inst.base.log.event(&format!(
            "fmi3InstantiateCoSimulation: '{name}' for Co-Simulation"
        ));
        Box::into_raw(Box::new(inst)).cast::<c_void>()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    _instanceName: fmi3String,
    _instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    _loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
) -> fmi3Instance {
    shield(ptr::null_mut(), || {
        Log::fmi3(logMessage, instanceEnvironment, false).error(
            "fmi3InstantiateModelExchange: the SkyhookController is a Co-Simulation FMU only",
        );
        ptr::null_mut()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
    _instanceName: fmi3String,
    _instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    _loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
    _clockUpdate: fmi3ClockUpdateCallback,
    _lockPreemption: fmi3LockPreemptionCallback,
    _unlockPreemption: fmi3UnlockPreemptionCallback,
) -> fmi3Instance {
    shield(ptr::null_mut(), || {
        Log::fmi3(logMessage, instanceEnvironment, false).error(
            "fmi3InstantiateScheduledExecution: the SkyhookController is a Co-Simulation FMU only",
        );
        ptr::null_mut()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
    free_instance::<Instance>(instance, Version::Fmi3)
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: fmi3Instance,
    _toleranceDefined: fmi3Boolean,
    _tolerance: fmi3Float64,
    startTime: fmi3Float64,
    _stopTimeDefined: fmi3Boolean,
    _stopTime: fmi3Float64,
) -> fmi3Status {
    guard(
        instance,
        &call("fmi3EnterInitializationMode", &[Instantiated]),
        |inst| {
            inst.set_start_time(startTime)?;
            inst.enter_initialization_mode()
        },
    )
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status {
    guard(
        instance,
        &call("fmi3ExitInitializationMode", &[InitializationMode]),
        |inst| inst.exit_initialization_mode(),
    )
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status {
    guard(instance, &call("fmi3Terminate", &[StepMode]), |inst| {
        inst.terminate()
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(instance: fmi3Instance) -> fmi3Status {
    guard(instance, &call("fmi3Reset", ANY), |inst| inst.reset()).fmi3()
}

/// The value references and values of a scalar getter or setter (one value per reference).
unsafe fn scalars<'a>(
    vr: *const fmi3ValueReference,
    nvr: usize,
    n_values: usize,
) -> Result<&'a [u32], Failure> {
    if n_values != nvr {
        return refuse(format!(
            "nValues = {n_values} but nValueReferences = {nvr}: every variable of this FMU is a scalar"
        ));
    }
    slice(vr, nvr, "valueReferences")
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    guard(instance, &call("fmi3GetFloat64", GETTERS), |inst| {
        let vrs = scalars(valueReferences, nValueReferences, nValues)?;
        inst.get(vrs, slice_mut(values, nValues, "values")?)
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    guard(instance, &call("fmi3SetFloat64", SETTERS), |inst| {
        let vrs = scalars(valueReferences, nValueReferences, nValues)?;
        inst.set(vrs, slice(values, nValues, "values")?)
    })
    .fmi3()
}

/// Getters and setters of the types this FMU has no variables of.
macro_rules! no_such_type {
    ($($name:ident, $modes:expr, $values:ty, $type_name:literal;)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            _values: $values,
            _nValues: usize,
        ) -> fmi3Status {
            guard(instance, &call(stringify!($name), $modes), |inst| {
                let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
                inst.no_such_type(vrs, $type_name)
            })
            .fmi3()
        }
    )*};
}

no_such_type! {
    fmi3GetFloat32, GETTERS, *mut fmi3Float32, "Float32";
    fmi3GetInt8, GETTERS, *mut fmi3Int8, "Int8";
    fmi3GetUInt8, GETTERS, *mut fmi3UInt8, "UInt8";
    fmi3GetInt16, GETTERS, *mut fmi3Int16, "Int16";
    fmi3GetUInt16, GETTERS, *mut fmi3UInt16, "UInt16";
    fmi3GetInt32, GETTERS, *mut fmi3Int32, "Int32";
    fmi3GetUInt32, GETTERS, *mut fmi3UInt32, "UInt32";
    fmi3GetInt64, GETTERS, *mut fmi3Int64, "Int64";
    fmi3GetUInt64, GETTERS, *mut fmi3UInt64, "UInt64";
    fmi3GetBoolean, GETTERS, *mut fmi3Boolean, "Boolean";
    fmi3GetString, GETTERS, *mut fmi3String, "String";
    fmi3SetFloat32, SETTERS, *const fmi3Float32, "Float32";
    fmi3SetInt8, SETTERS, *const fmi3Int8, "Int8";
    fmi3SetUInt8, SETTERS, *const fmi3UInt8, "UInt8";
    fmi3SetInt16, SETTERS, *const fmi3Int16, "Int16";
    fmi3SetUInt16, SETTERS, *const fmi3UInt16, "UInt16";
    fmi3SetInt32, SETTERS, *const fmi3Int32, "Int32";
    fmi3SetUInt32, SETTERS, *const fmi3UInt32, "UInt32";
    fmi3SetInt64, SETTERS, *const fmi3Int64, "Int64";
    fmi3SetUInt64, SETTERS, *const fmi3UInt64, "UInt64";
    fmi3SetBoolean, SETTERS, *const fmi3Boolean, "Boolean";
    fmi3SetString, SETTERS, *const fmi3String, "String";
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _valueSizes: *mut usize,
    _values: *mut fmi3Binary,
    _nValues: usize,
) -> fmi3Status {
    guard(instance, &call("fmi3GetBinary", GETTERS), |inst| {
        let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
        inst.no_such_type(vrs, "Binary")
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _valueSizes: *const usize,
    _values: *const fmi3Binary,
    _nValues: usize,
) -> fmi3Status {
    guard(instance, &call("fmi3SetBinary", SETTERS), |inst| {
        let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
        inst.no_such_type(vrs, "Binary")
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetClock(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _values: *mut fmi3Clock,
) -> fmi3Status {
    guard(instance, &call("fmi3GetClock", GETTERS), |inst| {
        let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
        inst.no_such_type(vrs, "Clock")
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetClock(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    _values: *const fmi3Clock,
) -> fmi3Status {
    guard(instance, &call("fmi3SetClock", SETTERS), |inst| {
        let vrs = slice(valueReferences, nValueReferences, "valueReferences")?;
        inst.no_such_type(vrs, "Clock")
    })
    .fmi3()
}

/// Functions the FMU does not support: each refuses with `$message`, in any mode.
macro_rules! unsupported {
    ($($name:ident($($arg:ident: $ty:ty),*) => $message:expr;)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $name(instance: fmi3Instance $(, $arg: $ty)*) -> fmi3Status {
            $(let _ = $arg;)*
            guard(instance, &call(stringify!($name), ANY), |_| refuse($message)).fmi3()
        }
    )*};
}

const NO_STATE: &str = "FMU states are not supported (canGetAndSetFMUState = false): the \
                        controller has no state beyond its inputs and parameters";
const NO_DERIVATIVES: &str =
    "partial derivatives are not provided (providesDirectionalDerivatives = false)";
const NO_EVENT_MODE: &str = "this FMU has no event mode (hasEventMode = false)";
const NO_CLOCKS: &str = "this FMU has no clocks";
const CS_ONLY: &str =
    "a Model Exchange function: the SkyhookController is a Co-Simulation FMU only";

unsupported! {
    fmi3GetNumberOfVariableDependencies(_vr: fmi3ValueReference, _n: *mut usize) =>
        "variable dependencies are given in the modelDescription only";
    fmi3GetVariableDependencies(_dependent: fmi3ValueReference, _a: *mut usize,
        _b: *mut fmi3ValueReference, _c: *mut usize, _d: *mut fmi3DependencyKind, _n: usize) =>
        "variable dependencies are given in the modelDescription only";
    fmi3GetFMUState(_state: *mut fmi3FMUState) => NO_STATE;
    fmi3SetFMUState(_state: fmi3FMUState) => NO_STATE;
    fmi3FreeFMUState(_state: *mut fmi3FMUState) => NO_STATE;
    fmi3SerializedFMUStateSize(_state: fmi3FMUState, _size: *mut usize) => NO_STATE;
    fmi3SerializeFMUState(_state: fmi3FMUState, _bytes: *mut fmi3Byte, _size: usize) => NO_STATE;
    fmi3DeserializeFMUState(_bytes: *const fmi3Byte, _size: usize, _state: *mut fmi3FMUState) =>
        NO_STATE;
    fmi3GetDirectionalDerivative(_u: *const fmi3ValueReference, _nu: usize,
        _k: *const fmi3ValueReference, _nk: usize, _seed: *const fmi3Float64, _ns: usize,
        _sens: *mut fmi3Float64, _nsens: usize) => NO_DERIVATIVES;
    fmi3GetAdjointDerivative(_u: *const fmi3ValueReference, _nu: usize,
        _k: *const fmi3ValueReference, _nk: usize, _seed: *const fmi3Float64, _ns: usize,
        _sens: *mut fmi3Float64, _nsens: usize) => NO_DERIVATIVES;
    fmi3EnterConfigurationMode() => "this FMU has no structural parameters (no configuration mode)";
    fmi3ExitConfigurationMode() => "this FMU has no structural parameters (no configuration mode)";
    fmi3GetIntervalDecimal(_vr: *const fmi3ValueReference, _n: usize, _i: *mut fmi3Float64,
        _q: *mut fmi3IntervalQualifier) => NO_CLOCKS;
    fmi3GetIntervalFraction(_vr: *const fmi3ValueReference, _n: usize, _c: *mut fmi3UInt64,
        _r: *mut fmi3UInt64, _q: *mut fmi3IntervalQualifier) => NO_CLOCKS;
    fmi3GetShiftDecimal(_vr: *const fmi3ValueReference, _n: usize, _s: *mut fmi3Float64) =>
        NO_CLOCKS;
    fmi3GetShiftFraction(_vr: *const fmi3ValueReference, _n: usize, _c: *mut fmi3UInt64,
        _r: *mut fmi3UInt64) => NO_CLOCKS;
    fmi3SetIntervalDecimal(_vr: *const fmi3ValueReference, _n: usize, _i: *const fmi3Float64) =>
        NO_CLOCKS;
    fmi3SetIntervalFraction(_vr: *const fmi3ValueReference, _n: usize, _c: *const fmi3UInt64,
        _r: *const fmi3UInt64) => NO_CLOCKS;
    fmi3SetShiftDecimal(_vr: *const fmi3ValueReference, _n: usize, _s: *const fmi3Float64) =>
        NO_CLOCKS;
    fmi3SetShiftFraction(_vr: *const fmi3ValueReference, _n: usize, _c: *const fmi3UInt64,
        _r: *const fmi3UInt64) => NO_CLOCKS;
    fmi3ActivateModelPartition(_clock: fmi3ValueReference, _t: fmi3Float64) => NO_CLOCKS;
    fmi3EnterEventMode() => NO_EVENT_MODE;
    fmi3EnterStepMode() => NO_EVENT_MODE;
    fmi3EvaluateDiscreteStates() => NO_EVENT_MODE;
    fmi3UpdateDiscreteStates(_a: *mut fmi3Boolean, _b: *mut fmi3Boolean, _c: *mut fmi3Boolean,
        _d: *mut fmi3Boolean, _e: *mut fmi3Boolean, _t: *mut fmi3Float64) => NO_EVENT_MODE;
    fmi3EnterContinuousTimeMode() => CS_ONLY;
    fmi3CompletedIntegratorStep(_no_set: fmi3Boolean, _event: *mut fmi3Boolean,
        _terminate: *mut fmi3Boolean) => CS_ONLY;
    fmi3SetTime(_time: fmi3Float64) => CS_ONLY;
    fmi3SetContinuousStates(_x: *const fmi3Float64, _n: usize) => CS_ONLY;
    fmi3GetContinuousStateDerivatives(_dx: *mut fmi3Float64, _n: usize) => CS_ONLY;
    fmi3GetEventIndicators(_z: *mut fmi3Float64, _n: usize) => CS_ONLY;
    fmi3GetContinuousStates(_x: *mut fmi3Float64, _n: usize) => CS_ONLY;
    fmi3GetNominalsOfContinuousStates(_x: *mut fmi3Float64, _n: usize) => CS_ONLY;
    fmi3GetNumberOfEventIndicators(_n: *mut usize) => CS_ONLY;
    fmi3GetNumberOfContinuousStates(_n: *mut usize) => CS_ONLY;
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetOutputDerivatives(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    orders: *const fmi3Int32,
    values: *mut fmi3Float64,
    nValues: usize,
) -> fmi3Status {
    let modes = &[StepMode, Terminated, Error];
    guard(instance, &call("fmi3GetOutputDerivatives", modes), |_| {
        let _ = (
            slice(valueReferences, nValueReferences, "valueReferences")?,
            slice(orders, nValueReferences, "orders")?,
            slice_mut(values, nValues, "values")?,
        );
        if nValueReferences == 0 {
            return Ok(Status::Ok);
        }
        refuse("output derivatives are not provided (maxOutputDerivativeOrder = 0)")
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    instance: fmi3Instance,
    currentCommunicationPoint: fmi3Float64,
    communicationStepSize: fmi3Float64,
    _noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    eventHandlingNeeded: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    earlyReturn: *mut fmi3Boolean,
    lastSuccessfulTime: *mut fmi3Float64,
) -> fmi3Status {
    guard(instance, &call("fmi3DoStep", &[StepMode]), |inst| {
        // Output arguments first, so they are defined even when the step is refused.
        put(eventHandlingNeeded, false, "eventHandlingNeeded")?;
        put(terminateSimulation, false, "terminateSimulation")?;
        put(earlyReturn, false, "earlyReturn")?;
        put(lastSuccessfulTime, inst.time(), "lastSuccessfulTime")?;
        let status = inst.do_step(currentCommunicationPoint, communicationStepSize)?;
        put(lastSuccessfulTime, inst.time(), "lastSuccessfulTime")?;
        Ok(status)
    })
    .fmi3()
}

// Every export has exactly the official header's function type (checked at compile time).
const _: fmi3GetVersionTYPE = Some(fmi3GetVersion);
const _: fmi3SetDebugLoggingTYPE = Some(fmi3SetDebugLogging);
const _: fmi3InstantiateModelExchangeTYPE = Some(fmi3InstantiateModelExchange);
const _: fmi3InstantiateCoSimulationTYPE = Some(fmi3InstantiateCoSimulation);
const _: fmi3InstantiateScheduledExecutionTYPE = Some(fmi3InstantiateScheduledExecution);
const _: fmi3FreeInstanceTYPE = Some(fmi3FreeInstance);
const _: fmi3EnterInitializationModeTYPE = Some(fmi3EnterInitializationMode);
const _: fmi3ExitInitializationModeTYPE = Some(fmi3ExitInitializationMode);
const _: fmi3EnterEventModeTYPE = Some(fmi3EnterEventMode);
const _: fmi3TerminateTYPE = Some(fmi3Terminate);
const _: fmi3ResetTYPE = Some(fmi3Reset);
const _: fmi3GetFloat32TYPE = Some(fmi3GetFloat32);
const _: fmi3GetFloat64TYPE = Some(fmi3GetFloat64);
const _: fmi3GetInt8TYPE = Some(fmi3GetInt8);
const _: fmi3GetUInt8TYPE = Some(fmi3GetUInt8);
const _: fmi3GetInt16TYPE = Some(fmi3GetInt16);
const _: fmi3GetUInt16TYPE = Some(fmi3GetUInt16);
const _: fmi3GetInt32TYPE = Some(fmi3GetInt32);
const _: fmi3GetUInt32TYPE = Some(fmi3GetUInt32);
const _: fmi3GetInt64TYPE = Some(fmi3GetInt64);
const _: fmi3GetUInt64TYPE = Some(fmi3GetUInt64);
const _: fmi3GetBooleanTYPE = Some(fmi3GetBoolean);
const _: fmi3GetStringTYPE = Some(fmi3GetString);
const _: fmi3GetBinaryTYPE = Some(fmi3GetBinary);
const _: fmi3GetClockTYPE = Some(fmi3GetClock);
const _: fmi3SetFloat32TYPE = Some(fmi3SetFloat32);
const _: fmi3SetFloat64TYPE = Some(fmi3SetFloat64);
const _: fmi3SetInt8TYPE = Some(fmi3SetInt8);
const _: fmi3SetUInt8TYPE = Some(fmi3SetUInt8);
const _: fmi3SetInt16TYPE = Some(fmi3SetInt16);
const _: fmi3SetUInt16TYPE = Some(fmi3SetUInt16);
const _: fmi3SetInt32TYPE = Some(fmi3SetInt32);
const _: fmi3SetUInt32TYPE = Some(fmi3SetUInt32);
const _: fmi3SetInt64TYPE = Some(fmi3SetInt64);
const _: fmi3SetUInt64TYPE = Some(fmi3SetUInt64);
const _: fmi3SetBooleanTYPE = Some(fmi3SetBoolean);
const _: fmi3SetStringTYPE = Some(fmi3SetString);
const _: fmi3SetBinaryTYPE = Some(fmi3SetBinary);
const _: fmi3SetClockTYPE = Some(fmi3SetClock);
const _: fmi3GetNumberOfVariableDependenciesTYPE = Some(fmi3GetNumberOfVariableDependencies);
const _: fmi3GetVariableDependenciesTYPE = Some(fmi3GetVariableDependencies);
const _: fmi3GetFMUStateTYPE = Some(fmi3GetFMUState);
const _: fmi3SetFMUStateTYPE = Some(fmi3SetFMUState);
const _: fmi3FreeFMUStateTYPE = Some(fmi3FreeFMUState);
const _: fmi3SerializedFMUStateSizeTYPE = Some(fmi3SerializedFMUStateSize);
const _: fmi3SerializeFMUStateTYPE = Some(fmi3SerializeFMUState);
const _: fmi3DeserializeFMUStateTYPE = Some(fmi3DeserializeFMUState);
const _: fmi3GetDirectionalDerivativeTYPE = Some(fmi3GetDirectionalDerivative);
const _: fmi3GetAdjointDerivativeTYPE = Some(fmi3GetAdjointDerivative);
const _: fmi3EnterConfigurationModeTYPE = Some(fmi3EnterConfigurationMode);
const _: fmi3ExitConfigurationModeTYPE = Some(fmi3ExitConfigurationMode);
const _: fmi3GetIntervalDecimalTYPE = Some(fmi3GetIntervalDecimal);
const _: fmi3GetIntervalFractionTYPE = Some(fmi3GetIntervalFraction);
const _: fmi3GetShiftDecimalTYPE = Some(fmi3GetShiftDecimal);
const _: fmi3GetShiftFractionTYPE = Some(fmi3GetShiftFraction);
const _: fmi3SetIntervalDecimalTYPE = Some(fmi3SetIntervalDecimal);
const _: fmi3SetIntervalFractionTYPE = Some(fmi3SetIntervalFraction);
const _: fmi3SetShiftDecimalTYPE = Some(fmi3SetShiftDecimal);
const _: fmi3SetShiftFractionTYPE = Some(fmi3SetShiftFraction);
const _: fmi3EvaluateDiscreteStatesTYPE = Some(fmi3EvaluateDiscreteStates);
const _: fmi3UpdateDiscreteStatesTYPE = Some(fmi3UpdateDiscreteStates);
const _: fmi3EnterContinuousTimeModeTYPE = Some(fmi3EnterContinuousTimeMode);
const _: fmi3CompletedIntegratorStepTYPE = Some(fmi3CompletedIntegratorStep);
const _: fmi3SetTimeTYPE = Some(fmi3SetTime);
const _: fmi3SetContinuousStatesTYPE = Some(fmi3SetContinuousStates);
const _: fmi3GetContinuousStateDerivativesTYPE = Some(fmi3GetContinuousStateDerivatives);
const _: fmi3GetEventIndicatorsTYPE = Some(fmi3GetEventIndicators);
const _: fmi3GetContinuousStatesTYPE = Some(fmi3GetContinuousStates);
const _: fmi3GetNominalsOfContinuousStatesTYPE = Some(fmi3GetNominalsOfContinuousStates);
const _: fmi3GetNumberOfEventIndicatorsTYPE = Some(fmi3GetNumberOfEventIndicators);
const _: fmi3GetNumberOfContinuousStatesTYPE = Some(fmi3GetNumberOfContinuousStates);
const _: fmi3EnterStepModeTYPE = Some(fmi3EnterStepMode);
const _: fmi3GetOutputDerivativesTYPE = Some(fmi3GetOutputDerivatives);
const _: fmi3DoStepTYPE = Some(fmi3DoStep);
const _: fmi3ActivateModelPartitionTYPE = Some(fmi3ActivateModelPartition);
