//! The benchmark's C loop computes the same thing as the core: without this the speed ratio
//! would compare different work.

use qcar::model::integrator::rk4_step;
use qcar::model::{static_equilibrium, Inputs, Params};

#[path = "../benches/c-loop/from_qcar.rs"]
mod from_qcar;
use from_qcar::c_params;

#[test]
fn c_reference_step_equals_the_core_step() {
    for p in [
        Params::plausible(),
        Params {
            k1: 0.95,
            k2: 0.83,
            k3: 0.7,
            c5: 1e6,
            ..Params::plausible()
        },
    ] {
        let eq = static_equilibrium(&p).unwrap();
        let cp = c_params(&p, &eq);
        let mut x = [0.0; 6];
        let mut y = [0.0; 4];
        for k in 0..2000 {
            let q = 0.02 * (k as f64 * 0.011).sin();
            x = rk4_step(&p, &eq, &x, 0.0, 1e-3, &|_| Inputs::road(q));
            qcar_cref::rk4_step(&cp, &mut y, q, 1e-3);
        }
        for i in 0..4 {
            assert!(
                (x[i] - y[i]).abs() <= 1e-12 * x[i].abs().max(1e-3),
                "{x:?} {y:?}"
            );
        }
    }
}
