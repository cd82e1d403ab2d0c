//! The fleet engine of `scripts/sweep.py` (`--engine native`): a batch of runs of one road, each
//! a parameter set (the batch's base with a few parameters of its own, the wear factors of a
//! vehicle at a mileage), simulated and reduced to the ride metrics of `qcar metrics` in one call,
//! with the results as one array per metric. What a run computes is what the FMU engine computes
//! (the FMI 3 FMU stepped once per road sample with the sample held, then `qcar metrics` on the
//! run's CSV): the same core (`qcar::model::simulate`), the same sampling rate read from the
//! times, the same `qcar::ride::ride_metrics`; without the FMU's per-step calls, the CSV, the
//! process, or a Python object per run.

use std::time::Instant;

use numpy::{AllowTypeChange, PyArray1, PyArrayLike2, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use qcar::model::{simulate, InputSeries, Model, ModelError, Outputs, Params};
use qcar::ride::RideMetrics;

use crate::convert::{array_out, input_series, params_of, ArrayIn};

/// The per-run metrics of a sweep, in the order of the arrays returned: the figures of
/// `qcar metrics`, the mode lists split into the body and the wheel-hop mode.
pub const METRICS: [&str; 11] = [
    "weighted_rms_body_accel",
    "vdv",
    "crest_factor",
    "rms_susp_travel",
    "rms_dynamic_tire_load",
    "relative_dynamic_tire_load",
    "lift_off_share",
    "body_mode_hz",
    "wheel_hop_hz",
    "body_damping_ratio",
    "wheel_hop_damping_ratio",
];

/// How one run ended.
pub enum Outcome {
    Ok(RideMetrics),
    /// `status` (`diverged` or `failed`), the message, the good samples before the failure.
    Stopped(&'static str, String, usize),
}

/// One run: its outcome, the outputs kept (the trajectory, when asked for) and where its time
/// went.
pub struct Run {
    pub outcome: Outcome,
    pub trajectory: Option<Vec<Outputs>>,
    pub model_seconds: f64,
    pub metrics_seconds: f64,
}

/// Rows an FMU run keeps when the core stops with `error`: the initial row and one per step
/// completed before it (none when the model cannot be initialized).
fn good_samples(params: &Params, series: &InputSeries) -> usize {
    let Ok(mut model) = Model::initialize(params.clone(), series.time[0], series.inputs[0]) else {
        return 0;
    };
    let mut rows = 1;
    for k in 0..series.time.len() - 1 {
        let stepped = model.set_inputs(series.inputs[k]).and_then(|()| {
            model.set_time(series.time[k]);
            model.do_step(series.time[k + 1] - series.time[k])
        });
        if stepped.is_err() {
            break;
        }
        rows += 1;
    }
    rows
}

/// Simulates `params` over `series` and reduces the run to its metrics; `keep` keeps the
/// trajectory.
pub fn run(params: &Params, series: &InputSeries, keep: bool) -> Run {
    let start = Instant::now();
    let simulated = simulate(params, series);
    let model_seconds = start.elapsed().as_secs_f64();
    let trajectory = match simulated {
        Ok(t) => t,
        Err(e) => {
            let samples = good_samples(params, series);
            let status = match (&e, samples) {
                (ModelError::Diverged(_), n) if n > 0 => "diverged",
                _ => "failed",
            };
            return Run {
                outcome: Outcome::Stopped(status, e.to_string(), samples),
                trajectory: None,
                model_seconds,
                metrics_seconds: 0.0,
            };
        }
    };
    let start = Instant::now();
    let column =
        |pick: fn(&Outputs) -> f64| -> Vec<f64> { trajectory.outputs.iter().map(pick).collect() };
    let time = &series.time;
    // The rate `qcar metrics` reads from the run's time column.
    let rate_hz = (time.len() - 1) as f64 / (time[time.len() - 1] - time[0]);
    let outcome = match qcar::ride::ride_metrics(
        params,
        rate_hz,
        &column(|o| o.body_accel),
        &column(|o| o.susp_travel),
        &column(|o| o.tire_force),
    ) {
        Ok(m) => Outcome::Ok(m),
        Err(e) => Outcome::Stopped("failed", format!("qcar metrics: {e}"), time.len()),
    };
    Run {
        outcome,
        trajectory: keep.then_some(trajectory.outputs),
        model_seconds,
        metrics_seconds: start.elapsed().as_secs_f64(),
    }
}

/// The sweep's metric values of `m`, in [`METRICS`] order; a mode that is not there (overdamped)
/// is NaN.
pub fn metric_values(m: &RideMetrics) -> [f64; 11] {
    let mode = |name: &str, of: &[f64]| {
        m.mode_names
            .iter()
            .position(|n| *n == name)
            .map_or(f64::NAN, |i| of[i])
    };
    let c = &m.comfort;
    [
        c.weighted_rms,
        c.vdv,
        c.crest_factor,
        m.rms_susp_travel,
        m.rms_dynamic_tire_load,
        m.relative_dynamic_tire_load,
        m.lift_off_share,
        mode("body", &m.mode_frequencies_hz),
        mode("wheel hop", &m.mode_frequencies_hz),
        mode("body", &m.mode_damping_ratios),
        mode("wheel hop", &m.mode_damping_ratios),
    ]
}

/// sweep_runs(params, names, values, time, road_height, road_velocity=None, actuator_force=None,
/// outputs=()) -> dict
///
/// The fleet engine: one run per row of `values` (a 2-D float64 array, one column per name of
/// `names`), each the parameters `params` (a dict laid over `plausible`, a set's name or a
/// parameter file) with that row's values set, over the same road (`time`, increasing;
/// `road_height`; `road_velocity` and `actuator_force` 0 when None), one communication step per
/// sample interval with the sample held, then the ride metrics of `qcar metrics`. Returns
/// `"status"`, `"message"` and `"comfort"` (lists of str, one per run: status `ok`, `diverged` or
/// `failed`), `"samples"` (rows simulated), one float64 array per metric (NaN without a result,
/// or for an overdamped mode), `"model_seconds"` and `"metrics_seconds"` per run, and for each
/// name in `outputs` (model outputs, as `simulate` returns them) a (runs, samples) array, NaN
/// where a run has no result. A parameter value that the model refuses fails its run alone; a
/// name that is no parameter is a `ValueError`.
/// Runs without the GIL.
#[pyfunction]
#[pyo3(signature = (params, names, values, time, road_height, road_velocity=None,
                    actuator_force=None, outputs=vec![]))]
#[allow(clippy::too_many_arguments)]
pub fn sweep_runs<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyAny>,
    names: Vec<String>,
    #[pyo3(from_py_with = crate::args::table)] values: PyArrayLike2<'py, f64, AllowTypeChange>,
    #[pyo3(from_py_with = crate::args::time)] time: ArrayIn<'py>,
    #[pyo3(from_py_with = crate::args::road_height)] road_height: ArrayIn<'py>,
    #[pyo3(from_py_with = crate::args::road_velocity_opt)] road_velocity: Option<ArrayIn<'py>>,
    #[pyo3(from_py_with = crate::args::actuator_force_opt)] actuator_force: Option<ArrayIn<'py>>,
    outputs: Vec<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let base = params_of(params, "params")?;
    let table = values.as_array();
    if table.ncols() != names.len() {
        return Err(PyValueError::new_err(format!(
            "values has {} columns, names has {}: one column per name",
            table.ncols(),
            names.len()
        )));
    }
    // A name that is no parameter is a bad argument, not a run the model refuses; each name is
    // looked up once, not once per run.
    let column_params: Vec<qcar::variables::Param> = names
        .iter()
        .map(|name| {
            qcar::variables::parameter(name)
                .map_err(|e| PyValueError::new_err(format!("names: {e}")))
        })
        .collect::<PyResult<_>>()?;
    let picks = outputs
        .iter()
        .map(|name| {
            Outputs::NAMES
                .iter()
                .position(|n| n == name)
                .ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "outputs: unknown output {} (one of {})",
                        qcar::timeseries::quote(name),
                        Outputs::NAMES.join(", ")
                    ))
                })
        })
        .collect::<PyResult<Vec<usize>>>()?;
    let series = input_series(
        &time,
        &road_height,
        road_velocity.as_ref(),
        actuator_force.as_ref(),
    )?;
    let keep = !picks.is_empty();
    // The runs go on without the GIL: other Python threads (Dask's) go on meanwhile.
    let runs: Vec<Run> = py.detach(|| {
        table
            .rows()
            .into_iter()
            .map(|row| {
                let mut p = base.clone();
                for (param, &value) in column_params.iter().zip(row) {
                    if let Err(e) = param.set(&mut p, value) {
                        return Run {
                            outcome: Outcome::Stopped("failed", format!("params: {e}"), 0),
                            trajectory: None,
                            model_seconds: 0.0,
                            metrics_seconds: 0.0,
                        };
                    }
                }
                run(&p, &series, keep)
            })
            .collect()
    });
    results(py, &runs, &picks, series.time.len())
}

/// The arrays of [`sweep_runs`] from its runs.
fn results<'py>(
    py: Python<'py>,
    runs: &[Run],
    picks: &[usize],
    samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let mut status = Vec::with_capacity(runs.len());
    let mut message = Vec::with_capacity(runs.len());
    let mut comfort = Vec::with_capacity(runs.len());
    let mut rows = Vec::with_capacity(runs.len());
    let mut metrics = vec![Vec::with_capacity(runs.len()); METRICS.len()];
    for r in runs {
        let values = match &r.outcome {
            Outcome::Ok(m) => {
                status.push("ok");
                message.push(String::new());
                comfort.push(qcar::comfort::comfort_wording(m.comfort.weighted_rms));
                rows.push(samples as i64);
                metric_values(m)
            }
            Outcome::Stopped(s, text, n) => {
                status.push(s);
                message.push(text.clone());
                comfort.push(String::new());
                rows.push(*n as i64);
                [f64::NAN; METRICS.len()]
            }
        };
        for (column, v) in metrics.iter_mut().zip(values) {
            column.push(v);
        }
    }
    let out = PyDict::new(py);
    out.set_item("status", PyList::new(py, status)?)?;
    out.set_item("message", PyList::new(py, message)?)?;
    out.set_item("comfort", PyList::new(py, comfort)?)?;
    out.set_item("samples", PyArray1::from_vec(py, rows))?;
    for (name, column) in METRICS.iter().zip(metrics) {
        out.set_item(*name, array_out(py, column))?;
    }
    let seconds = |pick: fn(&Run) -> f64| runs.iter().map(pick).collect::<Vec<f64>>();
    out.set_item("model_seconds", array_out(py, seconds(|r| r.model_seconds)))?;
    out.set_item(
        "metrics_seconds",
        array_out(py, seconds(|r| r.metrics_seconds)),
    )?;
    for &pick in picks {
        let mut table = vec![f64::NAN; runs.len() * samples];
        for (r, row) in runs.iter().zip(table.chunks_mut(samples.max(1))) {
            if let Some(trajectory) = &r.trajectory {
                for (cell, o) in row.iter_mut().zip(trajectory) {
                    *cell = o.values()[pick];
                }
            }
        }
        let array = PyArray1::from_vec(py, table).reshape([runs.len(), samples])?;
        out.set_item(Outputs::NAMES[pick], array)?;
    }
    Ok(out)
}
