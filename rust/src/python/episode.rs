//! Episode records, the info schema and the observation layout as Python data.

use numpy::{PyArray1, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::errors::{guard, to_py};
use crate::env::info::{BOOL_NAMES, COLUMNS, F64_NAMES, INT_NAMES};
use crate::env::EndReason;
use crate::rollout::Episode;

/// The per-obstacle info block's layout ([`crate::env::info::OBSTACLE_BLOCK`]): a list of
/// (name, offset, len), each slot's row holding `len` numbers of `name` from `offset`.
#[pyfunction]
pub(crate) fn obstacle_block() -> PyResult<Vec<(&'static str, usize, usize)>> {
    super::errors::guard(|| {
        Ok(crate::env::info::OBSTACLE_BLOCK.iter().map(|c| (c.name, c.offset, c.len)).collect())
    })
}

/// Every info column: a list of {name, dtype, width ("one" or "per_obstacle"), unit, doc}.
#[pyfunction]
pub(crate) fn info_columns<'py>(py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
    guard(|| {
        COLUMNS
            .iter()
            .map(|c| {
                let d = PyDict::new(py);
                d.set_item("name", c.name)?;
                d.set_item("dtype", c.dtype.name())?;
                d.set_item("width", c.width.name())?;
                d.set_item("unit", c.unit)?;
                d.set_item("doc", c.doc)?;
                Ok(d)
            })
            .collect()
    })
}

/// Two float32 arrays: (low, high).
pub(crate) type Bounds<'py> = (Bound<'py, PyArray1<f32>>, Bound<'py, PyArray1<f32>>);

/// (low, high) of the observation space, float32: the 29 entries, then (±5 m/s each) the
/// 6 obstacle velocities with `observe_obstacle_velocities` and the flow sensor's 2 with
/// `observe_current`, as [`crate::env::FishEnv::observation_bounds`].
#[pyfunction]
#[pyo3(signature = (observe_current = false, observe_obstacle_velocities = false))]
pub(crate) fn observation_bounds(
    py: Python<'_>,
    observe_current: bool,
    observe_obstacle_velocities: bool,
) -> PyResult<Bounds<'_>> {
    guard(|| {
        let mut config = crate::scenario::ScenarioConfig::track();
        config.water.observe_current = observe_current;
        config.observe_obstacle_velocities = observe_obstacle_velocities;
        let env = crate::env::FishEnv::new(config).map_err(|e| to_py(py, e))?;
        let (low, high) = env.observation_bounds();
        Ok((PyArray1::from_vec(py, low), PyArray1::from_vec(py, high)))
    })
}

/// The observation's blocks: a list of {first, len, content, unit}, in index order.
#[pyfunction]
pub(crate) fn observation_entries<'py>(py: Python<'py>) -> PyResult<Vec<Bound<'py, PyDict>>> {
    guard(|| {
        crate::observation::ENTRIES
            .iter()
            .map(|e| {
                let d = PyDict::new(py);
                d.set_item("first", e.first)?;
                d.set_item("len", e.len)?;
                d.set_item("content", e.content)?;
                d.set_item("unit", e.unit)?;
                Ok(d)
            })
            .collect()
    })
}

/// An episode as a dict of numpy arrays: `states` (steps + 1, 5), `times` (steps + 1,),
/// `actions` (steps, 2), `rewards`, `act_times`, `fallbacks` and every scalar info column
/// (steps,), `obstacle_distances` (steps + 1, slots: the reset state's row first),
/// `end_reason` (str) and `steps`.
pub(crate) fn episode_dict<'py>(
    py: Python<'py>,
    e: &Episode,
    slots: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let n = e.infos.len();
    let flat = |rows: &[[f64; 5]]| rows.iter().flatten().copied().collect::<Vec<f64>>();
    d.set_item("states", PyArray1::from_vec(py, flat(&e.states)).reshape([e.states.len(), 5])?)?;
    d.set_item("times", PyArray1::from_slice(py, &e.times))?;
    let actions: Vec<f64> = e.actions.iter().flatten().copied().collect();
    d.set_item("actions", PyArray1::from_vec(py, actions).reshape([n, 2])?)?;
    let rewards: Vec<f64> = e.infos.iter().map(|i| i.reward.total).collect();
    d.set_item("rewards", PyArray1::from_vec(py, rewards))?;
    for (k, name) in F64_NAMES.iter().enumerate() {
        let column: Vec<f64> = e.infos.iter().map(|i| i.f64_row()[k]).collect();
        d.set_item(*name, PyArray1::from_vec(py, column))?;
    }
    for (k, name) in BOOL_NAMES.iter().enumerate() {
        let column: Vec<bool> = e.infos.iter().map(|i| i.bool_row()[k]).collect();
        d.set_item(*name, PyArray1::from_vec(py, column))?;
    }
    for (k, name) in INT_NAMES.iter().enumerate() {
        let column: Vec<i64> = e.infos.iter().map(|i| i.int_row()[k]).collect();
        d.set_item(*name, PyArray1::from_vec(py, column))?;
    }
    let distances =
        PyArray1::from_slice(py, &e.obstacle_distances).reshape([e.states.len(), slots])?;
    d.set_item("obstacle_distances", distances)?;
    if !e.obstacle_info.is_empty() {
        // Moving obstacles: (rows, slots, 2) positions and velocities from the info block.
        let rows = e.states.len();
        let width = crate::env::MOVING_OBSTACLE_INFO;
        for column in crate::env::info::obstacle_block(width).filter(|c| c.len > 1) {
            let part = crate::env::info::block_part(&e.obstacle_info, width, column);
            let part = PyArray1::from_vec(py, part).reshape([rows, slots, column.len])?;
            d.set_item(column.name, part)?;
        }
    }
    d.set_item("act_times", PyArray1::from_slice(py, &e.act_times))?;
    d.set_item("fallbacks", PyArray1::from_slice(py, &e.fallbacks))?;
    d.set_item("end_reason", EndReason::NAMES[EndReason::code(e.end_reason) as usize])?;
    d.set_item("steps", n)?;
    Ok(d)
}
