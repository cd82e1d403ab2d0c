//! The API's arguments, each extracted with its name in its errors (`#[pyo3(from_py_with =
//! ...)]`): a wrong type is a `TypeError` and a value out of range a `ValueError`, each naming
//! the argument, never pyo3's `OverflowError` that names none.

use numpy::{AllowTypeChange, PyArrayLike2};
use pyo3::exceptions::PyTypeError;
use pyo3::prelude::*;
use qcar::spectral::MAX_NPERSEG;

use crate::convert::{array, integer, named_array_error, real, ArrayIn};

/// Array arguments by name.
macro_rules! arrays {
    ($($f:ident => $name:literal),* $(,)?) => {$(
        pub fn $f<'py>(obj: &Bound<'py, PyAny>) -> PyResult<ArrayIn<'py>> {
            array(obj, $name)
        }
    )*};
}

/// Optional array arguments by name, `None` meaning "not given".
macro_rules! optional_arrays {
    ($($f:ident => $name:literal),* $(,)?) => {$(
        pub fn $f<'py>(obj: &Bound<'py, PyAny>) -> PyResult<Option<ArrayIn<'py>>> {
            if obj.is_none() {
                Ok(None)
            } else {
                array(obj, $name).map(Some)
            }
        }
    )*};
}

arrays!(x => "x", y => "y", time => "time", road_height => "road_height");
optional_arrays!(road_velocity_opt => "road_velocity", actuator_force_opt => "actuator_force");

/// `values` of `sweep_runs`: a 2-D float64 table (one row per run), named in its errors as an
/// array argument is.
pub fn table<'py>(obj: &Bound<'py, PyAny>) -> PyResult<PyArrayLike2<'py, f64, AllowTypeChange>> {
    obj.extract::<PyArrayLike2<'py, f64, AllowTypeChange>>()
        .map_err(|e| named_array_error(obj, "values", "a 2-D array of numbers", e))
}

/// Real-number arguments by name.
macro_rules! reals {
    ($($f:ident => $name:literal),* $(,)?) => {$(
        pub fn $f(obj: &Bound<'_, PyAny>) -> PyResult<f64> {
            real(obj, $name)
        }
    )*};
}

reals!(
    fs => "fs",
    max_lag => "max_lag",
    speed => "speed",
    duration => "duration",
    rate => "rate",
    f_min => "f_min",
    f_max => "f_max",
    fade => "fade",
    validation_fraction => "validation_fraction",
);

/// `nperseg`: 2 to the spectral core's [`MAX_NPERSEG`]; `None` is scipy's default, 256.
pub fn nperseg(obj: &Bound<'_, PyAny>) -> PyResult<usize> {
    if obj.is_none() {
        return Ok(256);
    }
    Ok(integer(obj, "nperseg", 2, MAX_NPERSEG as u64)? as usize)
}

/// `noverlap`: 0 to [`MAX_NPERSEG`] - 1, or `None` (`nperseg // 2`).
pub fn noverlap(obj: &Bound<'_, PyAny>) -> PyResult<Option<usize>> {
    if obj.is_none() {
        return Ok(None);
    }
    Ok(Some(
        integer(obj, "noverlap", 0, MAX_NPERSEG as u64 - 1)? as usize
    ))
}

/// `seed`: any integer a u64 holds.
pub fn seed(obj: &Bound<'_, PyAny>) -> PyResult<u64> {
    integer(obj, "seed", 0, u64::MAX)
}

/// Road events (`bumps`, `potholes`): a sequence of `(height, length, position)` triples.
fn events(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<(f64, f64, f64)>> {
    let items: Vec<Bound<'_, PyAny>> = obj.extract().map_err(|_| {
        PyTypeError::new_err(format!(
            "{name} must be a sequence of (height, length, position) triples"
        ))
    })?;
    items
        .iter()
        .enumerate()
        .map(|(i, item)| {
            let triple: Vec<Bound<'_, PyAny>> = item
                .extract()
                .ok()
                .filter(|v: &Vec<Bound<'_, PyAny>>| v.len() == 3)
                .ok_or_else(|| {
                    PyTypeError::new_err(format!(
                        "{name}[{i}] must be a (height, length, position) triple"
                    ))
                })?;
            let at = |k: usize, what: &str| real(&triple[k], &format!("{name}[{i}].{what}"));
            Ok((at(0, "height")?, at(1, "length")?, at(2, "position")?))
        })
        .collect()
}

pub fn bumps(obj: &Bound<'_, PyAny>) -> PyResult<Vec<(f64, f64, f64)>> {
    events(obj, "bumps")
}

pub fn potholes(obj: &Bound<'_, PyAny>) -> PyResult<Vec<(f64, f64, f64)>> {
    events(obj, "potholes")
}
