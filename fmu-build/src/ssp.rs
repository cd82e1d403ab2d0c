//! The co-simulation archives `QuarterCarSkyhook-fmi2.ssp` and `-fmi3.ssp` (SSP 1.0): the one
//! system structure `cosim/SystemStructure.ssd`, unchanged, with the QuarterCar and
//! SkyhookController FMUs of one FMI version under the names it gives them
//! (`resources/QuarterCar.fmu`, `resources/SkyhookController.fmu`) and the parameter sets of
//! both (`resources/*.ssv`), so that the same description serves both versions.

use qcar::model::params::PARAMETER_SETS;
use qcar::model::Params;

use crate::controller;
use crate::package::{Entry, FmiVersion};
use crate::ssv::parameter_set;

/// The system structure, as committed (the connections are written once, there).
pub const SYSTEM_STRUCTURE: &str = include_str!("../../cosim/SystemStructure.ssd");
/// Its name inside the archive (the one SSP tools look for).
pub const SSD_NAME: &str = "SystemStructure.ssd";
/// The component sources the description names.
pub const CAR_SOURCE: &str = "resources/QuarterCar.fmu";
pub const CONTROLLER_SOURCE: &str = "resources/SkyhookController.fmu";

pub fn file_name(version: FmiVersion) -> String {
    match version {
        FmiVersion::Fmi2 => "QuarterCarSkyhook-fmi2.ssp".to_string(),
        FmiVersion::Fmi3 => "QuarterCarSkyhook-fmi3.ssp".to_string(),
    }
}

/// Every file of the archive, given the two FMUs (zip bytes) of one FMI version.
pub fn contents(car_fmu: &[u8], controller_fmu: &[u8]) -> Vec<Entry> {
    let mut entries = vec![
        Entry::text(SSD_NAME.into(), SYSTEM_STRUCTURE.into()),
        Entry {
            path: CAR_SOURCE.into(),
            data: car_fmu.to_vec(),
            executable: false,
        },
        Entry {
            path: CONTROLLER_SOURCE.into(),
            data: controller_fmu.to_vec(),
            executable: false,
        },
    ];
    for name in PARAMETER_SETS {
        let params = Params::named(name).expect("PARAMETER_SETS names built-in sets");
        entries.push(Entry::text(
            format!("resources/{name}.ssv"),
            parameter_set(name, &params),
        ));
    }
    for (name, gains) in controller::PARAMETER_SETS {
        entries.push(Entry::text(
            format!("resources/{name}.ssv"),
            controller::parameter_set(name, &gains),
        ));
    }
    entries
}
