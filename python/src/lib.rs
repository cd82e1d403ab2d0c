//! The Python module `qcar`: the notebook API (`api`: simulate, road, metrics, modes, the
//! spectra, diagnose), the fleet engine of `scripts/sweep.py` (`fleet`: a batch of runs of one
//! road, metrics in arrays) and `run_metrics`, one run and its ride metrics as a dict. A run
//! computes exactly what the FMU engine of the sweep computes (the FMI 3 FMU stepped by fmpy once
//! per road sample with the sample held, then `qcar metrics` on the run's CSV).

// The notebook API (simulate, road, metrics, modes, spectra, diagnose; stubs in qcar.pyi).
mod api;
mod args;
mod convert;
// The fleet engine of scripts/sweep.py (sweep_runs).
mod fleet;

use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;
use qcar::model::{InputSeries, Inputs};

use fleet::Outcome;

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
    // The simulation runs without the GIL: other Python threads go on meanwhile.
    let run = py.detach(|| fleet::run(&params, &series, false));
    let result = PyDict::new(py);
    match run.outcome {
        Outcome::Ok(metrics) => {
            result.set_item("status", "ok")?;
            result.set_item("message", "")?;
            result.set_item("samples", series.time.len())?;
            let metrics = json.call_method1("loads", (metrics.to_json().to_string(),))?;
            result.set_item("metrics", metrics)?;
        }
        Outcome::Stopped(status, message, samples) => {
            result.set_item("status", status)?;
            result.set_item("message", message)?;
            result.set_item("samples", samples)?;
            result.set_item("metrics", py.None())?;
        }
    }
    result.set_item("model_seconds", run.model_seconds)?;
    Ok(result)
}

#[pymodule(name = "qcar")]
fn qcar_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(fleet::sweep_runs, m)?)?;
    api::register(m)?;
    Ok(())
}
