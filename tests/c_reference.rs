//! The benchmark's C loop computes the same thing as the core: without this the speed ratio
//! would compare different work.

use qcar::model::integrator::rk4_step;
use qcar::model::{static_equilibrium, Inputs, Params};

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
        let cp = qcar_cref::CParams {
            m1: p.m1,
            m2: p.m2,
            c1: p.c1,
            c2: p.c2,
            c3: p.c3,
            c4: p.c4,
            c5: p.c5,
            x1: p.x1,
            x2: p.x2,
            x3: p.x3,
            x4: p.x4,
            x5: p.x5,
            x6: p.x6,
            sigma_dz: p.sigma_dz,
            k1: p.k1,
            k2: p.k2,
            k3: p.k3,
            g: p.gravity,
            s0: eq.s0,
            d0: eq.d0,
        };
        let mut x = [0.0; 4];
        let mut y = x;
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
