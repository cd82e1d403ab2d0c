//! The one variable table: names, value references, types, causality, variability, units, ranges
//! and descriptions of every FMI variable. The FMI layers, both `modelDescription.xml` files, the
//! parameter files and the documentation are all derived from it.

use crate::model::integrator::MAX_VELOCITY;
use crate::model::{Inputs, Params, TanhMode};

/// FMI model identifier: the shared library's name inside the FMU (`QuarterCar.so`).
pub const MODEL_IDENTIFIER: &str = "QuarterCar";
/// FMI 2 `guid` and FMI 3 `instantiationToken`. Change it whenever the variable table changes
/// incompatibly (value references, types), so an FMU never runs a foreign description.
pub const INSTANTIATION_TOKEN: &str = "{6f0b7d2e-1c4a-4a8e-9a51-7a3c2d9e0b13}";
/// Model version written into both descriptions.
pub const MODEL_VERSION: &str = env!("CARGO_PKG_VERSION");

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    /// FMI 2 `Real`, FMI 3 `Float64`.
    Real,
    /// FMI 2 `Integer`, FMI 3 `Int32`.
    Integer,
    Boolean,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Independent,
    Parameter,
    Input,
    Output,
    Local,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    Fixed,
    Tunable,
    Continuous,
}

/// Where a variable's value lives in an instance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    Time,
    Param(Param),
    Input(Input),
    /// Index into [`crate::model::Outputs::NAMES`].
    Output(usize),
    /// Continuous state `i` that is not an output (the actuator's lag state).
    State(usize),
    /// Derivative of continuous state `i` (`[z1, v1, z2, v2, Fa]` order).
    Derivative(usize),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    RoadHeight,
    RoadVelocity,
    ActuatorForce,
}

impl Input {
    /// Every input, in the variable table's order.
    pub const ALL: [Input; 3] = [Input::RoadHeight, Input::RoadVelocity, Input::ActuatorForce];
}

/// Every parameter of model.md.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Param {
    M1,
    M2,
    C1,
    C2,
    C3,
    C4,
    C5,
    X1,
    X2,
    X3,
    X4,
    X5,
    X6,
    SigmaDz,
    TanhMode,
    K1,
    K2,
    K3,
    Gravity,
    SolverStep,
    FrictionForce,
    FrictionVEps,
    BumpStopGap,
    BumpStopStiffness,
    TireLiftOff,
    TireDamping,
    PayloadMass,
    ActuatorGain,
    ActuatorLag,
    TopMountStiffness,
    TopMountDamping,
    CorrectionSuspD2,
    CorrectionSuspD3,
    CorrectionSuspV2,
    CorrectionSuspV3,
    CorrectionSuspDv,
    CorrectionTireD2,
    CorrectionTireD3,
    CorrectionSuspVc,
    CorrectionSuspKc,
    CorrectionSuspKr,
}

impl Param {
    /// The value as the FMI layer exchanges it (Booleans and Integers as 0/1 codes).
    pub fn get(self, p: &Params) -> f64 {
        match self {
            Param::M1 => p.m1,
            Param::M2 => p.m2,
            Param::C1 => p.c1,
            Param::C2 => p.c2,
            Param::C3 => p.c3,
            Param::C4 => p.c4,
            Param::C5 => p.c5,
            Param::X1 => p.x1,
            Param::X2 => p.x2,
            Param::X3 => p.x3,
            Param::X4 => p.x4,
            Param::X5 => p.x5,
            Param::X6 => p.x6,
            Param::SigmaDz => p.sigma_dz,
            Param::TanhMode => p.tanh_mode.code() as f64,
            Param::K1 => p.k1,
            Param::K2 => p.k2,
            Param::K3 => p.k3,
            Param::Gravity => p.gravity,
            Param::SolverStep => p.solver_step,
            Param::FrictionForce => p.friction_force,
            Param::FrictionVEps => p.friction_v_eps,
            Param::BumpStopGap => p.bump_stop_gap,
            Param::BumpStopStiffness => p.bump_stop_stiffness,
            Param::TireLiftOff => f64::from(u8::from(p.tire_lift_off)),
            Param::TireDamping => p.tire_damping,
            Param::PayloadMass => p.payload_mass,
            Param::ActuatorGain => p.actuator_gain,
            Param::ActuatorLag => p.actuator_lag,
            Param::TopMountStiffness => p.top_mount_stiffness,
            Param::TopMountDamping => p.top_mount_damping,
            Param::CorrectionSuspD2 => p.correction.susp_d2,
            Param::CorrectionSuspD3 => p.correction.susp_d3,
            Param::CorrectionSuspV2 => p.correction.susp_v2,
            Param::CorrectionSuspV3 => p.correction.susp_v3,
            Param::CorrectionSuspDv => p.correction.susp_dv,
            Param::CorrectionTireD2 => p.correction.tire_d2,
            Param::CorrectionTireD3 => p.correction.tire_d3,
            Param::CorrectionSuspVc => p.correction.susp_vc,
            Param::CorrectionSuspKc => p.correction.susp_kc,
            Param::CorrectionSuspKr => p.correction.susp_kr,
        }
    }

    /// Sets the value; the Integer and Boolean parameters accept only their codes. Physical
    /// validity of the whole set is checked separately ([`Params::validate`]).
    pub fn set(self, p: &mut Params, v: f64) -> Result<(), String> {
        let slot = match self {
            Param::TanhMode => {
                p.tanh_mode = TanhMode::from_code(v as i64)
                    .filter(|_| v.fract() == 0.0)
                    .ok_or_else(|| {
                        format!("damper.tanh_mode must be 0 (tanh) or 1 (cubic), got {v}")
                    })?;
                return Ok(());
            }
            Param::TireLiftOff => {
                p.tire_lift_off = match v {
                    0.0 => false,
                    1.0 => true,
                    _ => return Err(format!("tire.lift_off must be 0 or 1, got {v}")),
                };
                return Ok(());
            }
            Param::M1 => &mut p.m1,
            Param::M2 => &mut p.m2,
            Param::C1 => &mut p.c1,
            Param::C2 => &mut p.c2,
            Param::C3 => &mut p.c3,
            Param::C4 => &mut p.c4,
            Param::C5 => &mut p.c5,
            Param::X1 => &mut p.x1,
            Param::X2 => &mut p.x2,
            Param::X3 => &mut p.x3,
            Param::X4 => &mut p.x4,
            Param::X5 => &mut p.x5,
            Param::X6 => &mut p.x6,
            Param::SigmaDz => &mut p.sigma_dz,
            Param::K1 => &mut p.k1,
            Param::K2 => &mut p.k2,
            Param::K3 => &mut p.k3,
            Param::Gravity => &mut p.gravity,
            Param::SolverStep => &mut p.solver_step,
            Param::FrictionForce => &mut p.friction_force,
            Param::FrictionVEps => &mut p.friction_v_eps,
            Param::BumpStopGap => &mut p.bump_stop_gap,
            Param::BumpStopStiffness => &mut p.bump_stop_stiffness,
            Param::TireDamping => &mut p.tire_damping,
            Param::PayloadMass => &mut p.payload_mass,
            Param::ActuatorGain => &mut p.actuator_gain,
            Param::ActuatorLag => &mut p.actuator_lag,
            Param::TopMountStiffness => &mut p.top_mount_stiffness,
            Param::TopMountDamping => &mut p.top_mount_damping,
            Param::CorrectionSuspD2 => &mut p.correction.susp_d2,
            Param::CorrectionSuspD3 => &mut p.correction.susp_d3,
            Param::CorrectionSuspV2 => &mut p.correction.susp_v2,
            Param::CorrectionSuspV3 => &mut p.correction.susp_v3,
            Param::CorrectionSuspDv => &mut p.correction.susp_dv,
            Param::CorrectionTireD2 => &mut p.correction.tire_d2,
            Param::CorrectionTireD3 => &mut p.correction.tire_d3,
            Param::CorrectionSuspVc => &mut p.correction.susp_vc,
            Param::CorrectionSuspKc => &mut p.correction.susp_kc,
            Param::CorrectionSuspKr => &mut p.correction.susp_kr,
        };
        *slot = v;
        Ok(())
    }
}

/// One FMI variable.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variable {
    pub name: &'static str,
    pub vr: u32,
    pub ty: VarType,
    pub causality: Causality,
    pub variability: Variability,
    pub slot: Slot,
    /// Unit name, one of [`UNITS`].
    pub unit: Option<&'static str>,
    /// Display unit, one of the unit's display units.
    pub display_unit: Option<&'static str>,
    pub min: Option<f64>,
    pub max: Option<f64>,
    pub description: &'static str,
}

/// A unit with its SI base-unit exponents and display units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Unit {
    pub name: &'static str,
    /// Exponents of kg, m, s.
    pub kg: i32,
    pub m: i32,
    pub s: i32,
    /// Display units: (name, factor) with `display = factor * value`.
    pub display: &'static [(&'static str, f64)],
}

/// Standard gravity, for the `g` display unit of accelerations.
pub const STANDARD_GRAVITY: f64 = 9.80665;

pub const UNITS: &[Unit] = &[
    Unit {
        name: "s",
        kg: 0,
        m: 0,
        s: 1,
        display: &[],
    },
    Unit {
        name: "kg",
        kg: 1,
        m: 0,
        s: 0,
        display: &[],
    },
    Unit {
        name: "m",
        kg: 0,
        m: 1,
        s: 0,
        display: &[("mm", 1000.0)],
    },
    Unit {
        name: "m/s",
        kg: 0,
        m: 1,
        s: -1,
        display: &[("mm/s", 1000.0)],
    },
    Unit {
        name: "m/s2",
        kg: 0,
        m: 1,
        s: -2,
        display: &[("g", 1.0 / STANDARD_GRAVITY)],
    },
    Unit {
        name: "N",
        kg: 1,
        m: 1,
        s: -2,
        display: &[],
    },
    Unit {
        name: "N/m",
        kg: 1,
        m: 0,
        s: -2,
        display: &[("N/mm", 0.001)],
    },
    Unit {
        name: "N/m2",
        kg: 1,
        m: -1,
        s: -2,
        display: &[],
    },
    Unit {
        name: "N/m3",
        kg: 1,
        m: -2,
        s: -2,
        display: &[],
    },
    Unit {
        name: "N/s",
        kg: 1,
        m: 1,
        s: -3,
        display: &[],
    },
    Unit {
        name: "N.s3/m3",
        kg: 1,
        m: -2,
        s: 1,
        display: &[],
    },
    Unit {
        name: "N.s/m2",
        kg: 1,
        m: -1,
        s: -1,
        display: &[],
    },
    Unit {
        name: "N.s/m",
        kg: 1,
        m: 0,
        s: -1,
        display: &[],
    },
    Unit {
        name: "N.s2/m2",
        kg: 1,
        m: -1,
        s: 0,
        display: &[],
    },
];

const fn var(
    name: &'static str,
    vr: u32,
    causality: Causality,
    variability: Variability,
    slot: Slot,
    unit: Option<&'static str>,
    description: &'static str,
) -> Variable {
    Variable {
        name,
        vr,
        ty: VarType::Real,
        causality,
        variability,
        slot,
        unit,
        display_unit: None,
        min: None,
        max: None,
        description,
    }
}

const fn output(
    name: &'static str,
    vr: u32,
    index: usize,
    unit: &'static str,
    description: &'static str,
) -> Variable {
    let display_unit = match unit.as_bytes() {
        b"m" => Some("mm"),
        b"m/s2" => Some("g"),
        _ => None,
    };
    Variable {
        display_unit,
        ..var(
            name,
            vr,
            Causality::Output,
            Variability::Continuous,
            Slot::Output(index),
            Some(unit),
            description,
        )
    }
}

const fn param(
    name: &'static str,
    vr: u32,
    p: Param,
    variability: Variability,
    unit: Option<&'static str>,
    min: Option<f64>,
    description: &'static str,
) -> Variable {
    Variable {
        min,
        ..var(
            name,
            vr,
            Causality::Parameter,
            variability,
            Slot::Param(p),
            unit,
            description,
        )
    }
}

use Variability::{Fixed, Tunable};

/// The declared minimum of a quantity that must be positive but has no physical lower bound of
/// its own (a length scale, a velocity scale, gravity).
const POS: Option<f64> = Some(1e-9);
const NONNEG: Option<f64> = Some(0.0);

/// Declared minimum of `m1` and `m2` \[kg\]: 10 g is no vehicle, not even a scale model. Above it an
/// acceleration `F / m` is finite for every force below about 1e306 N (`5e-324` kg made
/// `wheel_accel` -inf).
pub const MIN_MASS: f64 = 0.01;
/// Declared minimum of `solver.step` \[s\]: a 1 s communication step is then 10^6 RK4 substeps,
/// about 0.25 s of CPU on the project's machine (measured; `1e-9` took over 100 s, a hang for an
/// importer). The FMI layer's cap on substeps per call is the same 10^6.
pub const MIN_SOLVER_STEP: f64 = 1e-6;
/// Declared range of `road_height` \[m\], either sign: the road is measured from the static
/// equilibrium at initialization, and a road more than 1 km above or below it is not a road
/// profile (`1e300` made every output NaN).
pub const MAX_ROAD_HEIGHT: f64 = 1e3;
/// Declared range of `actuator_force` \[N\], either sign: 1 MN (100 tonnes-force) between a quarter
/// car's body and wheel is no actuator.
pub const MAX_ACTUATOR_COMMAND: f64 = 1e6;
/// Declared range of `actuator.gain` \[1\], either sign. With [`MAX_ACTUATOR_COMMAND`] it bounds the
/// applied force `|gain * actuator_force|` by [`crate::model::integrator::MAX_APPLIED_FORCE`].
pub const MAX_ACTUATOR_GAIN: f64 = 1e3;

const fn range(max: f64) -> (Option<f64>, Option<f64>) {
    (Some(-max), Some(max))
}

/// Every variable, in value-reference order. Outputs follow model.md's list; `Outputs::NAMES`
/// gives the same order.
pub const VARIABLES: &[Variable] = &[
    var("time", 0, Causality::Independent, Variability::Continuous, Slot::Time, Some("s"), "Simulation time"),
    output("body_accel", 1, 0, "m/s2", "Body (sprung mass) vertical acceleration z2'', gravity removed, up positive"),
    output("wheel_accel", 2, 1, "m/s2", "Wheel (unsprung mass) vertical acceleration z1'', gravity removed, up positive"),
    output("body_pos", 3, 2, "m", "Body displacement z2 from the static equilibrium, up positive (state)"),
    output("wheel_pos", 4, 3, "m", "Wheel displacement z1 from the static equilibrium, up positive (state)"),
    output("body_vel", 5, 4, "m/s", "Body vertical velocity v2, up positive (state)"),
    output("wheel_vel", 6, 5, "m/s", "Wheel vertical velocity v1, up positive (state)"),
    output("susp_travel", 7, 6, "m", "Suspension travel z2 - z1, positive in rebound"),
    output("tire_compression", 8, 7, "m", "Total tire compression D = D0 + q - z1, > 0 in contact"),
    output("spring_force", 9, 8, "N", "Spring force Fs = k1*(c1*s + c2*s^3), compression positive"),
    output("damper_force", 10, 9, "N", "Damper force Fd (eq. 5 with k2), compression positive"),
    output("tire_force", 11, 10, "N", "Total tire force Ftire (eq. 6 with k3, tire damping, lift-off clamp)"),
    output("susp_force", 12, 11, "N", "Total suspension force Fs + Fd + Ff + Fb + Fa + Fc (Fc: the correction terms), pushing body and wheel apart"),
    var("actuator_applied_force", 13, Causality::Local, Variability::Continuous, Slot::State(4), Some("N"), "Applied actuator force Fa (state of the actuator lag: lag*Fa' = gain*actuator_force - Fa; equal to gain*actuator_force and unused while actuator.lag = 0)"),
    var("top_mount_deflection", 14, Causality::Local, Variability::Continuous, Slot::State(5), Some("m"), "Compression of the damper's top mount (state; unused while top_mount.stiffness = 0, a rigid mount)"),
    Variable {
        min: range(MAX_ROAD_HEIGHT).0,
        max: range(MAX_ROAD_HEIGHT).1,
        ..var("road_height", 20, Causality::Input, Variability::Continuous, Slot::Input(Input::RoadHeight), Some("m"), "Road height q under the tire, up positive")
    },
    Variable {
        min: range(MAX_VELOCITY).0,
        max: range(MAX_VELOCITY).1,
        ..var("road_velocity", 21, Causality::Input, Variability::Continuous, Slot::Input(Input::RoadVelocity), Some("m/s"), "Road vertical velocity dq/dt (feeds tire damping only)")
    },
    Variable {
        min: range(MAX_ACTUATOR_COMMAND).0,
        max: range(MAX_ACTUATOR_COMMAND).1,
        ..var("actuator_force", 22, Causality::Input, Variability::Continuous, Slot::Input(Input::ActuatorForce), Some("N"), "Active-suspension force between body and wheel, positive pushing them apart")
    },
    var("der(wheel_pos)", 30, Causality::Local, Variability::Continuous, Slot::Derivative(0), Some("m/s"), "Derivative of wheel_pos"),
    var("der(wheel_vel)", 31, Causality::Local, Variability::Continuous, Slot::Derivative(1), Some("m/s2"), "Derivative of wheel_vel"),
    var("der(body_pos)", 32, Causality::Local, Variability::Continuous, Slot::Derivative(2), Some("m/s"), "Derivative of body_pos"),
    var("der(body_vel)", 33, Causality::Local, Variability::Continuous, Slot::Derivative(3), Some("m/s2"), "Derivative of body_vel"),
    var("der(actuator_applied_force)", 34, Causality::Local, Variability::Continuous, Slot::Derivative(4), Some("N/s"), "Derivative of actuator_applied_force (0 while actuator.lag = 0)"),
    var("der(top_mount_deflection)", 35, Causality::Local, Variability::Continuous, Slot::Derivative(5), Some("m/s"), "Derivative of top_mount_deflection (0 while top_mount.stiffness = 0)"),
    param("m1", 100, Param::M1, Fixed, Some("kg"), Some(MIN_MASS), "Unsprung mass (wheel, quarter car)"),
    param("m2", 101, Param::M2, Fixed, Some("kg"), Some(MIN_MASS), "Sprung mass (body, quarter car), without payload"),
    param("spring.c1", 102, Param::C1, Tunable, Some("N/m"), None, "Spring linear stiffness (eq. 4)"),
    param("spring.c2", 103, Param::C2, Tunable, Some("N/m3"), None, "Spring cubic stiffness (eq. 4)"),
    param("tire.c3", 104, Param::C3, Tunable, Some("N/m"), None, "Tire linear radial stiffness (eq. 6)"),
    param("tire.c4", 105, Param::C4, Tunable, Some("N/m2"), None, "Tire quadratic radial stiffness (eq. 6)"),
    param("tire.c5", 106, Param::C5, Tunable, Some("N/m3"), None, "Tire cubic radial stiffness (eq. 6)"),
    param("damper.x1", 107, Param::X1, Tunable, Some("N"), None, "Damper constant force term (eq. 5)"),
    param("damper.x2", 108, Param::X2, Tunable, Some("N.s/m"), None, "Damper linear coefficient in compression (eq. 5)"),
    param("damper.x3", 109, Param::X3, Tunable, Some("N.s/m"), None, "Damper linear coefficient in rebound (eq. 5)"),
    param("damper.x4", 110, Param::X4, Tunable, Some("N.s2/m2"), None, "Damper quadratic coefficient, times sdot*|sdot| (eq. 5)"),
    param("damper.x5", 111, Param::X5, Tunable, None, None, "Damper position factor, constant part (eq. 5)"),
    param("damper.x6", 112, Param::X6, Tunable, None, None, "Damper position factor, tanh part (eq. 5)"),
    param("damper.sigma_dz", 113, Param::SigmaDz, Tunable, Some("m"), POS, "Standard deviation of suspension travel scaling the tanh argument (eq. 5)"),
    Variable {
        ty: VarType::Integer,
        min: Some(0.0),
        max: Some(1.0),
        ..param("damper.tanh_mode", 114, Param::TanhMode, Fixed, None, None, "Damper position shape: 0 exact tanh, 1 the paper's cubic u - u^3/3 (valid for |u| < 1)")
    },
    param("degradation.k1", 115, Param::K1, Tunable, None, NONNEG, "Spring degradation factor (1 new, 0.95 after 200 000 km)"),
    param("degradation.k2", 116, Param::K2, Tunable, None, NONNEG, "Damper degradation factor (1 new, 0.83 after 200 000 km)"),
    param("degradation.k3", 117, Param::K3, Tunable, None, NONNEG, "Tire degradation factor (1 new, 0.70 after 200 000 km)"),
    param("gravity", 118, Param::Gravity, Fixed, Some("m/s2"), POS, "Gravitational acceleration"),
    param("solver.step", 119, Param::SolverStep, Fixed, Some("s"), Some(MIN_SOLVER_STEP), "Largest RK4 substep inside a communication step"),
    param("friction.force", 120, Param::FrictionForce, Tunable, Some("N"), NONNEG, "Strut dry friction force Fc (smoothed by tanh(sdot/v_eps))"),
    param("friction.v_eps", 121, Param::FrictionVEps, Tunable, Some("m/s"), POS, "Strut friction smoothing velocity"),
    param("bump_stop.gap", 122, Param::BumpStopGap, Tunable, Some("m"), NONNEG, "Free compression travel from the static equilibrium before the bump stop"),
    param("bump_stop.stiffness", 123, Param::BumpStopStiffness, Tunable, Some("N/m"), NONNEG, "Bump stop stiffness kb"),
    Variable {
        ty: VarType::Boolean,
        ..param("tire.lift_off", 124, Param::TireLiftOff, Tunable, None, None, "Clamp the total tire force to >= 0 so the wheel can leave the road")
    },
    param("tire.damping", 125, Param::TireDamping, Tunable, Some("N.s/m"), NONNEG, "Tire damping coefficient ct"),
    param("payload.mass", 126, Param::PayloadMass, Tunable, Some("kg"), None, "Payload (passengers, luggage) added to the sprung mass; negative for a body lighter than m2, down to -0.5*m2"),
    Variable {
        max: range(MAX_ACTUATOR_GAIN).1,
        ..param("actuator.gain", 127, Param::ActuatorGain, Tunable, None, range(MAX_ACTUATOR_GAIN).0, "Actuator gain: the applied force follows actuator.gain * actuator_force (either sign)")
    },
    param("actuator.lag", 128, Param::ActuatorLag, Tunable, Some("s"), NONNEG, "Actuator first-order lag time constant (0: the force is applied at once)"),
    param("top_mount.stiffness", 129, Param::TopMountStiffness, Tunable, Some("N/m"), NONNEG, "Compliant damper top mount: series stiffness between damper and body (0: rigid)"),
    param("top_mount.damping", 130, Param::TopMountDamping, Tunable, Some("N.s/m"), NONNEG, "Compliant damper top mount: series damping between damper and body (with top_mount.stiffness > 0)"),
    param("correction.susp_d2", 131, Param::CorrectionSuspD2, Tunable, Some("N/m2"), None, "Generic suspension-force correction: coefficient of d^2 (d = z1 - z2)"),
    param("correction.susp_d3", 132, Param::CorrectionSuspD3, Tunable, Some("N/m3"), None, "Generic suspension-force correction: coefficient of d^3"),
    param("correction.susp_v2", 133, Param::CorrectionSuspV2, Tunable, Some("N.s2/m2"), None, "Generic suspension-force correction: coefficient of sdot*|sdot|"),
    param("correction.susp_v3", 134, Param::CorrectionSuspV3, Tunable, Some("N.s3/m3"), None, "Generic suspension-force correction: coefficient of sdot^3"),
    param("correction.susp_dv", 135, Param::CorrectionSuspDv, Tunable, Some("N.s/m2"), None, "Generic suspension-force correction: coefficient of d*sdot"),
    param("correction.tire_d2", 136, Param::CorrectionTireD2, Tunable, Some("N/m2"), None, "Generic tire-force correction: coefficient of (q - z1)^2"),
    param("correction.tire_d3", 137, Param::CorrectionTireD3, Tunable, Some("N/m3"), None, "Generic tire-force correction: coefficient of (q - z1)^3"),
    param("correction.susp_vc", 138, Param::CorrectionSuspVc, Tunable, Some("N.s/m"), None, "Generic suspension-force correction: coefficient of max(sdot, 0), the compression side's slope"),
    param("correction.susp_kc", 139, Param::CorrectionSuspKc, Tunable, Some("N"), None, "Generic suspension-force correction: coefficient of tanh(max(sdot, 0) / 0.1 m/s), a compression-side valve knee"),
    param("correction.susp_kr", 140, Param::CorrectionSuspKr, Tunable, Some("N"), None, "Generic suspension-force correction: coefficient of tanh(min(sdot, 0) / 0.1 m/s), a rebound-side valve knee"),
];

/// The variable with value reference `vr`.
pub fn by_vr(vr: u32) -> Option<&'static Variable> {
    VARIABLES.iter().find(|v| v.vr == vr)
}

/// The variable named `name`.
pub fn by_name(name: &str) -> Option<&'static Variable> {
    VARIABLES.iter().find(|v| v.name == name)
}

impl Variable {
    /// Checks `x` against the variable's declared range (the `min` and `max` of both
    /// modelDescriptions): finite, and `min <= x <= max` where declared. The one range check of
    /// the project: the FMI setters, [`Params::validate`], [`check_inputs`] and the FMU state's
    /// deserialization all call it. The message names the variable, the value and the bound.
    #[inline]
    pub fn check_range(&self, x: f64) -> Result<(), String> {
        // This runs at every simulation step: the message is made only when the check fails.
        let below = self.min.is_some_and(|min| x < min);
        let above = self.max.is_some_and(|max| x > max);
        if x.is_finite() && !below && !above {
            Ok(())
        } else {
            Err(self.range_message(x))
        }
    }

    #[cold]
    #[inline(never)]
    fn range_message(&self, x: f64) -> String {
        let unit = self.unit.map(|u| format!(" {u}")).unwrap_or_default();
        if !x.is_finite() {
            return format!("{} = {x} is not finite", self.name);
        }
        match (self.min, self.max) {
            (Some(min), _) if x < min => format!(
                "{} = {}{unit} is below its declared minimum {}{unit}",
                self.name,
                show(x),
                show(min)
            ),
            (_, Some(max)) => format!(
                "{} = {}{unit} is above its declared maximum {}{unit}",
                self.name,
                show(x),
                show(max)
            ),
            _ => unreachable!("range_message is called for a value out of range"),
        }
    }
}

/// A number for a message: plain between 1e-3 and 1e6, in exponent form outside (`5e-324`, not
/// 324 digits).
pub fn show(x: f64) -> String {
    if x == 0.0 || (1e-3..1e6).contains(&x.abs()) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

/// The variable of an input.
pub fn input_variable(input: Input) -> &'static Variable {
    VARIABLES
        .iter()
        .find(|v| v.slot == Slot::Input(input))
        .expect("every input is in the table")
}

/// The value of an input.
pub fn input_value(u: &Inputs, input: Input) -> f64 {
    match input {
        Input::RoadHeight => u.road_height,
        Input::RoadVelocity => u.road_velocity,
        Input::ActuatorForce => u.actuator_force,
    }
}

/// Checks every input against its declared range ([`Variable::check_range`]).
pub fn check_inputs(u: &Inputs) -> Result<(), String> {
    // Looked up once: the core checks the inputs at every communication step.
    static VARIABLES_OF_INPUTS: std::sync::OnceLock<[&'static Variable; 3]> =
        std::sync::OnceLock::new();
    let variables = VARIABLES_OF_INPUTS.get_or_init(|| Input::ALL.map(input_variable));
    for (input, variable) in Input::ALL.into_iter().zip(variables) {
        variable.check_range(input_value(u, input))?;
    }
    Ok(())
}

/// The parameters, in table order.
pub fn parameters() -> impl Iterator<Item = (&'static Variable, Param)> {
    VARIABLES.iter().filter_map(|v| match v.slot {
        Slot::Param(p) => Some((v, p)),
        _ => None,
    })
}

/// A variable's start value: the `plausible` set for parameters, 0 for inputs.
pub fn start_value(v: &Variable) -> Option<f64> {
    match v.slot {
        Slot::Param(p) => Some(p.get(&Params::plausible())),
        Slot::Input(_) => Some(0.0),
        _ => None,
    }
}

/// The parameter named `name`, or why there is none.
pub fn parameter(name: &str) -> Result<Param, String> {
    match by_name(name) {
        Some(Variable {
            slot: Slot::Param(p),
            ..
        }) => Ok(*p),
        Some(_) => Err(format!("'{name}' is not a parameter")),
        None => Err(format!("unknown parameter '{name}'")),
    }
}

/// Applies `name = value` to a parameter set (parameter files, FMI start values).
pub fn set_parameter(params: &mut Params, name: &str, value: f64) -> Result<(), String> {
    parameter(name)?.set(params, value)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Outputs;
    use std::collections::HashSet;

    #[test]
    fn names_and_value_references_are_unique() {
        let names: HashSet<_> = VARIABLES.iter().map(|v| v.name).collect();
        let vrs: HashSet<_> = VARIABLES.iter().map(|v| v.vr).collect();
        assert_eq!(names.len(), VARIABLES.len());
        assert_eq!(vrs.len(), VARIABLES.len());
    }

    #[test]
    fn outputs_match_the_model_order() {
        for (i, name) in Outputs::NAMES.iter().enumerate() {
            assert_eq!(by_name(name).unwrap().slot, Slot::Output(i), "{name}");
        }
    }

    #[test]
    fn every_unit_is_defined_and_every_parameter_round_trips() {
        for v in VARIABLES {
            if let Some(u) = v.unit {
                let unit = UNITS
                    .iter()
                    .find(|x| x.name == u)
                    .unwrap_or_else(|| panic!("unit {u}"));
                if let Some(d) = v.display_unit {
                    assert!(unit.display.iter().any(|(n, _)| *n == d), "{} {d}", v.name);
                }
            }
        }
        let mut p = Params::paper_table1();
        for (v, param) in parameters() {
            let value = param.get(&p);
            param.set(&mut p, value).unwrap();
            assert_eq!(param.get(&p), value, "{}", v.name);
        }
        assert_eq!(p, Params::paper_table1());
        assert_eq!(parameters().count(), 41);
    }
}
