//! The exported FMI 2.0 / 3.0 functions called directly through the rlib, as an importer
//! would: the life cycle, the law on the outputs, refused values that change nothing, illegal
//! call sequences, foreign pointers and the messages the logger receives.
//!
//! FMI 2's logger is variadic; the FMU always calls it with the format `"%s"` and one string
//! argument, so a non-variadic callback with that one extra argument receives the same registers
//! under the x86_64 System V ABI (the only platform the FMU is built for), as in the QuarterCar's
//! `tests/fmi_abi.rs`.
#![cfg(all(target_os = "linux", target_arch = "x86_64"))]

use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr;
use std::sync::Mutex;

use fmi_sys::fmi2 as f2;
use fmi_sys::fmi3 as f3;
use qcar_controller::law::{actuator_force, DEFAULT_GAINS};
use qcar_controller::variables::INSTANTIATION_TOKEN;
use skyhook_controller::fmi2::*;
use skyhook_controller::fmi3::*;

type Messages = Mutex<Vec<(u32, String, String)>>;

fn record(env: *mut c_void, status: u32, category: *const c_char, message: String) {
    // SAFETY: env is the test's `Messages` box.
    let messages = unsafe { &*(env as *const Messages) };
    let category = unsafe { CStr::from_ptr(category) }
        .to_string_lossy()
        .into_owned();
    messages.lock().unwrap().push((status, category, message));
}

unsafe extern "C" fn log2(
    env: f2::fmi2ComponentEnvironment,
    _instance_name: f2::fmi2String,
    status: f2::fmi2Status,
    category: f2::fmi2String,
    format: f2::fmi2String,
    arg: *const c_char,
) {
    let format = CStr::from_ptr(format).to_string_lossy();
    let message = if format == "%s" {
        CStr::from_ptr(arg).to_string_lossy().into_owned()
    } else {
        format!("BAD FORMAT {format}")
    };
    record(env, status, category, message);
}

unsafe extern "C" fn log3(
    env: f3::fmi3InstanceEnvironment,
    status: f3::fmi3Status,
    category: f3::fmi3String,
    message: f3::fmi3String,
) {
    let message = CStr::from_ptr(message).to_string_lossy().into_owned();
    record(env, status, category, message);
}

fn fmi2_logger() -> f2::fmi2CallbackLogger {
    type Fixed = unsafe extern "C" fn(
        f2::fmi2ComponentEnvironment,
        f2::fmi2String,
        f2::fmi2Status,
        f2::fmi2String,
        f2::fmi2String,
        *const c_char,
    );
    type Variadic = unsafe extern "C" fn(
        f2::fmi2ComponentEnvironment,
        f2::fmi2String,
        f2::fmi2Status,
        f2::fmi2String,
        f2::fmi2String,
        ...
    );
    // SAFETY: see the module documentation.
    Some(unsafe { std::mem::transmute::<Fixed, Variadic>(log2 as Fixed) })
}

const BODY_VEL: u32 = 1;
const WHEEL_VEL: u32 = 2;
const FORCE: u32 = 3;
const C_SKY: u32 = 10;
const C_GROUND: u32 = 11;
const FORCE_MAX: u32 = 12;

const OK2: u32 = f2::fmi2Status_fmi2OK;
const ERR2: u32 = f2::fmi2Status_fmi2Error;
const OK3: u32 = f3::fmi3Status_fmi3OK;
const ERR3: u32 = f3::fmi3Status_fmi3Error;

fn errors(messages: &Messages) -> Vec<String> {
    messages
        .lock()
        .unwrap()
        .iter()
        .filter(|m| m.1 == "logStatusError")
        .map(|m| m.2.clone())
        .collect()
}

#[test]
fn fmi2_computes_the_law_and_refuses_bad_values_without_changing_anything() {
    let messages = Box::<Messages>::default();
    let callbacks = f2::fmi2CallbackFunctions {
        logger: fmi2_logger(),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: &*messages as *const Messages as *mut c_void,
    };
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
        assert_eq!(errors(&messages).len(), 2, "{:?}", errors(&messages));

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
        assert!(errors(&messages)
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
        let n = errors(&messages).len();
        let vrs = [BODY_VEL, C_SKY];
        assert_eq!(fmi2SetReal(c, vrs.as_ptr(), 2, [0.5, -1.0].as_ptr()), ERR2);
        assert!(errors(&messages)[n].contains("c_sky"));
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
        assert!(errors(&messages).last().unwrap().contains("not supported"));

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
    let messages = Box::<Messages>::default();
    let env = &*messages as *const Messages as *mut c_void;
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
        assert!(errors(&messages)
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
