//! Active suspension closed natively: the skyhook / groundhook law of the SkyhookController FMU
//! (`controller/`) around the project's simulation core ([`crate::model::Model`]), stepped the
//! way a co-simulation master steps the two FMUs. `qcar simulate --controller skyhook` runs it;
//! it is the reference the co-simulations (`scripts/cosim.py`, `tests/python/test_cosim.py`)
//! are measured against.
//!
//! The law is written here a second time, on purpose: the native loop does not link the
//! controller FMU's code, so a co-simulation that agrees with it checks the FMU's law too.
//!
//! # Coupling
//! Each road interval `[t_k, t_k+1]` (the road sample held over it, as `qcar simulate` does) is
//! cut into `substeps` equal control steps of length `h`. The controller samples the car's
//! outputs at the control-step boundaries and its force is held over a control step, exactly as
//! between two FMUs whose master exchanges values every `h`:
//! - [`Coupling::GaussSeidel`]: the force held over `[t, t + h]` is the law of the outputs at
//!   `t` (read after the car's previous step). A sequential master that steps the controller
//!   right after the car, or before it with the car's latest outputs, computes this.
//! - [`Coupling::Jacobi`]: the force held over `[t, t + h]` is the law of the outputs at
//!   `t - h`: both FMUs step in parallel from the values exchanged at `t`, so the controller's
//!   output at `t` still belongs to the car's outputs at `t - h` (at the first step: those at
//!   `t0`). libcosim's fixed-step algorithm computes this.
//!
//! Either way the force lags the continuous law by a fraction of `h`: the coupling error is of
//! first order in `h`, and a finer control step (more `substeps`) approaches the continuous
//! closed loop.

use crate::model::{InputSeries, Inputs, ModelError, Outputs, Params, Trajectory};
use crate::timeseries::format_number;

/// The SkyhookController's parameters; the FMU's start values are [`Skyhook::DEFAULT`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Skyhook {
    /// `c_sky` [N s/m].
    pub c_sky: f64,
    /// `c_ground` [N s/m].
    pub c_ground: f64,
    /// `force.max` \[N\].
    pub force_max: f64,
}

impl Skyhook {
    /// The controller FMU's start values (`controller/src/law.rs`; a Python test compares them
    /// with the FMU's modelDescription).
    pub const DEFAULT: Skyhook = Skyhook {
        c_sky: 2500.0,
        c_ground: 0.0,
        force_max: 2000.0,
    };

    /// Every parameter finite and >= 0.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("c-sky", self.c_sky),
            ("c-ground", self.c_ground),
            ("force-max", self.force_max),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("--{name} {v} must be finite and >= 0"));
            }
        }
        Ok(())
    }

    /// The commanded actuator force \[N\] (positive pushes body and wheel apart, model.md).
    pub fn force(&self, body_vel: f64, wheel_vel: f64) -> f64 {
        (-self.c_sky * body_vel + self.c_ground * wheel_vel).clamp(-self.force_max, self.force_max)
    }
}

/// How the controller's samples are exchanged with the car (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Coupling {
    GaussSeidel,
    Jacobi,
}

/// The closed loop: the law, the coupling, and the control steps per road interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosedLoop {
    pub law: Skyhook,
    pub coupling: Coupling,
    /// Control steps per road interval (>= 1).
    pub substeps: usize,
}

/// A closed-loop run: the car's outputs at the road's sample times and the controller's output
/// there, the force it holds over the next control step (what a co-simulation master reads from
/// the controller FMU at that communication point). The car's outputs at a row belong to the
/// force held over the step that reached it, as outputs read after a step do.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ClosedTrajectory {
    pub trajectory: Trajectory,
    pub actuator_force: Vec<f64>,
}

/// Most control steps per road interval (`--control-substeps`): 10 000 controller samples
/// between two road samples is far past where the closed loop has converged.
pub const MAX_CONTROL_SUBSTEPS: usize = 10_000;

/// Simulates the car with the controller closing the loop through `actuator_force`.
/// `series` must not carry an actuator force of its own (the controller sets it).
pub fn simulate(
    params: &Params,
    series: &InputSeries,
    control: &ClosedLoop,
) -> Result<ClosedTrajectory, ModelError> {
    control.law.validate().map_err(ModelError::BadInput)?;
    if !(1..=MAX_CONTROL_SUBSTEPS).contains(&control.substeps) {
        return Err(ModelError::BadInput(format!(
            "--control-substeps must be from 1 to {MAX_CONTROL_SUBSTEPS}, got {}",
            control.substeps
        )));
    }
    series.check()?;
    let (time, inputs) = (&series.time, &series.inputs);
    if let Some(k) = inputs.iter().position(|u| u.actuator_force != 0.0) {
        return Err(ModelError::BadInput(format!(
            "the road gives actuator_force = {} at t = {}: with --controller the controller sets it",
            inputs[k].actuator_force, time[k]
        )));
    }
    let law = |o: &Outputs| control.law.force(o.body_vel, o.wheel_vel);
    // The controller's output at the current time: the force held over the next control step.
    let output = |now: &Outputs, before: &Outputs| match control.coupling {
        Coupling::GaussSeidel => law(now),
        Coupling::Jacobi => law(before),
    };
    let mut model = crate::model::Model::initialize(params.clone(), time[0], inputs[0])?;
    // Every interval within the substeps one step may take, before any runs.
    let substep = model.prepared().substep();
    for (t0, t1) in time.iter().zip(&time[1..]) {
        crate::model::simulation::check_substeps(t1 - t0, substep)?;
    }
    let mut now = model.outputs();
    // Jacobi: the outputs one control step before `now` (at t0: those of t0).
    let mut before = now;
    let mut out = ClosedTrajectory::default();
    let n = control.substeps;
    out.trajectory.time.push(time[0]);
    out.trajectory.outputs.push(now);
    out.actuator_force.push(output(&now, &before));
    for k in 0..time.len() - 1 {
        let (t0, t1) = (time[k], time[k + 1]);
        let h = (t1 - t0) / n as f64;
        for j in 0..n {
            let held = output(&now, &before);
            let start = t0 + j as f64 * h;
            let end = if j + 1 == n {
                t1
            } else {
                t0 + (j + 1) as f64 * h
            };
            model.set_time(start);
            model.set_inputs(Inputs {
                actuator_force: held,
                ..inputs[k]
            })?;
            model.do_step(end - start)?;
            before = now;
            now = model.outputs();
        }
        out.trajectory.time.push(t1);
        out.trajectory.outputs.push(now);
        out.actuator_force.push(output(&now, &before));
    }
    Ok(out)
}

/// The run as CSV text: `time`, every output of model.md, then `actuator_force` (the
/// controller's output at the row's time: the force held over the next control step), full
/// double precision.
pub fn csv(run: &ClosedTrajectory) -> String {
    let mut out = String::from("time");
    for name in Outputs::NAMES {
        out.push(',');
        out.push_str(name);
    }
    out.push_str(",actuator_force\n");
    for ((t, o), u) in run
        .trajectory
        .time
        .iter()
        .zip(&run.trajectory.outputs)
        .zip(&run.actuator_force)
    {
        out.push_str(&format_number(*t));
        for v in o.values() {
            out.push(',');
            out.push_str(&format_number(v));
        }
        out.push(',');
        out.push_str(&format_number(*u));
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::simulate as open_loop;

    /// A smooth 1 kHz road (2 s): a 1.5 Hz swell and an 11 Hz ripple, faded in.
    fn road() -> InputSeries {
        let time: Vec<f64> = (0..=2000).map(|k| k as f64 * 1e-3).collect();
        let inputs = time
            .iter()
            .map(|&t| {
                let fade = (t / 0.5).min(1.0);
                Inputs::road(
                    fade * (0.02 * (2.0 * std::f64::consts::PI * 1.5 * t).sin()
                        + 0.003 * (2.0 * std::f64::consts::PI * 11.0 * t).sin()),
                )
            })
            .collect();
        InputSeries { time, inputs }
    }

    fn rms(x: impl Iterator<Item = f64>) -> f64 {
        let v: Vec<f64> = x.collect();
        (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt()
    }

    fn body_accel(run: &ClosedTrajectory) -> Vec<f64> {
        run.trajectory
            .outputs
            .iter()
            .map(|o| o.body_accel)
            .collect()
    }

    fn run(law: Skyhook, coupling: Coupling, substeps: usize) -> ClosedTrajectory {
        simulate(
            &Params::plausible(),
            &road(),
            &ClosedLoop {
                law,
                coupling,
                substeps,
            },
        )
        .unwrap()
    }

    #[test]
    fn the_law_damps_the_body_and_the_wheel_with_the_signs_of_model_md() {
        let law = Skyhook {
            c_sky: 1000.0,
            c_ground: 300.0,
            force_max: 1e9,
        };
        assert_eq!(law.force(0.1, 0.0), -100.0); // body moving up: pulled down
        assert_eq!(law.force(0.0, 0.1), 30.0); // wheel moving up: pushed down
        let limited = Skyhook {
            force_max: 50.0,
            ..law
        };
        assert_eq!(limited.force(0.1, 0.0), -50.0);
        assert_eq!(limited.force(-0.1, 0.0), 50.0);
        assert!(Skyhook { c_sky: -1.0, ..law }.validate().is_err());
        assert!(Skyhook {
            force_max: f64::NAN,
            ..law
        }
        .validate()
        .is_err());
    }

    #[test]
    fn without_gains_the_loop_is_the_open_loop_simulation() {
        let passive = Skyhook {
            c_sky: 0.0,
            c_ground: 0.0,
            force_max: 2000.0,
        };
        let open = open_loop(&Params::plausible(), &road()).unwrap();
        for coupling in [Coupling::GaussSeidel, Coupling::Jacobi] {
            let closed = run(passive, coupling, 1);
            assert_eq!(closed.trajectory, open);
            assert!(closed.actuator_force.iter().all(|&u| u == 0.0));
        }
    }

    #[test]
    fn skyhook_lowers_the_body_acceleration() {
        let passive = run(
            Skyhook {
                c_sky: 0.0,
                ..Skyhook::DEFAULT
            },
            Coupling::GaussSeidel,
            1,
        );
        let active = run(Skyhook::DEFAULT, Coupling::GaussSeidel, 1);
        let (p, a) = (
            rms(body_accel(&passive).into_iter()),
            rms(body_accel(&active).into_iter()),
        );
        assert!(a < 0.8 * p, "skyhook {a} against passive {p}");
    }

    #[test]
    fn the_coupling_error_is_of_first_order_in_the_control_step() {
        // Reference: 64 control steps per road interval; the road is the same held signal.
        let reference = body_accel(&run(Skyhook::DEFAULT, Coupling::GaussSeidel, 64));
        let error = |coupling, substeps| {
            let got = body_accel(&run(Skyhook::DEFAULT, coupling, substeps));
            rms(got.iter().zip(&reference).map(|(g, r)| g - r)) / rms(reference.iter().copied())
        };
        for coupling in [Coupling::GaussSeidel, Coupling::Jacobi] {
            let (e1, e2, e4) = (error(coupling, 1), error(coupling, 2), error(coupling, 4));
            assert!(e1 > 1e-4 && e1 < 0.2, "{coupling:?}: {e1}");
            for (coarse, fine) in [(e1, e2), (e2, e4)] {
                let ratio = fine / coarse;
                assert!(
                    (0.4..0.56).contains(&ratio),
                    "{coupling:?}: {coarse} -> {fine}"
                );
            }
        }
        // Jacobi lags by h more than Gauss-Seidel: its error is larger at the same step.
        assert!(error(Coupling::Jacobi, 1) > 1.5 * error(Coupling::GaussSeidel, 1));
    }

    #[test]
    fn a_road_with_its_own_actuator_force_or_no_control_step_is_refused() {
        let mut series = road();
        series.inputs[3].actuator_force = 1.0;
        let control = ClosedLoop {
            law: Skyhook::DEFAULT,
            coupling: Coupling::GaussSeidel,
            substeps: 1,
        };
        let e = simulate(&Params::plausible(), &series, &control).unwrap_err();
        assert!(e.to_string().contains("actuator_force"), "{e}");
        let zero = ClosedLoop {
            substeps: 0,
            ..control
        };
        assert!(simulate(&Params::plausible(), &road(), &zero).is_err());
    }
}
