//! Why a diagnosis failed, the one error type of every stage (at the bottom of the stack:
//! docs/architecture.md).

/// Why a diagnosis failed. One line each; input errors name the file, the line and the column.
#[derive(Debug, thiserror::Error)]
pub enum DiagnosisError {
    /// A bad recording, baseline or option.
    #[error("{0}")]
    Input(String),
    /// The baseline cannot be simulated with the recorded road.
    #[error("{0}")]
    Model(String),
    /// Rendering or writing the outputs failed.
    #[error("{0}")]
    Output(String),
}
