//! The Python module `qcar`: one run of the quarter car over a road and its ride metrics, in the
//! calling process. It computes exactly what the FMU engine of `scripts/sweep.py` computes (the
//! FMI 3 FMU stepped by fmpy once per road sample with the sample held, then `qcar metrics` on
//! the run's CSV): the same core (`qcar::model::simulate`, one communication step per sample
//! interval with the sample held), the same sampling rate read from the times, the same
//! `qcar::ride::ride_metrics`, without the FMU's per-step calls, the CSV file or the process.

use std::time::Instant;

// The notebook API (simulate, road, metrics, modes, spectra, diagnose; stubs in qcar.pyi).
mod api;
mod convert;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use qcar::model::{simulate, InputSeries, Inputs, Model, ModelError, Params};

/// How a run ended, in the words of the sweep's records.
enum Outcome {
    /// The `qcar metrics` JSON.
    Ok(String),
    /// `status`, `message`, good samples before the failure.
    Stopped(&'static str, String, usize),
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

fn run(params: &Params, series: &InputSeries, model_seconds: &mut f64) -> Outcome {
    let start = Instant::now();
    let simulated = simulate(params, series);
    *model_seconds = start.elapsed().as_secs_f64();
    let trajectory = match simulated {
        Ok(t) => t,
        Err(e) => {
            let samples = good_samples(params, series);
            let status = match (&e, samples) {
                (ModelError::Diverged(_), n) if n > 0 => "diverged",
                _ => "failed",
            };
            return Outcome::Stopped(status, e.to_string(), samples);
        }
    };
    let column = |pick: fn(&qcar::model::Outputs) -> f64| -> Vec<f64> {
        trajectory.outputs.iter().map(pick).collect()
    };
    let time = &series.time;
    // The rate `qcar metrics` reads from the run's time column.
    let rate_hz = (time.len() - 1) as f64 / (time[time.len() - 1] - time[0]);
    match qcar::ride::ride_metrics(
        params,
        rate_hz,
        &column(|o| o.body_accel),
        &column(|o| o.susp_travel),
        &column(|o| o.tire_force),
    ) {
        Ok(m) => Outcome::Ok(m.to_json().to_string()),
        Err(e) => Outcome::Stopped("failed", format!("qcar metrics: {e}"), time.len()),
    }
}

/// run_metrics(params, time, road_height, road_velocity) -> dict
///
/// One run of the quarter car with `params` (a dict of FMI names to values, laid over the
/// `plausible` set, as a parameter file) over the road samples (`time` [s], increasing;
/// `road_height` [m]; `road_velocity` [m/s]), one communication step per sample interval with the
/// sample held, then the ride metrics of `qcar metrics`. Returns `{"status": "ok" | "diverged" |
/// "failed", "message": str, "samples": rows simulated, "metrics": the `qcar metrics` JSON as a
/// dict (None unless ok), "model_seconds": time spent in the simulation}`.
#[pyfunction]
fn run_metrics<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyDict>,
    time: Vec<f64>,
    road_height: Vec<f64>,
    road_velocity: Vec<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let json = py.import("json")?;
    let params_text: String = json.call_method1("dumps", (params,))?.extract()?;
    let params = qcar::paramfile::parse(&params_text, "params")
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    if time.len() < 2 || time.len() != road_height.len() || time.len() != road_velocity.len() {
        return Err(PyValueError::new_err(format!(
            "need at least two samples and as many of each: time {}, road_height {}, road_velocity {}",
            time.len(),
            road_height.len(),
            road_velocity.len()
        )));
    }
    let series = InputSeries {
        inputs: road_height
            .iter()
            .zip(&road_velocity)
            .map(|(&q, &v)| Inputs {
                road_height: q,
                road_velocity: v,
                actuator_force: 0.0,
            })
            .collect(),
        time,
    };
    let mut model_seconds = 0.0;
    // The simulation runs without the GIL: other Python threads go on meanwhile.
    let outcome = py.detach(|| run(&params, &series, &mut model_seconds));
    let result = PyDict::new(py);
    match outcome {
        Outcome::Ok(metrics) => {
            result.set_item("status", "ok")?;
            result.set_item("message", "")?;
            result.set_item("samples", series.time.len())?;
            let metrics = json.call_method1("loads", (metrics,))?;
            result.set_item("metrics", metrics)?;
        }
        Outcome::Stopped(status, message, samples) => {
            result.set_item("status", status)?;
            result.set_item("message", message)?;
            result.set_item("samples", samples)?;
            result.set_item("metrics", py.None())?;
        }
    }
    result.set_item("model_seconds", model_seconds)?;
    Ok(result)
}

#[pymodule(name = "qcar")]
fn qcar_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_metrics, m)?)?;
    api::register(m)?;
    Ok(())
}
