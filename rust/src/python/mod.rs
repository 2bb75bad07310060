//! The pyo3 bindings: the only module that knows Python. Compiled with feature `python` into
//! `fishenv._core`, which is private; `fishenv` is the public API.

mod action;
mod agents;
mod config;
mod env;
mod errors;
mod vec_env;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("OBS_DIM", crate::env::OBS_DIM)?;
    m.add("FishenvError", m.py().get_type::<errors::FishenvError>())?;
    m.add("InternalError", m.py().get_type::<errors::InternalError>())?;
    m.add_class::<env::PyFishEnv>()?;
    m.add_class::<agents::PyAgent>()?;
    m.add_class::<vec_env::PyVecEnv>()?;
    m.add_function(wrap_pyfunction!(agents::agent_keys, m)?)?;
    m.add_function(wrap_pyfunction!(config::config_keys, m)?)?;
    m.add_function(wrap_pyfunction!(env::_restore_env, m)?)?;
    m.add_function(wrap_pyfunction!(agents::_restore_agent, m)?)?;
    Ok(())
}
