//! `VecEnvCore`: the Rust batch as a Python object (wrapped by `fishenv.vector.FishVectorEnv`).
//! It owns numpy output arrays (observations, rewards, flags and every info column),
//! allocated once; each step writes into them with the GIL released, and hands out the same
//! arrays (the wrapper copies them unless `copy=False`).

use numpy::ndarray::{Dimension, Ix2, Ix3};
use numpy::{
    Element, PyArray, PyArray1, PyArray2, PyArray3, PyArrayMethods, PyReadonlyArray2,
    PyUntypedArrayMethods,
};
use pyo3::exceptions::PyValueError;
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PySlice};

use super::config::scenario_config;
use super::env::{render_array, water_dict};
use super::errors::{guard, to_py};
use crate::env::info::{BOOL_NAMES, F64_NAMES, INT_NAMES, N_BOOL, N_F64, N_INT};
use crate::env::{EndReason, FishEnv};
use crate::vec_env::{Autoreset, Buffers, VecEnv};

/// The output arrays handed to Python: observations, rewards, terminations, truncations.
type OutputArrays = (Py<PyArray2<f32>>, Py<PyArray1<f64>>, Py<PyArray1<bool>>, Py<PyArray1<bool>>);

/// The batch core. Holds the Rust batch as `inner` and its numpy output arrays.
#[pyclass(name = "VecEnvCore", module = "fishenv._core")]
pub struct PyVecEnv {
    inner: VecEnv,
    obs: Py<PyArray2<f32>>,
    rewards: Py<PyArray1<f64>>,
    terminated: Py<PyArray1<bool>>,
    truncated: Py<PyArray1<bool>>,
    /// Same-step autoreset: last observations of the episodes that ended, (n, OBS_DIM);
    /// (0, OBS_DIM) in next-step mode.
    final_obs: Py<PyArray2<f32>>,
    info: InfoArrays,
}

/// The info columns as numpy arrays: one (n, width) block per dtype, written in place by
/// Rust, and a view of each column made once, so `info()` hands out the same objects.
struct InfoArrays {
    f64_columns: Py<PyArray2<f64>>,
    bool_columns: Py<PyArray2<bool>>,
    int_columns: Py<PyArray2<i64>>,
    /// (n, slots, k): per slot the distance, then with moving obstacles x, y, vx, vy
    /// ([`FishEnv::write_obstacle_info`]).
    obstacles: Py<PyArray3<f64>>,
    end_reason: Py<PyArray1<u8>>,
    reset: Py<PyArray1<bool>>,
    /// (name, column view) of every scalar column, in the schema's order.
    views: Vec<(&'static str, Py<PyAny>)>,
    /// (name, view) of the obstacle block's parts: `obstacle_distances` (n, slots), and with
    /// moving obstacles `obstacle_positions` and `obstacle_velocities` (n, slots, 2).
    obstacle_views: Vec<(&'static str, Py<PyAny>)>,
}

/// A C-contiguous numpy array of `shape` filled with `fill`, made by numpy itself so that a
/// batch too large for memory is numpy's `MemoryError` (rust-numpy's constructors panic).
fn filled<'py, T, D>(
    py: Python<'py>,
    shape: &[usize],
    fill: impl IntoPyObject<'py>,
) -> PyResult<Bound<'py, PyArray<T, D>>>
where
    T: Element,
    D: Dimension,
{
    let numpy = py.import(intern!(py, "numpy"))?;
    let kwargs = PyDict::new(py);
    kwargs.set_item(intern!(py, "dtype"), T::get_dtype(py))?;
    let array = numpy.call_method(intern!(py, "full"), (shape.to_vec(), fill), Some(&kwargs))?;
    Ok(array.cast_into::<PyArray<T, D>>()?)
}

impl InfoArrays {
    fn new(py: Python<'_>, n: usize, slots: usize, per_slot: usize) -> PyResult<Self> {
        let f64_columns = filled::<f64, Ix2>(py, &[n, N_F64], 0.0)?;
        let bool_columns = filled::<bool, Ix2>(py, &[n, N_BOOL], false)?;
        let int_columns = filled::<i64, Ix2>(py, &[n, N_INT], 0)?;
        let mut views = Vec::new();
        for (block, names) in [
            (f64_columns.as_any(), F64_NAMES),
            (bool_columns.as_any(), BOOL_NAMES),
            (int_columns.as_any(), INT_NAMES),
        ] {
            for (k, name) in names.iter().enumerate() {
                views.push((*name, block.get_item((py.Ellipsis(), k))?.unbind()));
            }
        }
        // +inf (no obstacle) until the first reset, as the Rust batch's own buffers.
        let obstacles = filled::<f64, Ix3>(py, &[n, slots, per_slot], f64::INFINITY)?;
        let mut obstacle_views = Vec::new();
        for column in crate::env::info::obstacle_block(per_slot) {
            let view = match column.len {
                1 => obstacles.get_item((py.Ellipsis(), column.offset))?,
                len => {
                    let (a, b) = (column.offset as isize, (column.offset + len) as isize);
                    obstacles.get_item((py.Ellipsis(), PySlice::new(py, a, b, 1)))?
                }
            };
            obstacle_views.push((column.name, view.unbind()));
        }
        Ok(InfoArrays {
            f64_columns: f64_columns.unbind(),
            bool_columns: bool_columns.unbind(),
            int_columns: int_columns.unbind(),
            obstacles: obstacles.unbind(),
            end_reason: filled(py, &[n], 0u8)?.unbind(),
            reset: filled(py, &[n], false)?.unbind(),
            views,
            obstacle_views,
        })
    }
}

impl PyVecEnv {
    /// Sub-env `index`, or a `ValueError` naming `index` and its range (a negative one too).
    fn sub_env(&self, index: &Bound<'_, PyAny>) -> PyResult<&FishEnv> {
        let index = super::school::index_arg("index", index, self.inner.len())?;
        Ok(&self.inner.envs()[index])
    }

    /// Runs `f` on the batch and its output buffers, with the GIL released.
    fn with_buffers<F>(&mut self, py: Python<'_>, f: F) -> PyResult<()>
    where
        F: FnOnce(&mut VecEnv, Buffers<'_>) -> crate::Result<()> + Send,
    {
        let i = &self.info;
        // Each borrow fails (and nothing is stepped) if Python holds a conflicting one; the
        // guards live until the step returns.
        macro_rules! borrowed {
            ($buffers:ident; $($field:ident = $array:expr),* $(,)?) => {
                $(let mut $field = $array.bind(py).try_readwrite().map_err(|e| busy(&e))?;)*
                let $buffers = Buffers {
                    $($field: $field.as_slice_mut().map_err(|e| busy(&e))?,)*
                };
            };
        }
        borrowed!(
            buffers;
            obs = self.obs,
            rewards = self.rewards,
            terminated = self.terminated,
            truncated = self.truncated,
            final_obs = self.final_obs,
            f64_columns = i.f64_columns,
            bool_columns = i.bool_columns,
            int_columns = i.int_columns,
            obstacles = i.obstacles,
            end_reason = i.end_reason,
            reset = i.reset,
        );
        let inner = &mut self.inner;
        py.detach(|| f(inner, buffers)).map_err(|e| to_py(py, e))
    }
}

fn busy(e: &dyn std::fmt::Display) -> PyErr {
    PyValueError::new_err(format!("the batch's output arrays are in use elsewhere: {e}"))
}

#[pymethods]
impl PyVecEnv {
    /// `VecEnvCore(preset, num_envs, num_threads=1, config=None, same_step=False,
    /// disabled=False)`; `same_step=True` resets ended sub-envs within the step (SB3's
    /// convention); `disabled=True` never resets them (masked `reset` does).
    #[new]
    #[pyo3(signature = (
        preset, num_envs, num_threads = 1, config = None, same_step = false, disabled = false
    ))]
    fn new(
        py: Python<'_>,
        preset: &str,
        num_envs: i64,
        num_threads: i64,
        config: Option<&Bound<'_, PyDict>>,
        same_step: bool,
        disabled: bool,
    ) -> PyResult<Self> {
        guard(|| {
            let n = usize::try_from(num_envs).map_err(|_| {
                PyValueError::new_err(format!("invalid `num_envs`: must be >= 1, got {num_envs}"))
            })?;
            let threads = usize::try_from(num_threads).map_err(|_| {
                PyValueError::new_err(format!(
                    "invalid `num_threads`: must be >= 1, got {num_threads}"
                ))
            })?;
            let config = scenario_config(preset, config)?;
            let mut inner = VecEnv::new(config, n, threads).map_err(|e| to_py(py, e))?;
            if same_step && disabled {
                return Err(PyValueError::new_err(
                    "invalid `same_step`: same_step and disabled are exclusive",
                ));
            }
            if same_step {
                inner.set_autoreset(Autoreset::SameStep).expect("a new batch has no pending reset");
            }
            if disabled {
                inner.set_autoreset(Autoreset::Disabled).expect("a new batch has no pending reset");
            }
            let per_slot = inner.envs()[0].obstacle_info_width();
            let info = InfoArrays::new(py, n, inner.slots(), per_slot)?;
            let width = inner.obs_width();
            Ok(PyVecEnv {
                obs: filled(py, &[n, width], 0.0f32)?.unbind(),
                rewards: filled(py, &[n], 0.0)?.unbind(),
                terminated: filled(py, &[n], false)?.unbind(),
                truncated: filled(py, &[n], false)?.unbind(),
                final_obs: filled(py, &[if same_step { n } else { 0 }, width], 0.0f32)?.unbind(),
                info,
                inner,
            })
        })
    }

    /// The batch is not picklable (N copies of every track); a clear error instead of pyo3's.
    fn __reduce__(&self) -> PyResult<()> {
        Err(pyo3::exceptions::PyTypeError::new_err(
            "a FishVectorEnv cannot be pickled or deep-copied: pickle its single envs \
             (gymnasium.make) or build the batch again with gymnasium.make_vec",
        ))
    }

    /// Number of sub-envs.
    #[getter]
    fn num_envs(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.len()))
    }

    /// Threads stepping the batch.
    #[getter]
    fn num_threads(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.threads()))
    }

    /// (low, high) of the observation space (float32), [`FishEnv::observation_bounds`].
    fn observation_bounds<'py>(&self, py: Python<'py>) -> PyResult<super::episode::Bounds<'py>> {
        guard(|| {
            let (low, high) = self.inner.envs()[0].observation_bounds();
            Ok((PyArray1::from_vec(py, low), PyArray1::from_vec(py, high)))
        })
    }

    /// Observation entries per sub-env (29, plus 6 with `observe_obstacle_velocities` and 2 with
    /// `observe_current`).
    #[getter]
    fn obs_dim(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.obs_width()))
    }

    /// Sampling time (s).
    #[getter]
    fn dt(&self) -> PyResult<f64> {
        guard(|| Ok(self.inner.envs()[0].config().dt))
    }

    /// Keep the sub-envs' trails for rendering.
    fn record_trail(&mut self, on: bool) -> PyResult<()> {
        guard(|| {
            self.inner.record_trail(on);
            Ok(())
        })
    }

    /// Resets every sub-env, or with `mask` only those where it is set (the others' rows
    /// are left as they are); `seeds` has one int or None per sub-env.
    #[pyo3(signature = (seeds, mask = None))]
    fn reset(
        &mut self,
        py: Python<'_>,
        seeds: Vec<Option<u64>>,
        mask: Option<Vec<bool>>,
    ) -> PyResult<()> {
        guard(|| match mask {
            None => self.with_buffers(py, move |v, b| v.reset(&seeds, b)),
            Some(mask) => self.with_buffers(py, move |v, b| v.reset_masked(&seeds, &mask, b)),
        })
    }

    /// The current info of the sub-envs `indices` (after a same-step autoreset: their reset
    /// info), as the info blocks hold it: (f64 (k, width), bool (k, width), int64 (k, width),
    /// obstacle info (k, slots, 1 or 5: distance, then with moving obstacles x, y, vx, vy),
    /// end-reason codes (k,)).
    #[allow(clippy::type_complexity)]
    fn sub_infos<'py>(
        &self,
        py: Python<'py>,
        indices: Vec<usize>,
    ) -> PyResult<(
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<bool>>,
        Bound<'py, PyArray2<i64>>,
        Bound<'py, PyArray3<f64>>,
        Bound<'py, PyArray1<u8>>,
    )> {
        guard(|| {
            let envs = self.inner.envs();
            let (slots, info_width) = (self.inner.slots(), self.inner.obstacle_info());
            let (mut f, mut b, mut k, mut d, mut c) = (vec![], vec![], vec![], vec![], vec![]);
            for &i in &indices {
                let env = envs.get(i).ok_or_else(|| {
                    PyValueError::new_err(format!(
                        "invalid `indices`: must be < {}, got {i}",
                        envs.len()
                    ))
                })?;
                let info = env.last_info().ok_or_else(|| {
                    to_py(py, crate::error::Error::state("call reset() before reading infos"))
                })?;
                f.extend_from_slice(&info.f64_row());
                b.extend_from_slice(&info.bool_row());
                k.extend_from_slice(&info.int_row());
                let start = d.len();
                d.resize(start + info_width, 0.0);
                env.write_obstacle_info(&mut d[start..]);
                c.push(EndReason::code(info.end_reason));
            }
            let m = indices.len();
            let shaped = |e: numpy::ndarray::ShapeError| PyValueError::new_err(e.to_string());
            use numpy::ndarray::{Array2, Array3};
            let per_slot = self.inner.envs()[0].obstacle_info_width();
            Ok((
                PyArray2::from_owned_array(
                    py,
                    Array2::from_shape_vec((m, N_F64), f).map_err(shaped)?,
                ),
                PyArray2::from_owned_array(
                    py,
                    Array2::from_shape_vec((m, N_BOOL), b).map_err(shaped)?,
                ),
                PyArray2::from_owned_array(
                    py,
                    Array2::from_shape_vec((m, N_INT), k).map_err(shaped)?,
                ),
                PyArray3::from_owned_array(
                    py,
                    Array3::from_shape_vec((m, slots, per_slot), d).map_err(shaped)?,
                ),
                PyArray1::from_vec(py, c),
            ))
        })
    }

    /// Steps every sub-env with `actions` (float32, shape (num_envs, 2)), resetting ended ones
    /// by the next step or (same_step) within this one.
    fn step(&mut self, py: Python<'_>, actions: PyReadonlyArray2<'_, f32>) -> PyResult<()> {
        guard(|| {
            let n = self.inner.len();
            if actions.shape() != [n, 2] {
                return Err(PyValueError::new_err(format!(
                    "invalid `actions`: must have shape ({n}, 2), got {:?}",
                    actions.shape()
                )));
            }
            let owned;
            let flat: &[f32] = match actions.as_slice() {
                Ok(s) => s,
                Err(_) => {
                    owned = actions.as_array().iter().copied().collect::<Vec<f32>>();
                    &owned
                }
            };
            self.with_buffers(py, move |v, b| v.step(flat, b))
        })
    }

    /// The output arrays: (obs, rewards, terminated, truncated) — the same objects every step.
    fn outputs<'py>(&self, py: Python<'py>) -> OutputArrays {
        (
            self.obs.clone_ref(py),
            self.rewards.clone_ref(py),
            self.terminated.clone_ref(py),
            self.truncated.clone_ref(py),
        )
    }

    /// Same-step autoreset: the (num_envs, OBS_DIM) array of last observations, rows valid
    /// where `info()["autoreset"]` is set after a step — the same object every step.
    fn final_observations(&self, py: Python<'_>) -> Py<PyArray2<f32>> {
        self.final_obs.clone_ref(py)
    }

    /// The info columns, keyed as the single env's info: the core's own arrays, the same
    /// objects every call, overwritten in place by every reset and step. The scalar columns
    /// are column views of one (num_envs, width) block per dtype; `obstacle_distances` is
    /// (num_envs, slots) and, with moving obstacles, `obstacle_positions` and
    /// `obstacle_velocities` (num_envs, slots, 2), views of one obstacle block; `end_reason_code` indexes `end_reasons()`; `autoreset` marks the
    /// sub-envs this step reset.
    fn info<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let i = &self.info;
        let d = PyDict::new(py);
        for (name, view) in &i.views {
            d.set_item(*name, view.bind(py))?;
        }
        for (name, view) in &i.obstacle_views {
            d.set_item(*name, view.bind(py))?;
        }
        d.set_item("end_reason_code", i.end_reason.bind(py))?;
        d.set_item("autoreset", i.reset.bind(py))?;
        Ok(d)
    }

    /// Names of the end-reason codes 0, 1, 2, ... (0 is "": running).
    #[staticmethod]
    fn end_reasons() -> Vec<&'static str> {
        EndReason::NAMES.to_vec()
    }

    /// Whether the sub-envs' water is disturbed, so their reset infos carry `water`.
    #[getter]
    fn reports_water(&self) -> PyResult<bool> {
        guard(|| Ok(!self.inner.envs()[0].config().water.is_calm()))
    }

    /// The numbers sub-env `index`'s water was drawn with at its last reset (the single
    /// env's reset info `water`).
    fn water<'py>(
        &self,
        py: Python<'py>,
        index: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let env = self.sub_env(index)?;
            water_dict(py, env.water())
        })
    }

    /// An RGB frame of sub-env `index` (after reset), shape (height, width, 3).
    #[pyo3(signature = (index, width = 480, height = 480))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        index: &Bound<'py, PyAny>,
        width: i64,
        height: i64,
    ) -> PyResult<Bound<'py, numpy::PyArray3<u8>>> {
        guard(|| {
            let env = self.sub_env(index)?;
            let (width, height) = super::env::frame_size_args(width, height)?;
            render_array(py, env, width, height)
        })
    }
}
