//! [`Overlay`] to and from Python: a dict of float64 arrays, `{"plans": [(N, 2), ...],
//! "candidates": [(N, 2), ...], "markers": (K, 2), "highlighted": (M, 3)}` (world
//! coordinates in m; every key optional on the way in).

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use super::errors::to_py;
use crate::overlay::{Overlay, MAX_POINTS};

/// The keys an overlay dict may hold, with the columns of each array.
const KEYS: [(&str, usize); 4] =
    [("plans", 2), ("candidates", 2), ("markers", 2), ("highlighted", 3)];

fn allowed() -> String {
    KEYS.iter().map(|(k, _)| *k).collect::<Vec<_>>().join(", ")
}

/// `value` as an (N, `columns`) float64 array's rows; an empty sequence is no rows. Errors
/// name `what`.
fn rows<const C: usize>(value: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<[f64; C]>> {
    let py = value.py();
    let shape_error = |got: String| {
        PyValueError::new_err(format!(
            "invalid {what}: must be an (N, {C}) array of floats (m), got {got}"
        ))
    };
    let kwargs = PyDict::new(py);
    kwargs.set_item("dtype", "float64")?;
    let array =
        py.import("numpy")?.call_method("asarray", (value,), Some(&kwargs)).map_err(|e| {
            PyTypeError::new_err(format!(
                "invalid {what}: must be an (N, {C}) array of floats (m), got a {} ({e})",
                value.get_type().name().map(|n| n.to_string()).unwrap_or_default()
            ))
        })?;
    let shape: Vec<usize> = array.getattr("shape")?.extract()?;
    // No rows: an empty sequence, or (0, C).
    if shape == [0] || shape == [0, C] {
        return Ok(Vec::new());
    }
    if shape.len() != 2 || shape[1] != C {
        return Err(shape_error(format!("shape {shape:?}")));
    }
    if shape[0] > MAX_POINTS {
        return Err(shape_error(format!("{} rows (at most {MAX_POINTS})", shape[0])));
    }
    let array: PyReadonlyArray2<'_, f64> = array.extract()?;
    let view = array.as_array();
    Ok(view.rows().into_iter().map(|r| std::array::from_fn(|i| r[i])).collect())
}

/// A list (or tuple) of (N, 2) arrays.
fn lines(value: &Bound<'_, PyAny>, key: &str) -> PyResult<Vec<Vec<[f64; 2]>>> {
    let not_a_list = || {
        PyTypeError::new_err(format!(
            "invalid `overlay[\"{key}\"]`: must be a list of (N, 2) arrays of floats (m), got \
             a {}",
            value.get_type().name().map(|n| n.to_string()).unwrap_or_default()
        ))
    };
    if value.is_instance_of::<pyo3::types::PyString>() {
        return Err(not_a_list());
    }
    let items: Vec<Bound<'_, PyAny>> = value.extract().map_err(|_| not_a_list())?;
    items
        .iter()
        .enumerate()
        .map(|(i, item)| rows(item, &format!("`overlay[\"{key}\"][{i}]`")))
        .collect()
}

/// The overlay a Python dict describes (see the module), checked: unknown keys, wrong types
/// and shapes, non-finite points, negative radii and more than [`MAX_POINTS`] points are
/// errors naming the key.
pub(crate) fn overlay_from_py(py: Python<'_>, value: &Bound<'_, PyAny>) -> PyResult<Overlay> {
    let dict = value.cast::<PyDict>().map_err(|_| {
        PyTypeError::new_err(format!(
            "invalid `overlay`: must be None or a dict with keys among {} (an agent's \
             `overlay()`), got a {}",
            allowed(),
            value.get_type().name().map(|n| n.to_string()).unwrap_or_default()
        ))
    })?;
    let mut overlay = Overlay::default();
    for (key, item) in dict.iter() {
        let key: String = key.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "invalid `overlay`: keys must be strings among {}",
                allowed()
            ))
        })?;
        match key.as_str() {
            "plans" => overlay.plans = lines(&item, "plans")?,
            "candidates" => overlay.candidates = lines(&item, "candidates")?,
            "markers" => overlay.markers = rows(&item, "`overlay[\"markers\"]`")?,
            "highlighted" => overlay.highlighted = rows(&item, "`overlay[\"highlighted\"]`")?,
            _ => {
                return Err(PyValueError::new_err(format!(
                    "invalid `overlay`: unknown key {key:?}; accepted: {}",
                    allowed()
                )))
            }
        }
    }
    overlay.validate().map_err(|e| to_py(py, e))?;
    Ok(overlay)
}

/// `points` as an (N, C) float64 array.
fn array<'py, const C: usize>(py: Python<'py>, points: &[[f64; C]]) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f64> = points.iter().flatten().copied().collect();
    Ok(PyArray1::from_vec(py, flat).reshape([points.len(), C])?.into_any())
}

/// `value` as (N, 2) world points, errors naming `what`.
pub(crate) fn points_from_py(value: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<[f64; 2]>> {
    rows(value, what)
}

/// `points` as an (N, 2) float64 array.
pub(crate) fn points_to_py<'py>(
    py: Python<'py>,
    points: &[[f64; 2]],
) -> PyResult<Bound<'py, PyAny>> {
    array(py, points)
}

/// The dict of `overlay` (every key present).
pub(crate) fn overlay_to_py<'py>(
    py: Python<'py>,
    overlay: &Overlay,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (key, lines) in [("plans", &overlay.plans), ("candidates", &overlay.candidates)] {
        let list = PyList::empty(py);
        for line in lines {
            list.append(array(py, line)?)?;
        }
        d.set_item(key, list)?;
    }
    d.set_item("markers", array(py, &overlay.markers)?)?;
    d.set_item("highlighted", array(py, &overlay.highlighted)?)?;
    Ok(d)
}
