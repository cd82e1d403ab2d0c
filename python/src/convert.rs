//! What every function of the API converts the same way: parameters (a dict, a set's name or a
//! parameter file), arrays in (numpy arrays read in place, other sequences converted once),
//! arrays out (numpy arrays that take over the Rust vectors), paths and errors.

use std::borrow::Cow;
use std::path::PathBuf;

use numpy::{AllowTypeChange, PyArray1, PyArray2, PyArrayLike1, PyArrayMethods};
use pyo3::exceptions::{PyOverflowError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyString};
use qcar::model::{InputSeries, Outputs, Params};
use serde_json::{Map, Number, Value};

/// A 1-D float64 array argument: a numpy float64 array is borrowed as it is, anything else
/// (a list, another dtype) is converted by numpy once.
pub type ArrayIn<'py> = PyArrayLike1<'py, f64, AllowTypeChange>;

/// The values of an array argument: the array's own memory when it is contiguous, else a copy.
pub fn values<'a>(array: &'a ArrayIn<'_>) -> Cow<'a, [f64]> {
    match array.as_slice() {
        Ok(slice) => Cow::Borrowed(slice),
        Err(_) => Cow::Owned(array.as_array().to_vec()),
    }
}

/// The road inputs of array arguments as a checked series (`timeseries::inputs_from_arrays`),
/// `road_velocity` and `actuator_force` 0 when not given.
pub fn input_series(
    time: &ArrayIn<'_>,
    road_height: &ArrayIn<'_>,
    road_velocity: Option<&ArrayIn<'_>>,
    actuator_force: Option<&ArrayIn<'_>>,
) -> PyResult<InputSeries> {
    let (t, q) = (values(time), values(road_height));
    let v = road_velocity.map(values);
    let f = actuator_force.map(values);
    qcar::timeseries::inputs_from_arrays(&t, &q, v.as_deref(), f.as_deref()).map_err(value_error)
}

/// A numpy array that owns `v` (no copy).
pub fn array_out(py: Python<'_>, v: Vec<f64>) -> Bound<'_, PyArray1<f64>> {
    PyArray1::from_vec(py, v)
}

/// The rows of a trajectory as one (samples, 12) float64 array in [`Outputs::NAMES`] column
/// order, taking over the rows' memory (no copy).
pub fn outputs_table(py: Python<'_>, rows: Vec<Outputs>) -> PyResult<Bound<'_, PyArray2<f64>>> {
    const COLUMNS: usize = Outputs::NAMES.len();
    const _: () = assert!(
        std::mem::size_of::<Outputs>() == COLUMNS * std::mem::size_of::<f64>()
            && std::mem::align_of::<Outputs>() == std::mem::align_of::<f64>()
    );
    let samples = rows.len();
    let mut rows = std::mem::ManuallyDrop::new(rows);
    // SAFETY: `Outputs` is `repr(C)` of twelve f64 (size and alignment asserted above), so `n`
    // rows of capacity `c` are the same allocation, with the same alignment, as 12 n f64 of
    // capacity 12 c; `rows` is not used or dropped after this.
    let flat = unsafe {
        Vec::from_raw_parts(
            rows.as_mut_ptr().cast::<f64>(),
            samples * COLUMNS,
            rows.capacity() * COLUMNS,
        )
    };
    PyArray1::from_vec(py, flat).reshape([samples, COLUMNS])
}

/// Per-bin values with undefined ones (`None`) as NaN, as a numpy array.
pub fn maybe_out<'py>(py: Python<'py>, v: &[Option<f64>]) -> Bound<'py, PyArray1<f64>> {
    array_out(py, v.iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}

/// An integer argument `name` in `min..=max`: a `TypeError` naming it for what is not an integer
/// (`operator.index` refuses it; a bool is refused too), a `ValueError` naming it and the range
/// for an integer outside it (pyo3's own conversion raises an `OverflowError` that names
/// nothing).
pub fn integer(obj: &Bound<'_, PyAny>, name: &str, min: u64, max: u64) -> PyResult<u64> {
    let not_an_integer =
        || PyTypeError::new_err(format!("{name} must be an integer, got {}", type_name(obj)));
    if obj.is_instance_of::<PyBool>() {
        return Err(not_an_integer());
    }
    let index = obj
        .py()
        .import("operator")?
        .call_method1("index", (obj,))
        .map_err(|_| not_an_integer())?;
    match index.extract::<i128>() {
        Ok(v) if (i128::from(min)..=i128::from(max)).contains(&v) => Ok(v as u64),
        _ => Err(PyValueError::new_err(format!(
            "{name} must be an integer from {min} to {max}, got {}",
            short_repr(&index)
        ))),
    }
}

/// A real-number argument `name` (a float, an int, anything with `__float__`): a `TypeError`
/// naming it for what is not a number, a `ValueError` naming it for an int too large for a
/// float. Whether the value is admissible (finite, positive) is the library's check.
pub fn real(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    obj.extract::<f64>().map_err(|e| {
        if e.is_instance_of::<PyOverflowError>(obj.py()) {
            PyValueError::new_err(format!(
                "{name} must be a number a float can hold, got {}",
                short_repr(obj)
            ))
        } else {
            PyTypeError::new_err(format!(
                "{name} must be a real number, got {}",
                type_name(obj)
            ))
        }
    })
}

/// An array argument `name` ([`ArrayIn`]): what numpy cannot make a 1-D float64 array of is a
/// `TypeError` (a wrong type or shape) or a `ValueError` (values a float cannot hold, ragged
/// lists), each naming the argument.
pub fn array<'py>(obj: &Bound<'py, PyAny>, name: &str) -> PyResult<ArrayIn<'py>> {
    obj.extract::<ArrayIn<'py>>()
        .map_err(|e| named_array_error(obj, name, "a 1-D array of numbers", e))
}

/// numpy's refusal `e` of `obj` as argument `name` (which must be `what`): a `TypeError` stays
/// one, anything else (values a float cannot hold, ragged lists) is a `ValueError`.
pub fn named_array_error(obj: &Bound<'_, PyAny>, name: &str, what: &str, e: PyErr) -> PyErr {
    let py = obj.py();
    let why = e
        .value(py)
        .str()
        .map_or_else(|_| "?".to_string(), |s| s.to_string().replace('\n', " "));
    if e.is_instance_of::<PyTypeError>(py) {
        PyTypeError::new_err(format!(
            "{name} must be {what}, got {} ({why})",
            type_name(obj)
        ))
    } else {
        PyValueError::new_err(format!("{name} must be {what}: {why}"))
    }
}

/// `repr(obj)`, cut to 40 characters (an int of a thousand digits stays one line).
fn short_repr(obj: &Bound<'_, PyAny>) -> String {
    let text = obj
        .repr()
        .map_or_else(|_| "?".to_string(), |r| r.to_string());
    if text.chars().count() > 40 {
        format!("{}...", text.chars().take(40).collect::<String>())
    } else {
        text
    }
}

/// A library error as the `ValueError` of its one-line message.
pub fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A `str` or an `os.PathLike` argument as a path (`os.fspath`).
pub fn path_of(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<PathBuf> {
    let os = obj.py().import("os")?;
    let text: String = os
        .call_method1("fspath", (obj,))
        .and_then(|p| p.extract())
        .map_err(|_| {
            PyValueError::new_err(format!(
                "{what}: expected a path (str or os.PathLike), got {}",
                type_name(obj)
            ))
        })?;
    Ok(PathBuf::from(text))
}

/// Whether `obj` is a `str` or an `os.PathLike`.
pub fn is_path(obj: &Bound<'_, PyAny>) -> bool {
    obj.is_instance_of::<PyString>() || obj.hasattr("__fspath__").unwrap_or(false)
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map_or_else(|_| "?".to_string(), |n| n.to_string())
}

/// Parameters as every command's `--params` takes them, plus a dict: a dict of FMI names to
/// numbers (Booleans as `True`/`False` or 0/1) laid over the `plausible` set, read by the
/// parameter-file reader itself (`qcar::paramfile::parse`, errors naming `params`); a set's name
/// (`"plausible"`, `"paper-table1"`) or the path of a parameter file (`qcar::paramfile::load`).
/// `what` names the argument in errors.
pub fn params_of(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Params> {
    if let Ok(dict) = obj.cast::<PyDict>() {
        let mut map = Map::new();
        for (key, value) in dict.iter() {
            let name: String = key.extract().map_err(|_| {
                PyValueError::new_err(format!(
                    "{what}: parameter names must be str, got {}",
                    type_name(&key)
                ))
            })?;
            let json = if value.is_instance_of::<PyBool>() {
                Value::Bool(value.extract()?)
            } else if let Ok(text) = value.cast::<PyString>() {
                // The reader's own refusal: "'name': expected a number, got 'text'".
                Value::String(text.to_string())
            } else {
                let number: f64 = value.extract().map_err(|_| {
                    PyValueError::new_err(format!(
                        "{what}: '{name}': expected a number, got {}",
                        type_name(&value)
                    ))
                })?;
                Value::Number(Number::from_f64(number).ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "{what}: '{name}': {number} is not a finite number"
                    ))
                })?)
            };
            map.insert(name, json);
        }
        // serde_json writes each number in its shortest round-trip form and the reader
        // (float_roundtrip) reads it back bit for bit.
        return qcar::paramfile::parse(&Value::Object(map).to_string(), what).map_err(value_error);
    }
    if is_path(obj) {
        let arg = path_of(obj, what)?;
        return qcar::paramfile::load(&arg.to_string_lossy()).map_err(value_error);
    }
    Err(PyValueError::new_err(format!(
        "{what}: expected a dict of parameter names to numbers, a set name or a parameter file, got {}",
        type_name(obj)
    )))
}

/// A JSON value of the library (`qcar modes`, `qcar metrics`, `diagnosis.json`) as Python
/// objects, through `json.loads` (numbers read back exactly as written).
pub fn json_to_py<'py>(py: Python<'py>, text: &str) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (text,))
}
