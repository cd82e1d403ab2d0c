//! The exported FMI 2.0 / 3.0 functions called directly through the rlib, as an importer
//! would: the life cycle, the law on the outputs, refused values that change nothing, illegal
//! call sequences, foreign pointers and the messages the logger receives.
//!
//! The loggers are the ABI test harness the QuarterCar's `tests/fmi_abi.rs` uses too
//! (`qcar_fmi_plumbing::harness`, which explains how FMI 2's variadic logger is received).
#![cfg(all(target_os = "linux", target_arch = "x86_64"))]

use std::ffi::{c_void, CString};
use std::ptr;

use fmi_sys::fmi2 as f2;
use qcar_controller::law::{actuator_force, DEFAULT_GAINS};
use qcar_controller::variables::INSTANTIATION_TOKEN;
use qcar_fmi_plumbing::harness::{log3, Recorder, ERR2, ERR3, OK2, OK3};
use skyhook_controller::fmi2::*;
use skyhook_controller::fmi3::*;

const BODY_VEL: u32 = 1;
const WHEEL_VEL: u32 = 2;
const FORCE: u32 = 3;
const C_SKY: u32 = 10;
const C_GROUND: u32 = 11;
const FORCE_MAX: u32 = 12;

#[test]
fn fmi2_computes_the_law_and_refuses_bad_values_without_changing_anything() {
    let messages = Recorder::default();
    let callbacks = messages.fmi2_callbacks();
    let guid = CString::new(INSTANTIATION_TOKEN).unwrap();
    unsafe {
        // Model Exchange and a foreign GUID are refused with a message.
        let me = fmi2Instantiate(
            c"c".as_ptr(),
            f2::fmi2Type_fmi2ModelExchange,
            guid.as_ptr(),
            ptr::null(),
            &callbacks,
            0,
            0,
        );
        assert!(me.is_null());
        let wrong = fmi2Instantiate(
            c"c".as_ptr(),
            f2::fmi2Type_fmi2CoSimulation,
            c"{0}".as_ptr(),
            ptr::null(),
            &callbacks,
            0,
            0,
        );
        assert!(wrong.is_null());
        assert_eq!(messages.errors().len(), 2, "{:?}", messages.errors());

        let c = fmi2Instantiate(
            c"c".as_ptr(),
            f2::fmi2Type_fmi2CoSimulation,
            guid.as_ptr(),
            ptr::null(),
            &callbacks,
            0,
            1,
        );
        assert!(!c.is_null());
        // Getters are not allowed before initialization (FMI 2).
        let mut out = [0.0];
        assert_eq!(fmi2GetReal(c, &FORCE, 1, out.as_mut_ptr()), ERR2);
        assert!(messages
            .errors()
            .last()
            .unwrap()
            .contains("illegal call sequence"));
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK2);
        assert_eq!(fmi2EnterInitializationMode(c), OK2);
        assert_eq!(fmi2ExitInitializationMode(c), OK2);

        let vrs = [BODY_VEL, WHEEL_VEL, C_GROUND];
        assert_eq!(
            fmi2SetReal(c, vrs.as_ptr(), 3, [0.1, -0.2, 400.0].as_ptr()),
            OK2
        );
        assert_eq!(fmi2DoStep(c, 0.0, 0.001, 1), OK2);
        assert_eq!(fmi2GetReal(c, &FORCE, 1, out.as_mut_ptr()), OK2);
        let gains = qcar_controller::law::Gains {
            c_ground: 400.0,
            ..DEFAULT_GAINS
        };
        assert_eq!(out[0], actuator_force(&gains, 0.1, -0.2));
        assert_eq!(out[0], -2500.0 * 0.1 - 400.0 * 0.2);

        // A negative gain in a batch with a good input: refused, nothing applied.
        let n = messages.errors().len();
        let vrs = [BODY_VEL, C_SKY];
        assert_eq!(fmi2SetReal(c, vrs.as_ptr(), 2, [0.5, -1.0].as_ptr()), ERR2);
        assert!(messages.errors()[n].contains("c_sky"));
        let mut both = [0.0; 2];
        assert_eq!(fmi2GetReal(c, vrs.as_ptr(), 2, both.as_mut_ptr()), OK2);
        assert_eq!(both, [0.1, DEFAULT_GAINS.c_sky]);
        // A NaN input, the output, an unknown value reference: refused.
        assert_eq!(fmi2SetReal(c, &WHEEL_VEL, 1, &f64::NAN), ERR2);
        assert_eq!(fmi2SetReal(c, &FORCE, 1, &1.0), ERR2);
        assert_eq!(fmi2SetReal(c, &99, 1, &1.0), ERR2);
        assert_eq!(fmi2GetReal(c, &99, 1, out.as_mut_ptr()), ERR2);
        assert_eq!(fmi2SetInteger(c, &C_SKY, 1, &1), ERR2);
        assert_eq!(fmi2DoStep(c, 0.001, -1.0, 1), ERR2);
        // Saturation.
        assert_eq!(fmi2SetReal(c, &FORCE_MAX, 1, &50.0), OK2);
        assert_eq!(fmi2GetReal(c, &FORCE, 1, out.as_mut_ptr()), OK2);
        assert_eq!(out[0], -50.0);
        // Unsupported functions say so.
        let mut state: f2::fmi2FMUstate = ptr::null_mut();
        assert_eq!(fmi2GetFMUstate(c, &mut state), ERR2);
        assert!(messages.errors().last().unwrap().contains("not supported"));

        // Reset restores every start value.
        assert_eq!(fmi2Terminate(c), OK2);
        assert_eq!(fmi2Reset(c), OK2);
        assert_eq!(fmi2EnterInitializationMode(c), OK2);
        let vrs = [BODY_VEL, C_SKY, C_GROUND, FORCE_MAX, FORCE];
        let mut all = [9.0; 5];
        assert_eq!(fmi2GetReal(c, vrs.as_ptr(), 5, all.as_mut_ptr()), OK2);
        assert_eq!(
            all,
            [
                0.0,
                DEFAULT_GAINS.c_sky,
                DEFAULT_GAINS.c_ground,
                DEFAULT_GAINS.force_max,
                0.0
            ]
        );
        let formats_ok = messages
            .lock()
            .unwrap()
            .iter()
            .all(|m| !m.2.starts_with("BAD FORMAT"));
        assert!(formats_ok);
        fmi2FreeInstance(c);
        // A freed or foreign pointer is refused without being touched.
        let mut junk = [0u64; 16];
        let foreign = junk.as_mut_ptr().cast::<c_void>();
        assert_eq!(fmi2DoStep(foreign, 0.0, 0.001, 1), ERR2);
        assert_eq!(fmi2DoStep(ptr::null_mut(), 0.0, 0.001, 1), ERR2);
        fmi2FreeInstance(foreign);
    }
}

#[test]
fn fmi3_runs_the_life_cycle_and_steps_the_time() {
    let messages = Recorder::default();
    let env = messages.environment();
    let token = CString::new(INSTANTIATION_TOKEN).unwrap();
    unsafe {
        let me = fmi3InstantiateModelExchange(
            c"c".as_ptr(),
            token.as_ptr(),
            ptr::null(),
            false,
            false,
            env,
            Some(log3),
        );
        assert!(me.is_null());
        let c = fmi3InstantiateCoSimulation(
            c"c".as_ptr(),
            token.as_ptr(),
            ptr::null(),
            false,
            true,
            false,
            false,
            ptr::null(),
            0,
            env,
            Some(log3),
            None,
        );
        assert!(!c.is_null());
        assert_eq!(
            fmi3EnterInitializationMode(c, false, 0.0, 2.0, false, 0.0),
            OK3
        );
        assert_eq!(fmi3ExitInitializationMode(c), OK3);
        let vrs = [BODY_VEL, C_SKY];
        assert_eq!(
            fmi3SetFloat64(c, vrs.as_ptr(), 2, [-0.3, 1000.0].as_ptr(), 2),
            OK3
        );
        // nValues must match for scalars
        assert_eq!(
            fmi3SetFloat64(c, vrs.as_ptr(), 2, [0.0; 3].as_ptr(), 3),
            ERR3
        );
        let (mut event, mut terminate, mut early, mut last) = (true, true, true, 0.0);
        assert_eq!(
            fmi3DoStep(
                c,
                2.0,
                0.5,
                false,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last
            ),
            OK3
        );
        assert!(!event && !terminate && !early);
        assert_eq!(last, 2.5);
        let mut out = [0.0; 2];
        let vrs = [FORCE, 0];
        assert_eq!(fmi3GetFloat64(c, vrs.as_ptr(), 2, out.as_mut_ptr(), 2), OK3);
        assert_eq!(out, [300.0, 2.5]);
        assert_eq!(fmi3EnterEventMode(c), ERR3);
        assert_eq!(fmi3Terminate(c), OK3);
        assert_eq!(
            fmi3DoStep(
                c,
                2.5,
                0.5,
                false,
                &mut event,
                &mut terminate,
                &mut early,
                &mut last
            ),
            ERR3
        );
        assert!(messages
            .errors()
            .last()
            .unwrap()
            .contains("illegal call sequence"));
        fmi3FreeInstance(c);
    }
    let all = messages.lock().unwrap();
    assert!(
        all.iter().any(|m| m.1 == "logEvents"),
        "loggingOn sends events"
    );
}
