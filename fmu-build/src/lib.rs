//! fmu-build: packages the qcar library as the QuarterCar FMI 2.0 and FMI 3.0 FMUs. The library
//! part (what goes into an FMU, and how it is zipped) is separate from the command line so that
//! tests can check an FMU's contents without a release build.

pub mod documentation;
pub mod licenses;
pub mod package;
pub mod ssv;
