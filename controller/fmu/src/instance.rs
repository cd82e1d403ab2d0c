//! The one instance both FMI versions adapt: mode, parameters, held inputs, time, logger.

use qcar_controller::law::{actuator_force, Gains};
use qcar_controller::variables::{by_vr, gain, set_gain, Causality, Slot};

use crate::{refuse, Base, Failure, Guarded, Interface, Log, Mode, Outcome, Status, Version};

/// The instance of this Co-Simulation-only FMU: Instantiated, Initialization Mode, Step Mode,
/// Terminated, and Error after a panic (only getters, Reset and FreeInstance).
pub struct Instance {
    /// Live mark, version, interface, mode and log (the plumbing's guard checks them).
    pub base: Base,
    gains: Gains,
    body_vel: f64,
    wheel_vel: f64,
    time: f64,
}

impl Guarded for Instance {
    const LIVE: [u64; 2] = [
        0x5348_4b59_464d_4932, // "SHKYFMI2"
        0x5348_4b59_464d_4933, // "SHKYFMI3"
    ];

    fn base(&self) -> &Base {
        &self.base
    }

    fn base_mut(&mut self) -> &mut Base {
        &mut self.base
    }
}

impl Instance {
    pub fn new(version: Version, log: Log) -> Self {
        let mut inst = Self {
            base: Base::new(Self::LIVE, version, Interface::CoSimulation, log),
            gains: Gains::default(),
            body_vel: 0.0,
            wheel_vel: 0.0,
            time: 0.0,
        };
        inst.set_start_values();
        inst
    }

    fn set_start_values(&mut self) {
        self.gains = Gains::default();
        self.body_vel = 0.0;
        self.wheel_vel = 0.0;
        self.time = 0.0;
    }

    pub fn version(&self) -> Version {
        self.base.version()
    }

    pub fn mode(&self) -> Mode {
        self.base.mode
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    /// The start time (FMI 2 SetupExperiment, FMI 3 EnterInitializationMode).
    pub fn set_start_time(&mut self, start: f64) -> Outcome {
        if !start.is_finite() {
            return refuse(format!("startTime {start} is not finite"));
        }
        self.time = start;
        Ok(Status::Ok)
    }

    pub fn enter_initialization_mode(&mut self) -> Outcome {
        self.base.mode = Mode::InitializationMode;
        Ok(Status::Ok)
    }

    pub fn exit_initialization_mode(&mut self) -> Outcome {
        self.base.mode = Mode::StepMode;
        Ok(Status::Ok)
    }

    pub fn terminate(&mut self) -> Outcome {
        self.base.mode = Mode::Terminated;
        Ok(Status::Ok)
    }

    // The mode changes below are logged by the guard (logEvents).

    /// Back to Instantiated with every start value.
    pub fn reset(&mut self) -> Outcome {
        self.set_start_values();
        self.base.mode = Mode::Instantiated;
        Ok(Status::Ok)
    }

    /// A communication step: the controller has no state, so only the time advances; the
    /// output stays the law of the inputs held (set before the step).
    pub fn do_step(&mut self, current: f64, h: f64) -> Outcome {
        if !(h > 0.0 && h.is_finite()) {
            return refuse(format!(
                "communication step size {h} must be finite and > 0"
            ));
        }
        if !current.is_finite() {
            return refuse(format!("communication point {current} is not finite"));
        }
        self.time = current + h;
        Ok(Status::Ok)
    }

    /// The value of variable `vr`.
    pub fn value(&self, vr: u32) -> Result<f64, Failure> {
        let Some(v) = by_vr(vr) else {
            return refuse(format!("unknown value reference {vr}"));
        };
        Ok(match v.slot {
            Slot::Time => self.time,
            Slot::BodyVel => self.body_vel,
            Slot::WheelVel => self.wheel_vel,
            Slot::ActuatorForce => actuator_force(&self.gains, self.body_vel, self.wheel_vel),
            slot => gain(&self.gains, slot).expect("the other slots are parameters"),
        })
    }

    /// Getter body: every value reference into `out`.
    pub fn get(&self, vrs: &[u32], out: &mut [f64]) -> Outcome {
        for (vr, slot) in vrs.iter().zip(out.iter_mut()) {
            *slot = self.value(*vr)?;
        }
        Ok(Status::Ok)
    }

    /// Setter body: all values are checked before any is applied.
    pub fn set(&mut self, vrs: &[u32], values: &[f64]) -> Outcome {
        let mut gains = self.gains;
        let (mut body_vel, mut wheel_vel) = (self.body_vel, self.wheel_vel);
        let mut changed = Vec::new();
        for (&vr, &value) in vrs.iter().zip(values) {
            let Some(v) = by_vr(vr) else {
                return refuse(format!("unknown value reference {vr}"));
            };
            match v.causality {
                Causality::Input => {
                    if !value.is_finite() {
                        return refuse(format!("input {} = {value} is not finite", v.name));
                    }
                    match v.slot {
                        Slot::BodyVel => body_vel = value,
                        _ => wheel_vel = value,
                    }
                }
                Causality::Parameter => {
                    set_gain(&mut gains, v.slot, value).map_err(Failure::Refused)?;
                    changed.push(v.name);
                }
                Causality::Output | Causality::Independent => {
                    return refuse(format!(
                        "{} (value reference {vr}) is an {} and cannot be set",
                        v.name,
                        if v.causality == Causality::Output {
                            "output"
                        } else {
                            "independent variable"
                        }
                    ));
                }
            }
        }
        self.gains = gains;
        self.body_vel = body_vel;
        self.wheel_vel = wheel_vel;
        if !changed.is_empty() {
            self.base.log.event(&format!(
                "parameters set: {} (c_sky = {}, c_ground = {}, force.max = {})",
                changed.join(", "),
                gains.c_sky,
                gains.c_ground,
                gains.force_max
            ));
        }
        Ok(Status::Ok)
    }

    /// Getters and setters of a type this FMU has no variables of: every value reference is
    /// refused (unknown, or of another type); none is OK.
    pub fn no_such_type(&self, vrs: &[u32], type_name: &str) -> Outcome {
        match vrs.first() {
            None => Ok(Status::Ok),
            Some(vr) => match by_vr(*vr) {
                Some(v) => refuse(format!(
                    "{} (value reference {vr}) is a Real/Float64 variable, not {type_name}",
                    v.name
                )),
                None => refuse(format!(
                    "unknown value reference {vr} (this FMU has no {type_name} variables)"
                )),
            },
        }
    }
}
