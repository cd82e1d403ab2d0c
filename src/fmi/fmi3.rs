//! The FMI 3.0 C API (Co-Simulation and Model Exchange; no Scheduled Execution): thin
//! `extern "C"` adapters of [`Instance`]. Every function the standard defines is exported; those
//! the FMU does not support return `fmi3Error` with a log message.
//!
//! Capabilities (as the modelDescription declares): directional and adjoint derivatives, FMU
//! state get/set and serialization, variable communication step size, `needsCompletedIntegratorStep`,
//! no event mode in Co-Simulation (`hasEventMode = false`; if an importer still sets
//! `eventModeUsed`, Event Mode is supported trivially), no intermediate update, no early return,
//! no clocks, no event indicators. Variables exist only of types Float64, Int32 and Boolean.

#![allow(non_snake_case)]
// The exported functions dereference the importer's pointers: their safety contract is the FMI
// standard's.
#![allow(clippy::missing_safety_doc)]

use std::ffi::c_void;
use std::ptr;

use fmi_sys::fmi3::*;

use super::instance::{N_EVENT_INDICATORS, N_STATES};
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
    use crate::fmi::{Call, Modes, Version::Fmi3};

    const fn call(name: &'static str, modes: &[Mode]) -> Call {
        Call::new(name, Fmi3, Modes::of(modes))
    }

    const fn any(name: &'static str) -> Call {
        Call::new(name, Fmi3, Modes::ANY)
    }

    // FMI 3 allows the getters in every mode this FMU has.
    const GETTERS: &[Mode] = &Mode::ALL;
    const SETTERS: &[Mode] = &[
        Instantiated,
        InitializationMode,
        EventMode,
        ContinuousTimeMode,
        StepMode,
    ];
    const MODEL_GETTERS: &[Mode] = &[
        InitializationMode,
        EventMode,
        ContinuousTimeMode,
        Terminated,
        Error,
    ];

    pub const SET_DEBUG_LOGGING: Call = any("fmi3SetDebugLogging");
    pub const ENTER_INITIALIZATION_MODE: Call =
        call("fmi3EnterInitializationMode", &[Instantiated]);
    pub const EXIT_INITIALIZATION_MODE: Call =
        call("fmi3ExitInitializationMode", &[InitializationMode]);
    pub const ENTER_EVENT_MODE: Call = call("fmi3EnterEventMode", &[ContinuousTimeMode, StepMode]);
    pub const TERMINATE: Call = call("fmi3Terminate", &[EventMode, ContinuousTimeMode, StepMode]);
    pub const RESET: Call = any("fmi3Reset");
    pub const GET_FLOAT64: Call = call("fmi3GetFloat64", GETTERS);
    pub const GET_INT32: Call = call("fmi3GetInt32", GETTERS);
    pub const GET_BOOLEAN: Call = call("fmi3GetBoolean", GETTERS);
    pub const SET_FLOAT64: Call = call("fmi3SetFloat64", SETTERS);
    pub const SET_INT32: Call = call("fmi3SetInt32", SETTERS);
    pub const SET_BOOLEAN: Call = call("fmi3SetBoolean", SETTERS);
    pub const GET_FLOAT32: Call = call("fmi3GetFloat32", GETTERS);
    pub const GET_INT8: Call = call("fmi3GetInt8", GETTERS);
    pub const GET_UINT8: Call = call("fmi3GetUInt8", GETTERS);
    pub const GET_INT16: Call = call("fmi3GetInt16", GETTERS);
    pub const GET_UINT16: Call = call("fmi3GetUInt16", GETTERS);
    pub const GET_UINT32: Call = call("fmi3GetUInt32", GETTERS);
    pub const GET_INT64: Call = call("fmi3GetInt64", GETTERS);
    pub const GET_UINT64: Call = call("fmi3GetUInt64", GETTERS);
    pub const GET_STRING: Call = call("fmi3GetString", GETTERS);
    pub const GET_BINARY: Call = call("fmi3GetBinary", GETTERS);
    pub const GET_CLOCK: Call = call("fmi3GetClock", GETTERS);
    pub const SET_FLOAT32: Call = call("fmi3SetFloat32", SETTERS);
    pub const SET_INT8: Call = call("fmi3SetInt8", SETTERS);
    pub const SET_UINT8: Call = call("fmi3SetUInt8", SETTERS);
    pub const SET_INT16: Call = call("fmi3SetInt16", SETTERS);
    pub const SET_UINT16: Call = call("fmi3SetUInt16", SETTERS);
    pub const SET_UINT32: Call = call("fmi3SetUInt32", SETTERS);
    pub const SET_INT64: Call = call("fmi3SetInt64", SETTERS);
    pub const SET_UINT64: Call = call("fmi3SetUInt64", SETTERS);
    pub const SET_STRING: Call = call("fmi3SetString", SETTERS);
    pub const SET_BINARY: Call = call("fmi3SetBinary", SETTERS);
    pub const SET_CLOCK: Call = call("fmi3SetClock", SETTERS);
    pub const GET_NUMBER_OF_VARIABLE_DEPENDENCIES: Call =
        any("fmi3GetNumberOfVariableDependencies");
    pub const GET_VARIABLE_DEPENDENCIES: Call = any("fmi3GetVariableDependencies");
    pub const GET_FMU_STATE: Call = any("fmi3GetFMUState");
    pub const SET_FMU_STATE: Call = any("fmi3SetFMUState");
    pub const FREE_FMU_STATE: Call = any("fmi3FreeFMUState");
    pub const SERIALIZED_FMU_STATE_SIZE: Call = any("fmi3SerializedFMUStateSize");
    pub const SERIALIZE_FMU_STATE: Call = any("fmi3SerializeFMUState");
    pub const DESERIALIZE_FMU_STATE: Call = any("fmi3DeserializeFMUState");
    const DERIVATIVES: &[Mode] = &[
        InitializationMode,
        EventMode,
        ContinuousTimeMode,
        StepMode,
        Terminated,
        Error,
    ];
    pub const GET_DIRECTIONAL_DERIVATIVE: Call = call("fmi3GetDirectionalDerivative", DERIVATIVES);
    pub const GET_ADJOINT_DERIVATIVE: Call = call("fmi3GetAdjointDerivative", DERIVATIVES);
    pub const ENTER_CONFIGURATION_MODE: Call = any("fmi3EnterConfigurationMode");
    pub const EXIT_CONFIGURATION_MODE: Call = any("fmi3ExitConfigurationMode");
    pub const GET_INTERVAL_DECIMAL: Call = any("fmi3GetIntervalDecimal");
    pub const GET_INTERVAL_FRACTION: Call = any("fmi3GetIntervalFraction");
    pub const GET_SHIFT_DECIMAL: Call = any("fmi3GetShiftDecimal");
    pub const GET_SHIFT_FRACTION: Call = any("fmi3GetShiftFraction");
    pub const SET_INTERVAL_DECIMAL: Call = any("fmi3SetIntervalDecimal");
    pub const SET_INTERVAL_FRACTION: Call = any("fmi3SetIntervalFraction");
    pub const SET_SHIFT_DECIMAL: Call = any("fmi3SetShiftDecimal");
    pub const SET_SHIFT_FRACTION: Call = any("fmi3SetShiftFraction");
    pub const EVALUATE_DISCRETE_STATES: Call =
        call("fmi3EvaluateDiscreteStates", &[EventMode, StepMode]);
    pub const UPDATE_DISCRETE_STATES: Call = call("fmi3UpdateDiscreteStates", &[EventMode]);
    // Model Exchange
    pub const ENTER_CONTINUOUS_TIME_MODE: Call =
        call("fmi3EnterContinuousTimeMode", &[EventMode]).me();
    pub const COMPLETED_INTEGRATOR_STEP: Call =
        call("fmi3CompletedIntegratorStep", &[ContinuousTimeMode]).me();
    pub const SET_TIME: Call = call("fmi3SetTime", &[EventMode, ContinuousTimeMode]).me();
    pub const SET_CONTINUOUS_STATES: Call =
        call("fmi3SetContinuousStates", &[ContinuousTimeMode]).me();
    pub const GET_CONTINUOUS_STATE_DERIVATIVES: Call =
        call("fmi3GetContinuousStateDerivatives", MODEL_GETTERS).me();
    pub const GET_EVENT_INDICATORS: Call = call("fmi3GetEventIndicators", MODEL_GETTERS).me();
    pub const GET_CONTINUOUS_STATES: Call = call("fmi3GetContinuousStates", MODEL_GETTERS).me();
    pub const GET_NOMINALS_OF_CONTINUOUS_STATES: Call = call(
        "fmi3GetNominalsOfContinuousStates",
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
    pub const GET_NUMBER_OF_EVENT_INDICATORS: Call = any("fmi3GetNumberOfEventIndicators");
    pub const GET_NUMBER_OF_CONTINUOUS_STATES: Call = any("fmi3GetNumberOfContinuousStates");
    // Co-Simulation
    pub const ENTER_STEP_MODE: Call = call("fmi3EnterStepMode", &[EventMode]).cs();
    pub const GET_OUTPUT_DERIVATIVES: Call =
        call("fmi3GetOutputDerivatives", &[StepMode, Terminated, Error]).cs();
    pub const DO_STEP: Call = call("fmi3DoStep", &[StepMode]).cs();
    pub const ACTIVATE_MODEL_PARTITION: Call = any("fmi3ActivateModelPartition");
}

// ---------------------------------------------------------------------------------------------
// Version, logging, instantiation
// ---------------------------------------------------------------------------------------------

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
    guard(instance, &table::SET_DEBUG_LOGGING, |inst| {
        set_debug_logging(&mut inst.base.log, loggingOn, nCategories, categories)
    })
    .fmi3()
}

/// Shared by the two supported instantiate functions (run inside `shield`).
unsafe fn instantiate(
    function: &str,
    interface: Interface,
    event_mode_used: bool,
    instance_name: fmi3String,
    instantiation_token: fmi3String,
    log: Log,
) -> fmi3Instance {
    let name = text(instance_name).unwrap_or_default();
    // Resources are not needed: any resource path (NULL or empty included) is fine.
    if let Err(message) = check_token(
        text(instantiation_token).as_deref(),
        INSTANTIATION_TOKEN,
        "instantiationToken",
    ) {
        log.error(&format!("{function}: {message}"));
        return ptr::null_mut();
    }
    let inst = Instance::new(Version::Fmi3, interface, log).with_event_mode(event_mode_used);
    inst.base.log.event(&format!("{function}: '{name}'"));
    Box::into_raw(Box::new(inst)).cast::<c_void>()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    instanceName: fmi3String,
    instantiationToken: fmi3String,
    _resourcePath: fmi3String,
    _visible: fmi3Boolean,
    loggingOn: fmi3Boolean,
    instanceEnvironment: fmi3InstanceEnvironment,
    logMessage: fmi3LogMessageCallback,
) -> fmi3Instance {
    shield(ptr::null_mut(), || {
        let log = Log::fmi3(logMessage, instanceEnvironment, loggingOn);
        instantiate(
            "fmi3InstantiateModelExchange",
            Interface::ModelExchange,
            false,
            instanceName,
            instantiationToken,
            log,
        )
    })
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
    // No intermediate update and no early return (providesIntermediateUpdate = false): the
    // callback and the required intermediate variables are never used.
    shield(ptr::null_mut(), || {
        let log = Log::fmi3(logMessage, instanceEnvironment, loggingOn);
        instantiate(
            "fmi3InstantiateCoSimulation",
            Interface::CoSimulation,
            eventModeUsed,
            instanceName,
            instantiationToken,
            log,
        )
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
            "fmi3InstantiateScheduledExecution: this FMU supports Co-Simulation and Model Exchange only, not Scheduled Execution",
        );
        ptr::null_mut()
    })
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(instance: fmi3Instance) {
    free_instance::<Instance>(instance, Version::Fmi3)
}

// ---------------------------------------------------------------------------------------------
// Initialization, events, termination, reset
// ---------------------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    instance: fmi3Instance,
    _toleranceDefined: fmi3Boolean,
    _tolerance: fmi3Float64,
    startTime: fmi3Float64,
    stopTimeDefined: fmi3Boolean,
    stopTime: fmi3Float64,
) -> fmi3Status {
    guard(instance, &table::ENTER_INITIALIZATION_MODE, |inst| {
        inst.setup_experiment(startTime, stopTimeDefined.then_some(stopTime))?;
        inst.enter_initialization_mode()
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ExitInitializationMode(instance: fmi3Instance) -> fmi3Status {
    guard(
        instance,
        &table::EXIT_INITIALIZATION_MODE,
        Instance::exit_initialization_mode,
    )
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterEventMode(instance: fmi3Instance) -> fmi3Status {
    guard(
        instance,
        &table::ENTER_EVENT_MODE,
        Instance::enter_event_mode,
    )
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Terminate(instance: fmi3Instance) -> fmi3Status {
    guard(instance, &table::TERMINATE, Instance::terminate).fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3Reset(instance: fmi3Instance) -> fmi3Status {
    guard(instance, &table::RESET, Instance::reset).fmi3()
}

// ---------------------------------------------------------------------------------------------
// Getting and setting variables
// ---------------------------------------------------------------------------------------------

/// The value references and the values array, whose length must equal theirs (all variables
/// are scalars).
unsafe fn arrays<'a, T>(
    vr: *const fmi3ValueReference,
    nvr: usize,
    values: *const T,
    n_values: usize,
) -> Result<(&'a [u32], &'a [T]), Failure> {
    if n_values != nvr {
        return refuse(format!(
            "nValues = {n_values} but {nvr} value references: every variable is a scalar"
        ));
    }
    Ok((
        slice(vr, nvr, "valueReferences")?,
        slice(values, n_values, "values")?,
    ))
}

unsafe fn arrays_mut<'a, T>(
    vr: *const fmi3ValueReference,
    nvr: usize,
    values: *mut T,
    n_values: usize,
) -> Result<(&'a [u32], &'a mut [T]), Failure> {
    if n_values != nvr {
        return refuse(format!(
            "nValues = {n_values} but {nvr} value references: every variable is a scalar"
        ));
    }
    Ok((
        slice(vr, nvr, "valueReferences")?,
        slice_mut(values, n_values, "values")?,
    ))
}

/// `arrays` of C bools read as bytes: a byte other than 0/1 must not become an invalid Rust bool.
unsafe fn bool_byte_arrays<'a>(
    vr: *const fmi3ValueReference,
    nvr: usize,
    values: *const fmi3Boolean,
    n_values: usize,
) -> Result<(&'a [u32], &'a [u8]), Failure> {
    arrays(vr, nvr, values.cast::<u8>(), n_values)
}

/// Typed getters and setters, one per row: `$body` (from `shared`) gets the value references
/// and the values array (`$arrays`: `arrays` for a setter's input, `arrays_mut` for a getter's
/// output) as slices, inside `guard`.
macro_rules! accessors {
    ($($name:ident, $call:ident, $values:ty, $arrays:ident, $body:expr;)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $name(
            instance: fmi3Instance,
            valueReferences: *const fmi3ValueReference,
            nValueReferences: usize,
            values: $values,
            nValues: usize,
        ) -> fmi3Status {
            guard(instance, &table::$call, |inst| {
                let (vrs, values) = $arrays(valueReferences, nValueReferences, values, nValues)?;
                $body(inst, vrs, values)
            })
            .fmi3()
        }
    )*};
}

accessors! {
    fmi3GetFloat64, GET_FLOAT64, *mut fmi3Float64, arrays_mut, get_real;
    fmi3GetInt32, GET_INT32, *mut fmi3Int32, arrays_mut, get_integer;
    fmi3GetBoolean, GET_BOOLEAN, *mut fmi3Boolean, arrays_mut, get_boolean;
    fmi3SetFloat64, SET_FLOAT64, *const fmi3Float64, arrays, set_real;
    fmi3SetInt32, SET_INT32, *const fmi3Int32, arrays, set_integer;
    fmi3SetBoolean, SET_BOOLEAN, *const fmi3Boolean, bool_byte_arrays, set_boolean;
}

/// Getters and setters of the types this FMU has no variables of.
macro_rules! no_such_type {
    ($($get:ident, $set:ident, $get_call:ident, $set_call:ident, $ty:ty, $name:literal;)*) => {$(
        accessors! {
            $get, $get_call, *mut $ty, arrays_mut, no_variables_of($name);
            $set, $set_call, *const $ty, arrays, no_variables_of($name);
        }
    )*};
}

no_such_type! {
    fmi3GetFloat32, fmi3SetFloat32, GET_FLOAT32, SET_FLOAT32, fmi3Float32, "Float32";
    fmi3GetInt8, fmi3SetInt8, GET_INT8, SET_INT8, fmi3Int8, "Int8";
    fmi3GetUInt8, fmi3SetUInt8, GET_UINT8, SET_UINT8, fmi3UInt8, "UInt8";
    fmi3GetInt16, fmi3SetInt16, GET_INT16, SET_INT16, fmi3Int16, "Int16";
    fmi3GetUInt16, fmi3SetUInt16, GET_UINT16, SET_UINT16, fmi3UInt16, "UInt16";
    fmi3GetUInt32, fmi3SetUInt32, GET_UINT32, SET_UINT32, fmi3UInt32, "UInt32";
    fmi3GetInt64, fmi3SetInt64, GET_INT64, SET_INT64, fmi3Int64, "Int64";
    fmi3GetUInt64, fmi3SetUInt64, GET_UINT64, SET_UINT64, fmi3UInt64, "UInt64";
    fmi3GetString, fmi3SetString, GET_STRING, SET_STRING, fmi3String, "String";
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    valueSizes: *mut usize,
    values: *mut fmi3Binary,
    nValues: usize,
) -> fmi3Status {
    guard(instance, &table::GET_BINARY, |inst| {
        let (vrs, _) = arrays_mut(valueReferences, nValueReferences, values, nValues)?;
        slice_mut(valueSizes, nValues, "valueSizes")?;
        inst.no_such_type(vrs, "Binary")
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBinary(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    valueSizes: *const usize,
    values: *const fmi3Binary,
    nValues: usize,
) -> fmi3Status {
    guard(instance, &table::SET_BINARY, |inst| {
        let (vrs, _) = arrays(valueReferences, nValueReferences, values, nValues)?;
        slice(valueSizes, nValues, "valueSizes")?;
        inst.no_such_type(vrs, "Binary")
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetClock(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *mut fmi3Clock,
) -> fmi3Status {
    guard(instance, &table::GET_CLOCK, |inst| {
        let (vrs, _) = arrays_mut(valueReferences, nValueReferences, values, nValueReferences)?;
        inst.no_such_type(vrs, "Clock")
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetClock(
    instance: fmi3Instance,
    valueReferences: *const fmi3ValueReference,
    nValueReferences: usize,
    values: *const fmi3Clock,
) -> fmi3Status {
    guard(instance, &table::SET_CLOCK, |inst| {
        let (vrs, _) = arrays(
            valueReferences,
            nValueReferences,
            values.cast::<u8>(),
            nValueReferences,
        )?;
        inst.no_such_type(vrs, "Clock")
    })
    .fmi3()
}

// ---------------------------------------------------------------------------------------------
// Variable dependencies, configuration mode, clocks: not supported
// ---------------------------------------------------------------------------------------------

/// Body of a function this FMU does not support.
fn unsupported(why: &str) -> impl FnOnce(&mut Instance) -> Result<Status, Failure> + '_ {
    move |_| refuse(format!("not supported: {why}"))
}

const NO_DEPENDENCIES: &str =
    "the dependencies are given in the modelDescription's ModelStructure \
                               (providesPerElementDependencies = false)";
const NO_CLOCKS: &str = "this FMU has no clocks";

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
    instance: fmi3Instance,
    _valueReference: fmi3ValueReference,
    _nDependencies: *mut usize,
) -> fmi3Status {
    guard(
        instance,
        &table::GET_NUMBER_OF_VARIABLE_DEPENDENCIES,
        unsupported(NO_DEPENDENCIES),
    )
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetVariableDependencies(
    instance: fmi3Instance,
    _dependent: fmi3ValueReference,
    _elementIndicesOfDependent: *mut usize,
    _independents: *mut fmi3ValueReference,
    _elementIndicesOfIndependents: *mut usize,
    _dependencyKinds: *mut fmi3DependencyKind,
    _nDependencies: usize,
) -> fmi3Status {
    guard(
        instance,
        &table::GET_VARIABLE_DEPENDENCIES,
        unsupported(NO_DEPENDENCIES),
    )
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterConfigurationMode(instance: fmi3Instance) -> fmi3Status {
    guard(
        instance,
        &table::ENTER_CONFIGURATION_MODE,
        unsupported("this FMU has no structural parameters"),
    )
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ExitConfigurationMode(instance: fmi3Instance) -> fmi3Status {
    guard(
        instance,
        &table::EXIT_CONFIGURATION_MODE,
        unsupported("this FMU has no structural parameters"),
    )
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetIntervalDecimal(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _intervals: *mut fmi3Float64,
    _qualifiers: *mut fmi3IntervalQualifier,
) -> fmi3Status {
    guard(
        instance,
        &table::GET_INTERVAL_DECIMAL,
        unsupported(NO_CLOCKS),
    )
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetIntervalFraction(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _counters: *mut fmi3UInt64,
    _resolutions: *mut fmi3UInt64,
    _qualifiers: *mut fmi3IntervalQualifier,
) -> fmi3Status {
    guard(
        instance,
        &table::GET_INTERVAL_FRACTION,
        unsupported(NO_CLOCKS),
    )
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetShiftDecimal(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _shifts: *mut fmi3Float64,
) -> fmi3Status {
    guard(instance, &table::GET_SHIFT_DECIMAL, unsupported(NO_CLOCKS)).fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetShiftFraction(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _counters: *mut fmi3UInt64,
    _resolutions: *mut fmi3UInt64,
) -> fmi3Status {
    guard(instance, &table::GET_SHIFT_FRACTION, unsupported(NO_CLOCKS)).fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetIntervalDecimal(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _intervals: *const fmi3Float64,
) -> fmi3Status {
    guard(
        instance,
        &table::SET_INTERVAL_DECIMAL,
        unsupported(NO_CLOCKS),
    )
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetIntervalFraction(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _counters: *const fmi3UInt64,
    _resolutions: *const fmi3UInt64,
) -> fmi3Status {
    guard(
        instance,
        &table::SET_INTERVAL_FRACTION,
        unsupported(NO_CLOCKS),
    )
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetShiftDecimal(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _shifts: *const fmi3Float64,
) -> fmi3Status {
    guard(instance, &table::SET_SHIFT_DECIMAL, unsupported(NO_CLOCKS)).fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetShiftFraction(
    instance: fmi3Instance,
    _valueReferences: *const fmi3ValueReference,
    _nValueReferences: usize,
    _counters: *const fmi3UInt64,
    _resolutions: *const fmi3UInt64,
) -> fmi3Status {
    guard(instance, &table::SET_SHIFT_FRACTION, unsupported(NO_CLOCKS)).fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3ActivateModelPartition(
    instance: fmi3Instance,
    _clockReference: fmi3ValueReference,
    _activationTime: fmi3Float64,
) -> fmi3Status {
    guard(
        instance,
        &table::ACTIVATE_MODEL_PARTITION,
        unsupported("this FMU does not support Scheduled Execution"),
    )
    .fmi3()
}

// ---------------------------------------------------------------------------------------------
// FMU state
// ---------------------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(
    instance: fmi3Instance,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    guard(instance, &table::GET_FMU_STATE, |inst| {
        get_fmu_state(inst, FMUState)
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
) -> fmi3Status {
    guard(instance, &table::SET_FMU_STATE, |inst| {
        inst.restore(snapshot(FMUState)?)
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(
    instance: fmi3Instance,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    guard(instance, &table::FREE_FMU_STATE, |_| {
        free_fmu_state(FMUState)
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    size: *mut usize,
) -> fmi3Status {
    guard(instance, &table::SERIALIZED_FMU_STATE_SIZE, |_| {
        snapshot(FMUState)?;
        put(size, SERIALIZED_SIZE, "size")?;
        Ok(Status::Ok)
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(
    instance: fmi3Instance,
    FMUState: fmi3FMUState,
    serializedState: *mut fmi3Byte,
    size: usize,
) -> fmi3Status {
    guard(instance, &table::SERIALIZE_FMU_STATE, |_| {
        serialize_fmu_state(FMUState, serializedState, size)
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(
    instance: fmi3Instance,
    serializedState: *const fmi3Byte,
    size: usize,
    FMUState: *mut fmi3FMUState,
) -> fmi3Status {
    guard(instance, &table::DESERIALIZE_FMU_STATE, |_| {
        deserialize_fmu_state(serializedState, size, FMUState)
    })
    .fmi3()
}

// ---------------------------------------------------------------------------------------------
// Partial derivatives
// ---------------------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
    instance: fmi3Instance,
    unknowns: *const fmi3ValueReference,
    nUnknowns: usize,
    knowns: *const fmi3ValueReference,
    nKnowns: usize,
    seed: *const fmi3Float64,
    nSeed: usize,
    sensitivity: *mut fmi3Float64,
    nSensitivity: usize,
) -> fmi3Status {
    guard(instance, &table::GET_DIRECTIONAL_DERIVATIVE, |inst| {
        let (u, k) = (
            slice(unknowns, nUnknowns, "unknowns")?,
            slice(knowns, nKnowns, "knowns")?,
        );
        let (s, out) = (
            slice(seed, nSeed, "seed")?,
            slice_mut(sensitivity, nSensitivity, "sensitivity")?,
        );
        inst.directional_derivative(u, k, s, out)
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetAdjointDerivative(
    instance: fmi3Instance,
    unknowns: *const fmi3ValueReference,
    nUnknowns: usize,
    knowns: *const fmi3ValueReference,
    nKnowns: usize,
    seed: *const fmi3Float64,
    nSeed: usize,
    sensitivity: *mut fmi3Float64,
    nSensitivity: usize,
) -> fmi3Status {
    guard(instance, &table::GET_ADJOINT_DERIVATIVE, |inst| {
        let (u, k) = (
            slice(unknowns, nUnknowns, "unknowns")?,
            slice(knowns, nKnowns, "knowns")?,
        );
        let (s, out) = (
            slice(seed, nSeed, "seed")?,
            slice_mut(sensitivity, nSensitivity, "sensitivity")?,
        );
        inst.adjoint_derivative(u, k, s, out)
    })
    .fmi3()
}

// ---------------------------------------------------------------------------------------------
// Discrete states (there are none)
// ---------------------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(instance: fmi3Instance) -> fmi3Status {
    guard(instance, &table::EVALUATE_DISCRETE_STATES, |_| {
        Ok(Status::Ok)
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    instance: fmi3Instance,
    discreteStatesNeedUpdate: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
    nominalsOfContinuousStatesChanged: *mut fmi3Boolean,
    valuesOfContinuousStatesChanged: *mut fmi3Boolean,
    nextEventTimeDefined: *mut fmi3Boolean,
    nextEventTime: *mut fmi3Float64,
) -> fmi3Status {
    guard(instance, &table::UPDATE_DISCRETE_STATES, |_| {
        // No discrete states, no time events: the event iteration ends at once.
        put(discreteStatesNeedUpdate, false, "discreteStatesNeedUpdate")?;
        put(terminateSimulation, false, "terminateSimulation")?;
        put(
            nominalsOfContinuousStatesChanged,
            false,
            "nominalsOfContinuousStatesChanged",
        )?;
        put(
            valuesOfContinuousStatesChanged,
            false,
            "valuesOfContinuousStatesChanged",
        )?;
        put(nextEventTimeDefined, false, "nextEventTimeDefined")?;
        put(nextEventTime, 0.0, "nextEventTime")?;
        Ok(Status::Ok)
    })
    .fmi3()
}

// ---------------------------------------------------------------------------------------------
// Model Exchange
// ---------------------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(instance: fmi3Instance) -> fmi3Status {
    guard(
        instance,
        &table::ENTER_CONTINUOUS_TIME_MODE,
        Instance::enter_continuous_time_mode,
    )
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
    instance: fmi3Instance,
    _noSetFMUStatePriorToCurrentPoint: fmi3Boolean,
    enterEventMode: *mut fmi3Boolean,
    terminateSimulation: *mut fmi3Boolean,
) -> fmi3Status {
    guard(instance, &table::COMPLETED_INTEGRATOR_STEP, |inst| {
        put(enterEventMode, false, "enterEventMode")?;
        put(terminateSimulation, false, "terminateSimulation")?;
        inst.completed_integrator_step()
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetTime(instance: fmi3Instance, time: fmi3Float64) -> fmi3Status {
    guard(instance, &table::SET_TIME, |inst| inst.set_time(time)).fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetContinuousStates(
    instance: fmi3Instance,
    continuousStates: *const fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    guard(instance, &table::SET_CONTINUOUS_STATES, |inst| {
        inst.set_continuous_states(slice(
            continuousStates,
            nContinuousStates,
            "continuousStates",
        )?)
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
    instance: fmi3Instance,
    derivatives: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    guard(instance, &table::GET_CONTINUOUS_STATE_DERIVATIVES, |inst| {
        inst.derivatives(slice_mut(derivatives, nContinuousStates, "derivatives")?)
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetEventIndicators(
    instance: fmi3Instance,
    eventIndicators: *mut fmi3Float64,
    nEventIndicators: usize,
) -> fmi3Status {
    guard(instance, &table::GET_EVENT_INDICATORS, |inst| {
        inst.event_indicators(slice_mut(
            eventIndicators,
            nEventIndicators,
            "eventIndicators",
        )?)
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStates(
    instance: fmi3Instance,
    continuousStates: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    guard(instance, &table::GET_CONTINUOUS_STATES, |inst| {
        inst.continuous_states(slice_mut(
            continuousStates,
            nContinuousStates,
            "continuousStates",
        )?)
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
    instance: fmi3Instance,
    nominals: *mut fmi3Float64,
    nContinuousStates: usize,
) -> fmi3Status {
    guard(
        instance,
        &table::GET_NOMINALS_OF_CONTINUOUS_STATES,
        |inst| inst.nominals(slice_mut(nominals, nContinuousStates, "nominals")?),
    )
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(
    instance: fmi3Instance,
    nEventIndicators: *mut usize,
) -> fmi3Status {
    guard(instance, &table::GET_NUMBER_OF_EVENT_INDICATORS, |_| {
        put(nEventIndicators, N_EVENT_INDICATORS, "nEventIndicators")?;
        Ok(Status::Ok)
    })
    .fmi3()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(
    instance: fmi3Instance,
    nContinuousStates: *mut usize,
) -> fmi3Status {
    guard(instance, &table::GET_NUMBER_OF_CONTINUOUS_STATES, |_| {
        put(nContinuousStates, N_STATES, "nContinuousStates")?;
        Ok(Status::Ok)
    })
    .fmi3()
}

// ---------------------------------------------------------------------------------------------
// Co-Simulation
// ---------------------------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterStepMode(instance: fmi3Instance) -> fmi3Status {
    guard(instance, &table::ENTER_STEP_MODE, Instance::enter_step_mode).fmi3()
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
    guard(instance, &table::GET_OUTPUT_DERIVATIVES, |_| {
        let _ = arrays_mut(valueReferences, nValueReferences, values, nValues)?;
        slice(orders, nValueReferences, "orders")?;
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
    guard(instance, &table::DO_STEP, |inst| {
        // Output arguments first, so they are defined even when the step fails.
        put(eventHandlingNeeded, false, "eventHandlingNeeded")?;
        put(terminateSimulation, false, "terminateSimulation")?;
        put(earlyReturn, false, "earlyReturn")?;
        put(
            lastSuccessfulTime,
            currentCommunicationPoint,
            "lastSuccessfulTime",
        )?;
        let status = inst.do_step(currentCommunicationPoint, communicationStepSize)?;
        put(lastSuccessfulTime, inst.time(), "lastSuccessfulTime")?;
        Ok(status)
    })
    .fmi3()
}

// ---------------------------------------------------------------------------------------------
// Every export has exactly the official header's function type (checked at compile time).
// ---------------------------------------------------------------------------------------------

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
