//! The pure model core: parameters, forces, static equilibrium, integrator and the simulation
//! loop. No FFI and no I/O: the FMI layers, the CLI and the tests all stand on this module.

pub mod equilibrium;
pub mod forces;
pub mod integrator;
pub mod linear;
pub mod params;
pub mod simulation;
pub mod stiffness;

pub use equilibrium::static_equilibrium;
pub use forces::{Equilibrium, Evaluation, Inputs, State};
pub use params::{wear_factors, Correction, Params, TanhMode, KNEE_VELOCITY};
pub use simulation::{first_refused_input, simulate, InputSeries, Model, Outputs, Trajectory};

/// Why the model refused a request. Values, never panics; the FMI layers log the message and
/// return an error status.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ModelError {
    /// A parameter set that describes no physical quarter car.
    #[error("non-physical parameters: {0}")]
    NonPhysical(String),
    /// The parameters admit no static equilibrium.
    #[error("no static equilibrium: {0}")]
    NoEquilibrium(String),
    /// The state left the physical range or became non-finite.
    #[error("diverged: {0}")]
    Diverged(String),
    /// A non-finite input, step size or state was given.
    #[error("bad input: {0}")]
    BadInput(String),
}
