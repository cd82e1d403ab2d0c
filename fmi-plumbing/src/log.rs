//! Logging through the importer's callback with the standard log categories.
//!
//! Policy (both versions, both FMUs): messages with status Error and Warning always reach the
//! logger, whatever the debug-logging setting: a returned `Error`/`Warning` promises the importer
//! that the logger has been called with the explanation. Event and Discard messages are debug
//! messages: they are sent only while their category is enabled (`loggingOn` at instantiation
//! enables every category; `SetDebugLogging` changes them). FMI 2's logger is variadic: the
//! message is always passed as the argument of a `"%s"` format, never as the format itself.
//! Interior NULs are replaced, so no message can fail to be sent.

use std::cell::RefCell;
use std::ffi::{c_char, CStr, CString};
use std::rc::Rc;

use fmi_sys::fmi2::{fmi2CallbackLogger, fmi2ComponentEnvironment};
use fmi_sys::fmi3::{fmi3InstanceEnvironment, fmi3LogMessageCallback};

use crate::{Status, Version};

/// The standard log categories (FMI 2 defines all of them, FMI 3 the first five).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    Events,
    StatusWarning,
    StatusDiscard,
    StatusError,
    StatusFatal,
    StatusPending,
    All,
}

impl Category {
    const FMI2: [Category; 7] = [
        Category::Events,
        Category::StatusWarning,
        Category::StatusDiscard,
        Category::StatusError,
        Category::StatusFatal,
        Category::StatusPending,
        Category::All,
    ];

    /// The categories a version defines (and the modelDescription lists), in order.
    pub fn of(version: Version) -> &'static [Category] {
        match version {
            Version::Fmi2 => &Self::FMI2,
            Version::Fmi3 => &Self::FMI2[..5],
        }
    }

    pub fn name(self) -> &'static str {
        self.c_name()
            .to_str()
            .expect("the category names are ASCII")
    }

    /// The names of the FMI 2.0 specification (section 2.2.4), which FMI 3.0 keeps.
    fn c_name(self) -> &'static CStr {
        match self {
            Category::Events => c"logEvents",
            Category::StatusWarning => c"logStatusWarning",
            Category::StatusDiscard => c"logStatusDiscard",
            Category::StatusError => c"logStatusError",
            Category::StatusFatal => c"logStatusFatal",
            Category::StatusPending => c"logStatusPending",
            Category::All => c"logAll",
        }
    }

    fn bit(self) -> u8 {
        1 << self as u8
    }
}

enum Sink {
    Silent,
    Fmi2 {
        logger: unsafe extern "C" fn(
            fmi2ComponentEnvironment,
            *const c_char,
            fmi_sys::fmi2::fmi2Status,
            *const c_char,
            *const c_char,
            ...
        ),
        environment: fmi2ComponentEnvironment,
        instance_name: CString,
    },
    Fmi3 {
        logger: unsafe extern "C" fn(
            fmi3InstanceEnvironment,
            fmi_sys::fmi3::fmi3Status,
            *const c_char,
            *const c_char,
        ),
        environment: fmi3InstanceEnvironment,
    },
    Capture(Captured),
}

/// Messages recorded by a capturing log ([`Log::capture`]): status, category, text.
pub type Captured = Rc<RefCell<Vec<(Status, &'static str, String)>>>;

/// An instance's logger and its enabled categories.
pub struct Log {
    sink: Sink,
    version: Version,
    enabled: u8,
}

/// `s` as a C string; interior NULs become U+FFFD.
pub fn c_string(s: &str) -> CString {
    CString::new(s.replace('\0', "\u{FFFD}")).unwrap_or_default()
}

impl Log {
    fn new(sink: Sink, version: Version, logging_on: bool) -> Self {
        let mut log = Self {
            sink,
            version,
            enabled: 0,
        };
        log.set_all(logging_on);
        log
    }

    /// FMI 2: the `logger` of the callback functions (NULL: no logging at all).
    pub fn fmi2(
        logger: fmi2CallbackLogger,
        environment: fmi2ComponentEnvironment,
        instance_name: &str,
        logging_on: bool,
    ) -> Self {
        let sink = match logger {
            Some(logger) => Sink::Fmi2 {
                logger,
                environment,
                instance_name: c_string(instance_name),
            },
            None => Sink::Silent,
        };
        Self::new(sink, Version::Fmi2, logging_on)
    }

    /// FMI 3: the `logMessage` callback (NULL: no logging at all).
    pub fn fmi3(
        logger: fmi3LogMessageCallback,
        environment: fmi3InstanceEnvironment,
        logging_on: bool,
    ) -> Self {
        let sink = match logger {
            Some(logger) => Sink::Fmi3 {
                logger,
                environment,
            },
            None => Sink::Silent,
        };
        Self::new(sink, Version::Fmi3, logging_on)
    }

    /// A log that records every message sent, for the FMUs' unit tests (not behind `cfg(test)`:
    /// those are other crates' tests).
    pub fn capture(version: Version, logging_on: bool) -> (Self, Captured) {
        let messages = Rc::default();
        (
            Self::new(Sink::Capture(Rc::clone(&messages)), version, logging_on),
            messages,
        )
    }

    fn set_all(&mut self, on: bool) {
        self.enabled = if on {
            Category::of(self.version)
                .iter()
                .fold(0, |bits, c| bits | c.bit())
        } else {
            0
        };
    }

    /// `SetDebugLogging`: no categories switches all of them; otherwise each named category is
    /// switched. An unknown name is refused and nothing changes.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Result<(), String> {
        if categories.is_empty() {
            self.set_all(on);
            return Ok(());
        }
        let known = Category::of(self.version);
        let mut bits = 0;
        for name in categories {
            let category = known.iter().find(|c| c.name() == *name).ok_or_else(|| {
                let names: Vec<_> = known.iter().map(|c| c.name()).collect();
                format!(
                    "unknown log category '{name}' (this FMU defines {})",
                    names.join(", ")
                )
            })?;
            bits |= if *category == Category::All {
                Category::of(self.version)
                    .iter()
                    .fold(0, |b, c| b | c.bit())
            } else {
                category.bit()
            };
        }
        if on {
            self.enabled |= bits;
        } else {
            self.enabled &= !bits;
        }
        Ok(())
    }

    pub fn enabled(&self, category: Category) -> bool {
        self.enabled & (category.bit() | Category::All.bit()) != 0
    }

    /// Sends a message unconditionally.
    pub fn send(&self, status: Status, category: Category, message: &str) {
        match &self.sink {
            Sink::Silent => {}
            Sink::Fmi2 {
                logger,
                environment,
                instance_name,
            } => {
                let message = c_string(message);
                // SAFETY: the importer's logger; "%s" takes exactly the one string argument.
                unsafe {
                    logger(
                        *environment,
                        instance_name.as_ptr(),
                        status.fmi2(),
                        category.c_name().as_ptr(),
                        c"%s".as_ptr(),
                        message.as_ptr(),
                    )
                }
            }
            Sink::Fmi3 {
                logger,
                environment,
            } => {
                let message = c_string(message);
                // SAFETY: the importer's logMessage callback with valid C strings.
                unsafe {
                    logger(
                        *environment,
                        status.fmi3(),
                        category.c_name().as_ptr(),
                        message.as_ptr(),
                    )
                }
            }
            Sink::Capture(messages) => {
                messages
                    .borrow_mut()
                    .push((status, category.name(), message.to_string()))
            }
        }
    }

    /// An error message: always sent.
    pub fn error(&self, message: &str) {
        self.send(Status::Error, Category::StatusError, message);
    }

    /// A warning: always sent (see the module documentation).
    pub fn warning(&self, message: &str) {
        self.send(Status::Warning, Category::StatusWarning, message);
    }

    /// A debug message about the simulation's progress, if `logEvents` is enabled.
    pub fn event(&self, message: &str) {
        if self.enabled(Category::Events) {
            self.send(Status::Ok, Category::Events, message);
        }
    }

    /// Why a call returned Discard, if `logStatusDiscard` is enabled.
    pub fn discard(&self, message: &str) {
        if self.enabled(Category::StatusDiscard) {
            self.send(Status::Discard, Category::StatusDiscard, message);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn categories_switch_individually_and_all_at_once() {
        let (mut log, _) = Log::capture(Version::Fmi3, false);
        assert!(!log.enabled(Category::Events));
        log.set_debug_logging(true, &["logEvents"]).unwrap();
        assert!(log.enabled(Category::Events) && !log.enabled(Category::StatusDiscard));
        log.set_debug_logging(true, &[]).unwrap();
        assert!(log.enabled(Category::StatusDiscard));
        log.set_debug_logging(false, &[]).unwrap();
        assert!(!log.enabled(Category::Events));
        // FMI 3 has no logAll; FMI 2 has.
        assert!(log
            .set_debug_logging(true, &["logAll"])
            .unwrap_err()
            .contains("logAll"));
        let (mut log2, _) = Log::capture(Version::Fmi2, false);
        log2.set_debug_logging(true, &["logAll"]).unwrap();
        assert!(log2.enabled(Category::Events));
        assert!(log2
            .set_debug_logging(true, &["logEvents", "nonsense"])
            .is_err());
    }

    #[test]
    fn errors_are_sent_with_logging_off_and_nuls_are_sanitized() {
        let (log, messages) = Log::capture(Version::Fmi2, false);
        log.event("not sent");
        log.error("bad\0value");
        let m = messages.borrow();
        assert_eq!(m.len(), 1);
        assert_eq!(m[0].0, Status::Error);
        assert_eq!(c_string(&m[0].2).to_str().unwrap(), "bad\u{FFFD}value");
    }
}
