//! Linearization about the static equilibrium (seed-findings.md): the damper's compression and
//! rebound slopes replaced by their mean `(x2 + x3) / 2`, every other term differentiated exactly
//! with forward-mode dual numbers through the same [`evaluate`] the simulation uses.
//!
//! `xdot = A x + B u`, `y = C x + D u`, state `x = [z1, v1, z2, v2]`, inputs
//! `u = [road_height, road_velocity, actuator_force]`, outputs `y` in [`Outputs::NAMES`] order.

use std::f64::consts::PI;

use num_dual::Dual64;

use super::equilibrium::static_equilibrium;
use super::forces::{evaluate, output_values, Inputs, State};
use super::params::Params;
use super::simulation::Outputs;
use super::ModelError;

/// Names of the linearization's inputs, in `B`/`D` column order.
pub const INPUT_NAMES: [&str; 3] = ["road_height", "road_velocity", "actuator_force"];
/// Names of the states, in `A` order.
pub const STATE_NAMES: [&str; 4] = ["wheel_pos", "wheel_vel", "body_pos", "body_vel"];

/// One mode of the linearization.
#[derive(Debug, Clone, PartialEq)]
pub struct Mode {
    /// Natural frequency `|lambda| / 2 pi` \[Hz\].
    pub frequency_hz: f64,
    /// Damping ratio `-Re(lambda) / |lambda|`.
    pub damping_ratio: f64,
    /// Damped frequency `Im(lambda) / 2 pi` \[Hz\].
    pub damped_frequency_hz: f64,
    /// Displacement shape `[wheel, body]`, normalized to the largest magnitude = 1; complex as
    /// (magnitude, phase in degrees) relative to the largest component.
    pub shape: [(f64, f64); 2],
    /// "body" or "wheel hop": which mass dominates the shape.
    pub name: &'static str,
}

/// The state-space linearization.
#[derive(Debug, Clone, PartialEq)]
pub struct Linearization {
    pub a: [[f64; 4]; 4],
    pub b: [[f64; 3]; 4],
    pub c: [[f64; 4]; 12],
    pub d: [[f64; 3]; 12],
}

/// The parameters the linearization is taken of: the damper slope set to the mean of compression
/// and rebound (the piecewise-linear damper has no derivative at `sdot = 0`), the actuator
/// without its lag (`Fa = gain * u`: the passive car's modes; the lag only filters the actuator
/// input column) and the damper's top mount rigid (the four mechanical states).
pub fn mean_slope_params(p: &Params) -> Params {
    let mean = 0.5 * (p.x2 + p.x3);
    Params {
        x2: mean,
        x3: mean,
        actuator_lag: 0.0,
        top_mount_stiffness: 0.0,
        ..p.clone()
    }
}

/// Linearizes `p` about its static equilibrium (road at 0, no actuator force).
pub fn linearize(p: &Params) -> Result<Linearization, ModelError> {
    let p = mean_slope_params(p);
    let eq = static_equilibrium(&p)?;
    let column = |direction: usize| -> ([f64; 4], [f64; 12]) {
        let seed = |i: usize| {
            if i == direction {
                Dual64::new(0.0, 1.0)
            } else {
                Dual64::from(0.0)
            }
        };
        let x: State<Dual64> = [
            seed(0),
            seed(1),
            seed(2),
            seed(3),
            Dual64::from(0.0),
            Dual64::from(0.0),
        ];
        let u = Inputs {
            road_height: seed(4),
            road_velocity: seed(5),
            actuator_force: seed(6),
        };
        let e = evaluate(&p, &eq, &x, &u);
        let dx = [x[1], e.wheel_accel, x[3], e.body_accel].map(|v| v.eps);
        (dx, output_values(&x, &e).map(|v| v.eps))
    };
    let mut lin = Linearization {
        a: [[0.0; 4]; 4],
        b: [[0.0; 3]; 4],
        c: [[0.0; 4]; 12],
        d: [[0.0; 3]; 12],
    };
    for j in 0..7 {
        let (dx, dy) = column(j);
        for (i, v) in dx.into_iter().enumerate() {
            if j < 4 {
                lin.a[i][j] = v;
            } else {
                lin.b[i][j - 4] = v;
            }
        }
        for (i, v) in dy.into_iter().enumerate() {
            if j < 4 {
                lin.c[i][j] = v;
            } else {
                lin.d[i][j - 4] = v;
            }
        }
    }
    Ok(lin)
}

impl Linearization {
    /// The modes (eigenvalues of `A` with positive imaginary part), lowest frequency first.
    /// Overdamped (real) eigenvalues are not oscillating modes and are left out.
    pub fn modes(&self) -> Vec<Mode> {
        let a = nalgebra::Matrix4::from_fn(|i, j| self.a[i][j]);
        let eigen = a.complex_eigenvalues();
        let mut modes = Vec::new();
        for lambda in eigen.iter().filter(|l| l.im > 1e-9) {
            // Mode shape: null vector of (A - lambda I); positions are components 0 and 2.
            let shifted = a.map(nalgebra::Complex::from) - nalgebra::Matrix4::identity() * *lambda;
            let svd = shifted.svd(false, true);
            let v_t = svd.v_t.expect("requested V^T");
            let (k, _) = svd.singular_values.argmin();
            let v = v_t.row(k).map(|c| c.conj());
            let (wheel, body) = (v[0], v[2]);
            let reference = if wheel.norm() >= body.norm() {
                wheel
            } else {
                body
            };
            let rel = |c: nalgebra::Complex<f64>| {
                let r = c / reference;
                (r.norm(), r.arg().to_degrees())
            };
            modes.push(Mode {
                frequency_hz: lambda.norm() / (2.0 * PI),
                damping_ratio: -lambda.re / lambda.norm(),
                damped_frequency_hz: lambda.im / (2.0 * PI),
                shape: [rel(wheel), rel(body)],
                name: if body.norm() >= wheel.norm() {
                    "body"
                } else {
                    "wheel hop"
                },
            });
        }
        modes.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
        modes
    }

    /// Output names, in `C`/`D` row order.
    pub fn output_names() -> [&'static str; 12] {
        Outputs::NAMES
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The classic 2-DOF quarter car in closed form: with ks, cs, kt the modes solve
    /// det(K - w^2 M + j w C) = 0. Checked here on the undamped frequencies, which have the
    /// closed-form biquadratic solution.
    #[test]
    fn undamped_modes_match_the_closed_form() {
        let p = Params {
            x2: 0.0,
            x3: 0.0,
            x4: 0.0,
            ..Params::plausible()
        };
        let eq = static_equilibrium(&p).unwrap();
        let ks = p.c1 + 3.0 * p.c2 * eq.s0 * eq.s0;
        let kt = p.c3 + 2.0 * p.c4 * eq.d0 + 3.0 * p.c5 * eq.d0 * eq.d0;
        let (m1, m2) = (p.m1, p.m2);
        // w^4 m1 m2 - w^2 (m1 ks + m2 (ks + kt)) + ks kt = 0
        let (a, b, c) = (m1 * m2, -(m1 * ks + m2 * (ks + kt)), ks * kt);
        let disc = (b * b - 4.0 * a * c).sqrt();
        let w_low = ((-b - disc) / (2.0 * a)).sqrt() / (2.0 * PI);
        let w_high = ((-b + disc) / (2.0 * a)).sqrt() / (2.0 * PI);
        let modes = linearize(&p).unwrap().modes();
        assert!(
            (modes[0].frequency_hz - w_low).abs() < 1e-9,
            "{modes:?} {w_low}"
        );
        assert!(
            (modes[1].frequency_hz - w_high).abs() < 1e-9,
            "{modes:?} {w_high}"
        );
        // seed-findings.md: undamped 1.99 and 14.68 Hz.
        assert!((w_low - 1.99).abs() < 0.01 && (w_high - 14.68).abs() < 0.01);
        assert_eq!(modes[0].name, "body");
        assert_eq!(modes[1].name, "wheel hop");
        assert!(modes[0].damping_ratio.abs() < 1e-12);
    }

    #[test]
    fn damped_modes_match_seed_findings() {
        let modes = linearize(&Params::plausible()).unwrap().modes();
        assert!(
            (modes[0].frequency_hz - 2.04).abs() < 0.01
                && (modes[0].damping_ratio - 0.21).abs() < 0.01
        );
        assert!(
            (modes[1].frequency_hz - 14.3).abs() < 0.1
                && (modes[1].damping_ratio - 0.44).abs() < 0.01
        );
    }

    #[test]
    fn input_matrices_have_the_physical_entries() {
        let p = Params::plausible();
        let lin = linearize(&p).unwrap();
        let eq = static_equilibrium(&p).unwrap();
        let kt = p.c3 + 2.0 * p.c4 * eq.d0;
        // Road height pushes the wheel through the tire: B[1][0] = kt / m1.
        assert!((lin.b[1][0] - kt / p.m1).abs() < 1e-9 * kt);
        // Road velocity acts only through tire damping (0 here).
        assert_eq!(lin.b[1][1], 0.0);
        // Actuator force: +1/m2 on the body, -1/m1 on the wheel.
        assert!(
            (lin.b[3][2] - 1.0 / p.m2).abs() < 1e-15 && (lin.b[1][2] + 1.0 / p.m1).abs() < 1e-15
        );
    }
}
