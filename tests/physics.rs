//! Physics checks of the model core against independent references: the static equilibrium
//! residual, the analytic transfer function of the linearization, RK4's convergence order, the
//! energy balance, and the effect of group 2 wear on the modes (seed-findings.md).

use std::f64::consts::PI;

use nalgebra::{Complex, Matrix2, Matrix4};
use qcar::model::linear::linearize;
use qcar::model::{static_equilibrium, Inputs, Model, Params};

/// Group 2 of Table 2 (after 200 000 km).
fn group2(p: Params) -> Params {
    Params {
        k1: 0.95,
        k2: 0.83,
        k3: 0.70,
        ..p
    }
}

/// `plausible` with the damper made symmetric at the mean slope (x2 = x3 = (x2 + x3)/2), the
/// linearization of seed-findings.md.
fn symmetric(p: Params) -> Params {
    let mean = 0.5 * (p.x2 + p.x3);
    Params {
        x2: mean,
        x3: mean,
        ..p
    }
}

/// The linear quarter car about the static equilibrium, derived here from the equations of
/// model.md (not from the core's force code): masses, suspension stiffness and damping, tire
/// stiffness.
struct Linear {
    m1: f64,
    m2: f64,
    ks: f64,
    cs: f64,
    kt: f64,
}

impl Linear {
    fn of(p: &Params) -> Self {
        let eq = static_equilibrium(p).unwrap();
        let (s0, d0) = (eq.s0, eq.d0);
        // d/ds of k1(c1 s + c2 s^3); d/dsdot of eq. 5 at sdot = 0, d = 0 (tanh(0) = 0; x4 term is
        // second order); the position term's slope x1*x6*T'(0)/(3 sigma) is zero for x1 = 0.
        let ks = p.k1 * (p.c1 + 3.0 * p.c2 * s0 * s0) + p.k2 * p.x1 * p.x6 / (3.0 * p.sigma_dz);
        let cs = p.k2 * 0.5 * (p.x2 + p.x3) * p.x5;
        let kt = p.k3 * (p.c3 + 2.0 * p.c4 * d0 + 3.0 * p.c5 * d0 * d0);
        Self {
            m1: p.m1,
            m2: p.sprung_mass(),
            ks,
            cs,
            kt,
        }
    }

    /// Road height to body acceleration at `f` Hz: solve the 2x2 complex system.
    fn body_accel_per_road(&self, f: f64) -> Complex<f64> {
        let w = 2.0 * PI * f;
        let jw = Complex::new(0.0, w);
        let s = Complex::new(self.ks, 0.0) + jw * self.cs;
        let kt = Complex::new(self.kt, 0.0);
        // Unknowns (Z1, Z2) per unit Q.
        let a = Matrix2::new(-w * w * self.m1 + s + kt, -s, -s, -w * w * self.m2 + s);
        let rhs = nalgebra::Vector2::new(kt, Complex::new(0.0, 0.0));
        let z = a.lu().solve(&rhs).unwrap();
        -w * w * z[1]
    }

    /// Actuator command (`actuator_force`) to body acceleration at `f` Hz with the actuator's
    /// gain and first-order lag: the applied force `gain / (1 + j w lag)` pushes body and wheel
    /// apart (+ on the body, - on the wheel).
    fn body_accel_per_command(&self, f: f64, gain: f64, lag: f64) -> Complex<f64> {
        let w = 2.0 * PI * f;
        let jw = Complex::new(0.0, w);
        let s = Complex::new(self.ks, 0.0) + jw * self.cs;
        let kt = Complex::new(self.kt, 0.0);
        let force = Complex::new(gain, 0.0) / (Complex::new(1.0, 0.0) + jw * lag);
        let a = Matrix2::new(-w * w * self.m1 + s + kt, -s, -s, -w * w * self.m2 + s);
        let rhs = nalgebra::Vector2::new(-force, force);
        let z = a.lu().solve(&rhs).unwrap();
        -w * w * z[1]
    }

    /// `xdot = A x` for the state [z1, v1, z2, v2].
    fn a(&self) -> Matrix4<f64> {
        let (m1, m2, ks, cs, kt) = (self.m1, self.m2, self.ks, self.cs, self.kt);
        Matrix4::new(
            0.0,
            1.0,
            0.0,
            0.0,
            -(ks + kt) / m1,
            -cs / m1,
            ks / m1,
            cs / m1,
            0.0,
            0.0,
            0.0,
            1.0,
            ks / m2,
            cs / m2,
            -ks / m2,
            -cs / m2,
        )
    }

    /// The input columns of `xdot = A x + B u`, `u = [road_height, road_velocity, actuator_force]`:
    /// the road pushes the wheel through the tire stiffness (tire damping 0 in these sets, so the
    /// road velocity acts on nothing), the actuator force `gain * u` (no lag) pushes body and
    /// wheel apart.
    fn b(&self, gain: f64) -> [[f64; 3]; 4] {
        [
            [0.0; 3],
            [self.kt / self.m1, 0.0, -gain / self.m1],
            [0.0; 3],
            [0.0, 0.0, gain / self.m2],
        ]
    }

    /// Modal natural frequencies |lambda|/2pi [Hz] and damping ratios, body mode first.
    fn modes(&self) -> [(f64, f64); 2] {
        let mut modes: Vec<(f64, f64)> = self
            .a()
            .complex_eigenvalues()
            .iter()
            .filter(|l| l.im > 0.0)
            .map(|l| (l.norm() / (2.0 * PI), -l.re / l.norm()))
            .collect();
        modes.sort_by(|a, b| a.0.total_cmp(&b.0));
        assert_eq!(modes.len(), 2, "both modes underdamped");
        [modes[0], modes[1]]
    }
}

#[test]
fn static_equilibrium_has_zero_residual() {
    for p in [
        Params::plausible(),
        Params::paper_table1(),
        group2(Params::plausible()),
        Params {
            payload_mass: 150.0,
            ..Params::plausible()
        },
    ] {
        let model = Model::initialize(p.clone(), 0.0, Inputs::road(0.0)).unwrap();
        let e = model.evaluation();
        // Residual forces relative to the weights they carry.
        let body = e.body_accel * p.sprung_mass() / (p.sprung_mass() * p.gravity);
        let wheel = e.wheel_accel * p.m1 / ((p.m1 + p.sprung_mass()) * p.gravity);
        assert!(body.abs() < 1e-13 && wheel.abs() < 1e-13, "{body} {wheel}");
        // A raised road gives the same equilibrium, shifted: no jolt.
        let mut raised = Model::initialize(p.clone(), 0.0, Inputs::road(0.05)).unwrap();
        raised.do_step(0.5).unwrap();
        assert!(
            (raised.state()[2] - 0.05).abs() < 1e-12,
            "{:?}",
            raised.state()
        );
    }
}

/// The project's linearization (`qcar modes`, the study's mode tables) against this file's own
/// linear quarter car: the same A and B, the same modes. The test's `Linear` stays derived from
/// model.md alone; `linearize` differentiates the core's force code with dual numbers.
#[test]
fn the_project_linearization_matches_the_independent_linear_model() {
    for (label, p) in [
        ("plausible", Params::plausible()),
        ("group 2", group2(Params::plausible())),
        (
            "payload -60 kg",
            Params {
                payload_mass: -60.0,
                ..Params::plausible()
            },
        ),
        // x1 != 0 and the cubic T(u): the damper's position term adds stiffness.
        ("paper-table1", Params::paper_table1()),
        (
            "actuator gain -2.5, lag 0.02 s",
            Params {
                actuator_gain: -2.5,
                actuator_lag: 0.02,
                ..Params::plausible()
            },
        ),
    ] {
        let mine = Linear::of(&p);
        let lin = linearize(&p).unwrap();
        let a = mine.a();
        let scale = a.amax();
        for i in 0..4 {
            for j in 0..4 {
                assert!(
                    (lin.a[i][j] - a[(i, j)]).abs() <= 1e-9 * scale,
                    "{label}: A[{i}][{j}] {} vs {}",
                    lin.a[i][j],
                    a[(i, j)]
                );
            }
        }
        let b = mine.b(p.actuator_gain);
        for (i, (row, expected)) in lin.b.iter().zip(&b).enumerate() {
            for (j, (x, e)) in row.iter().zip(expected).enumerate() {
                assert!(
                    (x - e).abs() <= 1e-9 * e.abs().max(1e-9),
                    "{label}: B[{i}][{j}] {x} vs {e}"
                );
            }
        }
        let expected = mine.modes();
        let modes = lin.modes();
        assert_eq!(modes.len(), 2, "{label}: {modes:?}");
        for (m, (f, zeta)) in modes.iter().zip(expected) {
            assert!(
                (m.frequency_hz - f).abs() <= 1e-6 * f,
                "{label}: {} Hz vs {f} Hz",
                m.frequency_hz
            );
            assert!(
                (m.damping_ratio - zeta).abs() <= 1e-6 * zeta.abs(),
                "{label}: damping ratio {} vs {zeta}",
                m.damping_ratio
            );
        }
        assert_eq!(
            (modes[0].name, modes[1].name),
            ("body", "wheel hop"),
            "{label}"
        );
    }
}

#[test]
fn linearization_modes_match_seed_findings() {
    let modes = Linear::of(&symmetric(Params::plausible())).modes();
    // seed-findings.md: 2.04 Hz (damping ratio 0.21) and 14.3 Hz (0.44).
    assert!((modes[0].0 - 2.04).abs() < 0.01, "{modes:?}");
    assert!((modes[0].1 - 0.21).abs() < 0.01, "{modes:?}");
    assert!((modes[1].0 - 14.3).abs() < 0.1, "{modes:?}");
    assert!((modes[1].1 - 0.44).abs() < 0.01, "{modes:?}");
}

/// Steady-state complex amplitude of `y` at `f` Hz by least squares on whole periods.
fn phasor(t: &[f64], y: &[f64], f: f64) -> Complex<f64> {
    let w = 2.0 * PI * f;
    let (mut cc, mut ss, mut cs, mut yc, mut ys) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for (&ti, &yi) in t.iter().zip(y) {
        let (c, s) = ((w * ti).cos(), (w * ti).sin());
        cc += c * c;
        ss += s * s;
        cs += c * s;
        yc += yi * c;
        ys += yi * s;
    }
    let det = cc * ss - cs * cs;
    let a = (yc * ss - ys * cs) / det; // cos coefficient
    let b = (ys * cc - yc * cs) / det; // sin coefficient
                                       // y = a cos + b sin = Re((a - j b) e^{jwt})
    Complex::new(a, -b)
}

#[test]
fn small_amplitude_response_follows_the_analytic_transfer_function() {
    for p in [
        symmetric(Params::plausible()),
        symmetric(group2(Params::plausible())),
        // A body 60 kg lighter than the nominal (signed payload).
        Params {
            payload_mass: -60.0,
            ..symmetric(Params::plausible())
        },
    ] {
        let linear = Linear::of(&p);
        for f in [0.7, 2.0, 5.0, 14.0, 25.0] {
            let amplitude = 1e-5; // 10 µm: the nonlinear terms stay far below the tolerance
            let road = |t: f64| Inputs {
                road_height: amplitude * (2.0 * PI * f * t).sin(),
                road_velocity: amplitude * 2.0 * PI * f * (2.0 * PI * f * t).cos(),
                actuator_force: 0.0,
            };
            let mut model = Model::initialize(p.clone(), 0.0, road(0.0)).unwrap();
            let h: f64 = 1e-4;
            let settle: f64 = 8.0; // the body mode decays as exp(-0.21 * 2pi * 2 Hz * t)
            let periods = (4.0 * f).ceil();
            let n_settle = (settle / h).round() as usize;
            let n_total = n_settle + (periods / f / h).round() as usize;
            let (mut t, mut y) = (Vec::new(), Vec::new());
            for k in 0..n_total {
                model.advance_with(h, &road).unwrap();
                if k + 1 > n_settle {
                    t.push((k + 1) as f64 * h);
                    y.push(model.outputs().body_accel);
                }
            }
            let measured = phasor(&t, &y, f) / amplitude;
            // Road phasor is amplitude * e^{j(wt - pi/2)} for a sine.
            let expected = linear.body_accel_per_road(f) * Complex::new(0.0, -1.0);
            let rel = (measured - expected).norm() / expected.norm();
            assert!(
                rel < 2e-3,
                "f = {f} Hz: measured {measured}, analytic {expected}, rel {rel}"
            );
        }
    }
}

/// A smooth multisine road and its velocity, evaluated at any time (the integrator's stages).
fn smooth_road(t: f64) -> Inputs {
    let lines = [
        (0.9, 0.004, 0.3),
        (2.3, 0.003, 1.1),
        (7.0, 0.001, 2.0),
        (13.0, 0.0006, 0.5),
    ];
    let (mut q, mut qd) = (0.0, 0.0);
    for (f, a, phase) in lines {
        let w = 2.0 * PI * f;
        q += a * (w * t + phase).sin();
        qd += a * w * (w * t + phase).cos();
    }
    // Start from q(0) so the road's initial offset is part of the equilibrium.
    Inputs {
        road_height: q,
        road_velocity: qd,
        actuator_force: 0.0,
    }
}

/// Params smooth enough for the textbook order of RK4: symmetric linear damper (no kink at
/// sdot = 0), no |sdot| term, but the nonlinear spring, tire and tanh position term kept.
fn smooth_params() -> Params {
    Params {
        x4: 0.0,
        c5: 2.0e6,
        ..symmetric(Params::plausible())
    }
}

fn final_state(p: &Params, step: f64, duration: f64) -> [f64; 6] {
    let p = Params {
        solver_step: step,
        ..p.clone()
    };
    let mut model = Model::initialize(p, 0.0, smooth_road(0.0)).unwrap();
    // One communication step: the core cuts it into equal substeps of `step`.
    model.advance_with(duration, &smooth_road).unwrap();
    *model.state()
}

#[test]
fn rk4_converges_with_order_four() {
    let p = smooth_params();
    let duration = 1.0;
    let reference = final_state(&p, 1e-3 / 64.0, duration);
    let error = |step: f64| {
        let x = final_state(&p, step, duration);
        // Scale positions and velocities alike by their typical size.
        ((x[0] - reference[0]) / 0.01)
            .abs()
            .max(((x[2] - reference[2]) / 0.01).abs())
            .max(((x[1] - reference[1]) / 0.1).abs())
            .max(((x[3] - reference[3]) / 0.1).abs())
    };
    let (e1, e2, e3) = (error(2e-3), error(1e-3), error(5e-4));
    let order12 = (e1 / e2).log2();
    let order23 = (e2 / e3).log2();
    assert!(
        (3.7..4.4).contains(&order12),
        "orders {order12} {order23} errors {e1} {e2} {e3}"
    );
    assert!(
        (3.7..4.4).contains(&order23),
        "orders {order12} {order23} errors {e1} {e2} {e3}"
    );
}

/// Simpson's rule over equally spaced samples (an even number of intervals).
fn simpson(y: &[f64], h: f64) -> f64 {
    assert!(y.len() % 2 == 1);
    let n = y.len() - 1;
    let inner: f64 = (1..n)
        .map(|i| if i % 2 == 1 { 4.0 * y[i] } else { 2.0 * y[i] })
        .sum();
    h / 3.0 * (y[0] + inner + y[n])
}

#[test]
fn energy_balance_holds_to_integrator_accuracy() {
    // Asymmetric damper, quadratic term and cubic tire kept: the balance holds for any forces.
    let p = Params {
        c5: 2.0e6,
        ..Params::plausible()
    };
    let eq = static_equilibrium(&p).unwrap();
    let h = 2.5e-4;
    let steps = 40_000; // 10 s, an even count for Simpson
    let mut model = Model::initialize(
        Params {
            solver_step: h,
            ..p.clone()
        },
        0.0,
        smooth_road(0.0),
    )
    .unwrap();

    let energy = |m: &Model| {
        let [z1, v1, z2, v2, _, _] = *m.state();
        let q = m.inputs().road_height;
        let s = eq.s0 + z1 - z2;
        let d = eq.d0 + q - z1;
        let kinetic = 0.5 * p.m1 * v1 * v1 + 0.5 * p.m2 * v2 * v2;
        let spring = p.k1
            * (p.c1 * (s * s - eq.s0 * eq.s0) / 2.0 + p.c2 * (s.powi(4) - eq.s0.powi(4)) / 4.0);
        let tire = p.k3
            * (p.c3 * (d * d - eq.d0 * eq.d0) / 2.0
                + p.c4 * (d.powi(3) - eq.d0.powi(3)) / 3.0
                + p.c5 * (d.powi(4) - eq.d0.powi(4)) / 4.0);
        let gravity = p.gravity * (p.m1 * z1 + p.m2 * z2);
        kinetic + spring + tire + gravity
    };
    let powers = |m: &Model| {
        let e = m.evaluation();
        let sdot = m.state()[1] - m.state()[3];
        (e.tire * m.inputs().road_velocity, e.damper * sdot)
    };

    let e0 = energy(&model);
    let (mut road_power, mut damper_power) = (vec![], vec![]);
    let (w, d) = powers(&model);
    road_power.push(w);
    damper_power.push(d);
    for _ in 0..steps {
        model.advance_with(h, &smooth_road).unwrap();
        let (w, d) = powers(&model);
        road_power.push(w);
        damper_power.push(d);
    }
    let work = simpson(&road_power, h);
    let dissipated = simpson(&damper_power, h);
    let stored = energy(&model) - e0;
    let imbalance = (work - dissipated - stored).abs();
    assert!(dissipated > 0.0 && work > 0.0);
    assert!(
        imbalance < 1e-6 * work,
        "work {work} J, dissipated {dissipated} J, stored {stored} J, imbalance {imbalance} J"
    );
}

#[test]
fn group2_wear_lowers_the_modes_as_seed_findings_says() {
    let new = Linear::of(&symmetric(Params::plausible())).modes();
    let worn = Linear::of(&symmetric(group2(Params::plausible()))).modes();
    let body_shift = worn[0].0 - new[0].0;
    // seed-findings.md: body frequency about -0.12 Hz, damping ratio 0.21 -> 0.16, wheel 14.3 -> 12.8 Hz.
    assert!((-0.2..-0.05).contains(&body_shift), "{new:?} {worn:?}");
    assert!((worn[0].1 - 0.16).abs() < 0.015, "{worn:?}");
    assert!((worn[1].0 - 12.8).abs() < 0.3, "{worn:?}");
}

/// Steady-state phasor of body_accel per unit command for a sinusoidal actuator command.
fn actuator_response(p: &Params, f: f64) -> Complex<f64> {
    let amplitude = 1.0; // 1 N of command: the nonlinear terms stay far below the tolerance
    let input = |t: f64| Inputs {
        road_height: 0.0,
        road_velocity: 0.0,
        actuator_force: amplitude * (2.0 * PI * f * t).sin(),
    };
    let mut model = Model::initialize(p.clone(), 0.0, input(0.0)).unwrap();
    let h: f64 = 1e-4;
    let n_settle = (8.0 / h).round() as usize;
    let n_total = n_settle + ((4.0 * f).ceil() / f / h).round() as usize;
    let (mut t, mut y) = (Vec::new(), Vec::new());
    for k in 0..n_total {
        model.advance_with(h, &input).unwrap();
        if k + 1 > n_settle {
            t.push((k + 1) as f64 * h);
            y.push(model.outputs().body_accel);
        }
    }
    phasor(&t, &y, f) / amplitude * Complex::new(0.0, 1.0)
}

#[test]
fn actuator_gain_and_lag_follow_the_analytic_transfer_function() {
    for (gain, lag) in [(1.0, 0.0), (-2.5, 0.02), (4.0, 0.005)] {
        let p = Params {
            actuator_gain: gain,
            actuator_lag: lag,
            ..symmetric(Params::plausible())
        };
        let linear = Linear::of(&p);
        for f in [1.0, 2.0, 8.0, 14.0] {
            let measured = actuator_response(&p, f);
            let expected = linear.body_accel_per_command(f, gain, lag);
            let rel = (measured - expected).norm() / expected.norm();
            assert!(
                rel < 2e-3,
                "gain {gain}, lag {lag}, f = {f} Hz: measured {measured}, analytic {expected}, rel {rel}"
            );
        }
    }
}

#[test]
fn actuator_lag_state_follows_the_first_order_step_response() {
    let (gain, lag, command) = (-2.5, 0.02, 100.0);
    let p = Params {
        actuator_gain: gain,
        actuator_lag: lag,
        ..Params::plausible()
    };
    let mut model = Model::initialize(p, 0.0, Inputs::road(0.0)).unwrap();
    assert_eq!(model.state()[4], 0.0);
    model
        .set_inputs(Inputs {
            actuator_force: command,
            ..Inputs::road(0.0)
        })
        .unwrap();
    for k in 1..=200 {
        model.set_time((k - 1) as f64 * 1e-3);
        model.do_step(1e-3).unwrap();
        let t = k as f64 * 1e-3;
        // lag Fa' = gain u - Fa, Fa(0) = 0: Fa = gain u (1 - exp(-t / lag)). RK4's local error
        // on exp(-h / lag) is (h / lag)^5 / 120 = 3e-9 of gain u per step, accumulating.
        let exact = gain * command * (1.0 - (-t / lag).exp());
        let e = model.evaluation();
        assert!(
            (e.actuator - exact).abs() < 4e-9 * k as f64 * (gain * command).abs(),
            "t = {t}: {} vs {exact}",
            e.actuator
        );
        assert_eq!(model.state()[4], e.actuator);
        // The applied force is part of the suspension force that moves the masses.
        let o = model.outputs();
        let rest = o.susp_force - o.spring_force - o.damper_force;
        assert!(
            (rest - e.actuator).abs() < 1e-12 * exact.abs(),
            "{rest} {exact}"
        );
    }
}

#[test]
fn an_actuator_without_lag_applies_gain_times_command_at_once() {
    let run = |gain: f64, command: f64| {
        let p = Params {
            actuator_gain: gain,
            ..Params::plausible()
        };
        let mut model = Model::initialize(p, 0.0, Inputs::road(0.0)).unwrap();
        (0..500)
            .map(|k| {
                let t = k as f64 * 1e-3;
                model
                    .set_inputs(Inputs {
                        actuator_force: command * (9.0 * t).sin(),
                        ..Inputs::road(0.0)
                    })
                    .unwrap();
                model.set_time(t);
                model.do_step(1e-3).unwrap();
                // The unused lag state stays where it started and has no derivative.
                assert_eq!(model.derivatives()[4], 0.0);
                model.outputs().body_accel
            })
            .collect::<Vec<_>>()
    };
    // gain -2.5 on a command of 40 N is the same force as gain 1 on -100 N (to rounding).
    let difference = |a: Vec<f64>, b: Vec<f64>| {
        a.iter()
            .zip(&b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    let scale = run(1.0, -100.0).iter().map(|v| v.abs()).fold(0.0, f64::max);
    assert!(difference(run(-2.5, 40.0), run(1.0, -100.0)) < 1e-12 * scale);
    assert!(difference(run(1.0, 40.0), run(1.0, -100.0)) > 0.5 * scale);
}

#[test]
fn switching_the_lag_on_mid_run_starts_from_the_force_applied_so_far() {
    let p = Params {
        actuator_gain: 2.0,
        ..Params::plausible()
    };
    let mut model = Model::initialize(p.clone(), 0.0, Inputs::road(0.0)).unwrap();
    model
        .set_inputs(Inputs {
            actuator_force: 50.0,
            ..Inputs::road(0.0)
        })
        .unwrap();
    model.do_step(0.01).unwrap();
    model
        .set_params(Params {
            actuator_lag: 0.01,
            ..p
        })
        .unwrap();
    // No jump in the applied force: 2 * 50 N before and after.
    assert_eq!(model.evaluation().actuator, 100.0);
    assert_eq!(model.derivatives()[4], 0.0);
}

/// Road to body acceleration of the linear quarter car whose damper (`cs`) acts through a
/// Kelvin-Voigt top mount (`km`, `cm`) in series: the damping path's dynamic stiffness is
/// `1 / (1 / (jw cs) + 1 / (km + jw cm))`, in parallel with the spring.
fn body_accel_with_mount(l: &Linear, km: f64, cm: f64, f: f64) -> Complex<f64> {
    let w = 2.0 * PI * f;
    let jw = Complex::new(0.0, w);
    let damper = jw * l.cs;
    let mount = Complex::new(km, 0.0) + jw * cm;
    let path =
        Complex::new(1.0, 0.0) / (Complex::new(1.0, 0.0) / damper + Complex::new(1.0, 0.0) / mount);
    let s = Complex::new(l.ks, 0.0) + path;
    let kt = Complex::new(l.kt, 0.0);
    let a = Matrix2::new(-w * w * l.m1 + s + kt, -s, -s, -w * w * l.m2 + s);
    let z = a
        .lu()
        .solve(&nalgebra::Vector2::new(kt, Complex::new(0.0, 0.0)))
        .unwrap();
    -w * w * z[1]
}

#[test]
fn a_compliant_top_mount_follows_the_series_impedance() {
    // A linear damper (no quadratic or position term) so the analytic series element applies.
    let p = Params {
        x4: 0.0,
        x6: 0.0,
        top_mount_stiffness: 3.0e5,
        top_mount_damping: 300.0,
        ..symmetric(Params::plausible())
    };
    let linear = Linear::of(&Params {
        top_mount_stiffness: 0.0,
        ..p.clone()
    });
    let mut differs = 0.0f64;
    for f in [1.0, 5.0, 14.0, 25.0, 40.0] {
        let amplitude = 1e-5;
        let road = |t: f64| Inputs {
            road_height: amplitude * (2.0 * PI * f * t).sin(),
            road_velocity: amplitude * 2.0 * PI * f * (2.0 * PI * f * t).cos(),
            actuator_force: 0.0,
        };
        let mut model = Model::initialize(p.clone(), 0.0, road(0.0)).unwrap();
        let h: f64 = 1e-4;
        let n_settle = (8.0 / h).round() as usize;
        let n_total = n_settle + ((4.0 * f).ceil() / f / h).round() as usize;
        let (mut t, mut y) = (Vec::new(), Vec::new());
        for k in 0..n_total {
            model.advance_with(h, &road).unwrap();
            if k + 1 > n_settle {
                t.push((k + 1) as f64 * h);
                y.push(model.outputs().body_accel);
            }
        }
        let measured = phasor(&t, &y, f) / amplitude;
        let expected = body_accel_with_mount(&linear, 3.0e5, 300.0, f) * Complex::new(0.0, -1.0);
        let rel = (measured - expected).norm() / expected.norm();
        assert!(
            rel < 2e-3,
            "f = {f} Hz: measured {measured}, analytic {expected}, rel {rel}"
        );
        let rigid = linear.body_accel_per_road(f) * Complex::new(0.0, -1.0);
        differs = differs.max((expected - rigid).norm() / rigid.norm());
    }
    // The mount matters (the comparison would not notice a rigid one).
    assert!(differs > 0.05, "{differs}");
}

#[test]
fn the_top_mount_carries_the_static_damper_force_a_stiff_one_takes_short_substeps() {
    let p = Params {
        x1: 40.0,
        top_mount_stiffness: 2.0e5,
        ..Params::plausible()
    };
    let model = Model::initialize(p.clone(), 0.0, Inputs::road(0.0)).unwrap();
    let e = model.evaluation();
    // At rest the accelerations vanish, with the mount compressed by the static damper force.
    assert!(
        e.body_accel.abs() < 1e-9 && e.wheel_accel.abs() < 1e-9,
        "{e:?}"
    );
    let u = model.state()[5];
    assert!(
        (2.0e5 * u - e.damper).abs() < 1e-9 * e.damper.abs(),
        "{u} {}",
        e.damper
    );
    assert!(e.damper > 0.0 && model.derivatives()[5].abs() < 1e-12);
    // A mount of 1e8 N/m has a time constant c / km of about 10 us, a hundredth of solver.step:
    // RK4 takes the substeps it needs (model::stiffness) and the car moves as with a rigid mount.
    let run = |km: f64| {
        let p = Params {
            top_mount_stiffness: km,
            ..Params::plausible()
        };
        let mut m = Model::initialize(p, 0.0, Inputs::road(0.0)).unwrap();
        let road = |t: f64| Inputs {
            road_height: 0.02 * (2.0 * PI * 1.5 * t).sin(),
            road_velocity: 0.02 * 2.0 * PI * 1.5 * (2.0 * PI * 1.5 * t).cos(),
            actuator_force: 0.0,
        };
        let mut accel = Vec::new();
        for k in 0..500 {
            m.set_time(k as f64 * 1e-3);
            m.advance_with(1e-3, &road).unwrap();
            accel.push(m.outputs().body_accel);
        }
        (m.prepared().substep(), accel)
    };
    let (stiff_step, stiff) = run(1.0e8);
    let (rigid_step, rigid) = run(0.0);
    assert_eq!(rigid_step, 1e-3);
    assert!(stiff_step < 3e-5, "{stiff_step}");
    let scale = rigid.iter().map(|a| a * a).sum::<f64>().sqrt();
    let diff = stiff
        .iter()
        .zip(&rigid)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt();
    assert!(diff < 0.02 * scale, "{diff} against {scale}");
    // One RK4 cannot resolve even at the least solver.step is refused, naming it.
    let rigid_in_effect = Params {
        top_mount_stiffness: 1.0e12,
        ..Params::plausible()
    };
    let msg = Model::initialize(rigid_in_effect, 0.0, Inputs::road(0.0))
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("top_mount.stiffness") && msg.contains("solver.step"),
        "{msg}"
    );
}

#[test]
fn the_generic_correction_adds_its_polynomial_and_keeps_the_equilibrium() {
    let c = qcar::model::Correction {
        susp_d2: 2.0e5,
        susp_d3: -3.0e6,
        susp_v2: 400.0,
        susp_v3: -90.0,
        susp_dv: 1500.0,
        susp_vc: 700.0,
        susp_kc: -60.0,
        susp_kr: 45.0,
        tire_d2: 4.0e5,
        tire_d3: -2.0e7,
    };
    let p = Params {
        correction: c,
        ..Params::plausible()
    };
    // The same equilibrium: every term vanishes at rest.
    let base = Model::initialize(Params::plausible(), 0.0, Inputs::road(0.0)).unwrap();
    let mut model = Model::initialize(p, 0.0, Inputs::road(0.0)).unwrap();
    assert_eq!(model.equilibrium(), base.equilibrium());
    let x = [0.012, 0.31, -0.004, -0.07, 0.0, 0.0];
    let u = Inputs::road(0.02);
    model.set_state(x).unwrap();
    model.set_inputs(u).unwrap();
    let mut plain = base.clone();
    plain.set_state(x).unwrap();
    plain.set_inputs(u).unwrap();
    let (e, e0) = (model.evaluation(), plain.evaluation());
    let (d, v, dq) = (x[0] - x[2], x[1] - x[3], 0.02 - x[0]);
    let susp = c.susp_d2 * d * d
        + c.susp_d3 * d.powi(3)
        + c.susp_v2 * v * v.abs()
        + c.susp_v3 * v.powi(3)
        + c.susp_dv * d * v
        + c.susp_vc * v.max(0.0)
        + c.susp_kc * (v.max(0.0) / qcar::model::KNEE_VELOCITY).tanh()
        + c.susp_kr * (v.min(0.0) / qcar::model::KNEE_VELOCITY).tanh();
    let tire = c.tire_d2 * dq * dq + c.tire_d3 * dq.powi(3);
    assert!((e.suspension - e0.suspension - susp).abs() < 1e-9 * susp.abs().max(1.0));
    assert!((e.tire - e0.tire - tire).abs() < 1e-9 * tire.abs().max(1.0));
    // The valve terms act on their own side only: in rebound, the rebound knee alone.
    let rebound = [0.012, -0.25, -0.004, 0.06, 0.0, 0.0];
    model.set_state(rebound).unwrap();
    plain.set_state(rebound).unwrap();
    let v = rebound[1] - rebound[3];
    let d = rebound[0] - rebound[2];
    let valves = c.susp_kr * (v / qcar::model::KNEE_VELOCITY).tanh();
    let poly = c.susp_d2 * d * d
        + c.susp_d3 * d.powi(3)
        + c.susp_v2 * v * v.abs()
        + c.susp_v3 * v.powi(3)
        + c.susp_dv * d * v;
    let (e, e0) = (model.evaluation(), plain.evaluation());
    assert!((e.suspension - e0.suspension - poly - valves).abs() < 1e-9);
}
