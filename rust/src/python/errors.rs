//! Mapping of [`crate::Error`] and of panics onto Python exceptions.

use pyo3::exceptions::{PyException, PyMemoryError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyString;

use crate::error::Error;

pyo3::create_exception!(
    _core,
    FishenvError,
    PyException,
    "Base class of fishenv's own exceptions."
);
pyo3::create_exception!(
    _core,
    InternalError,
    FishenvError,
    "A bug inside fishenv's Rust core (a caught panic). Please report it."
);

/// Bad configuration or arguments become `ValueError`; a call in the wrong state becomes
/// Gymnasium's `ResetNeeded` where Gymnasium is importable; a failed allocation `MemoryError`.
pub(crate) fn to_py(py: Python<'_>, error: Error) -> PyErr {
    match error {
        Error::InvalidConfig { .. } | Error::InvalidArgument { .. } => {
            PyValueError::new_err(error.to_string())
        }
        Error::InvalidState { .. } => {
            let message = error.to_string();
            match py.import("gymnasium.error").and_then(|m| m.getattr("ResetNeeded")) {
                Ok(cls) => {
                    PyErr::from_type(cls.cast_into().expect("ResetNeeded is a type"), message)
                }
                Err(_) => FishenvError::new_err(message),
            }
        }
        Error::OutOfMemory { .. } => PyMemoryError::new_err(error.to_string()),
    }
}

/// Runs `f`, turning a Rust panic into `InternalError` (a subclass of `Exception`) instead of
/// pyo3's `PanicException`, which escapes `except Exception` and kills vector-env workers.
pub(crate) fn guard<T>(f: impl FnOnce() -> PyResult<T>) -> PyResult<T> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)) {
        Ok(result) => result,
        Err(payload) => {
            let what = payload
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| payload.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".to_string());
            Err(InternalError::new_err(format!("internal error in fishenv core: {what}")))
        }
    }
}

/// The Python type name of `obj`, for messages.
pub(crate) fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n: Bound<'_, PyString>| n.to_string())
        .unwrap_or_else(|_| "?".to_string())
}
