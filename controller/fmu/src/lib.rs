//! The SkyhookController FMU's binary: FMI 2.0 ([`fmi2`]) and FMI 3.0 ([`fmi3`]) Co-Simulation
//! exports over one [`Instance`], the law and the variable table of `qcar-controller`.
//!
//! Layering: the FMI plumbing is the `qcar-fmi-plumbing` crate's ([`qcar_fmi_plumbing`]), which
//! the QuarterCar FMU (`src/fmi/`) uses too and which exports no symbols (both FMUs' libraries
//! export the same `fmi2*` / `fmi3*` names, so neither can link the other): the version-neutral
//! status, the entry guard, the logger and the interface state machine. This crate keeps its
//! `extern "C"` exports, its allowed-state tables and its instance. Every export that takes an
//! instance runs its body inside [`guard`], which checks the pointer (NULL, freed or foreign
//! instances are refused without touching them), the interface state (an illegal call sequence
//! is an error naming the function and the mode), catches panics (a panic becomes `Error` and
//! puts the instance into the error state; nothing unwinds across the C ABI) and logs every
//! error through the importer's logger. There is no process-global mutable state: everything
//! lives in the instance, so instances in parallel threads never see each other.
//!
//! The controller has no continuous state: its output is a function of its inputs and
//! parameters at any time (direct feedthrough), and `DoStep` only advances the time.

pub mod fmi2;
pub mod fmi3;
mod instance;

use std::ffi::c_void;

pub use instance::Instance;
pub use qcar_fmi_plumbing::{
    check_token, free_instance, put, refuse, set_debug_logging, shield, slice, slice_mut, text,
    Base, Call, Failure, Guarded, Interface, Log, Mode, Modes, Outcome, Status, Version,
};

/// The plumbing's [`guard`](qcar_fmi_plumbing::guard()) for this FMU's [`Instance`], so that the
/// exports' closures need not name their argument's type.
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

#[cfg(test)]
mod tests {
    use super::*;
    use qcar_controller::model_description::{FMI3_CATEGORIES, LOG_CATEGORIES};
    use qcar_fmi_plumbing::Category;

    /// The logger sends the categories the modelDescription declares.
    #[test]
    fn the_logger_categories_are_the_model_description_ones() {
        for (version, n) in [
            (Version::Fmi2, LOG_CATEGORIES.len()),
            (Version::Fmi3, FMI3_CATEGORIES),
        ] {
            let sent: Vec<&str> = Category::of(version).iter().map(|c| c.name()).collect();
            let declared: Vec<&str> = LOG_CATEGORIES[..n].iter().map(|c| c.0).collect();
            assert_eq!(sent, declared, "{version:?}");
        }
    }
}
