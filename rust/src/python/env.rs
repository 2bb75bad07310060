//! `FishEnvCore`: the Rust environment as a Python object (wrapped by `fishenv.FishEnv`).

use numpy::{PyArray1, PyArray2, PyArray3, PyArrayMethods};
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyString, PyTuple};

use super::action::read_action;
use super::config::{config_to_py, scenario_config};
use super::errors::{guard, to_py};
use crate::env::info::{block_part, obstacle_block, BOOL_NAMES, F64_NAMES, INT_NAMES};
use crate::env::{EndReason, FishEnv, StepInfo, OBS_DIM};
use crate::scenario::{PathSpec, Scenario};
use crate::water::Water;

/// The environment core. Holds the Rust env as `inner`.
#[pyclass(name = "FishEnvCore", module = "fishenv._core")]
pub struct PyFishEnv {
    pub(crate) inner: FishEnv,
}

/// The info keys as Python strings, made once: (float64, bool, int64) names in schema order.
static INFO_KEYS: PyOnceLock<[Vec<Py<PyString>>; 3]> = PyOnceLock::new();

/// The step's info as a dict, key by key from the schema ([`crate::env::info`]).
pub(crate) fn info_dict<'py>(
    py: Python<'py>,
    env: &FishEnv,
    info: &StepInfo,
) -> PyResult<Bound<'py, PyDict>> {
    let [f64_keys, bool_keys, int_keys] = INFO_KEYS.get_or_init(py, || {
        let keys =
            |names: &[&str]| names.iter().map(|n| PyString::intern(py, n).unbind()).collect();
        [keys(F64_NAMES), keys(BOOL_NAMES), keys(INT_NAMES)]
    });
    let d = PyDict::new(py);
    for (key, value) in f64_keys.iter().zip(info.f64_row()) {
        d.set_item(key.bind(py), value)?;
    }
    for (key, value) in bool_keys.iter().zip(info.bool_row()) {
        d.set_item(key.bind(py), value)?;
    }
    for (key, value) in int_keys.iter().zip(info.int_row()) {
        d.set_item(key.bind(py), value)?;
    }
    d.set_item(
        intern!(py, "obstacle_distances"),
        PyArray1::from_slice(py, env.obstacle_distances()),
    )?;
    let width = env.obstacle_info_width();
    if width > 1 {
        // Obstacles that move: the rest of the block, (slots, 2) per column (+inf, 0: unused).
        let slots = env.obstacle_distances().len();
        let mut block = vec![0.0; slots * width];
        env.write_obstacle_info(&mut block);
        for column in obstacle_block(width).filter(|c| c.len > 1) {
            let part = PyArray1::from_vec(py, block_part(&block, width, column));
            d.set_item(column.name, part.reshape([slots, column.len])?)?;
        }
    }
    d.set_item(
        intern!(py, "end_reason"),
        EndReason::NAMES[EndReason::code(info.end_reason) as usize],
    )?;
    Ok(d)
}

/// The numbers an episode's water was drawn with (the reset info's `water`): the current's
/// components (their drawn parameters), damping, actuator lag and gain, noise, speed limit.
pub(crate) fn water_dict<'py>(py: Python<'py>, water: &Water) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    let components = pyo3::types::PyList::empty(py);
    for c in &water.components {
        let e = PyDict::new(py);
        e.set_item("kind", c.kind())?;
        for (name, values) in c.drawn() {
            match values.as_slice() {
                [one] => e.set_item(name, one)?,
                many => e.set_item(name, many.to_vec())?,
            }
        }
        components.append(e)?;
    }
    d.set_item("current", components)?;
    d.set_item("damping", water.damping.to_vec())?;
    d.set_item("actuator_lag", water.actuator_lag)?;
    d.set_item("actuator_gain", water.actuator_gain)?;
    d.set_item("observation_noise", water.observation_noise.to_vec())?;
    d.set_item("max_speed", water.max_speed)?;
    Ok(d)
}

/// The observation as a float32 array of `env.obs_dim()` entries: `obs`, then what the env
/// adds after it (the flow sensor's, with `observe_current`).
fn observation_array<'py>(
    py: Python<'py>,
    env: &FishEnv,
    obs: &[f32; OBS_DIM],
) -> Bound<'py, PyArray1<f32>> {
    if env.obs_dim() == OBS_DIM {
        return PyArray1::from_slice(py, obs);
    }
    let mut full = [0.0f32; crate::env::MAX_OBS_DIM];
    let full = &mut full[..env.obs_dim()];
    full[..OBS_DIM].copy_from_slice(obs);
    env.write_extra_observation(&mut full[OBS_DIM..]);
    PyArray1::from_slice(py, full)
}

/// The env's frame as a (height, width, 3) uint8 array; sizes checked.
pub(crate) fn render_array<'py>(
    py: Python<'py>,
    env: &FishEnv,
    width: usize,
    height: usize,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    render_array_with(py, env, width, height, None)
}

/// `render_array` with an overlay drawn on top (`FishEnv::render_with`).
pub(crate) fn render_array_with<'py>(
    py: Python<'py>,
    env: &FishEnv,
    width: usize,
    height: usize,
    overlay: Option<&crate::overlay::Overlay>,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let canvas = checked_canvas(py, env, width, height, overlay)?;
    PyArray1::from_vec(py, canvas.pixels).reshape([height, width, 3])
}

/// The env's canvas, its sizes checked.
fn checked_canvas(
    py: Python<'_>,
    env: &FishEnv,
    width: usize,
    height: usize,
    overlay: Option<&crate::overlay::Overlay>,
) -> PyResult<crate::env::Canvas> {
    check_frame_size(width, height)?;
    env.render_with(width, height, overlay).map_err(|e| to_py(py, e))
}

/// A frame's `width` and `height` in [16, 4096] pixels, else a `ValueError` naming them.
pub(crate) fn check_frame_size(width: usize, height: usize) -> PyResult<()> {
    if !(16..=4096).contains(&width) || !(16..=4096).contains(&height) {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "invalid `width`/`height`: must be in [16, 4096] pixels, got {width} x {height}"
        )));
    }
    Ok(())
}

/// A frame's `width` and `height` as pixel counts in [16, 4096], else a `ValueError`
/// naming them (a negative one too, not an `OverflowError`).
pub(crate) fn frame_size_args(width: i64, height: i64) -> PyResult<(usize, usize)> {
    let size = |x: i64| usize::try_from(x).unwrap_or(0);
    if width < 0 || height < 0 {
        return Err(pyo3::exceptions::PyValueError::new_err(format!(
            "invalid `width`/`height`: must be in [16, 4096] pixels, got {width} x {height}"
        )));
    }
    check_frame_size(size(width), size(height))?;
    Ok((size(width), size(height)))
}

/// An env restored from `FishEnvCore.__reduce__`'s bytes (pickle, deepcopy).
#[pyfunction]
pub(crate) fn _restore_env(py: Python<'_>, state: &[u8]) -> PyResult<PyFishEnv> {
    guard(|| {
        let inner = FishEnv::from_snapshot(state).map_err(|e| to_py(py, e))?;
        Ok(PyFishEnv { inner })
    })
}

impl PyFishEnv {
    fn scenario(&self) -> PyResult<&Scenario> {
        self.inner.scenario().ok_or_else(|| {
            Python::attach(|py| to_py(py, crate::Error::state("call reset() first")))
        })
    }
}

#[pymethods]
impl PyFishEnv {
    /// `FishEnvCore(preset, config=None)`: the preset's scenario with `config`'s keywords applied.
    #[new]
    #[pyo3(signature = (preset, config = None))]
    fn new(py: Python<'_>, preset: &str, config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        guard(|| {
            let config = scenario_config(preset, config)?;
            let inner = FishEnv::new(config).map_err(|e| to_py(py, e))?;
            Ok(PyFishEnv { inner })
        })
    }

    /// Pickle support: the env as versioned bytes, restored by `_core._restore_env`.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<super::Reduced<'py>> {
        guard(|| super::reduce(py, "_restore_env", &self.inner.snapshot()))
    }

    /// Keep the trail of positions for rendering.
    fn record_trail(&mut self, on: bool) -> PyResult<()> {
        guard(|| {
            self.inner.record_trail(on);
            Ok(())
        })
    }

    /// `reset(seed)` -> (observation, info). `seed=None` continues the env's own generator.
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyTuple>> {
        guard(|| {
            let obs = self.inner.reset(seed).map_err(|e| to_py(py, e))?;
            let info = *self.inner.last_info().expect("reset sets info");
            let info = info_dict(py, &self.inner, &info)?;
            if !self.inner.water().calm {
                info.set_item(intern!(py, "water"), water_dict(py, self.inner.water())?)?;
            }
            let obs = observation_array(py, &self.inner, &obs);
            PyTuple::new(py, [obs.into_any(), info.into_any()])
        })
    }

    /// `step(action)` -> (observation, reward, terminated, truncated, info). A rejected action
    /// raises `ValueError` and leaves the env unchanged.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        action: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        guard(|| {
            let action = read_action(action)?;
            let mut obs = [0.0f32; OBS_DIM];
            let info = self.inner.step(action, &mut obs).map_err(|e| to_py(py, e))?;
            let (terminated, truncated) = info.flags();
            let info_d = info_dict(py, &self.inner, &info)?;
            PyTuple::new(
                py,
                [
                    observation_array(py, &self.inner, &obs).into_any(),
                    info.reward.total.into_pyobject(py)?.into_any(),
                    pyo3::types::PyBool::new(py, terminated).to_owned().into_any(),
                    pyo3::types::PyBool::new(py, truncated).to_owned().into_any(),
                    info_d.into_any(),
                ],
            )
        })
    }

    /// The true state [u, v, psi, X, Y] (float64 copy).
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guard(|| Ok(PyArray1::from_slice(py, self.inner.state().as_slice())))
    }

    /// Simulation time since reset (s).
    #[getter]
    fn time(&self) -> PyResult<f64> {
        guard(|| Ok(self.inner.time()))
    }

    /// Steps since reset.
    #[getter]
    fn steps(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.steps()))
    }

    /// The current (world frame, m/s) of this episode's water at each of the (n, 2)
    /// positions `points` (m: an array-like of any real dtype, as `world_to_pixel` reads
    /// it; an empty sequence is no points), as an (n, 2) float64 array: the one field the
    /// plant steps in (turbulence at its present value). After reset.
    fn current_at<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        guard(|| {
            self.scenario()?;
            let points = super::overlay::points_from_py(points, "`points`")?;
            let water = self.inner.water();
            let field: Vec<[f64; 2]> = points.iter().map(|&p| water.current_at(p)).collect();
            super::overlay::points_to_py(py, &field)
        })
    }

    /// (low, high) of the observation space (float32), [`FishEnv::observation_bounds`].
    fn observation_bounds<'py>(&self, py: Python<'py>) -> PyResult<super::episode::Bounds<'py>> {
        guard(|| {
            let (low, high) = self.inner.observation_bounds();
            Ok((PyArray1::from_vec(py, low), PyArray1::from_vec(py, high)))
        })
    }

    /// Observation entries (29, plus 6 with `observe_obstacle_velocities` and 2 with
    /// `observe_current`).
    #[getter]
    fn obs_dim(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.obs_dim()))
    }

    /// Sampling time (s).
    #[getter]
    fn dt(&self) -> PyResult<f64> {
        guard(|| Ok(self.inner.config().dt))
    }

    /// Acceleration limit F_p/m (m/s²).
    #[getter]
    fn max_acceleration(&self) -> PyResult<f64> {
        guard(|| Ok(self.inner.config().max_acceleration))
    }

    /// Safety distance, fish centre to obstacle centre (m).
    #[getter]
    fn safety_distance(&self) -> PyResult<f64> {
        guard(|| Ok(self.inner.config().safety_distance))
    }

    /// Name of the preset this env started from.
    #[getter]
    fn preset(&self) -> PyResult<String> {
        guard(|| Ok(self.inner.config().name.clone()))
    }

    /// Whether each reset draws a new random track.
    #[getter]
    fn random_track(&self) -> PyResult<bool> {
        guard(|| Ok(matches!(self.inner.config().path, PathSpec::Random(_))))
    }

    /// With `num_tracks`: which of the pool's tracks this episode runs on (after reset);
    /// `None` without a pool.
    #[getter]
    fn track_index(&self) -> PyResult<Option<usize>> {
        guard(|| {
            self.scenario()?;
            Ok(self.inner.track())
        })
    }

    /// With `num_tracks`: (tracks in the pool, tracks built so far, their heap bytes), shared
    /// by every env of this config in the process; `None` without a pool.
    fn pool_info(&self) -> PyResult<Option<(usize, usize, usize)>> {
        guard(|| Ok(self.inner.pool_heap_bytes()))
    }

    /// Steps after which the current episode truncates (after reset).
    #[getter]
    fn max_episode_steps(&self) -> PyResult<usize> {
        guard(|| Ok(self.scenario()?.max_episode_steps))
    }

    /// The step limit of every episode, before any reset: the given or derived one on a fixed
    /// path; on a random track without `episode_steps`, the largest one a track can derive.
    #[getter]
    fn step_limit(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.step_limit()))
    }

    /// Samples of the reference path, shape (n, 2), m (after reset).
    fn path_positions<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard(|| {
            let sc = self.scenario()?;
            let flat: Vec<f64> = sc.path.positions().flat_map(|p| p.into_iter()).collect();
            let n = flat.len() / 2;
            PyArray1::from_vec(py, flat).reshape([n, 2])
        })
    }

    /// Length of the reference path (m) and whether it is closed (after reset).
    fn path_info(&self) -> PyResult<(f64, bool)> {
        guard(|| {
            let sc = self.scenario()?;
            Ok((sc.path.length(), sc.path.is_closed()))
        })
    }

    /// The point (x, y) (m) projected onto the reference path (after reset): the arc length
    /// of its nearest point (m) and its signed lateral distance (m, > 0 left of the direction
    /// of travel), the global nearest point of `Path::project` (ties: the smallest arc length).
    fn project(&self, x: f64, y: f64) -> PyResult<(f64, f64)> {
        guard(|| {
            let projection = self.scenario()?.path.project([x, y]);
            Ok((projection.s, projection.signed_distance))
        })
    }

    /// Obstacles of the current episode, shape (n, 3): x, y, radius (m).
    fn obstacles<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard(|| {
            let sc = self.scenario()?;
            let flat: Vec<f64> =
                sc.obstacles.iter().flat_map(|o| [o.centre[0], o.centre[1], o.radius]).collect();
            PyArray1::from_vec(py, flat).reshape([sc.obstacles.len(), 3])
        })
    }

    /// When (s) the time-indexed reference reaches arc length `s` (m): the inverse of
    /// s_ref(t) (its ramp from rest, then the cruise speed), as `Timing::time_to_cover`.
    fn time_to_cover(&self, s: f64) -> PyResult<f64> {
        guard(|| Ok(self.scenario()?.timing.time_to_cover(s)))
    }

    /// The time-indexed reference point p_ref(t) (m) and its arc length s_ref(t) (m).
    fn reference(&self, t: f64) -> PyResult<(f64, f64, f64)> {
        guard(|| {
            let sc = self.scenario()?;
            let s = self.inner.reference_arc_length(t);
            let p = sc.path.at(s);
            Ok((p.position[0], p.position[1], s))
        })
    }

    /// The time-indexed reference at time `t`: (x, y) in m and velocity (vx, vy) in m/s.
    fn reference_state(&self, t: f64) -> PyResult<((f64, f64), (f64, f64))> {
        guard(|| {
            self.scenario()?;
            let (p, v) = self.inner.reference_state(t).expect("reset checked");
            Ok(((p[0], p[1]), (v[0], v[1])))
        })
    }

    /// The complete configuration: every keyword that applies to this env, with its value
    /// (JSON-serialisable), such that `FishEnvCore(preset, config())` rebuilds the same env.
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        guard(|| config_to_py(py, self.inner.config()))
    }

    /// An RGB image of the scene, shape (height, width, 3), uint8; with `overlay` (a dict as
    /// `AgentCore.overlay()` returns, at most 100,000 points) an agent's plan drawn on top, in
    /// time proportional to the pixels it covers (each line filled row by row over its span,
    /// clipped to the frame). Without one, or with an empty one, the same frame byte for byte.
    #[pyo3(signature = (width = 480, height = 480, overlay = None))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        width: i64,
        height: i64,
        overlay: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        guard(|| {
            let (width, height) = frame_size_args(width, height)?;
            let overlay = match overlay.filter(|o| !o.is_none()) {
                Some(o) => Some(super::overlay::overlay_from_py(py, o)?),
                None => None,
            };
            render_array_with(py, &self.inner, width, height, overlay.as_ref())
        })
    }

    /// Where the world points `points` ((N, 2), m) fall in a `width` × `height` frame of
    /// `render`: (N, 2) pixel coordinates (column, row; fractional, a pixel's centre at
    /// +0.5). The view depends on the scene and the fish's position, as `render`'s does.
    #[pyo3(signature = (points, width = 480, height = 480))]
    fn world_to_pixel<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
        width: usize,
        height: usize,
    ) -> PyResult<Bound<'py, PyAny>> {
        guard(|| {
            let points = super::overlay::points_from_py(points, "`points`")?;
            let canvas = checked_canvas(py, &self.inner, width, height, None)?;
            let pixels: Vec<[f64; 2]> = points.iter().map(|&p| canvas.pixel_of(p)).collect();
            super::overlay::points_to_py(py, &pixels)
        })
    }
}
