//! Speed of the model core: one RK4 step and a 1024-step simulation, each beside the same work
//! done by a plain C loop (benches/c-loop), so the ratio is measured in one run.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use qcar::model::integrator::rk4_step;
use qcar::model::{simulate, static_equilibrium, InputSeries, Inputs, Params};

#[path = "c-loop/from_qcar.rs"]
mod from_qcar;
use from_qcar::c_params;

fn road(n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| 0.01 * (k as f64 * 0.0137).sin() * (k as f64 * 0.0031).cos())
        .collect()
}

fn bench_step(c: &mut Criterion) {
    let p = Params::plausible();
    let eq = static_equilibrium(&p).unwrap();
    let x = [0.001, 0.02, -0.003, 0.01, 0.0, 0.0];
    let held = Inputs::road(0.004);
    let mut group = c.benchmark_group("rk4_step");
    group.bench_function("rust_core", |b| {
        b.iter(|| rk4_step(&p, &eq, black_box(&x), 0.0, 1e-3, &|_| black_box(held)))
    });
    let cp = c_params(&p, &eq);
    group.bench_function("c_loop", |b| {
        b.iter(|| {
            let mut y = black_box([x[0], x[1], x[2], x[3]]);
            qcar_cref::rk4_step(&cp, &mut y, black_box(0.004), 1e-3);
            y
        })
    });
    group.finish();
}

fn bench_simulation(c: &mut Criterion) {
    let p = Params::plausible();
    let n = 1024;
    let q = road(n + 1);
    let series = InputSeries {
        time: (0..=n).map(|k| k as f64 * 1e-3).collect(),
        inputs: q.iter().map(|&h| Inputs::road(h)).collect(),
    };
    let mut group = c.benchmark_group("simulate_1024_steps");
    group.bench_function("rust_core", |b| {
        b.iter(|| simulate(&p, black_box(&series)).unwrap())
    });
    let cp = c_params(&p, &static_equilibrium(&p).unwrap());
    group.bench_function("c_loop_states_only", |b| {
        b.iter(|| {
            let mut x = [q[0], 0.0, q[0], 0.0];
            qcar_cref::simulate(&cp, &mut x, black_box(&q[..n]), 1e-3);
            x
        })
    });
    group.finish();
}

criterion_group!(benches, bench_step, bench_simulation);
criterion_main!(benches);
