//! qcar: the nonlinear quarter car of the seed paper with service-life degradation, as a pure
//! model core ([`model`]), one variable table ([`variables`]), parameter files ([`paramfile`]) and
//! the FMI 2.0 / 3.0 adapters (`fmi`, exported from the cdylib).

pub mod comfort;
pub mod control;
pub mod diagnosis;
pub mod fmi;
pub mod model;
pub mod model_description;
pub mod modes;
pub mod output;
pub mod paramfile;
pub mod plot;
pub mod ride;
pub mod road;
pub mod spectral;
pub mod study;
pub mod timeseries;
pub mod variables;
