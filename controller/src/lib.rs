//! The SkyhookController: a small active-suspension controller FMU that sits beside the
//! QuarterCar FMU in a co-simulation. It reads the body and wheel velocities and writes the
//! actuator force
//!
//! `actuator_force = clamp(-c_sky * body_vel + c_ground * wheel_vel, -force.max, force.max)`
//!
//! This crate is the part without FFI: the law ([`law`]), the one variable table
//! ([`variables`]) and both `modelDescription.xml` files generated from it
//! ([`model_description`]). The FMI 2.0 / 3.0 Co-Simulation exports are the separate crate
//! `controller/fmu` (`qcar-controller-fmu`): a library that exports `fmi2DoStep` and friends
//! cannot be linked next to the QuarterCar library (fmu-build links both tables), so the exports
//! live in a crate that nothing else links.

pub mod law;
pub mod model_description;
pub mod variables;
