//! Logging through the importer's callback, with the standard log categories of
//! `qcar_controller::model_description::LOG_CATEGORIES`.
//!
//! Policy (the QuarterCar FMU's): Error and Warning messages always reach the logger, whatever
//! the debug-logging setting; event and discard messages only while their category is enabled
//! (`loggingOn` at instantiation enables every category, `SetDebugLogging` switches them). FMI
//! 2's variadic logger always gets the message as the argument of a `"%s"` format. Interior NULs
//! are replaced, so no message can fail to be sent.

use std::ffi::{c_char, CString};

use fmi_sys::fmi2::{fmi2CallbackLogger, fmi2ComponentEnvironment};
use fmi_sys::fmi3::{fmi3InstanceEnvironment, fmi3LogMessageCallback};
use qcar_controller::model_description::{FMI3_CATEGORIES, LOG_CATEGORIES};

use crate::{Status, Version};

const EVENTS: usize = 0;
const WARNING: usize = 1;
const DISCARD: usize = 2;
const ERROR: usize = 3;
const ALL: usize = 6;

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
}

/// An instance's logger and its enabled categories (bit i: `LOG_CATEGORIES[i]`).
pub struct Log {
    sink: Sink,
    version: Version,
    enabled: u8,
}

fn c_string(s: &str) -> CString {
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

    /// FMI 2: the callback functions' `logger` (NULL: no logging).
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

    /// FMI 3: the `logMessage` callback (NULL: no logging).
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

    fn known(&self) -> &'static [(&'static str, &'static str)] {
        match self.version {
            Version::Fmi2 => &LOG_CATEGORIES,
            Version::Fmi3 => &LOG_CATEGORIES[..FMI3_CATEGORIES],
        }
    }

    fn set_all(&mut self, on: bool) {
        let n = self.known().len();
        self.enabled = if on { ((1u16 << n) - 1) as u8 } else { 0 };
    }

    /// `SetDebugLogging`: no categories switches all of them; otherwise each named one. An
    /// unknown name is refused and nothing changes.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[String]) -> Result<(), String> {
        if categories.is_empty() {
            self.set_all(on);
            return Ok(());
        }
        let known = self.known();
        let mut bits = 0u8;
        for name in categories {
            let i = known.iter().position(|(n, _)| n == name).ok_or_else(|| {
                let names: Vec<_> = known.iter().map(|(n, _)| *n).collect();
                format!(
                    "unknown log category '{name}' (this FMU defines {})",
                    names.join(", ")
                )
            })?;
            bits |= if i == ALL {
                ((1u16 << known.len()) - 1) as u8
            } else {
                1 << i
            };
        }
        if on {
            self.enabled |= bits;
        } else {
            self.enabled &= !bits;
        }
        Ok(())
    }

    fn enabled(&self, category: usize) -> bool {
        self.enabled & ((1 << category) | (1 << ALL)) != 0
    }

    fn send(&self, status: Status, category: usize, message: &str) {
        let category = c_string(LOG_CATEGORIES[category].0);
        let message = c_string(message);
        match &self.sink {
            Sink::Silent => {}
            // SAFETY: the importer's logger; "%s" takes exactly the one string argument.
            Sink::Fmi2 {
                logger,
                environment,
                instance_name,
            } => unsafe {
                logger(
                    *environment,
                    instance_name.as_ptr(),
                    status.fmi2(),
                    category.as_ptr(),
                    c"%s".as_ptr(),
                    message.as_ptr(),
                )
            },
            // SAFETY: the importer's logMessage callback with valid C strings.
            Sink::Fmi3 {
                logger,
                environment,
            } => unsafe {
                logger(
                    *environment,
                    status.fmi3(),
                    category.as_ptr(),
                    message.as_ptr(),
                )
            },
        }
    }

    /// Always sent.
    pub fn error(&self, message: &str) {
        self.send(Status::Error, ERROR, message);
    }

    /// Always sent.
    pub fn warning(&self, message: &str) {
        self.send(Status::Warning, WARNING, message);
    }

    /// Sent while `logEvents` is enabled.
    pub fn event(&self, message: &str) {
        if self.enabled(EVENTS) {
            self.send(Status::Ok, EVENTS, message);
        }
    }

    /// Sent while `logStatusDiscard` is enabled.
    pub fn discard(&self, message: &str) {
        if self.enabled(DISCARD) {
            self.send(Status::Discard, DISCARD, message);
        }
    }
}
