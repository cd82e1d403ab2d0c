//! The version-neutral outcome of an FMI call and why a call did not succeed.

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
    /// the instance enters [`Mode::Error`](crate::Mode::Error), which accepts only getters,
    /// Reset and FreeInstance.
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
