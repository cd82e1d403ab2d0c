//! The one entry guard of every `extern "C"` function that takes an instance, and what it needs
//! of an FMU's instance: its [`Base`], found through [`Guarded`].

use std::ffi::c_void;
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::{Call, Category, Failure, Interface, Log, Mode, Outcome, Status, Version};

/// What every instance of either FMU carries for the guard: the live mark, the FMI version and
/// interface it was made for, its mode in the state machine, and its logger.
pub struct Base {
    live: LiveMark,
    version: Version,
    interface: Interface,
    /// The FMU's calls change it; the guard checks it and sets [`Mode::Error`] when a call
    /// fails the instance or panics.
    pub mode: Mode,
    pub log: Log,
}

impl Base {
    /// A new instance's, in `Instantiated`; `marks` is the FMU's [`Guarded::LIVE`].
    pub fn new(marks: [u64; 2], version: Version, interface: Interface, log: Log) -> Self {
        Self {
            live: LiveMark::new(marks, version),
            version,
            interface,
            mode: Mode::Instantiated,
            log,
        }
    }

    /// Whether this is a live instance of the FMU with `marks` made for `version` (not freed,
    /// not foreign). The marks come from the type, never from the memory being checked.
    fn is_live(&self, marks: [u64; 2], version: Version) -> bool {
        self.live == LiveMark::new(marks, version)
    }

    /// Called right before the instance is freed, so that a dangling pointer is refused where
    /// this can be detected.
    fn kill(&mut self) {
        self.live = LiveMark::DEAD;
    }

    pub fn version(&self) -> Version {
        self.version
    }

    pub fn interface(&self) -> Interface {
        self.interface
    }
}

/// The word a live instance carries: distinct per FMU and FMI version, 0 once freed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct LiveMark(u64);

impl LiveMark {
    const DEAD: LiveMark = LiveMark(0);

    const fn new(marks: [u64; 2], version: Version) -> Self {
        LiveMark(match version {
            Version::Fmi2 => marks[0],
            Version::Fmi3 => marks[1],
        })
    }
}

/// An FMU's instance type: the guard finds its [`Base`] through this.
pub trait Guarded {
    /// The words a live instance carries (FMI 2, FMI 3): distinct from every other FMU's, so
    /// that the guard refuses a pointer to another FMU's instance (or to the other version's)
    /// rather than use it, where this can be detected.
    const LIVE: [u64; 2];
    fn base(&self) -> &Base;
    fn base_mut(&mut self) -> &mut Base;
}

/// The entry guard: NULL and foreign-pointer check, interface and state check (an illegal call
/// sequence is an error with a log naming the function and the mode), `catch_unwind` (a panic
/// becomes `Error` and puts the instance into [`Mode::Error`], never unwinds across the C ABI),
/// error logging, and a `logEvents` message for every change of mode.
///
/// # Safety
/// `instance` must be NULL or a pointer returned by the FMU's instantiate functions (for an `I`)
/// and not yet freed.
pub unsafe fn guard<I: Guarded>(
    instance: *mut c_void,
    call: &Call,
    body: impl FnOnce(&mut I) -> Outcome,
) -> Status {
    let Some(inst) = (instance as *mut I).as_mut() else {
        return Status::Error;
    };
    if !inst.base().is_live(I::LIVE, call.version) {
        // Not one of our instances of this FMI version (freed, foreign, or the other version):
        // its logger cannot be trusted either.
        return Status::Error;
    }
    if let Some(only) = call.only {
        let base = inst.base();
        if base.interface() != only {
            base.log.error(&format!(
                "{}: this is a {} function, the instance was instantiated for {}",
                call.name,
                only.name(),
                base.interface().name()
            ));
            return Status::Error;
        }
    }
    let before = inst.base().mode;
    if !call.modes.contains(before) {
        inst.base().log.error(&format!(
            "{}: illegal call sequence: not allowed in {} (allowed in: {})",
            call.name,
            before.name(call.version),
            call.modes.names(call.version)
        ));
        return Status::Error;
    }
    let outcome = catch_unwind(AssertUnwindSafe(|| body(&mut *inst)));
    let base = inst.base_mut();
    match outcome {
        Ok(Ok(status)) => {
            let after = base.mode;
            if after != before && base.log.enabled(Category::Events) {
                base.log.event(&format!(
                    "{}: {} -> {}",
                    call.name,
                    before.name(call.version),
                    after.name(call.version)
                ));
            }
            status
        }
        Ok(Err(Failure::Refused(message))) => {
            base.log.error(&format!("{}: {message}", call.name));
            Status::Error
        }
        Ok(Err(Failure::Failed(message))) => {
            base.mode = Mode::Error;
            base.log.error(&format!(
                "{}: {message} (the instance now accepts only getters, Reset and FreeInstance)",
                call.name
            ));
            Status::Error
        }
        Ok(Err(Failure::Discard(message))) => {
            base.log.discard(&format!("{}: {message}", call.name));
            Status::Discard
        }
        Err(panic) => {
            base.mode = Mode::Error;
            base.log.error(&format!(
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

/// `FreeInstance`: NULL, freed and foreign pointers are ignored.
///
/// # Safety
/// `instance` must be NULL or a pointer returned by the FMU's instantiate functions (a
/// `Box<I>` turned into a raw pointer).
pub unsafe fn free_instance<I: Guarded>(instance: *mut c_void, version: Version) {
    shield((), || {
        let inst = instance as *mut I;
        if let Some(i) = inst.as_mut() {
            if i.base().is_live(I::LIVE, version) {
                i.base_mut().kill();
                drop(Box::from_raw(inst));
            }
        }
    })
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
