//! Reading actions from Python: the one statement of the action rules every shell follows.
//!
//! [`read_action`] is the single env's (`FishEnvCore.step`); [`parse_actions`]
//! (`fishenv._core.parse_actions`) reads a batch by the same rules, for the vector env, the
//! SB3 adapter and the school. One action is
//!
//! * a numpy array of shape (2,) with a floating-point or integer dtype (float32 and float64
//!   read as they are; other widths and integers through float64);
//! * a list or tuple of 2 real numbers (Python's or numpy's; bool is not a number here);
//! * any other object numpy turns into such an array (`numpy.asarray`: a torch tensor,
//!   `array.array`, ...).
//!
//! The shape is checked before the dtype. A complex dtype or component is a `TypeError` (its
//! imaginary part would be dropped); every other refusal is a `ValueError`; each message
//! names the argument (`action`, `actions`, `actions[3]`, `actions['fish_0']`). A batch is an
//! (n, 2) array of such a dtype, or a list or tuple of n actions; an object that is not a
//! batch at all (a number, None: nothing to iterate over) is a `TypeError`, as Gymnasium's
//! `SyncVectorEnv` raises. Finiteness is the stepping env's rule (`InvalidArgument`), not
//! this module's: NaN and ±inf pass through unchanged.

use std::fmt;

use numpy::{
    PyArray1, PyArray2, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods,
};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyComplex, PyFloat, PyInt, PyList, PyTuple};

use super::config::numpy_kind;
use super::errors::{guard, type_name};

/// The argument an action came in, as messages name it: `action`, a row of a batch given as a
/// sequence (`actions[3]`), or a name the caller chose (`actions['fish_0']`).
#[derive(Clone, Copy)]
enum Name<'a> {
    Plain(&'a str),
    Row(&'a str, usize),
}

impl fmt::Display for Name<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Name::Plain(name) => f.write_str(name),
            Name::Row(name, i) => write!(f, "{name}[{i}]"),
        }
    }
}

fn bad(name: Name<'_>, message: impl fmt::Display) -> PyErr {
    PyValueError::new_err(format!("invalid `{name}`: {message}"))
}

fn wrong_type(name: Name<'_>, message: impl fmt::Display) -> PyErr {
    PyTypeError::new_err(format!("invalid `{name}`: {message}"))
}

/// A shape as Python writes it: `()`, `(3,)`, `(2, 1)`.
fn shape_text(shape: &[usize]) -> String {
    match shape {
        [one] => format!("({one},)"),
        _ => {
            let parts: Vec<String> = shape.iter().map(usize::to_string).collect();
            format!("({})", parts.join(", "))
        }
    }
}

/// The dtype rule: a floating-point or integer dtype; complex is a `TypeError`.
fn check_dtype(array: &Bound<'_, PyUntypedArray>, name: Name<'_>) -> PyResult<()> {
    let dtype = array.dtype();
    match dtype.kind() {
        b'f' | b'i' | b'u' => Ok(()),
        b'c' => {
            Err(wrong_type(name, format!("must have a real floating-point dtype, got {dtype}")))
        }
        _ => Err(bad(
            name,
            format!(
                "must have a floating-point or integer dtype (float32 or float64), got {dtype}"
            ),
        )),
    }
}

/// `array` (float or integer, dtype already checked) as float64: float32 and float64 as they
/// are, anything else converted once by numpy.
fn as_f64<'py>(array: &Bound<'py, PyUntypedArray>) -> PyResult<Bound<'py, PyAny>> {
    if array.cast::<PyArray1<f64>>().is_ok() || array.cast::<PyArray2<f64>>().is_ok() {
        return Ok(array.clone().into_any());
    }
    array.call_method1("astype", ("float64",))
}

fn pair<T: Copy + Into<f64> + numpy::Element>(
    array: &Bound<'_, PyArray1<T>>,
    name: Name<'_>,
) -> PyResult<[f64; 2]> {
    let view =
        array.try_readonly().map_err(|e| bad(name, format!("cannot read the array: {e}")))?;
    let view = view.as_array();
    if view.len() != 2 {
        return Err(bad(name, format!("must have shape (2,), got ({},)", view.len())));
    }
    Ok([view[0].into(), view[1].into()])
}

/// One action from a numpy array of any dtype and shape.
fn array_action(array: &Bound<'_, PyUntypedArray>, name: Name<'_>) -> PyResult<[f64; 2]> {
    if array.shape() != [2] {
        return Err(bad(name, format!("must have shape (2,), got {}", shape_text(array.shape()))));
    }
    check_dtype(array, name)?;
    if let Ok(a) = array.cast::<PyArray1<f32>>() {
        return pair(a, name);
    }
    pair(as_f64(array)?.cast::<PyArray1<f64>>()?, name)
}

/// One component of a sequence action: a real number, not bool, not complex.
fn component(item: &Bound<'_, PyAny>, i: usize, name: Name<'_>) -> PyResult<f64> {
    // Python's own floats and ints (bool is a subclass of int, not an exact int): no numpy.
    if item.is_exact_instance_of::<PyFloat>() || item.is_exact_instance_of::<PyInt>() {
        return item
            .extract::<f64>()
            .map_err(|_| bad(name, format!("component {i} must be a real number, got int")));
    }
    let kind = numpy_kind(item);
    if item.is_instance_of::<PyBool>() || kind == Some('b') {
        return Err(bad(name, format!("component {i} must be a real number, got bool")));
    }
    if item.is_instance_of::<PyComplex>() || kind == Some('c') {
        // Complex (Python's or numpy's) would lose its imaginary part.
        return Err(wrong_type(
            name,
            format!("component {i} must be a real number, got {}", type_name(item)),
        ));
    }
    item.extract::<f64>().map_err(|_| {
        bad(name, format!("component {i} must be a real number, got {}", type_name(item)))
    })
}

/// `obj` as numpy makes it an array (`numpy.asarray`), unless that fails or gives a 0-d array
/// (a number, None, a str, a dict: nothing with a shape).
fn converted<'py>(obj: &Bound<'py, PyAny>) -> Option<Bound<'py, PyUntypedArray>> {
    let array = obj.py().import("numpy").ok()?.call_method1("asarray", (obj,)).ok()?;
    let array = array.cast_into::<PyUntypedArray>().ok()?;
    (array.ndim() > 0).then_some(array)
}

fn read_action_as(obj: &Bound<'_, PyAny>, name: Name<'_>) -> PyResult<[f64; 2]> {
    if let Ok(a) = obj.cast::<PyArray1<f32>>() {
        return pair(a, name);
    }
    if let Ok(a) = obj.cast::<PyArray1<f64>>() {
        return pair(a, name);
    }
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        return array_action(a, name);
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let len = obj.len()?;
        if len != 2 {
            return Err(bad(name, format!("must have shape (2,), got a sequence of length {len}")));
        }
        return Ok([
            component(&obj.get_item(0)?, 0, name)?,
            component(&obj.get_item(1)?, 1, name)?,
        ]);
    }
    match converted(obj) {
        Some(array) => array_action(&array, name),
        None => Err(bad(
            name,
            format!(
                "must be a numpy array of shape (2,) or a sequence of 2 numbers, got {}",
                type_name(obj)
            ),
        )),
    }
}

/// The two normalised action components of the single env's `action` as f64; finiteness is
/// checked by the env.
pub(crate) fn read_action(obj: &Bound<'_, PyAny>) -> PyResult<[f64; 2]> {
    read_action_as(obj, Name::Plain("action"))
}

/// A batch array's values by the action rules: shape (n, 2), then the dtype.
fn array_batch(array: &Bound<'_, PyUntypedArray>, n: usize) -> PyResult<Vec<[f64; 2]>> {
    let name = Name::Plain("actions");
    if array.ndim() == 0 {
        return Err(not_a_batch(array.as_any(), n));
    }
    if array.shape() != [n, 2] {
        return Err(bad(
            name,
            format!("must have shape ({n}, 2), got {}", shape_text(array.shape())),
        ));
    }
    check_dtype(array, name)?;
    let rows = |view: numpy::ndarray::ArrayView2<'_, f64>| {
        view.rows().into_iter().map(|r| [r[0], r[1]]).collect::<Vec<_>>()
    };
    if let Ok(a) = array.cast::<PyArray2<f32>>() {
        let view =
            a.try_readonly().map_err(|e| bad(name, format!("cannot read the array: {e}")))?;
        return Ok(rows(view.as_array().mapv(f64::from).view()));
    }
    let converted = as_f64(array)?;
    let a = converted.cast::<PyArray2<f64>>()?;
    let view = a.try_readonly().map_err(|e| bad(name, format!("cannot read the array: {e}")))?;
    Ok(rows(view.as_array()))
}

fn not_a_batch(obj: &Bound<'_, PyAny>, n: usize) -> PyErr {
    wrong_type(
        Name::Plain("actions"),
        format!(
            "must be an array of shape ({n}, 2) or a sequence of {n} actions, got {}",
            type_name(obj)
        ),
    )
}

/// The rows of a batch by the action rules (see the module docs).
fn read_batch(
    obj: &Bound<'_, PyAny>,
    n: usize,
    names: Option<&[String]>,
) -> PyResult<Vec<[f64; 2]>> {
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        return array_batch(a, n);
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let len = obj.len()?;
        if len != n {
            return Err(bad(
                Name::Plain("actions"),
                format!("must have shape ({n}, 2), got a sequence of length {len}"),
            ));
        }
        return (0..n)
            .map(|i| {
                let name = match names {
                    Some(names) => Name::Plain(&names[i]),
                    None => Name::Row("actions", i),
                };
                read_action_as(&obj.get_item(i)?, name)
            })
            .collect();
    }
    match converted(obj) {
        Some(array) => array_batch(&array, n),
        None => Err(not_a_batch(obj, n)),
    }
}

/// `parse_actions(actions, n, float32=True, names=None)`: a batch of `n` actions by the
/// single env's rules (the module docs), as the (n, 2) array a batch core steps with.
///
/// `float32=True` (the vector core's dtype): a float32 (n, 2) array is returned as it is (no
/// copy); other values are read as float64 and, where finite, clipped to [-1, 1] before
/// narrowing (as the single env clips; ±inf must not become ±1). `float32=False` (the
/// school's): float64, a float64 (n, 2) array returned as it is. `names` (n strings) names
/// the rows of a sequence in messages (default `actions[i]`).
#[pyfunction]
#[pyo3(signature = (actions, n, float32 = true, names = None))]
pub(crate) fn parse_actions<'py>(
    actions: &Bound<'py, PyAny>,
    n: usize,
    float32: bool,
    names: Option<Vec<String>>,
) -> PyResult<Bound<'py, PyAny>> {
    guard(|| {
        let py = actions.py();
        if let Some(names) = &names {
            if names.len() != n {
                return Err(PyValueError::new_err(format!(
                    "invalid `names`: must have {n} entries, got {}",
                    names.len()
                )));
            }
        }
        // The fast paths: already the output's dtype and shape.
        let same = if float32 {
            actions.cast::<PyArray2<f32>>().map(|a| a.shape() == [n, 2]).unwrap_or(false)
        } else {
            actions.cast::<PyArray2<f64>>().map(|a| a.shape() == [n, 2]).unwrap_or(false)
        };
        if same {
            return Ok(actions.clone());
        }
        let rows = read_batch(actions, n, names.as_deref())?;
        if float32 {
            let flat: Vec<f32> = rows
                .iter()
                .flatten()
                .map(|&v| if v.is_finite() { v.clamp(-1.0, 1.0) as f32 } else { v as f32 })
                .collect();
            Ok(PyArray1::from_vec(py, flat).reshape([n, 2])?.into_any())
        } else {
            let flat: Vec<f64> = rows.iter().flatten().copied().collect();
            Ok(PyArray1::from_vec(py, flat).reshape([n, 2])?.into_any())
        }
    })
}
