//! The controller's one variable table: names, value references, causality, variability, units,
//! ranges, start values and descriptions. The FMI layers (`controller/fmu`), both
//! `modelDescription.xml` files, the SSP parameter set of fmu-build and the SSP system
//! structure's connectors all come from it.

use crate::law::{Gains, DEFAULT_GAINS};

/// FMI model identifier: the shared library's name inside the FMU (`SkyhookController.so`).
pub const MODEL_IDENTIFIER: &str = "SkyhookController";
/// FMI 2 `guid` and FMI 3 `instantiationToken`. Change it whenever the table changes
/// incompatibly (value references, types), so the library never runs a foreign description.
pub const INSTANTIATION_TOKEN: &str = "{3d6e1f0a-9b47-4c1e-8f2a-5b7c0d4e9a31}";
/// Model version written into both descriptions.
pub const MODEL_VERSION: &str = env!("CARGO_PKG_VERSION");

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Independent,
    Parameter,
    Input,
    Output,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    Tunable,
    Continuous,
}

/// Where a variable's value lives in an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    Time,
    BodyVel,
    WheelVel,
    ActuatorForce,
    CSky,
    CGround,
    ForceMax,
}

/// One FMI variable (all are Real / Float64).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variable {
    pub name: &'static str,
    pub vr: u32,
    pub causality: Causality,
    pub variability: Variability,
    pub slot: Slot,
    pub unit: Option<&'static str>,
    /// Start value (inputs and parameters; `None` for the output and time).
    pub start: Option<f64>,
    pub min: Option<f64>,
    pub description: &'static str,
}

/// A unit and its SI base-unit exponents.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unit {
    pub name: &'static str,
    pub kg: i32,
    pub m: i32,
    pub s: i32,
}

/// The units the table uses, in the order the descriptions list them.
pub const UNITS: [Unit; 4] = [
    Unit {
        name: "s",
        kg: 0,
        m: 0,
        s: 1,
    },
    Unit {
        name: "m/s",
        kg: 0,
        m: 1,
        s: -1,
    },
    Unit {
        name: "N",
        kg: 1,
        m: 1,
        s: -2,
    },
    Unit {
        name: "N.s/m",
        kg: 1,
        m: 0,
        s: -1,
    },
];

/// Every variable, in value-reference order (the FMI 2 index is the position + 1).
pub const VARIABLES: [Variable; 7] = [
    Variable {
        name: "time",
        vr: 0,
        causality: Causality::Independent,
        variability: Variability::Continuous,
        slot: Slot::Time,
        unit: Some("s"),
        start: None,
        min: None,
        description: "Simulation time",
    },
    Variable {
        name: "body_vel",
        vr: 1,
        causality: Causality::Input,
        variability: Variability::Continuous,
        slot: Slot::BodyVel,
        unit: Some("m/s"),
        start: Some(0.0),
        min: None,
        description: "Measured body (sprung mass) vertical velocity v2, up positive",
    },
    Variable {
        name: "wheel_vel",
        vr: 2,
        causality: Causality::Input,
        variability: Variability::Continuous,
        slot: Slot::WheelVel,
        unit: Some("m/s"),
        start: Some(0.0),
        min: None,
        description: "Measured wheel (unsprung mass) vertical velocity v1, up positive",
    },
    Variable {
        name: "actuator_force",
        vr: 3,
        causality: Causality::Output,
        variability: Variability::Continuous,
        slot: Slot::ActuatorForce,
        unit: Some("N"),
        start: None,
        min: None,
        description: "Commanded force between body and wheel, positive pushing them apart: \
                      clamp(-c_sky*body_vel + c_ground*wheel_vel, -force.max, force.max)",
    },
    Variable {
        name: "c_sky",
        vr: 10,
        causality: Causality::Parameter,
        variability: Variability::Tunable,
        slot: Slot::CSky,
        unit: Some("N.s/m"),
        start: Some(DEFAULT_GAINS.c_sky),
        min: Some(0.0),
        description: "Skyhook damping on the body's absolute velocity (0: no skyhook)",
    },
    Variable {
        name: "c_ground",
        vr: 11,
        causality: Causality::Parameter,
        variability: Variability::Tunable,
        slot: Slot::CGround,
        unit: Some("N.s/m"),
        start: Some(DEFAULT_GAINS.c_ground),
        min: Some(0.0),
        description: "Groundhook damping on the wheel's absolute velocity (0: no groundhook)",
    },
    Variable {
        name: "force.max",
        vr: 12,
        causality: Causality::Parameter,
        variability: Variability::Tunable,
        slot: Slot::ForceMax,
        unit: Some("N"),
        start: Some(DEFAULT_GAINS.force_max),
        min: Some(0.0),
        description: "Actuator force limit: |actuator_force| <= force.max",
    },
];

/// The variable with value reference `vr`.
pub fn by_vr(vr: u32) -> Option<&'static Variable> {
    VARIABLES.iter().find(|v| v.vr == vr)
}

/// The variable named `name`.
pub fn by_name(name: &str) -> Option<&'static Variable> {
    VARIABLES.iter().find(|v| v.name == name)
}

/// A parameter's value in `gains`, or `None` for a variable that is not a parameter.
pub fn gain(gains: &Gains, slot: Slot) -> Option<f64> {
    match slot {
        Slot::CSky => Some(gains.c_sky),
        Slot::CGround => Some(gains.c_ground),
        Slot::ForceMax => Some(gains.force_max),
        _ => None,
    }
}

/// Sets a parameter in `gains` after checking it; `Err` for a bad value or a non-parameter.
pub fn set_gain(gains: &mut Gains, slot: Slot, value: f64) -> Result<(), String> {
    let v = VARIABLES
        .iter()
        .find(|v| v.slot == slot)
        .expect("every slot has a variable");
    let field = match slot {
        Slot::CSky => &mut gains.c_sky,
        Slot::CGround => &mut gains.c_ground,
        Slot::ForceMax => &mut gains.force_max,
        _ => return Err(format!("{} is not a parameter", v.name)),
    };
    crate::law::check_gain(v.name, value)?;
    *field = value;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn value_references_and_names_are_unique_and_sorted() {
        for (i, v) in VARIABLES.iter().enumerate() {
            for w in &VARIABLES[i + 1..] {
                assert!(v.vr < w.vr, "{} before {}", v.name, w.name);
                assert_ne!(v.name, w.name);
                assert_ne!(v.slot, w.slot);
            }
            assert_eq!(by_vr(v.vr), Some(v));
            assert_eq!(by_name(v.name), Some(v));
            if let Some(unit) = v.unit {
                assert!(UNITS.iter().any(|u| u.name == unit), "{unit}");
            }
        }
    }

    #[test]
    fn the_parameters_start_at_the_default_gains_and_setters_check_them() {
        let mut g = Gains::default();
        for v in VARIABLES
            .iter()
            .filter(|v| v.causality == Causality::Parameter)
        {
            assert_eq!(gain(&g, v.slot), v.start, "{}", v.name);
            set_gain(&mut g, v.slot, 7.0).unwrap();
            assert_eq!(gain(&g, v.slot), Some(7.0));
            assert!(set_gain(&mut g, v.slot, -1.0).unwrap_err().contains(v.name));
            assert_eq!(
                gain(&g, v.slot),
                Some(7.0),
                "a refused value changes nothing"
            );
        }
        assert!(set_gain(&mut g, Slot::BodyVel, 1.0).is_err());
    }
}
