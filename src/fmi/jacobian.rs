//! Exact partial derivatives for `GetDirectionalDerivative` (and FMI 3's adjoint): the state and
//! input vector is seeded with `num_dual::Dual64` along the requested direction, the model's own
//! `forces::evaluate::<Dual64>` is called, and the `.eps` parts are read. One set of equations,
//! no hand-derived second copy.
//!
//! Unknowns: the state derivatives (VRs 30..35) and the outputs (VRs 1..12). Knowns: the states
//! (`wheel_pos`, `wheel_vel`, `body_pos`, `body_vel`, `actuator_applied_force`,
//! `top_mount_deflection`) and the inputs (VRs 20..22).

use num_dual::Dual64;

use crate::model::forces::{evaluate, output_values, state_derivative, Inputs, State};
use crate::model::{Model, Outputs};
use crate::variables::{by_vr, Input, Slot};

/// A variable the derivative is taken with respect to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Known {
    /// Continuous state `i` (`[z1, v1, z2, v2, Fa]`).
    State(usize),
    Input(Input),
}

/// A variable whose derivative is asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Unknown {
    /// Output `k` of [`Outputs::NAMES`].
    Output(usize),
    /// Derivative of continuous state `i`.
    Derivative(usize),
}

/// The outputs that are the continuous states, in state order.
const STATE_OUTPUTS: [&str; 4] = ["wheel_pos", "wheel_vel", "body_pos", "body_vel"];

pub fn known(vr: u32) -> Result<Known, String> {
    let v = by_vr(vr).ok_or_else(|| format!("unknown value reference {vr}"))?;
    match v.slot {
        Slot::Input(input) => Ok(Known::Input(input)),
        Slot::State(i) => Ok(Known::State(i)),
        Slot::Output(k) => STATE_OUTPUTS
            .iter()
            .position(|name| *name == Outputs::NAMES[k])
            .map(Known::State)
            .ok_or_else(|| {
                format!(
                    "value reference {vr} ({}) is not a state or an input: it cannot be a known",
                    v.name
                )
            }),
        _ => Err(format!(
            "value reference {vr} ({}) is not a state or an input: it cannot be a known",
            v.name
        )),
    }
}

pub fn unknown(vr: u32) -> Result<Unknown, String> {
    let v = by_vr(vr).ok_or_else(|| format!("unknown value reference {vr}"))?;
    match v.slot {
        Slot::Output(k) => Ok(Unknown::Output(k)),
        Slot::Derivative(i) => Ok(Unknown::Derivative(i)),
        _ => Err(format!(
            "value reference {vr} ({}) is not an output or a state derivative: it cannot be an unknown",
            v.name
        )),
    }
}

/// One forward-mode evaluation at the model's state and inputs, seeded along `knowns`/`seed`;
/// the derivative of each unknown along the seed.
fn forward(model: &Model, knowns: &[Known], seed: &[f64], unknowns: &[Unknown], out: &mut [f64]) {
    let mut x: State<Dual64> = model.state().map(Dual64::from_re);
    let mut u: Inputs<Dual64> = model.inputs().lift();
    for (k, s) in knowns.iter().zip(seed) {
        match *k {
            Known::State(i) => x[i].eps += s,
            Known::Input(Input::RoadHeight) => u.road_height.eps += s,
            Known::Input(Input::RoadVelocity) => u.road_velocity.eps += s,
            Known::Input(Input::ActuatorForce) => u.actuator_force.eps += s,
        }
    }
    let e = evaluate(model.params(), model.equilibrium(), &x, &u);
    let outs = output_values(&x, &e);
    let ders = state_derivative(model.params(), &x, &u, &e);
    for (o, unknown) in out.iter_mut().zip(unknowns) {
        *o = match *unknown {
            Unknown::Output(k) => outs[k].eps,
            Unknown::Derivative(i) => ders[i].eps,
        };
    }
}

/// `out = J seed`.
pub fn directional(
    model: &Model,
    knowns: &[Known],
    seed: &[f64],
    unknowns: &[Unknown],
    out: &mut [f64],
) {
    forward(model, knowns, seed, unknowns, out);
}

/// `out = seed^T J`: column `j` of `J` from one forward evaluation seeded on known `j`.
pub fn adjoint(
    model: &Model,
    unknowns: &[Unknown],
    seed: &[f64],
    knowns: &[Known],
    out: &mut [f64],
) {
    let mut column = vec![0.0; unknowns.len()];
    for (o, k) in out.iter_mut().zip(knowns) {
        forward(
            model,
            std::slice::from_ref(k),
            &[1.0],
            unknowns,
            &mut column,
        );
        *o = column.iter().zip(seed).map(|(j, s)| j * s).sum();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Params;
    use crate::variables::VARIABLES;

    /// A state and a parameter set away from every kink, with every effect switched on.
    fn model() -> Model {
        let p = Params {
            friction_force: 40.0,
            bump_stop_gap: 0.001,
            bump_stop_stiffness: 2.0e5,
            tire_damping: 150.0,
            x1: 15.0,
            actuator_gain: -2.5,
            actuator_lag: 0.02,
            payload_mass: -30.0,
            top_mount_stiffness: 3.0e5,
            top_mount_damping: 200.0,
            correction: crate::model::Correction {
                susp_d2: 2.0e5,
                susp_d3: -1.0e6,
                susp_v2: 150.0,
                susp_v3: -40.0,
                susp_dv: 800.0,
                susp_vc: 500.0,
                susp_kc: -40.0,
                susp_kr: 30.0,
                tire_d2: 3.0e5,
                tire_d3: 1.0e7,
            },
            ..Params::plausible()
        };
        let u = Inputs {
            road_height: 0.012,
            road_velocity: 0.3,
            actuator_force: 25.0,
        };
        let mut m = Model::initialize(p, 0.0, u).unwrap();
        m.set_state([0.021, 0.35, 0.004, -0.12, 40.0, 0.0008])
            .unwrap();
        m
    }

    fn all_unknowns() -> Vec<(u32, Unknown)> {
        VARIABLES
            .iter()
            .filter_map(|v| unknown(v.vr).ok().map(|u| (v.vr, u)))
            .collect()
    }

    fn all_knowns() -> Vec<(u32, Known)> {
        VARIABLES
            .iter()
            .filter_map(|v| known(v.vr).ok().map(|k| (v.vr, k)))
            .collect()
    }

    /// The unknowns evaluated in plain `f64` with known `k` shifted by `delta`.
    fn perturbed(m: &Model, k: Known, delta: f64, unknowns: &[Unknown]) -> Vec<f64> {
        let mut x = *m.state();
        let mut u = *m.inputs();
        match k {
            Known::State(i) => x[i] += delta,
            Known::Input(Input::RoadHeight) => u.road_height += delta,
            Known::Input(Input::RoadVelocity) => u.road_velocity += delta,
            Known::Input(Input::ActuatorForce) => u.actuator_force += delta,
        }
        let e = evaluate(m.params(), m.equilibrium(), &x, &u);
        let outs = output_values(&x, &e);
        let ders = state_derivative(m.params(), &x, &u, &e);
        unknowns
            .iter()
            .map(|un| match *un {
                Unknown::Output(k) => outs[k],
                Unknown::Derivative(i) => ders[i],
            })
            .collect()
    }

    #[test]
    fn the_sets_of_knowns_and_unknowns_are_the_documented_ones() {
        let k: Vec<u32> = all_knowns().iter().map(|(vr, _)| *vr).collect();
        assert_eq!(k, [3, 4, 5, 6, 13, 14, 20, 21, 22]);
        assert_eq!(known(13), Ok(Known::State(4)));
        assert_eq!(known(14), Ok(Known::State(5)));
        assert_eq!(known(4), Ok(Known::State(0)));
        assert_eq!(known(6), Ok(Known::State(1)));
        assert_eq!(known(3), Ok(Known::State(2)));
        assert_eq!(known(5), Ok(Known::State(3)));
        let u: Vec<u32> = all_unknowns().iter().map(|(vr, _)| *vr).collect();
        assert_eq!(
            u,
            [1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 30, 31, 32, 33, 34, 35]
        );
        assert!(known(100).unwrap_err().contains("m1"));
        assert!(unknown(9999).unwrap_err().contains("9999"));
    }

    #[test]
    fn directional_derivatives_match_central_differences() {
        let m = model();
        let unknowns: Vec<Unknown> = all_unknowns().into_iter().map(|(_, u)| u).collect();
        for (vr, k) in all_knowns() {
            let mut exact = vec![0.0; unknowns.len()];
            directional(&m, &[k], &[1.0], &unknowns, &mut exact);
            let h = if matches!(k, Known::Input(Input::ActuatorForce)) {
                1e-3
            } else {
                1e-7
            };
            let plus = perturbed(&m, k, h, &unknowns);
            let minus = perturbed(&m, k, -h, &unknowns);
            for (j, un) in unknowns.iter().enumerate() {
                let fd = (plus[j] - minus[j]) / (2.0 * h);
                let tol = 1e-6 * (1.0 + exact[j].abs().max(fd.abs()));
                assert!(
                    (exact[j] - fd).abs() <= tol,
                    "d {un:?} / d vr {vr}: exact {} vs central difference {fd}",
                    exact[j]
                );
            }
        }
    }

    #[test]
    fn a_combined_seed_is_the_linear_combination_and_adjoint_is_the_transpose() {
        let m = model();
        let knowns: Vec<Known> = all_knowns().into_iter().map(|(_, k)| k).collect();
        let unknowns: Vec<Unknown> = all_unknowns().into_iter().map(|(_, u)| u).collect();
        // Full Jacobian, column by column.
        let columns: Vec<Vec<f64>> = knowns
            .iter()
            .map(|k| {
                let mut c = vec![0.0; unknowns.len()];
                directional(&m, &[*k], &[1.0], &unknowns, &mut c);
                c
            })
            .collect();
        let seed: Vec<f64> = (0..knowns.len()).map(|j| 0.3 * j as f64 - 0.7).collect();
        let mut combined = vec![0.0; unknowns.len()];
        directional(&m, &knowns, &seed, &unknowns, &mut combined);
        for i in 0..unknowns.len() {
            let expected: f64 = columns.iter().zip(&seed).map(|(c, s)| c[i] * s).sum();
            assert!((combined[i] - expected).abs() <= 1e-9 * (1.0 + expected.abs()));
        }
        let wseed: Vec<f64> = (0..unknowns.len())
            .map(|i| 1.0 / (1.0 + i as f64))
            .collect();
        let mut adj = vec![0.0; knowns.len()];
        adjoint(&m, &unknowns, &wseed, &knowns, &mut adj);
        for (j, c) in columns.iter().enumerate() {
            let expected: f64 = c.iter().zip(&wseed).map(|(a, w)| a * w).sum();
            assert!((adj[j] - expected).abs() <= 1e-9 * (1.0 + expected.abs()));
        }
    }
}
