//! The FMI 2.0 and FMI 3.0 C APIs (Co-Simulation and Model Exchange) over the pure model core.
//!
//! - [`instance`]: the one [`Instance`] both versions adapt: mode, parameters, inputs, model,
//!   logging. All FMI semantics that the two versions share live there.
//! - [`fmi2`], [`fmi3`]: thin `extern "C"` entries. Each one is `guard(instance, &CALL, body)`
//!   where `CALL` comes from that version's allowed-state table (one `const` per function, as the
//!   Reference FMUs' `MASK_fmi3DoStep = StepMode`).
//! - [`state`]: FMU state snapshots and their versioned, pointer-free serialized form.
//! - `jacobian`: exact directional derivatives by forward-mode dual numbers.
//! - `logging`: the importer's logger callback and the standard categories.
//!
//! No process-global mutable state: everything lives in the instance, so instances in parallel
//! threads never see each other.

pub mod fmi2;
pub mod fmi3;
pub mod instance;
mod jacobian;
mod logging;
mod shared;
pub mod state;

use std::borrow::Cow;
use std::ffi::{c_char, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

pub use instance::{Instance, Interface, Mode, Modes, Version};
pub use logging::{Category, Log};

/// The outcome of an FMI call, version-neutral (ordered by severity).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    Ok,
    Warning,
    Discard,
    Error,
    Fatal,
}

impl Status {
    pub fn fmi2(self) -> fmi_sys::fmi2::fmi2Status {
        use fmi_sys::fmi2::*;
        match self {
            Status::Ok => fmi2Status_fmi2OK,
            Status::Warning => fmi2Status_fmi2Warning,
            Status::Discard => fmi2Status_fmi2Discard,
            Status::Error => fmi2Status_fmi2Error,
            Status::Fatal => fmi2Status_fmi2Fatal,
        }
    }

    pub fn fmi3(self) -> fmi_sys::fmi3::fmi3Status {
        use fmi_sys::fmi3::*;
        match self {
            Status::Ok => fmi3Status_fmi3OK,
            Status::Warning => fmi3Status_fmi3Warning,
            Status::Discard => fmi3Status_fmi3Discard,
            Status::Error => fmi3Status_fmi3Error,
            Status::Fatal => fmi3Status_fmi3Fatal,
        }
    }
}

/// Why a call did not succeed. The guard logs the message, prefixed with the function's name.
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// The call is refused (bad arguments, unknown value reference, NaN, unsupported function):
    /// nothing was applied, the instance keeps its mode and may continue. Status Error.
    Refused(String),
    /// The model failed (no equilibrium, non-physical set at initialization, divergence, panic):
    /// the instance enters [`Mode::Error`], which accepts only getters, Reset and FreeInstance.
    Failed(String),
    /// The request cannot be answered but nothing is wrong (FMI `Discard`).
    Discard(String),
}

/// What a call body returns.
pub type Outcome = Result<Status, Failure>;

/// `Err(Failure::Refused(message))`.
pub fn refuse<T>(message: impl Into<String>) -> Result<T, Failure> {
    Err(Failure::Refused(message.into()))
}

/// One row of a version's allowed-state table: the function's name, the modes in which it may
/// be called and, for interface-specific functions, the interface.
#[derive(Debug, Clone, Copy)]
pub struct Call {
    pub name: &'static str,
    pub version: Version,
    pub modes: Modes,
    pub only: Option<Interface>,
}

impl Call {
    pub const fn new(name: &'static str, version: Version, modes: Modes) -> Self {
        Self {
            name,
            version,
            modes,
            only: None,
        }
    }

    pub const fn me(self) -> Self {
        Self {
            only: Some(Interface::ModelExchange),
            ..self
        }
    }

    pub const fn cs(self) -> Self {
        Self {
            only: Some(Interface::CoSimulation),
            ..self
        }
    }
}

/// The one entry guard of every `extern "C"` function that takes an instance: NULL and
/// foreign-pointer check, interface and state check (an illegal call sequence is an error with a
/// log naming the function and the mode), `catch_unwind` (a panic becomes `Error` and puts the
/// instance into [`Mode::Error`], never unwinds across the C ABI), and error logging.
///
/// # Safety
/// `instance` must be NULL or a pointer returned by this library's instantiate functions and not
/// yet freed.
pub unsafe fn guard(
    instance: *mut c_void,
    call: &Call,
    body: impl FnOnce(&mut Instance) -> Outcome,
) -> Status {
    let Some(inst) = (instance as *mut Instance).as_mut() else {
        return Status::Error;
    };
    if !inst.is_live(call.version) {
        // Not one of our instances of this FMI version (freed, foreign, or the other version):
        // its logger cannot be trusted either.
        return Status::Error;
    }
    if let Some(only) = call.only {
        if inst.interface() != only {
            inst.log.error(&format!(
                "{}: this is a {} function, the instance was instantiated for {}",
                call.name,
                only.name(),
                inst.interface().name()
            ));
            return Status::Error;
        }
    }
    let before = inst.mode();
    if !call.modes.contains(before) {
        inst.log.error(&format!(
            "{}: illegal call sequence: not allowed in {} (allowed in: {})",
            call.name,
            before.name(call.version),
            call.modes.names(call.version)
        ));
        return Status::Error;
    }
    let outcome = catch_unwind(AssertUnwindSafe(|| body(&mut *inst)));
    match outcome {
        Ok(Ok(status)) => {
            let after = inst.mode();
            if after != before && inst.log.enabled(Category::Events) {
                inst.log.event(&format!(
                    "{}: {} -> {}",
                    call.name,
                    before.name(call.version),
                    after.name(call.version)
                ));
            }
            status
        }
        Ok(Err(Failure::Refused(message))) => {
            inst.log.error(&format!("{}: {message}", call.name));
            Status::Error
        }
        Ok(Err(Failure::Failed(message))) => {
            inst.enter_error_mode();
            inst.log.error(&format!(
                "{}: {message} (the instance now accepts only getters, Reset and FreeInstance)",
                call.name
            ));
            Status::Error
        }
        Ok(Err(Failure::Discard(message))) => {
            inst.log.discard(&format!("{}: {message}", call.name));
            Status::Discard
        }
        Err(panic) => {
            inst.enter_error_mode();
            inst.log.error(&format!(
                "{}: internal error (panic: {}); the instance now accepts only getters, Reset and FreeInstance",
                call.name,
                panic_message(&*panic)
            ));
            Status::Error
        }
    }
}

/// Runs `body` for an entry without an instance (instantiation); a panic returns `fallback`.
pub fn shield<T>(fallback: T, body: impl FnOnce() -> T) -> T {
    catch_unwind(AssertUnwindSafe(body)).unwrap_or(fallback)
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown payload".to_string()
    }
}

/// The `n` elements at `ptr` as a slice. NULL is fine for `n = 0`; NULL with `n > 0` is refused
/// with a message naming the argument.
///
/// # Safety
/// A non-NULL `ptr` must point to `n` readable, initialized elements.
pub unsafe fn slice<'a, T>(ptr: *const T, n: usize, what: &str) -> Result<&'a [T], Failure> {
    if n == 0 {
        Ok(&[])
    } else if ptr.is_null() {
        refuse(format!("{what} is NULL but its length is {n}"))
    } else {
        Ok(std::slice::from_raw_parts(ptr, n))
    }
}

/// The `n` elements at `ptr` as a mutable slice; NULL as for [`slice()`].
///
/// # Safety
/// A non-NULL `ptr` must point to `n` writable elements.
pub unsafe fn slice_mut<'a, T>(ptr: *mut T, n: usize, what: &str) -> Result<&'a mut [T], Failure> {
    if n == 0 {
        Ok(&mut [])
    } else if ptr.is_null() {
        refuse(format!("{what} is NULL but its length is {n}"))
    } else {
        Ok(std::slice::from_raw_parts_mut(ptr, n))
    }
}

/// Writes `value` through an output argument; a NULL output argument is refused.
///
/// # Safety
/// A non-NULL `ptr` must be writable.
pub unsafe fn put<T>(ptr: *mut T, value: T, what: &str) -> Result<(), Failure> {
    match ptr.as_mut() {
        Some(slot) => {
            *slot = value;
            Ok(())
        }
        None => refuse(format!("output argument {what} is NULL")),
    }
}

/// A C string as text (lossy); `None` for NULL.
///
/// # Safety
/// A non-NULL `ptr` must point to a NUL-terminated string.
pub unsafe fn text<'a>(ptr: *const c_char) -> Option<Cow<'a, str>> {
    (!ptr.is_null()).then(|| CStr::from_ptr(ptr).to_string_lossy())
}

/// Checks the GUID / instantiation token given to Instantiate against the variable table's.
pub fn check_token(token: Option<&str>, what: &str) -> Result<(), String> {
    let expected = crate::variables::INSTANTIATION_TOKEN;
    match token {
        Some(t) if t == expected => Ok(()),
        Some(t) => Err(format!(
            "{what} '{t}' does not match this FMU's '{expected}': the modelDescription.xml belongs to another build"
        )),
        None => Err(format!("{what} is NULL (expected '{expected}')")),
    }
}
