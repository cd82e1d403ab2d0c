//! The one instance both FMI versions adapt: mode, parameters, held inputs, time, logger.

use qcar_controller::law::{actuator_force, Gains};
use qcar_controller::variables::{by_vr, gain, set_gain, Causality, Slot};

use crate::{refuse, Failure, Log, Outcome, Status, Version};

/// Marks a live instance of each version (a freed or foreign pointer does not carry it).
const LIVE_FMI2: u64 = 0x5348_4b59_464d_4932; // "SHKYFMI2"
const LIVE_FMI3: u64 = 0x5348_4b59_464d_4933; // "SHKYFMI3"

/// The interface states a Co-Simulation instance goes through.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    Instantiated,
    InitializationMode,
    StepMode,
    Terminated,
    /// After a panic: only getters, Reset and FreeInstance.
    Error,
}

impl Mode {
    /// The state's name in the version's standard.
    pub fn name(self, version: Version) -> &'static str {
        match (self, version) {
            (Mode::Instantiated, _) => "Instantiated",
            (Mode::InitializationMode, _) => "Initialization Mode",
            (Mode::StepMode, Version::Fmi2) => "slaveInitialized (step mode)",
            (Mode::StepMode, Version::Fmi3) => "Step Mode",
            (Mode::Terminated, _) => "Terminated",
            (Mode::Error, _) => "Error",
        }
    }
}

pub struct Instance {
    live: u64,
    version: Version,
    pub log: Log,
    mode: Mode,
    gains: Gains,
    body_vel: f64,
    wheel_vel: f64,
    time: f64,
}

impl Instance {
    pub fn new(version: Version, log: Log) -> Self {
        let mut inst = Self {
            live: match version {
                Version::Fmi2 => LIVE_FMI2,
                Version::Fmi3 => LIVE_FMI3,
            },
            version,
            log,
            mode: Mode::Instantiated,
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

    pub fn is_live(&self, version: Version) -> bool {
        self.live
            == match version {
                Version::Fmi2 => LIVE_FMI2,
                Version::Fmi3 => LIVE_FMI3,
            }
    }

    pub fn kill(&mut self) {
        self.live = 0;
    }

    pub fn version(&self) -> Version {
        self.version
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn enter_error_mode(&mut self) {
        self.mode = Mode::Error;
    }

    fn set_mode(&mut self, call: &str, mode: Mode) {
        self.log.event(&format!(
            "{call}: {} -> {}",
            self.mode.name(self.version),
            mode.name(self.version)
        ));
        self.mode = mode;
    }

    /// The start time (FMI 2 SetupExperiment, FMI 3 EnterInitializationMode).
    pub fn set_start_time(&mut self, start: f64) -> Outcome {
        if !start.is_finite() {
            return refuse(format!("startTime {start} is not finite"));
        }
        self.time = start;
        Ok(Status::Ok)
    }

    pub fn enter_initialization_mode(&mut self, call: &str) -> Outcome {
        self.set_mode(call, Mode::InitializationMode);
        Ok(Status::Ok)
    }

    pub fn exit_initialization_mode(&mut self, call: &str) -> Outcome {
        self.set_mode(call, Mode::StepMode);
        Ok(Status::Ok)
    }

    pub fn terminate(&mut self, call: &str) -> Outcome {
        self.set_mode(call, Mode::Terminated);
        Ok(Status::Ok)
    }

    /// Back to Instantiated with every start value.
    pub fn reset(&mut self, call: &str) -> Outcome {
        self.set_start_values();
        self.set_mode(call, Mode::Instantiated);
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
            self.log.event(&format!(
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
