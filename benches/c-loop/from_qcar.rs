//! `CParams` from qcar's parameters and static equilibrium, for the core benchmark and the test
//! that the C loop computes the same as the core. Included with `#[path]` by both, not part of
//! qcar-cref: qcar dev-depends on qcar-cref, so qcar-cref cannot depend on qcar.

use qcar::model::{Equilibrium, Params};

pub fn c_params(p: &Params, eq: &Equilibrium) -> qcar_cref::CParams {
    qcar_cref::CParams {
        m1: p.m1,
        m2: p.sprung_mass(),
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
    }
}
