//! The benchmark's C loop computes the same thing as the core: without this the speed ratio
//! would compare different work.

use qcar::model::{simulate, static_equilibrium, InputSeries, Inputs, Outputs, Params};

#[path = "../benches/c-loop/from_qcar.rs"]
mod from_qcar;
use from_qcar::c_params;

#[test]
fn c_reference_simulation_equals_the_core_simulation() {
    for p in [
        Params::plausible(),
        Params {
            k1: 0.95,
            k2: 0.83,
            k3: 0.7,
            c5: 1e6,
            payload_mass: 40.0,
            ..Params::plausible()
        },
    ] {
        let n = 2000;
        let road: Vec<f64> = (0..n).map(|k| 0.02 * (k as f64 * 0.011).sin()).collect();
        let series = InputSeries {
            time: (0..n).map(|k| k as f64 * 1e-3).collect(),
            inputs: road.iter().map(|&q| Inputs::road(q)).collect(),
        };
        let rust = simulate(&p, &series).unwrap();
        let prepared = c_params(&p, &static_equilibrium(&p).unwrap()).prepare();
        let mut x = [road[0], 0.0, road[0], 0.0];
        let mut c = vec![0.0; qcar_cref::OUTPUTS * n];
        qcar_cref::simulate(&prepared, &mut x, &road, 1e-3, &mut c);
        for (name, i) in Outputs::NAMES.iter().zip(0..) {
            let r: Vec<f64> = rust.outputs.iter().map(|o| o.values()[i]).collect();
            let scale = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(
                scale > 0.0,
                "{name} is zero throughout: the comparison would be empty"
            );
            for (k, rk) in r.iter().enumerate() {
                let ck = c[qcar_cref::OUTPUTS * k + i];
                assert!(
                    (rk - ck).abs() <= 1e-11 * scale,
                    "{name} at row {k}: Rust {rk}, C {ck}"
                );
            }
        }
    }
}
