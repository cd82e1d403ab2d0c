//! The exported FMI 2.0 / 3.0 functions called directly through the rlib, as an importer would,
//! with Rust logger callbacks that record every message per instance (the ABI test harness of
//! `qcar_fmi_plumbing::harness`, which explains how FMI 2's variadic logger is received; the
//! test also checks that the format is `"%s"`).
#![cfg(all(target_os = "linux", target_arch = "x86_64"))]

use std::ptr;

use fmi_sys::fmi2 as f2;
use fmi_sys::fmi3 as f3;
use qcar::fmi::fmi2::*;
use qcar::fmi::fmi3::*;
use qcar::model::{simulate, InputSeries, Inputs, Params};
use qcar::variables::INSTANTIATION_TOKEN;
use qcar_fmi_plumbing::harness::{log3, Recorder, ERR2, ERR3, OK2, OK3};

// Value references (from the variable table).
const BODY_ACCEL: u32 = 1;
const BODY_POS: u32 = 3;
const ROAD: u32 = 20;
const ACTUATOR: u32 = 22;
const M1: u32 = 100;
const K2: u32 = 116;
const TANH_MODE: u32 = 114;
const LIFT_OFF: u32 = 124;
const ACTUATOR_GAIN: u32 = 127;
const ACTUATOR_LAG: u32 = 128;
const TOP_MOUNT_STIFFNESS: u32 = 129;
const PAYLOAD: u32 = 126;

fn road(t: f64) -> f64 {
    0.02 * (2.0 * std::f64::consts::PI * 1.5 * t).sin()
        + 0.004 * (2.0 * std::f64::consts::PI * 11.0 * t).sin()
}

/// An FMI 2 instance with its recorded messages.
struct Fmu2 {
    c: f2::fmi2Component,
    messages: Recorder,
}

impl Fmu2 {
    fn new(kind: f2::fmi2Type) -> Self {
        let messages = Recorder::default();
        let callbacks = messages.fmi2_callbacks();
        let guid = std::ffi::CString::new(INSTANTIATION_TOKEN).unwrap();
        let c = unsafe {
            fmi2Instantiate(
                c"car".as_ptr(),
                kind,
                guid.as_ptr(),
                ptr::null(),
                &callbacks,
                0,
                0,
            )
        };
        assert!(!c.is_null());
        Self { c, messages }
    }

    fn cs() -> Self {
        Self::new(f2::fmi2Type_fmi2CoSimulation)
    }

    fn last(&self) -> String {
        self.messages.last()
    }

    fn count(&self) -> usize {
        self.messages.count()
    }

    fn init(&self) {
        unsafe {
            assert_eq!(fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0), OK2);
            assert_eq!(fmi2EnterInitializationMode(self.c), OK2);
            assert_eq!(fmi2ExitInitializationMode(self.c), OK2, "{}", self.last());
        }
    }

    /// Model Exchange: initialized and in Continuous-Time Mode.
    fn init_me(&self) {
        unsafe {
            assert_eq!(fmi2EnterInitializationMode(self.c), OK2);
            assert_eq!(fmi2ExitInitializationMode(self.c), OK2, "{}", self.last());
            assert_eq!(fmi2EnterContinuousTimeMode(self.c), OK2);
        }
    }

    fn set(&self, vr: u32, x: f64) -> u32 {
        unsafe { fmi2SetReal(self.c, &vr, 1, &x) }
    }

    fn get(&self, vr: u32) -> f64 {
        let mut x = f64::NAN;
        assert_eq!(
            unsafe { fmi2GetReal(self.c, &vr, 1, &mut x) },
            OK2,
            "{}",
            self.last()
        );
        x
    }

    /// Steps `n` communication steps of `h` from `k0 * h` with the road held; body_accel after each.
    fn run(&self, k0: usize, n: usize, h: f64) -> Vec<f64> {
        (k0..k0 + n)
            .map(|k| {
                let t = k as f64 * h;
                assert_eq!(self.set(ROAD, road(t)), OK2);
                assert_eq!(
                    unsafe { fmi2DoStep(self.c, t, (k + 1) as f64 * h - t, 1) },
                    OK2,
                    "{}",
                    self.last()
                );
                self.get(BODY_ACCEL)
            })
            .collect()
    }
}

impl Drop for Fmu2 {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) }
    }
}

/// An FMI 3 instance with its recorded messages.
struct Fmu3 {
    c: f3::fmi3Instance,
    messages: Recorder,
}

impl Fmu3 {
    fn cs() -> Self {
        let messages = Recorder::default();
        let env = messages.environment();
        let token = std::ffi::CString::new(INSTANTIATION_TOKEN).unwrap();
        let c = unsafe {
            fmi3InstantiateCoSimulation(
                c"car3".as_ptr(),
                token.as_ptr(),
                c"".as_ptr(),
                false,
                false,
                false,
                false,
                ptr::null(),
                0,
                env,
                Some(log3),
                None,
            )
        };
        assert!(!c.is_null());
        Self { c, messages }
    }

    fn me() -> Self {
        let messages = Recorder::default();
        let env = messages.environment();
        let token = std::ffi::CString::new(INSTANTIATION_TOKEN).unwrap();
        let c = unsafe {
            fmi3InstantiateModelExchange(
                ptr::null(),
                token.as_ptr(),
                ptr::null(),
                false,
                false,
                env,
                Some(log3),
            )
        };
        assert!(!c.is_null());
        Self { c, messages }
    }

    fn last(&self) -> String {
        self.messages.last()
    }

    fn init(&self) {
        unsafe {
            assert_eq!(
                fmi3EnterInitializationMode(self.c, false, 0.0, 0.0, true, 10.24),
                OK3
            );
            assert_eq!(fmi3ExitInitializationMode(self.c), OK3, "{}", self.last());
        }
    }

    fn set(&self, vr: u32, x: f64) -> u32 {
        unsafe { fmi3SetFloat64(self.c, &vr, 1, &x, 1) }
    }

    fn get(&self, vr: u32) -> f64 {
        let mut x = f64::NAN;
        assert_eq!(
            unsafe { fmi3GetFloat64(self.c, &vr, 1, &mut x, 1) },
            OK3,
            "{}",
            self.last()
        );
        x
    }

    fn run(&self, k0: usize, n: usize, h: f64) -> Vec<f64> {
        (k0..k0 + n)
            .map(|k| {
                let t = k as f64 * h;
                assert_eq!(self.set(ROAD, road(t)), OK3);
                let (mut event, mut terminate, mut early, mut last) = (true, true, true, f64::NAN);
                let tn = (k + 1) as f64 * h;
                let status = unsafe {
                    fmi3DoStep(
                        self.c,
                        t,
                        tn - t,
                        true,
                        &mut event,
                        &mut terminate,
                        &mut early,
                        &mut last,
                    )
                };
                assert_eq!(status, OK3, "{}", self.last());
                assert!(!event && !terminate && !early);
                assert_eq!(last, tn);
                self.get(BODY_ACCEL)
            })
            .collect()
    }
}

impl Drop for Fmu3 {
    fn drop(&mut self) {
        unsafe { fmi3FreeInstance(self.c) }
    }
}

/// The native simulator's body_accel for the same held road.
fn native(n: usize, h: f64) -> Vec<f64> {
    let time: Vec<f64> = (0..=n).map(|k| k as f64 * h).collect();
    let inputs = time.iter().map(|&t| Inputs::road(road(t))).collect();
    let trajectory = simulate(&Params::plausible(), &InputSeries { time, inputs }).unwrap();
    trajectory.outputs[1..]
        .iter()
        .map(|o| o.body_accel)
        .collect()
}

#[test]
fn co_simulation_equals_the_native_simulator_and_reset_reruns_bit_identically() {
    let expected = native(400, 0.001);
    let f2 = Fmu2::cs();
    f2.init();
    assert_eq!(f2.run(0, 400, 0.001), expected);
    assert_eq!(unsafe { fmi2Reset(f2.c) }, OK2);
    f2.init();
    assert_eq!(f2.run(0, 400, 0.001), expected);

    let f3 = Fmu3::cs();
    f3.init();
    assert_eq!(f3.run(0, 400, 0.001), expected);
    assert_eq!(unsafe { fmi3Reset(f3.c) }, OK3);
    f3.init();
    assert_eq!(f3.run(0, 400, 0.001), expected);
    // Nothing but debug messages were logged (logging is off: none at all).
    assert_eq!(f2.count(), 0);
    assert_eq!(f3.messages.lock().unwrap().len(), 0);
}

#[test]
fn instances_in_parallel_threads_equal_one_alone() {
    let alone = {
        let f = Fmu3::cs();
        f.init();
        f.run(0, 300, 0.002)
    };
    let threads: Vec<_> = (0..4)
        .map(|i| {
            std::thread::spawn(move || {
                if i % 2 == 0 {
                    let f = Fmu3::cs();
                    f.init();
                    f.run(0, 300, 0.002)
                } else {
                    let f = Fmu2::cs();
                    f.init();
                    f.run(0, 300, 0.002)
                }
            })
        })
        .collect();
    for t in threads {
        assert_eq!(t.join().unwrap(), alone);
    }
    // Interleaved in one thread.
    let (a, b) = (Fmu2::cs(), Fmu3::cs());
    a.init();
    b.init();
    let (mut ra, mut rb) = (Vec::new(), Vec::new());
    for k in 0..300 {
        ra.extend(a.run(k, 1, 0.002));
        rb.extend(b.run(k, 1, 0.002));
    }
    assert_eq!(ra, alone);
    assert_eq!(rb, alone);
}

#[test]
fn illegal_call_sequences_are_errors_with_messages() {
    let f = Fmu2::cs();
    unsafe {
        assert_eq!(fmi2DoStep(f.c, 0.0, 0.001, 1), ERR2);
        assert!(
            f.last().contains("fmi2DoStep") && f.last().contains("Instantiated"),
            "{}",
            f.last()
        );
        assert_eq!(fmi2ExitInitializationMode(f.c), ERR2);
        let mut x = 0.0;
        assert_eq!(fmi2GetReal(f.c, &BODY_POS, 1, &mut x), ERR2);
        assert_eq!(fmi2SetTime(f.c, 0.0), ERR2);
        assert!(f.last().contains("Model Exchange"), "{}", f.last());
        assert_eq!(fmi2CancelStep(f.c), ERR2);
        f.init();
        assert_eq!(fmi2EnterInitializationMode(f.c), ERR2);
        assert_eq!(fmi2DoStep(f.c, 0.0, -1.0, 1), ERR2);
        assert!(f.last().contains("-1"), "{}", f.last());
        assert_eq!(fmi2Terminate(f.c), OK2);
        assert_eq!(fmi2DoStep(f.c, 0.0, 0.001, 1), ERR2);
        assert!(f.last().contains("Terminated"));
        assert_eq!(f.set(ROAD, 0.0), ERR2);
        assert_eq!(fmi2Reset(f.c), OK2);
        // NULL instances are refused quietly.
        assert_eq!(fmi2DoStep(ptr::null_mut(), 0.0, 0.001, 1), ERR2);
        assert_eq!(fmi3Terminate(ptr::null_mut()), ERR3);
    }
    let g = Fmu3::cs();
    unsafe {
        assert_eq!(fmi3EnterStepMode(g.c), ERR3);
        g.init();
        assert_eq!(fmi3EnterEventMode(g.c), ERR3);
        assert!(g.last().contains("eventModeUsed"), "{}", g.last());
        assert_eq!(fmi3EnterContinuousTimeMode(g.c), ERR3);
        let mut n = 7;
        assert_eq!(fmi3GetNumberOfContinuousStates(g.c, &mut n), OK3);
        assert_eq!(n, 6);
        // DoStep beyond the stop time 10.24 s.
        let (mut a, mut b, mut c, mut d) = (false, false, false, 0.0);
        assert_eq!(
            fmi3DoStep(g.c, 10.0, 1.0, true, &mut a, &mut b, &mut c, &mut d),
            ERR3
        );
        assert!(g.last().contains("stop time"), "{}", g.last());
    }
}

#[test]
fn bad_value_references_and_arrays_are_errors_naming_them() {
    let f = Fmu2::cs();
    f.init();
    unsafe {
        let mut x = [0.0; 2];
        assert_eq!(
            fmi2GetReal(f.c, [BODY_POS, 4242].as_ptr(), 2, x.as_mut_ptr()),
            ERR2
        );
        assert!(f.last().contains("4242"), "{}", f.last());
        let mut i = 0;
        assert_eq!(fmi2GetInteger(f.c, &BODY_POS, 1, &mut i), ERR2);
        assert!(f.last().contains("value reference 3"), "{}", f.last());
        assert_eq!(fmi2GetInteger(f.c, &TANH_MODE, 1, &mut i), OK2);
        assert_eq!(fmi2GetReal(f.c, ptr::null(), 2, x.as_mut_ptr()), ERR2);
        assert!(f.last().contains("NULL"));
        assert_eq!(fmi2GetReal(f.c, ptr::null(), 0, ptr::null_mut()), OK2);
        assert_eq!(fmi2SetReal(f.c, ptr::null(), 0, ptr::null()), OK2);
        let mut s: f2::fmi2String = ptr::null();
        assert_eq!(fmi2GetString(f.c, &BODY_POS, 1, &mut s), ERR2);
        assert_eq!(f.set(BODY_POS, 1.0), ERR2);
        assert!(f.last().contains("body_pos"));
        let mut b = 7;
        assert_eq!(fmi2GetBoolean(f.c, &LIFT_OFF, 1, &mut b), OK2);
        assert_eq!(b, 0);
        assert_eq!(fmi2SetBoolean(f.c, &LIFT_OFF, 1, &1), OK2);
        assert_eq!(fmi2GetBoolean(f.c, &LIFT_OFF, 1, &mut b), OK2);
        assert_eq!(b, 1);
        assert_eq!(fmi2SetRealInputDerivatives(f.c, &ROAD, 1, &1, &0.5), ERR2);
        assert!(f.last().contains("canInterpolateInputs"));
        let mut d = 0.0;
        assert_eq!(
            fmi2GetRealOutputDerivatives(f.c, &BODY_POS, 1, &1, &mut d),
            ERR2
        );
    }
    let g = Fmu3::cs();
    g.init();
    unsafe {
        let mut x = [0.0; 2];
        assert_eq!(
            fmi3GetFloat64(g.c, [BODY_POS, ROAD].as_ptr(), 2, x.as_mut_ptr(), 1),
            ERR3
        );
        assert!(g.last().contains("nValues"), "{}", g.last());
        let mut y = 0.0f32;
        assert_eq!(fmi3GetFloat32(g.c, &BODY_POS, 1, &mut y, 1), ERR3);
        assert!(
            g.last().contains("Float64") && g.last().contains("Float32"),
            "{}",
            g.last()
        );
        assert_eq!(fmi3GetFloat32(g.c, ptr::null(), 0, ptr::null_mut(), 0), OK3);
        let mut i = 0i64;
        assert_eq!(fmi3GetInt64(g.c, &9999, 1, &mut i, 1), ERR3);
        assert!(g.last().contains("9999"));
        let mut b = true;
        assert_eq!(fmi3GetBoolean(g.c, &LIFT_OFF, 1, &mut b, 1), OK3);
        assert!(!b);
        let mut clock = false;
        assert_eq!(fmi3GetClock(g.c, &BODY_POS, 1, &mut clock), ERR3);
        assert_eq!(fmi3EnterConfigurationMode(g.c), ERR3);
        assert!(g.last().contains("not supported"));
    }
}

#[test]
fn nan_inputs_and_non_physical_parameters_are_errors_and_the_process_survives() {
    let f = Fmu2::cs();
    f.init();
    assert_eq!(f.set(ROAD, 0.01), OK2);
    assert_eq!(f.set(ROAD, f64::NAN), ERR2);
    assert!(
        f.last().contains("road_height") && f.last().contains("NaN"),
        "{}",
        f.last()
    );
    assert_eq!(f.get(ROAD), 0.01);
    assert_eq!(f.set(ACTUATOR, f64::INFINITY), ERR2);
    // Fixed parameter after initialization.
    assert_eq!(f.set(M1, 30.0), ERR2);
    assert!(f.last().contains("fixed"));
    // Non-physical set at initialization: error, then only getters, Reset, FreeInstance.
    let g = Fmu3::cs();
    unsafe {
        assert_eq!(
            fmi3EnterInitializationMode(g.c, false, 0.0, 0.0, false, 0.0),
            OK3
        );
        // Below the declared minimum: refused when set, not applied.
        assert_eq!(g.set(M1, -27.5), ERR3);
        assert!(
            g.last().contains("m1") && g.last().contains("minimum"),
            "{}",
            g.last()
        );
        assert_eq!(g.get(M1), 27.5);
        // A rule between parameters (payload.mass >= -0.5 m2) fails the initialization.
        assert_eq!(g.set(PAYLOAD, -200.0), OK3);
        assert_eq!(fmi3ExitInitializationMode(g.c), ERR3);
        assert!(g.last().contains("payload.mass"), "{}", g.last());
        let (mut a, mut b, mut c, mut d) = (false, false, false, 0.0);
        assert_eq!(
            fmi3DoStep(g.c, 0.0, 0.001, true, &mut a, &mut b, &mut c, &mut d),
            ERR3
        );
        assert!(g.last().contains("Error"), "{}", g.last());
        assert_eq!(g.get(PAYLOAD), -200.0);
        assert_eq!(fmi3Reset(g.c), OK3);
    }
    g.init();
    assert_eq!(g.run(0, 10, 0.001).len(), 10);
}

#[test]
fn a_diverging_step_is_an_error_and_leaves_only_getters_and_reset() {
    let f = Fmu2::cs();
    // A damper that pushes with the motion (negative slopes) feeds the wheel hop until the
    // wheel leaves the road by a metre. (A stiff tire no longer diverges: RK4 takes the substeps
    // its stiffness needs.)
    let (vr_x2, vr_x3) = (108u32, 109u32);
    assert_eq!(f.set(vr_x2, -5000.0), OK2);
    assert_eq!(f.set(vr_x3, -5000.0), OK2);
    f.init();
    let mut status = OK2;
    for k in 0..2000 {
        let t = k as f64 * 0.01;
        f.set(ROAD, road(t));
        status = unsafe { fmi2DoStep(f.c, t, 0.01, 1) };
        if status != OK2 {
            break;
        }
    }
    assert_eq!(status, ERR2, "the simulation should diverge");
    assert!(f.last().contains("diverged"), "{}", f.last());
    assert!(f.get(BODY_POS).is_finite());
    assert_eq!(unsafe { fmi2DoStep(f.c, 0.0, 0.01, 1) }, ERR2);
    assert_eq!(f.set(ROAD, 0.0), ERR2);
    assert_eq!(unsafe { fmi2Reset(f.c) }, OK2);
    f.init();
    assert_eq!(f.run(0, 5, 0.001).len(), 5);
}

#[test]
fn fmu_state_round_trips_in_process_and_serialized_into_a_fresh_instance() {
    let f = Fmu2::cs();
    f.init();
    f.run(0, 250, 0.001);
    let mut state: f2::fmi2FMUstate = ptr::null_mut();
    unsafe {
        assert_eq!(fmi2GetFMUstate(f.c, &mut state), OK2);
        assert!(!state.is_null());
    }
    let reference = f.run(250, 250, 0.001);
    unsafe {
        assert_eq!(fmi2SetFMUstate(f.c, state), OK2);
        // Reusing the state object: GetFMUstate with a non-NULL pointer overwrites it.
        let before = state;
        assert_eq!(fmi2GetFMUstate(f.c, &mut state), OK2);
        assert_eq!(state, before);
    }
    assert_eq!(f.run(250, 250, 0.001), reference);

    unsafe { assert_eq!(fmi2SetFMUstate(f.c, state), OK2) };
    let mut size = 0;
    unsafe { assert_eq!(fmi2SerializedFMUstateSize(f.c, state, &mut size), OK2) };
    let mut bytes = vec![0u8; size];
    unsafe {
        assert_eq!(
            fmi2SerializeFMUstate(f.c, state, bytes.as_mut_ptr().cast(), size),
            OK2
        );
        assert_eq!(
            fmi2SerializeFMUstate(f.c, state, bytes.as_mut_ptr().cast(), size - 1),
            ERR2
        );
        assert_eq!(fmi2FreeFMUstate(f.c, &mut state), OK2);
        assert!(state.is_null());
        assert_eq!(fmi2FreeFMUstate(f.c, &mut state), OK2);
    }
    assert_eq!(&bytes[..4], b"QCAR");

    // A fresh FMI 2 instance, and a fresh FMI 3 one: the format is the same.
    let g = Fmu2::cs();
    unsafe {
        let mut restored: f2::fmi2FMUstate = ptr::null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(g.c, bytes.as_ptr().cast(), size, &mut restored),
            OK2
        );
        assert_eq!(fmi2SetFMUstate(g.c, restored), OK2);
        assert_eq!(fmi2FreeFMUstate(g.c, &mut restored), OK2);
    }
    assert_eq!(g.run(250, 250, 0.001), reference);
    let h = Fmu3::cs();
    unsafe {
        let mut restored: f3::fmi3FMUState = ptr::null_mut();
        assert_eq!(
            fmi3DeserializeFMUState(h.c, bytes.as_ptr(), size, &mut restored),
            OK3
        );
        assert_eq!(fmi3SetFMUState(h.c, restored), OK3);
        let mut size3 = 0;
        assert_eq!(fmi3SerializedFMUStateSize(h.c, restored, &mut size3), OK3);
        assert_eq!(size3, size);
        assert_eq!(fmi3FreeFMUState(h.c, &mut restored), OK3);
    }
    assert_eq!(h.run(250, 250, 0.001), reference);

    // Corrupted bytes are refused with a message.
    let mut bad = bytes.clone();
    bad[..4].copy_from_slice(b"XXXX");
    unsafe {
        let mut s: f2::fmi2FMUstate = ptr::null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(g.c, bad.as_ptr().cast(), size, &mut s),
            ERR2
        );
        assert!(g.last().contains("magic"), "{}", g.last());
        assert_eq!(
            fmi2DeSerializeFMUstate(g.c, bytes.as_ptr().cast(), size - 8, &mut s),
            ERR2
        );
        assert!(s.is_null());
        assert_eq!(fmi2SetFMUstate(g.c, ptr::null_mut()), ERR2);
    }
    // A Co-Simulation state does not fit a Model Exchange instance.
    let me = Fmu3::me();
    unsafe {
        let mut s: f3::fmi3FMUState = ptr::null_mut();
        assert_eq!(
            fmi3DeserializeFMUState(me.c, bytes.as_ptr(), size, &mut s),
            OK3
        );
        assert_eq!(fmi3SetFMUState(me.c, s), ERR3);
        assert_eq!(fmi3FreeFMUState(me.c, &mut s), OK3);
    }
}

#[test]
fn model_exchange_derivatives_and_directional_derivatives() {
    let f = Fmu3::me();
    unsafe {
        assert_eq!(
            fmi3EnterInitializationMode(f.c, false, 0.0, 0.0, false, 0.0),
            OK3
        );
        assert_eq!(f.set(ACTUATOR, 30.0), OK3);
        // An actuator with gain and lag: its applied force is the fifth state; a compliant top
        // mount: its compression the sixth.
        assert_eq!(f.set(ACTUATOR_GAIN, -2.0), OK3);
        assert_eq!(f.set(ACTUATOR_LAG, 0.02), OK3);
        assert_eq!(f.set(TOP_MOUNT_STIFFNESS, 3.0e5), OK3);
        assert_eq!(fmi3ExitInitializationMode(f.c), OK3);
        let mut flags = [true; 5];
        let mut next = 1.0;
        let [a, b, c, d, e] = &mut flags;
        assert_eq!(fmi3UpdateDiscreteStates(f.c, a, b, c, d, e, &mut next), OK3);
        assert_eq!(flags, [false; 5]);
        assert_eq!(fmi3EnterContinuousTimeMode(f.c), OK3);
        assert_eq!(fmi3SetTime(f.c, 0.1), OK3);
        let x = [0.004, 0.15, -0.002, -0.05, -40.0, 0.0004];
        assert_eq!(fmi3SetContinuousStates(f.c, x.as_ptr(), 6), OK3);
        assert_eq!(fmi3GetEventIndicators(f.c, ptr::null_mut(), 0), OK3);
        let mut nominals = [0.0; 6];
        assert_eq!(
            fmi3GetNominalsOfContinuousStates(f.c, nominals.as_mut_ptr(), 6),
            OK3
        );
        assert_eq!(nominals, [1.0; 6]);
        let der = |x: &[f64; 6]| {
            let mut dx = [0.0; 6];
            assert_eq!(fmi3SetContinuousStates(f.c, x.as_ptr(), 6), OK3);
            assert_eq!(
                fmi3GetContinuousStateDerivatives(f.c, dx.as_mut_ptr(), 6),
                OK3
            );
            dx
        };
        let d0 = der(&x);
        assert_eq!(d0[0], x[1]);
        // lag Fa' = gain u - Fa: (-2 * 30 + 40) / 0.02.
        assert!((d0[4] - (-60.0 + 40.0) / 0.02).abs() < 1e-9, "{d0:?}");
        // Jacobian column for each state (knowns wheel_pos 4, wheel_vel 6, body_pos 3, body_vel 5,
        // actuator_applied_force 13, top_mount_deflection 14) against central differences of
        // GetContinuousStateDerivatives.
        let unknowns = [30u32, 31, 32, 33, 34, 35];
        for (i, known) in [4u32, 6, 3, 5, 13, 14].into_iter().enumerate() {
            der(&x);
            let mut col = [0.0; 6];
            let status = fmi3GetDirectionalDerivative(
                f.c,
                unknowns.as_ptr(),
                6,
                &known,
                1,
                &1.0,
                1,
                col.as_mut_ptr(),
                6,
            );
            assert_eq!(status, OK3, "{}", f.last());
            let h = match i {
                4 => 1e-3, // a force [N]
                5 => 1e-8, // the mount's compression: its node is stiff
                _ => 1e-7,
            };
            let (mut xp, mut xm) = (x, x);
            xp[i] += h;
            xm[i] -= h;
            let (dp, dm) = (der(&xp), der(&xm));
            for j in 0..6 {
                let fd = (dp[j] - dm[j]) / (2.0 * h);
                assert!(
                    (col[j] - fd).abs() <= 1e-6 * (1.0 + fd.abs()),
                    "d der{j} / d vr {known}: {} vs {fd}",
                    col[j]
                );
            }
        }
        der(&x);
        let mut out = [0.0; 1];
        assert_eq!(
            fmi3GetDirectionalDerivative(f.c, &M1, 1, &4, 1, &1.0, 1, out.as_mut_ptr(), 1),
            ERR3
        );
        assert!(f.last().contains("m1"));
        assert_eq!(
            fmi3GetDirectionalDerivative(f.c, &BODY_ACCEL, 1, &4, 1, &1.0, 2, out.as_mut_ptr(), 1),
            ERR3
        );
        let mut adj = [0.0; 1];
        assert_eq!(
            fmi3GetAdjointDerivative(f.c, &31, 1, &4, 1, &1.0, 1, adj.as_mut_ptr(), 1),
            OK3
        );
        let mut col = [0.0; 1];
        assert_eq!(
            fmi3GetDirectionalDerivative(f.c, &31, 1, &4, 1, &1.0, 1, col.as_mut_ptr(), 1),
            OK3
        );
        assert_eq!(adj, col);
        let (mut enter, mut terminate) = (true, true);
        assert_eq!(
            fmi3CompletedIntegratorStep(f.c, true, &mut enter, &mut terminate),
            OK3
        );
        assert!(!enter && !terminate);
        assert_eq!(fmi3EnterEventMode(f.c), OK3);
        assert_eq!(f.set(K2, 0.83), OK3);
        assert_eq!(fmi3EnterContinuousTimeMode(f.c), OK3);
        assert_eq!(f.set(K2, 0.9), ERR3);
        assert!(f.last().contains("Event Mode"), "{}", f.last());
        assert_eq!(fmi3Terminate(f.c), OK3);
    }

    // FMI 2 Model Exchange: the same derivatives.
    let g = Fmu2::new(f2::fmi2Type_fmi2ModelExchange);
    unsafe {
        assert_eq!(fmi2EnterInitializationMode(g.c), OK2);
        assert_eq!(g.set(ACTUATOR, 30.0), OK2);
        assert_eq!(fmi2ExitInitializationMode(g.c), OK2);
        let mut info = f2::fmi2EventInfo {
            newDiscreteStatesNeeded: 1,
            ..Default::default()
        };
        assert_eq!(fmi2NewDiscreteStates(g.c, &mut info), OK2);
        assert_eq!(info.newDiscreteStatesNeeded, 0);
        assert_eq!(fmi2EnterContinuousTimeMode(g.c), OK2);
        let x = [0.004, 0.15, -0.002, -0.05, 30.0, 0.0];
        assert_eq!(fmi2SetContinuousStates(g.c, x.as_ptr(), 6), OK2);
        let mut dx = [0.0; 6];
        assert_eq!(fmi2GetDerivatives(g.c, dx.as_mut_ptr(), 6), OK2);
        assert_eq!(dx[4], 0.0, "no lag: the actuator state is unused");
        assert_eq!(dx[5], 0.0, "a rigid mount: its state is unused");
        let mut col = [0.0; 6];
        let unknowns = [30u32, 31, 32, 33, 34, 35];
        assert_eq!(
            fmi2GetDirectionalDerivative(g.c, unknowns.as_ptr(), 6, &4, 1, &1.0, col.as_mut_ptr()),
            OK2
        );
        assert!(col[1] < 0.0, "a raised wheel is pushed down: {col:?}");
        let (mut enter, mut terminate) = (1, 1);
        assert_eq!(
            fmi2CompletedIntegratorStep(g.c, 1, &mut enter, &mut terminate),
            OK2
        );
        assert_eq!((enter, terminate), (0, 0));
        assert_eq!(
            fmi2SetContinuousStates(g.c, [3.0, 0.0, 0.0, 0.0, 0.0, 0.0].as_ptr(), 6),
            OK2
        );
        assert_eq!(
            fmi2CompletedIntegratorStep(g.c, 1, &mut enter, &mut terminate),
            ERR2
        );
        assert!(g.last().contains("diverged"), "{}", g.last());
        assert_eq!(fmi2GetDerivatives(g.c, dx.as_mut_ptr(), 6), OK2);
    }
}

#[test]
fn instantiation_checks_token_interface_and_tolerates_null_callbacks() {
    let messages = Recorder::default();
    let env = messages.environment();
    let callbacks = messages.fmi2_callbacks();
    let last = || messages.last();
    unsafe {
        let c = fmi2Instantiate(
            c"x".as_ptr(),
            f2::fmi2Type_fmi2CoSimulation,
            c"{wrong}".as_ptr(),
            ptr::null(),
            &callbacks,
            0,
            0,
        );
        assert!(c.is_null());
        assert!(last().contains("{wrong}"), "{}", last());
        let guid = std::ffi::CString::new(INSTANTIATION_TOKEN).unwrap();
        assert!(fmi2Instantiate(
            c"x".as_ptr(),
            7,
            guid.as_ptr(),
            ptr::null(),
            &callbacks,
            0,
            0
        )
        .is_null());
        assert!(last().contains("fmuType"));
        // NULL callbacks and name: works, without any logging.
        let c = fmi2Instantiate(
            ptr::null(),
            f2::fmi2Type_fmi2ModelExchange,
            guid.as_ptr(),
            ptr::null(),
            ptr::null(),
            0,
            1,
        );
        assert!(!c.is_null());
        assert_eq!(fmi2DoStep(c, 0.0, 1.0, 0), ERR2);
        fmi2FreeInstance(c);
        fmi2FreeInstance(ptr::null_mut());
        // Debug logging: all categories at once, named ones, unknown ones.
        let c = fmi2Instantiate(
            c"x".as_ptr(),
            f2::fmi2Type_fmi2CoSimulation,
            guid.as_ptr(),
            c"".as_ptr(),
            &callbacks,
            0,
            0,
        );
        assert_eq!(fmi2SetDebugLogging(c, 1, 0, ptr::null()), OK2);
        assert_eq!(fmi2EnterInitializationMode(c), OK2);
        assert!(last().contains("Initialization Mode"), "{}", last());
        assert_eq!(
            fmi2SetDebugLogging(c, 0, 1, [c"logBogus".as_ptr()].as_ptr()),
            ERR2
        );
        assert!(last().contains("logBogus"));
        assert_eq!(
            fmi2SetDebugLogging(c, 0, 1, [c"logAll".as_ptr()].as_ptr()),
            OK2
        );
        let n = messages.lock().unwrap().len();
        assert_eq!(fmi2ExitInitializationMode(c), OK2);
        assert_eq!(messages.lock().unwrap().len(), n);
        assert!(messages
            .lock()
            .unwrap()
            .iter()
            .all(|m| !m.2.starts_with("BAD FORMAT")));
        fmi2FreeInstance(c);

        let token = std::ffi::CString::new(INSTANTIATION_TOKEN).unwrap();
        let c = fmi3InstantiateScheduledExecution(
            c"s".as_ptr(),
            token.as_ptr(),
            ptr::null(),
            false,
            false,
            env,
            Some(log3),
            None,
            None,
            None,
        );
        assert!(c.is_null());
        assert!(last().contains("Scheduled Execution"));
        assert!(fmi3InstantiateModelExchange(
            c"m".as_ptr(),
            c"nope".as_ptr(),
            ptr::null(),
            false,
            false,
            env,
            Some(log3)
        )
        .is_null());
        let c = fmi3InstantiateModelExchange(
            c"m".as_ptr(),
            token.as_ptr(),
            ptr::null(),
            false,
            false,
            ptr::null_mut(),
            None,
        );
        assert!(!c.is_null());
        assert_eq!(fmi3SetDebugLogging(c, true, 0, ptr::null()), OK3);
        let mut state: f3::fmi3FMUState = ptr::null_mut();
        assert_eq!(fmi3GetFMUState(c, &mut state), OK3);
        assert_eq!(fmi3FreeFMUState(c, &mut state), OK3);
        fmi3FreeInstance(c);
        assert_eq!(
            std::ffi::CStr::from_ptr(fmi3GetVersion()).to_str(),
            Ok("3.0")
        );
        assert_eq!(
            std::ffi::CStr::from_ptr(fmi2GetVersion()).to_str(),
            Ok("2.0")
        );
        assert_eq!(
            std::ffi::CStr::from_ptr(fmi2GetTypesPlatform()).to_str(),
            Ok("default")
        );
    }
}

#[test]
fn integer_and_boolean_parameters_through_both_versions() {
    let f = Fmu3::cs();
    unsafe {
        assert_eq!(fmi3SetInt32(f.c, &TANH_MODE, 1, &1, 1), OK3);
        assert_eq!(fmi3SetInt32(f.c, &TANH_MODE, 1, &2, 1), ERR3);
        assert!(f.last().contains("tanh_mode"), "{}", f.last());
        let mut m = 0;
        assert_eq!(fmi3GetInt32(f.c, &TANH_MODE, 1, &mut m, 1), OK3);
        assert_eq!(m, 1);
        assert_eq!(fmi3SetBoolean(f.c, &LIFT_OFF, 1, &true, 1), OK3);
        let mut b = false;
        assert_eq!(fmi3GetBoolean(f.c, &LIFT_OFF, 1, &mut b, 1), OK3);
        assert!(b);
        assert_eq!(fmi3SetBoolean(f.c, &LIFT_OFF, 1, &false, 1), OK3);
    }
    f.init();
    // The cubic warning arrives once, as fmi3Warning, with a message.
    let statuses: Vec<u32> = (0..200)
        .map(|k| unsafe {
            let t = k as f64 * 0.001;
            f.set(ROAD, 0.05);
            let (mut a, mut b, mut c, mut d) = (false, false, false, 0.0);
            fmi3DoStep(f.c, t, 0.001, true, &mut a, &mut b, &mut c, &mut d)
        })
        .collect();
    assert_eq!(
        statuses
            .iter()
            .filter(|s| **s == f3::fmi3Status_fmi3Warning)
            .count(),
        1
    );
    assert!(
        statuses
            .iter()
            .all(|s| *s == OK3 || *s == f3::fmi3Status_fmi3Warning),
        "{statuses:?}"
    );
    assert!(f.last().contains("cubic"));
}

// ---------------------------------------------------------------------------------------------
// Hardening (issue 12): declared ranges, finite values, Model Exchange bounds, bounded call time
// ---------------------------------------------------------------------------------------------

const BODY_VEL: u32 = 5;
const SPRING_C1: u32 = 102;
const DAMPER_X1: u32 = 107;
const DAMPER_X5: u32 = 111;
const SOLVER_STEP: u32 = 119;
const OUTPUT_VRS: [u32; 12] = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12];

/// The declared bound of a variable, as the modelDescription states it.
fn declared(name: &str) -> (Option<f64>, Option<f64>) {
    let v = qcar::variables::by_name(name).unwrap();
    (v.min, v.max)
}

/// All outputs through fmi2GetReal: the status and the values.
fn outputs2(f: &Fmu2) -> (u32, [f64; 12]) {
    let mut y = [f64::NAN; 12];
    let status = unsafe { fmi2GetReal(f.c, OUTPUT_VRS.as_ptr(), 12, y.as_mut_ptr()) };
    (status, y)
}

fn outputs3(f: &Fmu3) -> (u32, [f64; 12]) {
    let mut y = [f64::NAN; 12];
    let status = unsafe { fmi3GetFloat64(f.c, OUTPUT_VRS.as_ptr(), 12, y.as_mut_ptr(), 12) };
    (status, y)
}

#[test]
fn values_outside_the_declared_range_are_refused_naming_the_variable_and_the_bound() {
    let (m1_min, _) = declared("m1");
    let m1_min = m1_min.expect("m1 declares a minimum");
    let (road_min, road_max) = declared("road_height");
    assert!(road_min.is_some() && road_max.is_some());
    let f = Fmu2::cs();
    let g = Fmu3::cs();
    // 5e-324 kg is > 0 but no mass: it used to initialize and give wheel_accel = -inf.
    assert_eq!(f.set(M1, 5e-324), ERR2);
    for text in ["m1", "5e-324", "minimum 0.01 kg"] {
        assert!(f.last().contains(text), "{text}: {}", f.last());
    }
    assert_eq!(g.set(M1, 5e-324), ERR3);
    assert!(g.last().contains("m1") && g.last().contains("minimum 0.01 kg"));
    // The bound itself is accepted, the next number below it is not.
    assert_eq!(f.set(M1, m1_min.next_down()), ERR2);
    assert_eq!(f.set(M1, m1_min), OK2, "{}", f.last());
    assert_eq!(f.set(M1, 27.5), OK2);
    // solver.step below its minimum (1e-9 made doStep(h = 1) run for minutes).
    assert_eq!(f.set(SOLVER_STEP, 1e-9), ERR2);
    assert!(
        f.last().contains("solver.step") && f.last().contains("minimum 1e-6 s"),
        "{}",
        f.last()
    );
    f.init();
    g.init();
    // Inputs beyond their declared range: refused, not applied, the outputs stay finite and OK.
    for (vr, x, name) in [
        (ROAD, 1e300, "road_height"),
        (ROAD, road_min.unwrap().next_down(), "road_height"),
        (21, -1e300, "road_velocity"),
        (ACTUATOR, 1e300, "actuator_force"),
    ] {
        assert_eq!(f.set(vr, x), ERR2);
        assert!(
            f.last().contains(name) && f.last().contains("declared"),
            "{}",
            f.last()
        );
        assert_eq!(g.set(vr, x), ERR3);
        assert!(g.last().contains(name), "{}", g.last());
        let (s2, y2) = outputs2(&f);
        let (s3, y3) = outputs3(&g);
        assert_eq!((s2, s3), (OK2, OK3));
        assert!(y2.iter().chain(&y3).all(|y| y.is_finite()), "{y2:?} {y3:?}");
    }
    assert_eq!(f.get(ROAD), 0.0);
    // The whole declared range of the road is usable: a road 1 km up is a shifted equilibrium.
    assert_eq!(f.set(ROAD, road_max.unwrap()), OK2);
    assert_eq!(f.set(ACTUATOR_GAIN, 1e300), ERR2);
    assert!(f.last().contains("actuator.gain"), "{}", f.last());
    assert_eq!(f.run(0, 3, 0.001).len(), 3);
}

#[test]
fn a_non_finite_output_is_an_error_before_and_after_a_failed_step_never_nan_with_ok() {
    // Parameters without a declared bound can still make a force overflow: the damper's constant
    // term x1 * x5 = 1e308 * 10 N. Getters then refuse instead of returning inf with OK.
    let f = Fmu2::cs();
    f.init();
    assert_eq!(f.set(DAMPER_X1, 1e308), OK2);
    assert_eq!(f.set(DAMPER_X5, 10.0), OK2);
    let (status, _) = outputs2(&f);
    assert_eq!(status, ERR2);
    assert!(
        f.last().contains("not finite") && f.last().contains("value reference"),
        "{}",
        f.last()
    );
    // Parameters and the time are still readable.
    assert_eq!(f.get(M1), 27.5);
    // The step diverges (non-finite state): the instance fails; its getters still never return
    // a non-finite value with OK.
    assert_eq!(unsafe { fmi2DoStep(f.c, 0.0, 0.001, 1) }, ERR2);
    assert!(f.last().contains("diverged"), "{}", f.last());
    assert_eq!(outputs2(&f).0, ERR2);
    assert!(f.get(BODY_POS).is_finite());
    assert_eq!(f.set(DAMPER_X1, 0.0), ERR2, "Error mode accepts no setter");
    assert_eq!(unsafe { fmi2Reset(f.c) }, OK2);
    f.init();
    assert_eq!(f.run(0, 5, 0.001).len(), 5);

    let g = Fmu3::cs();
    g.init();
    // A spring too stiff for RK4 at the least solver.step is refused and changes nothing.
    assert_eq!(g.set(SPRING_C1, 1e308), ERR3);
    assert!(g.last().contains("too stiff"), "{}", g.last());
    assert_eq!(g.get(SPRING_C1), 50_000.0);
    assert_eq!(g.set(DAMPER_X1, 1e308), OK3);
    assert_eq!(g.set(DAMPER_X5, 10.0), OK3);
    let (status, _) = outputs3(&g);
    assert_eq!(status, ERR3, "{}", g.last());
    assert!(g.last().contains("not finite"), "{}", g.last());
}

#[test]
fn model_exchange_checks_velocities_the_actuator_state_and_finite_derivatives() {
    unsafe {
        let f = Fmu3::me();
        assert_eq!(
            fmi3EnterInitializationMode(f.c, false, 0.0, 0.0, false, 0.0),
            OK3
        );
        assert_eq!(fmi3ExitInitializationMode(f.c), OK3);
        assert_eq!(fmi3EnterContinuousTimeMode(f.c), OK3);
        // A velocity of 1e160 m/s: its damper force overflows, the derivatives are not finite.
        let x = [0.0, 0.0, 0.0, 1e160, 0.0, 0.0];
        assert_eq!(fmi3SetContinuousStates(f.c, x.as_ptr(), 6), OK3);
        let mut dx = [0.0; 6];
        assert_eq!(
            fmi3GetContinuousStateDerivatives(f.c, dx.as_mut_ptr(), 6),
            ERR3
        );
        assert!(
            f.last().contains("der(") && f.last().contains("not finite"),
            "{}",
            f.last()
        );
        // The state itself is finite and readable (a trial state of the importer's solver).
        assert_eq!(f.get(BODY_VEL), 1e160);
        let mut back = [0.0; 6];
        assert_eq!(fmi3GetContinuousStates(f.c, back.as_mut_ptr(), 6), OK3);
        assert_eq!(back, x);
        let mut col = [0.0; 1];
        assert_eq!(
            fmi3GetDirectionalDerivative(f.c, &31, 1, &6, 1, &1.0, 1, col.as_mut_ptr(), 1),
            ERR3,
            "{col:?}"
        );
        // Accepting it as an integrator step fails the instance: it used to return OK.
        let (mut enter, mut terminate) = (true, true);
        assert_eq!(
            fmi3CompletedIntegratorStep(f.c, true, &mut enter, &mut terminate),
            ERR3
        );
        assert!(
            f.last().contains("body_vel") && f.last().contains("diverged"),
            "{}",
            f.last()
        );
        assert_eq!(fmi3SetContinuousStates(f.c, x.as_ptr(), 6), ERR3);
        assert_eq!(fmi3Reset(f.c), OK3);

        // FMI 2: a velocity whose derivatives are still finite, and the actuator state.
        let g = Fmu2::new(f2::fmi2Type_fmi2ModelExchange);
        for (x, word) in [
            ([0.0, 1e100, 0.0, 0.0, 0.0], "wheel_vel"),
            ([0.0, 0.0, 0.0, 0.0, 1e12], "actuator_applied_force"),
        ] {
            assert_eq!(fmi2Reset(g.c), OK2);
            assert_eq!(fmi2EnterInitializationMode(g.c), OK2);
            assert_eq!(fmi2ExitInitializationMode(g.c), OK2);
            assert_eq!(fmi2EnterContinuousTimeMode(g.c), OK2);
            assert_eq!(fmi2SetContinuousStates(g.c, x.as_ptr(), 6), OK2);
            let mut dx = [f64::NAN; 6];
            let status = fmi2GetDerivatives(g.c, dx.as_mut_ptr(), 6);
            assert!(
                status == ERR2 || dx.iter().all(|d| d.is_finite()),
                "OK with {dx:?}"
            );
            let (mut enter, mut terminate) = (1, 1);
            assert_eq!(
                fmi2CompletedIntegratorStep(g.c, 1, &mut enter, &mut terminate),
                ERR2
            );
            assert!(
                g.last().contains(word) && g.last().contains("diverged"),
                "{}",
                g.last()
            );
        }
        // A seed that overflows the sensitivity is an error, not inf with OK.
        assert_eq!(fmi2Reset(g.c), OK2);
        g.init_me();
        let mut out = [0.0; 1];
        assert_eq!(
            fmi2GetDirectionalDerivative(g.c, &31, 1, &4, 1, &1e308, out.as_mut_ptr()),
            ERR2
        );
        assert!(g.last().contains("der(wheel_vel)"), "{}", g.last());
        assert_eq!(
            fmi2GetDirectionalDerivative(g.c, &31, 1, &4, 1, &f64::NAN, out.as_mut_ptr()),
            ERR2
        );
        assert_eq!(
            fmi2GetDirectionalDerivative(g.c, &31, 1, &4, 1, &1.0, out.as_mut_ptr()),
            OK2
        );
        assert!(out[0].is_finite() && out[0] < 0.0);
    }
}

#[test]
fn solver_step_at_its_declared_minimum_steps_one_second_in_well_under_a_second() {
    // A hang guard, not a speed test: 1e-9 s took over 100 s per second simulated; at the declared
    // minimum a 1 s step is 10^6 RK4 substeps (about 0.25 s measured on the project's machine).
    let (min, _) = declared("solver.step");
    let min = min.unwrap();
    let f = Fmu2::cs();
    assert_eq!(f.set(SOLVER_STEP, min), OK2);
    f.init();
    assert_eq!(f.set(ROAD, 0.01), OK2);
    let start = std::time::Instant::now();
    assert_eq!(unsafe { fmi2DoStep(f.c, 0.0, 1.0, 1) }, OK2, "{}", f.last());
    let seconds = start.elapsed().as_secs_f64();
    eprintln!("doStep(h = 1 s) at solver.step = {min} s: {seconds:.3} s");
    assert!(seconds < 5.0, "{seconds} s");
    // The body settled on the raised road, as with the default solver step.
    assert!((f.get(BODY_POS) - 0.01).abs() < 1e-3, "{}", f.get(BODY_POS));

    // A step that needs more substeps than one call takes is refused at once (h = 1e10 s at the
    // default 1 ms used to run for days), and the instance goes on.
    let g = Fmu3::cs();
    unsafe {
        assert_eq!(
            fmi3EnterInitializationMode(g.c, false, 0.0, 0.0, false, 0.0),
            OK3
        );
        assert_eq!(fmi3ExitInitializationMode(g.c), OK3);
        for h in [1e10, 1e300, f64::MAX, 1000.001] {
            let (mut a, mut b, mut c, mut d) = (false, false, false, 0.0);
            let start = std::time::Instant::now();
            assert_eq!(
                fmi3DoStep(g.c, 0.0, h, true, &mut a, &mut b, &mut c, &mut d),
                ERR3
            );
            assert!(start.elapsed().as_secs_f64() < 1.0);
            assert!(g.last().contains("substeps"), "{}", g.last());
        }
        let (mut a, mut b, mut c, mut d) = (false, false, false, 0.0);
        assert_eq!(
            fmi3DoStep(g.c, 1e308, 1e308, true, &mut a, &mut b, &mut c, &mut d),
            ERR3
        );
        assert!(g.last().contains("not finite"), "{}", g.last());
        assert_eq!(g.run(0, 3, 0.001).len(), 3);
    }
}
