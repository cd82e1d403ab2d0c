//! The quarter car's simulation loop in C (base model, tanh mode 0; see the comment at the top of
//! rk4.c for what it covers), written as a C programmer writes it for speed: the reference the
//! core benchmark measures the Rust core against. Benchmark-only: nothing in qcar depends on it.

use std::ffi::c_ulong;

/// Mirrors `qcar_params` in rk4.c; `from_qcar.rs` (next to `src/`, outside this crate) fills it
/// from qcar's parameters (`m2` is the sprung mass, payload included).
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct CParams {
    pub m1: f64,
    pub m2: f64,
    pub c1: f64,
    pub c2: f64,
    pub c3: f64,
    pub c4: f64,
    pub c5: f64,
    pub x1: f64,
    pub x2: f64,
    pub x3: f64,
    pub x4: f64,
    pub x5: f64,
    pub x6: f64,
    pub sigma_dz: f64,
    pub k1: f64,
    pub k2: f64,
    pub k3: f64,
    pub g: f64,
    pub s0: f64,
    pub d0: f64,
}

/// `qcar_prepared` of rk4.c: the constants the loop uses, computed once by `qcar_c_prepare`.
/// Opaque here: only C reads it.
#[repr(C)]
#[derive(Debug, Clone, Copy)]
pub struct CPrepared {
    values: [f64; PREPARED_VALUES],
}

/// Doubles in `qcar_prepared` (rk4.c asserts the same size).
const PREPARED_VALUES: usize = 17;

/// Values per output row (model.md's 12 outputs, in its order).
pub const OUTPUTS: usize = 12;

extern "C" {
    fn qcar_c_prepare(p: *const CParams, out: *mut CPrepared);
    fn qcar_c_rk4_step(p: *const CPrepared, x: *mut f64, q: f64, dt: f64);
    fn qcar_c_simulate(
        p: *const CPrepared,
        x: *mut f64,
        road: *const f64,
        samples: c_ulong,
        dt: f64,
        out: *mut f64,
    );
}

impl CParams {
    /// The constants of the C loop, computed once per simulation.
    pub fn prepare(&self) -> CPrepared {
        let mut out = CPrepared {
            values: [0.0; PREPARED_VALUES],
        };
        // SAFETY: both point to valid structs of the layouts rk4.c declares.
        unsafe { qcar_c_prepare(self, &mut out) };
        out
    }
}

/// One RK4 step of the C reference, road height `q` held.
pub fn rk4_step(p: &CPrepared, x: &mut [f64; 4], q: f64, dt: f64) {
    // SAFETY: p and x point to valid, properly sized data for the duration of the call.
    unsafe { qcar_c_rk4_step(p, x.as_mut_ptr(), q, dt) }
}

/// The simulation of qcar's `simulate` over road samples of step `dt`: `out` gets one row of
/// [`OUTPUTS`] values per sample (row 0 the initial state, row k + 1 after the step over sample
/// k, held); `x` ends at the last state.
pub fn simulate(p: &CPrepared, x: &mut [f64; 4], road: &[f64], dt: f64, out: &mut [f64]) {
    assert_eq!(
        out.len(),
        OUTPUTS * road.len(),
        "one output row per road sample"
    );
    // SAFETY: road holds road.len() samples, out OUTPUTS per sample, x 4 values.
    unsafe {
        qcar_c_simulate(
            p,
            x.as_mut_ptr(),
            road.as_ptr(),
            road.len() as c_ulong,
            dt,
            out.as_mut_ptr(),
        )
    }
}
