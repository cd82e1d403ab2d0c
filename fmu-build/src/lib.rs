//! fmu-build: packages the qcar library as the QuarterCar FMI 2.0 and FMI 3.0 FMUs, the
//! SkyhookController library as its two FMUs, and both into the co-simulation SSP archives. The
//! library part (what goes into an archive, and how it is zipped) is separate from the command
//! line so that tests can check the contents without a release build.

pub mod controller;
pub mod documentation;
pub mod licenses;
pub mod package;
pub mod ssp;
pub mod ssv;
