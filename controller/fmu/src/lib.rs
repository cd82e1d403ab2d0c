//! The SkyhookController FMU's binary: FMI 2.0 ([`fmi2`]) and FMI 3.0 ([`fmi3`]) Co-Simulation
//! exports over one [`Instance`], the law and the variable table of `qcar-controller`.
//!
//! The patterns are the QuarterCar FMU's (`src/fmi/`): every export that takes an instance runs
//! its body inside [`guard`], which checks the pointer (NULL, freed or foreign instances are
//! refused without touching them), the interface state (an illegal call sequence is an error
//! naming the function and the mode), catches panics (a panic becomes `Error` and puts the
//! instance into the error state; nothing unwinds across the C ABI) and logs every error through
//! the importer's logger. There is no process-global mutable state: everything lives in the
//! instance, so instances in parallel threads never see each other.
//!
//! The controller has no continuous state: its output is a function of its inputs and
//! parameters at any time (direct feedthrough), and `DoStep` only advances the time.

pub mod fmi2;
pub mod fmi3;
mod instance;
mod log;

use std::ffi::{c_char, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

pub use instance::{Instance, Mode};
pub use log::Log;

/// The FMI version an instance was made for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Version {
    Fmi2,
    Fmi3,
}

/// The outcome of a call, version-neutral.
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

/// Why a call did not succeed.
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// Refused (bad argument, unknown value reference, unsupported function): nothing was
    /// applied and the instance may continue. Status Error.
    Refused(String),
    /// The request cannot be answered but nothing is wrong. Status Discard.
    Discard(String),
}

pub type Outcome = Result<Status, Failure>;

pub fn refuse<T>(message: impl Into<String>) -> Result<T, Failure> {
    Err(Failure::Refused(message.into()))
}

/// A function's name and the modes in which it may be called.
#[derive(Debug, Clone, Copy)]
pub struct Call {
    pub name: &'static str,
    pub version: Version,
    pub modes: &'static [Mode],
}

/// The entry guard of every export that takes an instance (see the crate documentation).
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
        return Status::Error;
    }
    let mode = inst.mode();
    if !call.modes.contains(&mode) {
        let allowed: Vec<&str> = call.modes.iter().map(|m| m.name(call.version)).collect();
        inst.log.error(&format!(
            "{}: illegal call sequence: not allowed in {} (allowed in: {})",
            call.name,
            mode.name(call.version),
            allowed.join(", ")
        ));
        return Status::Error;
    }
    match catch_unwind(AssertUnwindSafe(|| body(&mut *inst))) {
        Ok(Ok(status)) => status,
        Ok(Err(Failure::Refused(message))) => {
            inst.log.error(&format!("{}: {message}", call.name));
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

/// Runs `body` for an entry without an instance; a panic returns `fallback`.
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

/// The `n` elements at `ptr` (NULL is fine for `n = 0`).
///
/// # Safety
/// A non-NULL `ptr` must point to `n` readable elements.
pub unsafe fn slice<'a, T>(ptr: *const T, n: usize, what: &str) -> Result<&'a [T], Failure> {
    if n == 0 {
        Ok(&[])
    } else if ptr.is_null() {
        refuse(format!("{what} is NULL but its length is {n}"))
    } else {
        Ok(std::slice::from_raw_parts(ptr, n))
    }
}

/// The `n` elements at `ptr`, writable (NULL as for [`slice()`]).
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

/// Writes through an output argument; NULL is refused.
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
pub unsafe fn text(ptr: *const c_char) -> Option<String> {
    (!ptr.is_null()).then(|| CStr::from_ptr(ptr).to_string_lossy().into_owned())
}

/// Checks the GUID / instantiation token against the variable table's.
pub fn check_token(token: Option<&str>, what: &str) -> Result<(), String> {
    let expected = qcar_controller::variables::INSTANTIATION_TOKEN;
    match token {
        Some(t) if t == expected => Ok(()),
        Some(t) => Err(format!(
            "{what} '{t}' does not match this FMU's '{expected}': the modelDescription.xml belongs to another build"
        )),
        None => Err(format!("{what} is NULL (expected '{expected}')")),
    }
}

/// Frees an instance (NULL and foreign pointers are ignored).
///
/// # Safety
/// `c` must be NULL or a pointer returned by this library's instantiate functions.
pub unsafe fn free_instance(c: *mut c_void, version: Version) {
    shield((), || {
        let inst = c as *mut Instance;
        if let Some(i) = inst.as_mut() {
            if i.is_live(version) {
                i.kill();
                drop(Box::from_raw(inst));
            }
        }
    })
}
