//! The FMI 2.0 and FMI 3.0 C APIs (Co-Simulation and Model Exchange) over the pure model core.
//!
//! Layering: what both of the project's FMUs need of FMI (the version-neutral status, failures,
//! the entry guard and pointer checks, the logger, the interface state machine) is the
//! `qcar-fmi-plumbing` crate's ([`qcar_fmi_plumbing`]), re-exported here; it has no exported
//! symbols, so the SkyhookController FMU (`controller/fmu`), whose library exports the same
//! `fmi2*` / `fmi3*` names, links it too. This module is the QuarterCar's own part:
//!
//! - [`instance`]: the one [`Instance`] both versions adapt: mode, parameters, inputs, model,
//!   logging. All FMI semantics that the two versions share live there.
//! - [`fmi2`], [`fmi3`]: thin `extern "C"` entries. Each one is `guard(instance, &CALL, body)`
//!   where `CALL` comes from that version's allowed-state table (one `const` per function, as the
//!   Reference FMUs' `MASK_fmi3DoStep = StepMode`).
//! - [`state`]: FMU state snapshots and their versioned, pointer-free serialized form.
//! - `jacobian`: exact directional derivatives by forward-mode dual numbers.
//! - `shared`: the bodies both versions' entries share word for word.
//!
//! No process-global mutable state: everything lives in the instance, so instances in parallel
//! threads never see each other.

pub mod fmi2;
pub mod fmi3;
pub mod instance;
mod jacobian;
mod shared;
pub mod state;

use std::ffi::c_void;

pub use instance::Instance;
pub use qcar_fmi_plumbing::{
    check_token, free_instance, put, refuse, set_debug_logging, shield, slice, slice_mut, text,
    Base, Call, Category, Failure, Guarded, Interface, Log, Mode, Modes, Outcome, Status, Version,
};

/// The plumbing's [`guard`](qcar_fmi_plumbing::guard()) for this FMU's [`Instance`], so that the
/// entries' closures need not name their argument's type.
///
/// # Safety
/// `instance` must be NULL or a pointer returned by this library's instantiate functions and not
/// yet freed.
pub unsafe fn guard(
    instance: *mut c_void,
    call: &Call,
    body: impl FnOnce(&mut Instance) -> Outcome,
) -> Status {
    qcar_fmi_plumbing::guard(instance, call, body)
}
