//! A C implementation of the quarter car's RK4 step (base model, tanh mode 0), the speed
//! reference of the core benchmark. Benchmark-only: nothing in qcar depends on it.

/// Mirrors `qcar_params` in rk4.c; `from_qcar.rs` (next to `src/`, outside this crate) fills it
/// from qcar's parameters.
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

extern "C" {
    fn qcar_c_rk4_step(p: *const CParams, x: *mut f64, q: f64, dt: f64);
    fn qcar_c_simulate(
        p: *const CParams,
        x: *mut f64,
        road: *const f64,
        n: std::ffi::c_ulong,
        dt: f64,
    );
}

/// One RK4 step of the C reference, road height `q` held.
pub fn rk4_step(p: &CParams, x: &mut [f64; 4], q: f64, dt: f64) {
    // SAFETY: p and x point to valid, properly sized data for the duration of the call.
    unsafe { qcar_c_rk4_step(p, x.as_mut_ptr(), q, dt) }
}

/// One RK4 step per road sample.
pub fn simulate(p: &CParams, x: &mut [f64; 4], road: &[f64], dt: f64) {
    // SAFETY: road holds road.len() samples; x holds 4.
    unsafe {
        qcar_c_simulate(
            p,
            x.as_mut_ptr(),
            road.as_ptr(),
            road.len() as std::ffi::c_ulong,
            dt,
        )
    }
}
