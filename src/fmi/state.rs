//! FMU state snapshots (`Get/Set/FreeFMUState`) and their serialized form.
//!
//! A [`Snapshot`] is a copy of the whole instance's simulation state: mode, parameters, held
//! inputs, time, start time and, once initialized, equilibrium, state and the cubic-warning flag.
//! Not included: the instance name, logger and log categories, and the stop time: they are the
//! importer's settings of the instance it restores into (a state saved by a run that stopped at
//! 1 s can be continued beyond 1 s).
//!
//! Serialized form, format version 3: pointer-free, fixed length ([`SERIALIZED_SIZE`] bytes),
//! little-endian, fields in this order:
//!
//! | bytes | field |
//! |---|---|
//! | 4 | magic `b"QCAR"` |
//! | u32 | format version (3; version 2 had 29 parameters and 5 states, version 1 27 and 4) |
//! | u8 | mode ([`Mode::code`]: 0 Instantiated, 1 Initialization, 2 Event, 3 Continuous-Time, 4 Step, 5 Terminated, 6 Error) |
//! | u8 | phase: 0 before initialization, 1 initialized |
//! | u8 | cubic tanh warning already given (0/1) |
//! | f64 ×2 | start time, time |
//! | u32 | number of parameters `n` (38) |
//! | f64 ×n | the parameters in variable-table order (Integer/Boolean as their codes) |
//! | f64 ×3 | inputs `road_height`, `road_velocity`, `actuator_force` |
//! | f64 ×2 | static compressions `s0`, `D0` (0 before initialization) |
//! | f64 ×6 | state `[wheel_pos, wheel_vel, body_pos, body_vel, actuator_applied_force, top_mount_deflection]` (0 before initialization) |
//!
//! Deserialization checks the length, magic, version, every code and that every number is
//! finite, then rebuilds and validates the model (`Model::restore`); bad data is an error.

use crate::model::forces::N_STATES;
use crate::model::{Equilibrium, Inputs, Model, Params};
use crate::variables::{parameters, Slot, VARIABLES};

use super::instance::{Core, Mode};

pub const MAGIC: [u8; 4] = *b"QCAR";
pub const FORMAT_VERSION: u32 = 3;

const fn parameter_count() -> usize {
    let mut n = 0;
    let mut i = 0;
    while i < VARIABLES.len() {
        if let Slot::Param(_) = VARIABLES[i].slot {
            n += 1;
        }
        i += 1;
    }
    n
}

/// Number of parameters in the serialized form.
pub const N_PARAMS: usize = parameter_count();

/// Length of every serialized FMU state.
pub const SERIALIZED_SIZE: usize =
    4 + 4 + 3 + 2 * 8 + 4 + N_PARAMS * 8 + 3 * 8 + 2 * 8 + N_STATES * 8;

/// Tag of a live snapshot behind an `FMUstate` pointer.
const LIVE: u64 = u64::from_le_bytes(*b"QCARsnap");

/// A copy of an instance's simulation state.
#[derive(Debug, Clone, PartialEq)]
pub struct Snapshot {
    live: u64,
    mode: Mode,
    core: Core,
    start_time: f64,
}

impl Snapshot {
    pub(crate) fn new(mode: Mode, core: Core, start_time: f64) -> Self {
        Self {
            live: LIVE,
            mode,
            core,
            start_time,
        }
    }

    pub fn mode(&self) -> Mode {
        self.mode
    }

    pub(crate) fn core(&self) -> &Core {
        &self.core
    }

    pub fn start_time(&self) -> f64 {
        self.start_time
    }

    pub(crate) fn is_live(&self) -> bool {
        self.live == LIVE
    }

    pub(crate) fn kill(&mut self) {
        self.live = 0;
    }

    /// The serialized form (see the module documentation).
    pub fn serialize(&self) -> Vec<u8> {
        let mut w = Vec::with_capacity(SERIALIZED_SIZE);
        let (phase, params, inputs, time, eq, state, warned) = match &self.core {
            Core::Setup { params, inputs } => (
                0u8,
                params,
                inputs,
                self.start_time,
                Equilibrium { s0: 0.0, d0: 0.0 },
                [0.0; N_STATES],
                false,
            ),
            Core::Running(m) => (
                1u8,
                m.params(),
                m.inputs(),
                m.time(),
                *m.equilibrium(),
                *m.state(),
                m.cubic_range_warned(),
            ),
        };
        w.extend_from_slice(&MAGIC);
        w.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        w.extend_from_slice(&[self.mode.code(), phase, u8::from(warned)]);
        let f64s = |w: &mut Vec<u8>, xs: &[f64]| {
            xs.iter()
                .for_each(|x| w.extend_from_slice(&x.to_le_bytes()))
        };
        f64s(&mut w, &[self.start_time, time]);
        w.extend_from_slice(&(N_PARAMS as u32).to_le_bytes());
        let values: Vec<f64> = parameters().map(|(_, p)| p.get(params)).collect();
        f64s(&mut w, &values);
        f64s(
            &mut w,
            &[
                inputs.road_height,
                inputs.road_velocity,
                inputs.actuator_force,
            ],
        );
        f64s(&mut w, &[eq.s0, eq.d0]);
        f64s(&mut w, &state);
        debug_assert_eq!(w.len(), SERIALIZED_SIZE);
        w
    }

    /// Parses and validates a serialized FMU state.
    pub fn deserialize(bytes: &[u8]) -> Result<Self, String> {
        if bytes.len() != SERIALIZED_SIZE {
            return Err(format!(
                "a serialized QuarterCar FMU state has {SERIALIZED_SIZE} bytes, this one has {}",
                bytes.len()
            ));
        }
        let mut r = Reader { bytes, at: 0 };
        if r.take::<4>() != MAGIC {
            return Err("not a serialized QuarterCar FMU state (bad magic)".into());
        }
        let version = u32::from_le_bytes(r.take());
        if version != FORMAT_VERSION {
            return Err(format!("serialized FMU state format version {version}; this FMU reads version {FORMAT_VERSION}"));
        }
        let [mode, phase, warned] = r.take::<3>();
        let mode = Mode::from_code(mode).ok_or_else(|| format!("bad mode code {mode}"))?;
        let flag = |b: u8, what: &str| match b {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(format!("bad {what} flag {b}")),
        };
        let warned = flag(warned, "warning")?;
        let [start_time, time] = r.f64s::<2>()?;
        let n = u32::from_le_bytes(r.take());
        if n as usize != N_PARAMS {
            return Err(format!("{n} parameters, this FMU has {N_PARAMS}"));
        }
        let mut params = Params::plausible();
        for (v, p) in parameters() {
            let [x] = r.f64s::<1>()?;
            p.set(&mut params, x)
                .map_err(|e| format!("parameter {}: {e}", v.name))?;
        }
        let [road_height, road_velocity, actuator_force] = r.f64s::<3>()?;
        let inputs = Inputs {
            road_height,
            road_velocity,
            actuator_force,
        };
        let [s0, d0] = r.f64s::<2>()?;
        let state = r.f64s::<N_STATES>()?;

        let setup_mode = matches!(
            mode,
            Mode::Instantiated | Mode::InitializationMode | Mode::Error
        );
        let running_mode = !matches!(mode, Mode::Instantiated | Mode::InitializationMode);
        let core = match phase {
            0 if setup_mode => {
                // Before initialization only the declared ranges hold (the rules between
                // parameters are checked when the model is initialized), as for the setters.
                params.check_declared_ranges().map_err(|e| e.to_string())?;
                crate::variables::check_inputs(&inputs)?;
                Core::Setup { params, inputs }
            }
            1 if running_mode => Core::Running(
                Model::restore(params, Equilibrium { s0, d0 }, state, inputs, time, warned)
                    .map_err(|e| e.to_string())?,
            ),
            0 | 1 => return Err(format!("phase {phase} does not match mode {mode:?}")),
            _ => return Err(format!("bad phase code {phase}")),
        };
        Ok(Snapshot::new(mode, core, start_time))
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    /// The next `N` bytes (the length was checked up front).
    fn take<const N: usize>(&mut self) -> [u8; N] {
        let mut out = [0; N];
        out.copy_from_slice(&self.bytes[self.at..self.at + N]);
        self.at += N;
        out
    }

    fn f64s<const N: usize>(&mut self) -> Result<[f64; N], String> {
        let mut out = [0.0; N];
        for x in &mut out {
            *x = f64::from_le_bytes(self.take());
            if !x.is_finite() {
                return Err(format!("non-finite number {x} at byte {}", self.at - 8));
            }
        }
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn running() -> Snapshot {
        let p = Params {
            k2: 0.83,
            tanh_mode: crate::model::TanhMode::Cubic,
            tire_lift_off: true,
            actuator_gain: 2.0,
            actuator_lag: 0.01,
            payload_mass: -20.0,
            top_mount_stiffness: 4.0e5,
            ..Params::plausible()
        };
        let mut m = Model::initialize(p, 0.5, Inputs::road(0.01)).unwrap();
        m.set_inputs(Inputs {
            road_height: 0.02,
            road_velocity: 0.1,
            actuator_force: -3.0,
        })
        .unwrap();
        m.do_step(0.01).unwrap();
        Snapshot::new(Mode::StepMode, Core::Running(m), 0.5)
    }

    #[test]
    fn round_trip_is_exact() {
        for s in [
            running(),
            Snapshot::new(
                Mode::InitializationMode,
                Core::Setup {
                    params: Params::paper_table1(),
                    inputs: Inputs::road(0.003),
                },
                1.0,
            ),
        ] {
            let bytes = s.serialize();
            assert_eq!(bytes.len(), SERIALIZED_SIZE);
            assert_eq!(&bytes[..4], b"QCAR");
            assert_eq!(Snapshot::deserialize(&bytes).unwrap(), s);
        }
    }

    #[test]
    fn corrupted_bytes_are_rejected() {
        let good = running().serialize();
        let mut cases: Vec<(Vec<u8>, &str)> = vec![
            (good[..good.len() - 1].to_vec(), "bytes"),
            ([good.clone(), vec![0]].concat(), "bytes"),
            (Vec::new(), "bytes"),
        ];
        let mut bad_magic = good.clone();
        bad_magic[0] = b'X';
        cases.push((bad_magic, "magic"));
        let mut bad_version = good.clone();
        bad_version[4] = 1;
        cases.push((bad_version, "version"));
        let mut bad_mode = good.clone();
        bad_mode[8] = 42;
        cases.push((bad_mode, "mode"));
        let mut bad_phase = good.clone();
        bad_phase[9] = 0; // setup phase in Step Mode
        cases.push((bad_phase, "phase"));
        // The first parameter (m1) follows the 11-byte header, two f64 and the u32 count.
        const M1_AT: usize = 11 + 16 + 4;
        let mut nan = good.clone();
        nan[M1_AT..M1_AT + 8].copy_from_slice(&f64::NAN.to_le_bytes());
        cases.push((nan, "non-finite"));
        let mut negative_mass = good.clone();
        negative_mass[M1_AT..M1_AT + 8].copy_from_slice(&(-1.0f64).to_le_bytes());
        cases.push((negative_mass, "m1"));
        let mut diverged = good.clone();
        let state_at = SERIALIZED_SIZE - 8 * N_STATES;
        diverged[state_at..state_at + 8].copy_from_slice(&5.0f64.to_le_bytes());
        cases.push((diverged, "diverged"));
        for (bytes, expected) in cases {
            let err = Snapshot::deserialize(&bytes).unwrap_err();
            assert!(err.contains(expected), "expected '{expected}' in '{err}'");
        }
    }
}
