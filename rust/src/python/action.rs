//! Reading an action from Python: numpy float arrays (fast path), integer arrays, or a sequence
//! of 2 numbers.

use numpy::{PyArray1, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyComplex, PyList, PyTuple};

use super::config::numpy_kind;
use super::errors::type_name;

fn bad(message: String) -> PyErr {
    PyValueError::new_err(format!("invalid `action`: {message}"))
}

fn pair<T: Copy + Into<f64> + numpy::Element>(
    array: &Bound<'_, PyArray1<T>>,
) -> PyResult<[f64; 2]> {
    let view = array.try_readonly().map_err(|e| bad(format!("cannot read the array: {e}")))?;
    let view = view.as_array();
    if view.len() != 2 {
        return Err(bad(format!("must have shape (2,), got ({},)", view.len())));
    }
    Ok([view[0].into(), view[1].into()])
}

/// The two normalised action components as f64; finiteness is checked by the env.
pub(crate) fn read_action(obj: &Bound<'_, PyAny>) -> PyResult<[f64; 2]> {
    if let Ok(a) = obj.cast::<PyArray1<f32>>() {
        return pair(a);
    }
    if let Ok(a) = obj.cast::<PyArray1<f64>>() {
        return pair(a);
    }
    if let Ok(a) = obj.cast::<PyUntypedArray>() {
        let shape = a.shape().to_vec();
        if shape != [2] {
            return Err(bad(format!("must have shape (2,), got {shape:?}")));
        }
        let dtype = a.dtype();
        let kind = dtype.kind();
        if kind == b'c' {
            return Err(PyTypeError::new_err(format!(
                "invalid `action`: must have a real floating-point dtype, got {dtype}"
            )));
        }
        if !matches!(kind, b'f' | b'i' | b'u') {
            return Err(bad(format!(
                "must have a floating-point or integer dtype (float32 or float64), got {dtype}"
            )));
        }
        // Other float widths (float16, longdouble) and integers, as a list of ints is read:
        // convert once through numpy.
        let converted = obj.call_method1("astype", ("float64",))?;
        return pair(converted.cast::<PyArray1<f64>>()?);
    }
    if obj.is_instance_of::<PyList>() || obj.is_instance_of::<PyTuple>() {
        let len = obj.len()?;
        if len != 2 {
            return Err(bad(format!("must have 2 components, got a sequence of length {len}")));
        }
        let mut out = [0.0; 2];
        for (i, slot) in out.iter_mut().enumerate() {
            let item = obj.get_item(i)?;
            if item.is_instance_of::<PyBool>() {
                return Err(bad(format!("component {i} must be a real number, got bool")));
            }
            if item.is_instance_of::<PyComplex>() || numpy_kind(&item) == Some('c') {
                // Complex (Python's or numpy's) would lose its imaginary part.
                return Err(PyTypeError::new_err(format!(
                    "invalid `action`: component {i} must be a real number, got {}",
                    type_name(&item)
                )));
            }
            *slot = item.extract::<f64>().map_err(|_| {
                bad(format!("component {i} must be a real number, got {}", type_name(&item)))
            })?;
        }
        return Ok(out);
    }
    Err(bad(format!(
        "must be a numpy float array of shape (2,) or a sequence of 2 numbers, got {}",
        type_name(obj)
    )))
}
