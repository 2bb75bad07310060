//! The pyo3 bindings: the only module that knows Python. Compiled with feature `python` into
//! `fishenv._core`, which is private; `fishenv` is the public API.

mod action;
mod agents;
mod config;
mod env;
mod episode;
mod errors;
mod overlay;
mod school;
mod vec_env;

use pyo3::prelude::*;
use pyo3::types::PyBytes;

/// What `__reduce__` returns for a snapshot: `(fishenv._core.<restore>, (bytes,))`.
type Reduced<'py> = (Bound<'py, PyAny>, (Bound<'py, PyBytes>,));

/// The `__reduce__` value of a core object whose snapshot is `bytes`, restored by the
/// module function `restore` (pickle, deepcopy, cloudpickle).
fn reduce<'py>(py: Python<'py>, restore: &str, bytes: &[u8]) -> PyResult<Reduced<'py>> {
    let restore = py.import("fishenv._core")?.getattr(restore)?;
    Ok((restore, (PyBytes::new(py, bytes),)))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("OBS_DIM", crate::env::OBS_DIM)?;
    m.add("FishenvError", m.py().get_type::<errors::FishenvError>())?;
    m.add("InternalError", m.py().get_type::<errors::InternalError>())?;
    m.add_class::<env::PyFishEnv>()?;
    m.add_class::<agents::PyAgent>()?;
    m.add_class::<vec_env::PyVecEnv>()?;
    m.add_class::<school::PySchoolEnv>()?;
    m.add_class::<school::PySchoolController>()?;
    m.add_function(wrap_pyfunction!(school::school_keys, m)?)?;
    m.add_function(wrap_pyfunction!(school::_restore_school, m)?)?;
    m.add_function(wrap_pyfunction!(school::_restore_school_controller, m)?)?;
    m.add_function(wrap_pyfunction!(agents::agent_keys, m)?)?;
    m.add_function(wrap_pyfunction!(agents::agent_kinds, m)?)?;
    m.add_function(wrap_pyfunction!(agents::imitation_rollouts, m)?)?;
    m.add_function(wrap_pyfunction!(agents::mlp_feature_names, m)?)?;
    m.add_function(wrap_pyfunction!(config::config_keys, m)?)?;
    m.add_function(wrap_pyfunction!(config::presets, m)?)?;
    m.add_function(wrap_pyfunction!(config::current_kinds, m)?)?;
    m.add_function(wrap_pyfunction!(action::parse_actions, m)?)?;
    m.add_function(wrap_pyfunction!(episode::info_columns, m)?)?;
    m.add_function(wrap_pyfunction!(episode::obstacle_block, m)?)?;
    m.add_function(wrap_pyfunction!(episode::observation_entries, m)?)?;
    m.add_function(wrap_pyfunction!(episode::observation_bounds, m)?)?;
    m.add_function(wrap_pyfunction!(env::_restore_env, m)?)?;
    m.add_function(wrap_pyfunction!(agents::_restore_agent, m)?)?;
    Ok(())
}
