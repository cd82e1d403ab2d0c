//! The ABI test harness both FMUs' tests use: logger callbacks that record every message of an
//! instance, called through the exported functions as an importer would.
//!
//! FMI 2's logger is variadic, which stable Rust cannot define. The FMUs always call it with the
//! format `"%s"` and exactly one string argument, so a non-variadic callback with that one extra
//! argument receives the same registers under the x86_64 System V ABI (the only platform these
//! FMUs support, hence this module's `cfg`); a message with another format is recorded as
//! `"BAD FORMAT <format>"`, for the tests to refuse.
//!
//! Plain code, not behind a feature: the workspace keeps one feature set for its builds and its
//! tests, and nothing here is reachable from the FMUs' exports, so none of it ends up in their
//! binaries.

use std::ffi::{c_char, c_void, CStr};
use std::ops::Deref;
use std::sync::Mutex;

use fmi_sys::fmi2 as f2;
use fmi_sys::fmi3 as f3;

pub const OK2: u32 = f2::fmi2Status_fmi2OK;
pub const WARNING2: u32 = f2::fmi2Status_fmi2Warning;
pub const DISCARD2: u32 = f2::fmi2Status_fmi2Discard;
pub const ERR2: u32 = f2::fmi2Status_fmi2Error;
pub const OK3: u32 = f3::fmi3Status_fmi3OK;
pub const WARNING3: u32 = f3::fmi3Status_fmi3Warning;
pub const DISCARD3: u32 = f3::fmi3Status_fmi3Discard;
pub const ERR3: u32 = f3::fmi3Status_fmi3Error;

/// One message: status, category, text.
pub type Message = (u32, String, String);
pub type Messages = Mutex<Vec<Message>>;

/// The messages of one instance. Boxed, so that its address, the instance environment the
/// callbacks receive, stays put while the recorder moves.
#[derive(Default)]
pub struct Recorder(Box<Messages>);

impl Deref for Recorder {
    type Target = Messages;

    fn deref(&self) -> &Messages {
        &self.0
    }
}

impl Recorder {
    /// The `componentEnvironment` / `instanceEnvironment` to give with [`log2`] or [`log3`].
    pub fn environment(&self) -> *mut c_void {
        &*self.0 as *const Messages as *mut c_void
    }

    /// FMI 2 callbacks with the recording logger and no memory functions.
    pub fn fmi2_callbacks(&self) -> f2::fmi2CallbackFunctions {
        f2::fmi2CallbackFunctions {
            logger: fmi2_logger(),
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: self.environment(),
        }
    }

    pub fn count(&self) -> usize {
        self.lock().unwrap().len()
    }

    /// The messages from the `from`th on.
    pub fn since(&self, from: usize) -> Vec<Message> {
        self.lock().unwrap()[from..].to_vec()
    }

    /// The last message's text ("" if none).
    pub fn last(&self) -> String {
        self.lock()
            .unwrap()
            .last()
            .map(|m| m.2.clone())
            .unwrap_or_default()
    }

    /// The texts of the messages in category `logStatusError`.
    pub fn errors(&self) -> Vec<String> {
        self.lock()
            .unwrap()
            .iter()
            .filter(|m| m.1 == "logStatusError")
            .map(|m| m.2.clone())
            .collect()
    }
}

fn record(env: *mut c_void, status: u32, category: *const c_char, message: String) {
    // SAFETY: env is a `Recorder`'s messages (see `Recorder::environment`).
    let messages = unsafe { &*(env as *const Messages) };
    let category = unsafe { CStr::from_ptr(category) }
        .to_string_lossy()
        .into_owned();
    messages.lock().unwrap().push((status, category, message));
}

/// The FMI 2 logger with its one `"%s"` argument (see the module documentation).
///
/// # Safety
/// `env` must be a [`Recorder::environment`]; the strings must be NUL-terminated.
pub unsafe extern "C" fn log2(
    env: f2::fmi2ComponentEnvironment,
    _instance_name: f2::fmi2String,
    status: f2::fmi2Status,
    category: f2::fmi2String,
    format: f2::fmi2String,
    arg: *const c_char,
) {
    let format = CStr::from_ptr(format).to_string_lossy();
    let message = if format == "%s" {
        CStr::from_ptr(arg).to_string_lossy().into_owned()
    } else {
        format!("BAD FORMAT {format}")
    };
    record(env, status, category, message);
}

/// The FMI 3 `logMessage` callback.
///
/// # Safety
/// `env` must be a [`Recorder::environment`]; the strings must be NUL-terminated.
pub unsafe extern "C" fn log3(
    env: f3::fmi3InstanceEnvironment,
    status: f3::fmi3Status,
    category: f3::fmi3String,
    message: f3::fmi3String,
) {
    let message = CStr::from_ptr(message).to_string_lossy().into_owned();
    record(env, status, category, message);
}

/// [`log2`] as FMI 2's variadic `fmi2CallbackLogger`.
pub fn fmi2_logger() -> f2::fmi2CallbackLogger {
    type Fixed = unsafe extern "C" fn(
        f2::fmi2ComponentEnvironment,
        f2::fmi2String,
        f2::fmi2Status,
        f2::fmi2String,
        f2::fmi2String,
        *const c_char,
    );
    type Variadic = unsafe extern "C" fn(
        f2::fmi2ComponentEnvironment,
        f2::fmi2String,
        f2::fmi2Status,
        f2::fmi2String,
        f2::fmi2String,
        ...
    );
    // SAFETY: see the module documentation.
    Some(unsafe { std::mem::transmute::<Fixed, Variadic>(log2 as Fixed) })
}

/// [`log3`] as FMI 3's `fmi3LogMessageCallback`.
pub fn fmi3_logger() -> f3::fmi3LogMessageCallback {
    Some(log3)
}
