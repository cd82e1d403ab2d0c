//! The notebook API: one Python function per `qcar` command, each calling the library function
//! the command calls (`qcar::model::simulate`, `qcar::road`, `qcar::ride`, `qcar::modes`,
//! `qcar::spectral`, `qcar::diagnosis`), with arrays in and out instead of files. No numerics
//! here: only conversions. Every refusal is a `ValueError` with the library's one-line message.

use std::time::Instant;

use numpy::{Complex64, PyArray1};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PySlice};
use qcar::model::{Outputs, Params};
use qcar::road::{RoadEvent, RoadSpec};
use qcar::spectral::report::{analyse, check_finite, Analysis};
use qcar::spectral::{estimates, Welch, WelchSettings};
use qcar::timeseries::{self, Sampling};

use crate::args;
use crate::convert::{
    array_out, input_series, is_path, json_to_py, maybe_out, outputs_table, params_of, path_of,
    value_error, values, ArrayIn,
};

/// Adds the API's functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(road, m)?)?;
    m.add_function(wrap_pyfunction!(metrics, m)?)?;
    m.add_function(wrap_pyfunction!(modes, m)?)?;
    m.add_function(wrap_pyfunction!(welch, m)?)?;
    m.add_function(wrap_pyfunction!(csd, m)?)?;
    m.add_function(wrap_pyfunction!(coherence, m)?)?;
    m.add_function(wrap_pyfunction!(transfer, m)?)?;
    m.add_function(wrap_pyfunction!(spectra, m)?)?;
    m.add_function(wrap_pyfunction!(diagnose, m)?)?;
    Ok(())
}

/// simulate(params, time, road_height, road_velocity=None, actuator_force=None) -> dict
///
/// `qcar simulate` on arrays: the car of `params` over the road samples, one communication step
/// per sample interval with the sample held over it. Returns `"time"` and the 12 outputs of the
/// model as float64 arrays of the input's length.
#[pyfunction]
#[pyo3(signature = (params, time, road_height, road_velocity=None, actuator_force=None))]
pub fn simulate<'py>(
    py: Python<'py>,
    params: &Bound<'py, PyAny>,
    #[pyo3(from_py_with = args::time)] time: ArrayIn<'py>,
    #[pyo3(from_py_with = args::road_height)] road_height: ArrayIn<'py>,
    #[pyo3(from_py_with = args::road_velocity_opt)] road_velocity: Option<ArrayIn<'py>>,
    #[pyo3(from_py_with = args::actuator_force_opt)] actuator_force: Option<ArrayIn<'py>>,
) -> PyResult<Bound<'py, PyDict>> {
    let params = params_of(params, "params")?;
    let series = input_series(
        &time,
        &road_height,
        road_velocity.as_ref(),
        actuator_force.as_ref(),
    )?;
    // The simulation runs without the GIL: other Python threads go on meanwhile.
    let trajectory = py
        .detach(|| qcar::model::simulate(&params, &series))
        .map_err(value_error)?;
    // The trajectory's memory as it is, one (samples, 12) table; each output a column of it
    // (a strided view): no copy, no transposition.
    let table = outputs_table(py, trajectory.outputs)?;
    let out = PyDict::new(py);
    out.set_item("time", array_out(py, trajectory.time))?;
    let all = PySlice::full(py);
    for (i, name) in Outputs::NAMES.iter().enumerate() {
        out.set_item(*name, table.get_item((&all, i))?)?;
    }
    Ok(out)
}

/// road(iso_class="A", speed=30.0, duration=10.24, rate=100.0, seed=1, f_min=0.1, f_max=50.0,
/// fade=1.0, bumps=(), potholes=()) -> dict
///
/// `qcar road`: an ISO 8608 road (random-phase multisine) as a time signal. Returns `"time"`,
/// `"road_height"` and `"road_velocity"` as float64 arrays.
#[pyfunction]
#[pyo3(signature = (iso_class="A", speed=30.0, duration=10.24, rate=100.0, seed=1, f_min=0.1,
                    f_max=50.0, fade=1.0, bumps=vec![], potholes=vec![]))]
#[allow(clippy::too_many_arguments)]
pub fn road<'py>(
    py: Python<'py>,
    iso_class: &str,
    #[pyo3(from_py_with = args::speed)] speed: f64,
    #[pyo3(from_py_with = args::duration)] duration: f64,
    #[pyo3(from_py_with = args::rate)] rate: f64,
    #[pyo3(from_py_with = args::seed)] seed: u64,
    #[pyo3(from_py_with = args::f_min)] f_min: f64,
    #[pyo3(from_py_with = args::f_max)] f_max: f64,
    #[pyo3(from_py_with = args::fade)] fade: f64,
    #[pyo3(from_py_with = args::bumps)] bumps: Vec<(f64, f64, f64)>,
    #[pyo3(from_py_with = args::potholes)] potholes: Vec<(f64, f64, f64)>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut letters = iso_class.chars();
    let class = match (letters.next(), letters.next()) {
        (Some(c), None) => c,
        _ => {
            return Err(PyValueError::new_err(format!(
                "iso_class: expected one letter A to H, got {}",
                timeseries::quote(iso_class)
            )))
        }
    };
    let event = |&(height, length, position): &(f64, f64, f64)| RoadEvent {
        height,
        length,
        position,
    };
    let bumps: Vec<RoadEvent> = bumps.iter().map(event).collect();
    let potholes: Vec<RoadEvent> = potholes.iter().map(event).collect();
    let spec = RoadSpec {
        class,
        speed,
        duration,
        rate,
        seed,
        f_min,
        f_max,
        fade,
        events: RoadEvent::bumps_and_potholes(&bumps, &potholes),
    };
    let road = py.detach(|| spec.generate()).map_err(value_error)?;
    let out = PyDict::new(py);
    out.set_item("time", array_out(py, road.time))?;
    out.set_item("road_height", array_out(py, road.height))?;
    out.set_item("road_velocity", array_out(py, road.velocity))?;
    Ok(out)
}

/// metrics(run, params="plausible") -> dict
///
/// `qcar metrics`: the ride metrics of a run, the JSON `qcar metrics` prints as a dict. `run` is
/// a mapping with `"time"`, `"body_accel"`, `"susp_travel"` and `"tire_force"` (what `simulate`
/// returns; time uniformly sampled) or the path of a run CSV.
#[pyfunction]
#[pyo3(signature = (run, params=None))]
pub fn metrics<'py>(
    py: Python<'py>,
    run: &Bound<'py, PyAny>,
    params: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let params = match params {
        Some(p) => params_of(p, "params")?,
        None => Params::plausible(),
    };
    let columns = qcar::ride::RUN_COLUMNS;
    let m = if is_path(run) {
        let path = path_of(run, "run")?;
        let c = timeseries::read_columns(&path, &columns).map_err(value_error)?;
        qcar::ride::ride_metrics(&params, c.rate_hz, &c.values[0], &c.values[1], &c.values[2])
    } else {
        let get = |name: &str| -> PyResult<ArrayIn<'py>> {
            let item = run.get_item(name).map_err(|_| {
                PyValueError::new_err(format!(
                    "run: no {} (needs time, {})",
                    timeseries::quote(name),
                    columns.join(", ")
                ))
            })?;
            item.extract().map_err(|e| {
                PyValueError::new_err(format!("run[{}]: {e}", timeseries::quote(name)))
            })
        };
        let arrays = [
            get("time")?,
            get(columns[0])?,
            get(columns[1])?,
            get(columns[2])?,
        ];
        let v: Vec<_> = arrays.iter().map(values).collect();
        let named: Vec<(&str, &[f64])> = columns
            .iter()
            .copied()
            .zip(v[1..].iter().map(|c| &c[..]))
            .collect();
        let rate =
            timeseries::check_arrays(&v[0], &named, Sampling::Uniform).map_err(value_error)?;
        qcar::ride::ride_metrics(&params, rate, &v[1], &v[2], &v[3])
    }
    .map_err(value_error)?;
    json_to_py(py, &m.to_json().to_string())
}

/// modes(params="plausible") -> dict
///
/// `qcar modes`: the linearization about the static equilibrium, the JSON of
/// `qcar modes --json` as a dict (`equilibrium`, `modes`, `states`, `inputs`, `outputs`, `A`,
/// `B`, `C`, `D`).
#[pyfunction]
#[pyo3(signature = (params=None))]
pub fn modes<'py>(
    py: Python<'py>,
    params: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let params = match params {
        Some(p) => params_of(p, "params")?,
        None => Params::plausible(),
    };
    let value = qcar::modes::modes_json(&params).map_err(value_error)?;
    json_to_py(py, &value.to_string())
}

/// The Welch settings of scipy's arguments and a signal checked as a file's column is.
fn settings(nperseg: usize, noverlap: Option<usize>, window: &str) -> PyResult<WelchSettings> {
    WelchSettings::scipy(nperseg, noverlap, window).map_err(value_error)
}

fn check(name: &str, x: &[f64]) -> PyResult<()> {
    timeseries::check_values(name, x).map_err(value_error)
}

type Spectrum<'py, T> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<T>>);

/// welch(x, fs, nperseg=256, noverlap=None, window="hann") -> (f, Pxx)
///
/// scipy.signal.welch with its defaults (`detrend="constant"`, `scaling="density"`, one-sided,
/// `average="mean"`): the one-sided power spectral density of `x` sampled at `fs` Hz.
#[pyfunction]
#[pyo3(signature = (x, fs, nperseg=256, noverlap=None, window="hann"))]
pub fn welch<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = args::x)] x: ArrayIn<'py>,
    #[pyo3(from_py_with = args::fs)] fs: f64,
    #[pyo3(from_py_with = args::nperseg)] nperseg: usize,
    #[pyo3(from_py_with = args::noverlap)] noverlap: Option<usize>,
    window: &str,
) -> PyResult<Spectrum<'py, f64>> {
    let s = settings(nperseg, noverlap, window)?;
    let x = values(&x);
    check("x", &x)?;
    let spectrum = py
        .detach(|| Welch::for_series(s, fs, x.len())?.auto(&x))
        .map_err(value_error)?;
    Ok((
        array_out(py, spectrum.frequency_hz),
        array_out(py, spectrum.gxx),
    ))
}

/// The cross spectra of `x` and `y` by the core, both checked.
fn cross(
    py: Python<'_>,
    x: &ArrayIn<'_>,
    y: &ArrayIn<'_>,
    fs: f64,
    s: WelchSettings,
) -> PyResult<qcar::spectral::CrossSpectra> {
    let (x, y) = (values(x), values(y));
    check("x", &x)?;
    check("y", &y)?;
    py.detach(|| Welch::for_series(s, fs, x.len())?.cross(&x, &y))
        .map_err(value_error)
}

/// csd(x, y, fs, nperseg=256, noverlap=None, window="hann") -> (f, Pxy)
///
/// scipy.signal.csd with its defaults: the one-sided cross spectral density `conj(X) Y`
/// (complex128).
#[pyfunction]
#[pyo3(signature = (x, y, fs, nperseg=256, noverlap=None, window="hann"))]
pub fn csd<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = args::x)] x: ArrayIn<'py>,
    #[pyo3(from_py_with = args::y)] y: ArrayIn<'py>,
    #[pyo3(from_py_with = args::fs)] fs: f64,
    #[pyo3(from_py_with = args::nperseg)] nperseg: usize,
    #[pyo3(from_py_with = args::noverlap)] noverlap: Option<usize>,
    window: &str,
) -> PyResult<Spectrum<'py, Complex64>> {
    let s = cross(py, &x, &y, fs, settings(nperseg, noverlap, window)?)?;
    Ok((array_out(py, s.frequency_hz), PyArray1::from_vec(py, s.gxy)))
}

/// coherence(x, y, fs, nperseg=256, noverlap=None, window="hann") -> (f, Cxy)
///
/// scipy.signal.coherence with its defaults: `|Pxy|^2 / (Pxx Pyy)`; NaN where undefined.
#[pyfunction]
#[pyo3(signature = (x, y, fs, nperseg=256, noverlap=None, window="hann"))]
pub fn coherence<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = args::x)] x: ArrayIn<'py>,
    #[pyo3(from_py_with = args::y)] y: ArrayIn<'py>,
    #[pyo3(from_py_with = args::fs)] fs: f64,
    #[pyo3(from_py_with = args::nperseg)] nperseg: usize,
    #[pyo3(from_py_with = args::noverlap)] noverlap: Option<usize>,
    window: &str,
) -> PyResult<Spectrum<'py, f64>> {
    let s = cross(py, &x, &y, fs, settings(nperseg, noverlap, window)?)?;
    let c = estimates::coherence(&s);
    Ok((array_out(py, s.frequency_hz), maybe_out(py, &c)))
}

/// `qcar spectra`'s analysis of two arrays (`qcar::spectral::report::analyse`, then the
/// command's check that the estimates are finite numbers).
fn analysis(
    py: Python<'_>,
    x: &ArrayIn<'_>,
    y: &ArrayIn<'_>,
    fs: f64,
    s: WelchSettings,
    max_lag: f64,
) -> PyResult<Analysis> {
    let (x, y) = (values(x), values(y));
    check("x", &x)?;
    check("y", &y)?;
    py.detach(|| {
        let a = analyse(&x, &y, fs, s, max_lag).map_err(|e| e.to_string())?;
        check_finite(&a, &x, &y, "x", "y")?;
        Ok::<_, String>(a)
    })
    .map_err(PyValueError::new_err)
}

/// The transfer-function estimates and their errors (the `spectra.json` keys).
fn put_transfer(out: &Bound<'_, PyDict>, a: &Analysis) -> PyResult<()> {
    let py = out.py();
    out.set_item(
        "frequency_hz",
        array_out(py, a.spectra.frequency_hz.clone()),
    )?;
    out.set_item("averages", a.spectra.averages)?;
    out.set_item("coherence", maybe_out(py, &a.coherence))?;
    out.set_item("h1_magnitude", maybe_out(py, &a.h1_magnitude))?;
    out.set_item("h1_phase_deg", maybe_out(py, &a.h1_phase_deg))?;
    out.set_item("h2_magnitude", maybe_out(py, &a.h2_magnitude))?;
    out.set_item("error_psd_random", maybe_out(py, &a.errors.psd))?;
    out.set_item("error_csd_random", maybe_out(py, &a.errors.csd))?;
    out.set_item("error_coherence_random", maybe_out(py, &a.errors.coherence))?;
    out.set_item("error_h_random", maybe_out(py, &a.errors.h))?;
    Ok(())
}

/// transfer(x, y, fs, nperseg=256, noverlap=None, window="hann") -> dict
///
/// The transfer-function estimates of `qcar spectra` from input `x` to output `y`, with the
/// keys of `spectra.json`: `frequency_hz`, `averages` (nd), `coherence`, `h1_magnitude`
/// (|Gxy| / Gxx), `h1_phase_deg` (unwrapped from the lowest bin), `h2_magnitude` (Gyy / |Gxy|)
/// and the Bendat and Piersol normalized random errors `error_psd_random`, `error_csd_random`,
/// `error_coherence_random`, `error_h_random`; undefined values NaN.
#[pyfunction]
#[pyo3(signature = (x, y, fs, nperseg=256, noverlap=None, window="hann"))]
pub fn transfer<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = args::x)] x: ArrayIn<'py>,
    #[pyo3(from_py_with = args::y)] y: ArrayIn<'py>,
    #[pyo3(from_py_with = args::fs)] fs: f64,
    #[pyo3(from_py_with = args::nperseg)] nperseg: usize,
    #[pyo3(from_py_with = args::noverlap)] noverlap: Option<usize>,
    window: &str,
) -> PyResult<Bound<'py, PyDict>> {
    // No cross-correlation lags: only the spectral estimates are returned.
    let a = analysis(py, &x, &y, fs, settings(nperseg, noverlap, window)?, 0.0)?;
    let out = PyDict::new(py);
    put_transfer(&out, &a)?;
    Ok(out)
}

/// spectra(x, y, fs, nperseg=256, noverlap=None, window="hann", max_lag=5.0) -> dict
///
/// Everything `qcar spectra` writes to `spectra.json`, for input `x` and output `y`: the keys of
/// `transfer`, plus `rate_hz`, `nperseg`, `noverlap`, `overlap`, `samples`, `psd_input`,
/// `psd_output`, `csd_re`, `csd_im`, `xcorr_lag_s`, `xcorr` (lags up to `max_lag` s),
/// `noise_bandwidth_hz`, `peaks` (a list of dicts) and `peak_rule`.
#[pyfunction]
#[pyo3(signature = (x, y, fs, nperseg=256, noverlap=None, window="hann", max_lag=5.0))]
#[allow(clippy::too_many_arguments)]
pub fn spectra<'py>(
    py: Python<'py>,
    #[pyo3(from_py_with = args::x)] x: ArrayIn<'py>,
    #[pyo3(from_py_with = args::y)] y: ArrayIn<'py>,
    #[pyo3(from_py_with = args::fs)] fs: f64,
    #[pyo3(from_py_with = args::nperseg)] nperseg: usize,
    #[pyo3(from_py_with = args::noverlap)] noverlap: Option<usize>,
    window: &str,
    #[pyo3(from_py_with = args::max_lag)] max_lag: f64,
) -> PyResult<Bound<'py, PyDict>> {
    let a = analysis(
        py,
        &x,
        &y,
        fs,
        settings(nperseg, noverlap, window)?,
        max_lag,
    )?;
    let out = PyDict::new(py);
    out.set_item("rate_hz", a.rate_hz)?;
    out.set_item("nperseg", a.settings.nperseg)?;
    out.set_item("noverlap", a.settings.noverlap())?;
    out.set_item("overlap", a.settings.overlap)?;
    out.set_item("samples", a.samples)?;
    put_transfer(&out, &a)?;
    let s = &a.spectra;
    out.set_item("psd_input", array_out(py, s.gxx.clone()))?;
    out.set_item("psd_output", array_out(py, s.gyy.clone()))?;
    out.set_item(
        "csd_re",
        array_out(py, s.gxy.iter().map(|c| c.re).collect()),
    )?;
    out.set_item(
        "csd_im",
        array_out(py, s.gxy.iter().map(|c| c.im).collect()),
    )?;
    out.set_item("xcorr_lag_s", array_out(py, a.xcorr.lag_s.clone()))?;
    out.set_item("xcorr", maybe_out(py, &a.xcorr.r))?;
    out.set_item("noise_bandwidth_hz", a.noise_bandwidth_hz)?;
    let peaks = PyList::empty(py);
    for p in &a.peaks {
        let d = PyDict::new(py);
        d.set_item("frequency_hz", p.frequency_hz)?;
        d.set_item("magnitude", p.magnitude)?;
        d.set_item("bandwidth_hz", p.bandwidth_hz)?;
        d.set_item("damping_ratio", p.damping_ratio)?;
        d.set_item("psd_bias_error", p.psd_bias_error)?;
        peaks.append(d)?;
    }
    out.set_item("peaks", peaks)?;
    out.set_item("peak_rule", qcar::spectral::report::peak_rule())?;
    Ok(out)
}

/// The `--calibrate` arguments of a `str` (comma-separated `NAME[=TOL|free]`), a sequence of
/// such `str`, or a dict of name to tolerance (a number, `"free"`, or None for the kind's).
fn calibrate_names(obj: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<String>> {
    let Some(obj) = obj else {
        return Ok(vec![]);
    };
    if let Ok(text) = obj.extract::<String>() {
        return Ok(text.split(',').map(str::to_string).collect());
    }
    if let Ok(dict) = obj.cast::<PyDict>() {
        return dict
            .iter()
            .map(|(k, v)| {
                let name = k.str()?.to_string();
                Ok(if v.is_none() {
                    name
                } else {
                    format!("{name}={}", v.str()?)
                })
            })
            .collect();
    }
    obj.extract::<Vec<String>>().map_err(|_| {
        PyValueError::new_err(
            "calibrate: expected parameter names (NAME, NAME=TOL or NAME=free), a list of str, one comma-separated str or a dict of name to tolerance",
        )
    })
}

/// `--sensor-gain` / `--sensor-delay` arguments of a dict of channel to prior (`"free"`,
/// `"fixed"`, a number) or a sequence of `CHANNEL=PRIOR` strings.
fn sensor_priors(obj: Option<&Bound<'_, PyAny>>, what: &str) -> PyResult<Vec<String>> {
    let Some(obj) = obj else {
        return Ok(vec![]);
    };
    if let Ok(dict) = obj.cast::<PyDict>() {
        return dict
            .iter()
            .map(|(k, v)| Ok(format!("{}={}", k.str()?, v.str()?)))
            .collect();
    }
    obj.extract::<Vec<String>>().map_err(|_| {
        PyValueError::new_err(format!(
            "{what}: expected a dict of channel to prior or a list of 'CHANNEL=PRIOR' str"
        ))
    })
}

/// diagnose(recording, baseline=None, validate_with=None, calibrate=None, out=None,
/// validation_fraction=0.3, sensor_gain=None, sensor_delay=None) -> dict
///
/// `qcar diagnose`: the recording (a CSV path) against the model of `baseline` (a dict, a set's
/// name or a parameter file; `plausible` when None). Returns the contents of `diagnosis.json`;
/// with `out` (a directory path) it also writes every file `qcar diagnose --out` writes.
/// `calibrate`: the `--calibrate` parameters, `NAME`, `NAME=TOL` or `NAME=free` (a list or one
/// comma-separated str), or a dict of name to tolerance (`{"spring.c1": 0.2, "m1": None}`).
/// `sensor_gain`, `sensor_delay`: the `--sensor-gain` / `--sensor-delay` priors, as a dict of
/// channel to prior (`{"body_accel": "free"}`) or a list of `"CHANNEL=PRIOR"`.
#[pyfunction]
#[pyo3(signature = (recording, baseline=None, validate_with=None, calibrate=None, out=None,
                    validation_fraction=0.3, sensor_gain=None, sensor_delay=None))]
#[allow(clippy::too_many_arguments)]
pub fn diagnose<'py>(
    py: Python<'py>,
    recording: &Bound<'py, PyAny>,
    baseline: Option<&Bound<'py, PyAny>>,
    validate_with: Option<&Bound<'py, PyAny>>,
    calibrate: Option<&Bound<'py, PyAny>>,
    out: Option<&Bound<'py, PyAny>>,
    #[pyo3(from_py_with = args::validation_fraction)] validation_fraction: f64,
    sensor_gain: Option<&Bound<'py, PyAny>>,
    sensor_delay: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyAny>> {
    let start = Instant::now();
    let mut args = qcar::diagnosis::cli::DiagnoseArgs::new(path_of(recording, "recording")?);
    args.validation_fraction = validation_fraction;
    args.validate_with = validate_with
        .map(|p| path_of(p, "validate_with"))
        .transpose()?;
    args.calibrate = calibrate_names(calibrate)?;
    args.sensor_gain = sensor_priors(sensor_gain, "sensor_gain")?;
    args.sensor_delay = sensor_priors(sensor_delay, "sensor_delay")?;
    let out_dir = out.map(|p| path_of(p, "out")).transpose()?;
    let baseline = match baseline {
        Some(b) => params_of(b, "baseline")?,
        None => Params::plausible(),
    };
    // The diagnosis runs without the GIL (it takes seconds to minutes).
    let json = py
        .detach(|| -> anyhow::Result<String> {
            let (_, files) = args.diagnose_with(&baseline, start)?;
            if let Some(dir) = &out_dir {
                qcar::diagnosis::report::write(dir, &files)?;
            }
            let (_, text) = files
                .into_iter()
                .find(|(name, _)| name == "diagnosis.json")
                .ok_or_else(|| anyhow::anyhow!("the diagnosis wrote no diagnosis.json"))?;
            Ok(String::from_utf8(text)?)
        })
        .map_err(|e| PyValueError::new_err(format!("{e:#}")))?;
    json_to_py(py, &json)
}
