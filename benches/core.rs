//! Speed of the model core: one RK4 step and a 1024-step simulation with every output per step,
//! each beside the same work done by a well-written C loop (benches/c-loop), so the ratio is
//! measured in one run. After criterion's groups the bench times both simulations again in
//! interleaved rounds and prints the per-step times and their ratio (Rust / C).

use std::hint::black_box;
use std::time::Instant;

use criterion::Criterion;
use qcar::model::forces::Prepared;
use qcar::model::integrator::rk4_step_prepared;
use qcar::model::{simulate, static_equilibrium, InputSeries, Inputs, Params};

#[path = "c-loop/from_qcar.rs"]
mod from_qcar;
use from_qcar::c_params;

const STEPS: usize = 1024;

fn road(n: usize) -> Vec<f64> {
    (0..n)
        .map(|k| 0.01 * (k as f64 * 0.0137).sin() * (k as f64 * 0.0031).cos())
        .collect()
}

fn series(q: &[f64]) -> InputSeries {
    InputSeries {
        time: (0..q.len()).map(|k| k as f64 * 1e-3).collect(),
        inputs: q.iter().map(|&h| Inputs::road(h)).collect(),
    }
}

fn bench_step(c: &mut Criterion) {
    let p = Params::plausible();
    let eq = static_equilibrium(&p).unwrap();
    let prepared = Prepared::new(p.clone(), eq);
    let x = [0.001, 0.02, -0.003, 0.01, 0.0, 0.0];
    let held = Inputs::road(0.004);
    let mut group = c.benchmark_group("rk4_step");
    group.bench_function("rust_core", |b| {
        b.iter(|| rk4_step_prepared(&prepared, black_box(&x), 0.0, 1e-3, &|_| black_box(held)))
    });
    let cp = c_params(&p, &eq).prepare();
    group.bench_function("c_loop", |b| {
        b.iter(|| {
            let mut y = black_box([x[0], x[1], x[2], x[3]]);
            qcar_cref::rk4_step(&cp, &mut y, black_box(0.004), 1e-3);
            y
        })
    });
    group.finish();
}

/// The two simulations the bench compares: Rust `simulate` (equilibrium, loop, every output per
/// step) and the C loop (its constants and every output per step).
struct Pair {
    params: Params,
    series: InputSeries,
    road: Vec<f64>,
    c_params: qcar_cref::CParams,
    c_out: Vec<f64>,
}

impl Pair {
    fn new() -> Self {
        let params = Params::plausible();
        let road = road(STEPS + 1);
        let c_params = c_params(&params, &static_equilibrium(&params).unwrap());
        Self {
            series: series(&road),
            c_out: vec![0.0; qcar_cref::OUTPUTS * road.len()],
            params,
            road,
            c_params,
        }
    }

    fn rust(&self) -> usize {
        simulate(&self.params, black_box(&self.series))
            .unwrap()
            .outputs
            .len()
    }

    fn c(&mut self) -> f64 {
        let prepared = black_box(&self.c_params).prepare();
        let mut x = [self.road[0], 0.0, self.road[0], 0.0];
        qcar_cref::simulate(
            &prepared,
            &mut x,
            black_box(&self.road),
            1e-3,
            &mut self.c_out,
        );
        self.c_out[self.c_out.len() - 1]
    }
}

fn bench_simulation(c: &mut Criterion) {
    let mut pair = Pair::new();
    let mut group = c.benchmark_group("simulate_1024_steps");
    group.bench_function("rust_core", |b| b.iter(|| pair.rust()));
    group.bench_function("c_loop", |b| b.iter(|| pair.c()));
    group.finish();
}

/// Per-step times of both simulations, as medians over interleaved rounds (the machine's load
/// changes alike for both), and their ratio. The Rust simulation solves the static equilibrium
/// once per run (the C loop is given it): its share is timed on its own in the same rounds.
fn print_ratio() {
    let mut pair = Pair::new();
    let (rounds, calls) = (41, 100);
    let mut rust = Vec::with_capacity(rounds);
    let mut c = Vec::with_capacity(rounds);
    let mut equilibrium = Vec::with_capacity(rounds);
    let per_step = |start: Instant| start.elapsed().as_secs_f64() * 1e9 / (calls * STEPS) as f64;
    for _ in 0..rounds {
        let start = Instant::now();
        for _ in 0..calls {
            black_box(pair.rust());
        }
        rust.push(per_step(start));
        let start = Instant::now();
        for _ in 0..calls {
            black_box(pair.c());
        }
        c.push(per_step(start));
        let start = Instant::now();
        for _ in 0..calls {
            black_box(static_equilibrium(black_box(&pair.params)).unwrap());
        }
        equilibrium.push(per_step(start));
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (r, cc, eq) = (median(&mut rust), median(&mut c), median(&mut equilibrium));
    println!(
        "simulate per step (every output, median of {rounds} interleaved rounds of {calls} runs \
         of {STEPS} steps): Rust {r:.1} ns, C {cc:.1} ns, ratio Rust / C = {:.3}",
        r / cc
    );
    println!(
        "of which the Rust run's static equilibrium: {eq:.1} ns per step ({:.2} us per run); \
         without it, ratio Rust / C = {:.3}",
        eq * STEPS as f64 * 1e-3,
        (r - eq) / cc
    );
}

fn main() {
    let mut criterion = Criterion::default().configure_from_args();
    bench_step(&mut criterion);
    bench_simulation(&mut criterion);
    criterion.final_summary();
    // `cargo test --benches` runs the bench once as a test: no timing there.
    if std::env::args().any(|a| a == "--bench") {
        print_ratio();
    }
}
