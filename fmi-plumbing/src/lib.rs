//! The FMI 2.0 / 3.0 plumbing the project's two FMUs share: the QuarterCar (`qcar`'s `src/fmi`)
//! and the SkyhookController (`controller/fmu`).
//!
//! Both FMUs' libraries export the same `fmi2*` / `fmi3*` symbols, so neither can link the other;
//! what they share lives here, in a library without exported symbols (no `#[no_mangle]`), and
//! each FMU keeps its `extern "C"` functions, its allowed-state tables and its instance type.
//!
//! - [`status`]: the version-neutral [`Status`] and its FMI 2 / FMI 3 codes; [`Failure`] (a
//!   refused call, a failed instance, a Discard) and [`Outcome`], what a call body returns.
//! - [`mode`]: the interface state machine: [`Version`], [`Interface`], [`Mode`], the sets of
//!   modes ([`Modes`]) and the rows of an allowed-state table ([`Call`]).
//! - [`guard`](mod@guard): the entry guard every export that takes an instance runs its body in
//!   ([`guard()`]): NULL, freed or foreign instances are refused without being touched, the
//!   interface and the mode are checked against the function's row, panics are caught (a panic
//!   becomes `Error` and puts the instance in the error state; nothing unwinds across the C
//!   ABI), every error is logged. An FMU's instance holds a [`Base`] (live mark, version,
//!   interface, mode, logger) and implements [`Guarded`] to give it to the guard.
//! - [`log`]: the importer's logger (FMI 2's variadic callback, FMI 3's `logMessage`) and the
//!   standard categories.
//! - [`args`]: the importer's arguments (pointer and length, output arguments, C strings, the
//!   instantiation token, `SetDebugLogging`'s names).
//! - [`harness`]: the ABI test harness of both FMUs' tests (recording loggers).

pub mod args;
pub mod guard;
#[cfg(all(target_os = "linux", target_arch = "x86_64"))]
pub mod harness;
pub mod log;
pub mod mode;
pub mod status;

pub use args::{check_token, put, set_debug_logging, slice, slice_mut, text};
pub use guard::{free_instance, guard, shield, Base, Guarded};
pub use log::{c_string, Captured, Category, Log};
pub use mode::{Call, Interface, Mode, Modes, Version};
pub use status::{refuse, Failure, Outcome, Status};

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::c_void;

    const MARKS: [u64; 2] = [
        u64::from_le_bytes(*b"TESTfmi2"),
        u64::from_le_bytes(*b"TESTfmi3"),
    ];

    struct Probe(Base);

    impl Guarded for Probe {
        const LIVE: [u64; 2] = MARKS;
        fn base(&self) -> &Base {
            &self.0
        }
        fn base_mut(&mut self) -> &mut Base {
            &mut self.0
        }
    }

    #[test]
    fn the_guard_checks_pointer_interface_and_mode_logs_transitions_and_catches_panics() {
        let (log, messages) = Log::capture(Version::Fmi3, true);
        let probe = Probe(Base::new(
            MARKS,
            Version::Fmi3,
            Interface::CoSimulation,
            log,
        ));
        let ptr = Box::into_raw(Box::new(probe));
        let c = ptr.cast::<c_void>();
        const INIT: Call = Call::new(
            "fmi3EnterInitializationMode",
            Version::Fmi3,
            Modes::of(&[Mode::Instantiated]),
        );
        const ME: Call = Call::new("fmi3SetTime", Version::Fmi3, Modes::ANY).me();
        const REFUSE: Call = Call::new("fmi3SetFloat64", Version::Fmi3, Modes::ANY);
        const FMI2: Call = Call::new("fmi2Reset", Version::Fmi2, Modes::ANY);
        let last = || messages.borrow().last().cloned().unwrap();
        unsafe {
            let enter = |p: &mut Probe| {
                p.0.mode = Mode::InitializationMode;
                Ok(Status::Ok)
            };
            assert_eq!(guard(c, &INIT, enter), Status::Ok);
            assert_eq!(
                last(),
                (
                    Status::Ok,
                    "logEvents",
                    "fmi3EnterInitializationMode: Instantiated -> Initialization Mode".into()
                )
            );
            assert_eq!(guard(c, &INIT, enter), Status::Error);
            assert!(last().2.contains("illegal call sequence: not allowed in Initialization Mode (allowed in: Instantiated)"));
            assert_eq!(guard::<Probe>(c, &ME, |_| Ok(Status::Ok)), Status::Error);
            assert!(last().2.contains("Model Exchange"));
            assert_eq!(guard::<Probe>(c, &REFUSE, |_| refuse("no")), Status::Error);
            assert_eq!(last().2, "fmi3SetFloat64: no");
            assert_eq!((*ptr).0.mode, Mode::InitializationMode);
            // The other version's functions and NULL: refused without a word.
            let n = messages.borrow().len();
            assert_eq!(guard::<Probe>(c, &FMI2, |_| Ok(Status::Ok)), Status::Error);
            assert_eq!(
                guard::<Probe>(std::ptr::null_mut(), &REFUSE, |_| Ok(Status::Ok)),
                Status::Error
            );
            assert_eq!(messages.borrow().len(), n);
            // A failure or a panic: Error, and the error mode.
            assert_eq!(
                guard::<Probe>(c, &REFUSE, |_| Err(Failure::Failed("diverged".into()))),
                Status::Error
            );
            assert!(last().2.contains("now accepts only getters"));
            (*ptr).0.mode = Mode::StepMode;
            assert_eq!(
                guard::<Probe>(c, &REFUSE, |_| panic!("boom")),
                Status::Error
            );
            assert!(last().2.contains("panic: boom"));
            assert_eq!((*ptr).0.mode, Mode::Error);
            assert_eq!(
                guard::<Probe>(c, &REFUSE, |_| Err(Failure::Discard("later".into()))),
                Status::Discard
            );
            free_instance::<Probe>(c, Version::Fmi3);
        }
    }

    #[test]
    fn null_and_foreign_pointers_are_not_touched() {
        // Zeroed memory the size of an instance: not freed, not written.
        let mut junk = [0u64; 16];
        assert!(std::mem::size_of::<Probe>() <= std::mem::size_of_val(&junk));
        const ANY: Call = Call::new("fmi2Reset", Version::Fmi2, Modes::ANY);
        unsafe {
            let foreign = junk.as_mut_ptr().cast::<c_void>();
            assert_eq!(
                guard::<Probe>(foreign, &ANY, |_| Ok(Status::Ok)),
                Status::Error
            );
            free_instance::<Probe>(std::ptr::null_mut(), Version::Fmi2);
            free_instance::<Probe>(foreign, Version::Fmi2);
        }
        assert_eq!(junk, [0; 16]);
    }

    #[test]
    fn statuses_have_the_standards_codes() {
        let all = [
            Status::Ok,
            Status::Warning,
            Status::Discard,
            Status::Error,
            Status::Fatal,
        ];
        for (code, status) in all.into_iter().enumerate() {
            assert_eq!(status.fmi2() as usize, code);
            assert_eq!(status.fmi3() as usize, code);
        }
    }

    #[test]
    fn tokens_and_modes() {
        assert!(check_token(Some("{1}"), "{1}", "fmuGUID").is_ok());
        assert!(check_token(Some("{2}"), "{1}", "fmuGUID")
            .unwrap_err()
            .contains("another build"));
        assert!(check_token(None, "{1}", "instantiationToken")
            .unwrap_err()
            .contains("NULL"));
        for m in Mode::ALL {
            assert_eq!(Mode::from_code(m.code()), Some(m));
        }
        let modes = Modes::of(&[Mode::Terminated, Mode::StepMode]);
        assert_eq!(modes.names(Version::Fmi2), "stepComplete, Terminated");
    }
}
