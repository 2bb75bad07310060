//! `SchoolEnvCore` and `SchoolControllerCore`: the school and its distributed controllers as
//! Python objects (wrapped by `fishenv.multi`).

use numpy::{PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::intern;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use super::agents::{agent_config, build_agents};
use super::config::{describe_keywords, scenario_config};
use super::env::{frame_size_args, info_dict, water_dict};
use super::errors::{guard, to_py};
use crate::agents::registry;
use crate::agents::{Agent, AnyAgent};
use crate::env::EndReason;
use crate::school::config::KEYWORDS;
use crate::school::controller::SchoolController;
use crate::school::{SchoolConfig, SchoolEnv};

/// `value` as an index in [0, `n`), else a `ValueError` naming `name` and the range (a
/// negative or huge integer too; a `TypeError` for a non-integer).
pub(crate) fn index_arg(name: &str, value: &Bound<'_, PyAny>, n: usize) -> PyResult<usize> {
    let out_of_range =
        || PyValueError::new_err(format!("invalid `{name}`: must be in [0, {n}), got {value}"));
    match value.extract::<i64>() {
        Ok(i) => usize::try_from(i).ok().filter(|&i| i < n).ok_or_else(out_of_range),
        Err(e) if e.is_instance_of::<pyo3::exceptions::PyOverflowError>(value.py()) => {
            Err(out_of_range())
        }
        Err(_) => Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "invalid `{name}`: must be an int, got {}",
            value.get_type().name()?
        ))),
    }
}

/// The school's keywords applied to the default (unknown names and wrong types name them).
fn school_config(config: Option<&Bound<'_, PyDict>>) -> PyResult<SchoolConfig> {
    agent_config("school", KEYWORDS, config)
}

/// The school's keywords, described as `fishenv.config_keys()` describes the scenario's.
#[pyfunction]
pub(crate) fn school_keys<'py>(py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let default = SchoolConfig::default();
        describe_keywords(py, KEYWORDS, |k| k.get(&default).unwrap_or(crate::schema::Value::None))
    })
}

/// A school restored from `SchoolEnvCore.__reduce__`'s bytes (pickle, deepcopy).
#[pyfunction]
pub(crate) fn _restore_school(py: Python<'_>, state: &[u8]) -> PyResult<PySchoolEnv> {
    guard(|| {
        let inner = SchoolEnv::from_snapshot(state).map_err(|e| to_py(py, e))?;
        Ok(PySchoolEnv { inner })
    })
}

/// The school core. Holds the Rust school as `inner`.
#[pyclass(name = "SchoolEnvCore", module = "fishenv._core")]
pub struct PySchoolEnv {
    pub(crate) inner: SchoolEnv,
}

impl PySchoolEnv {
    fn observations<'py>(
        &self,
        py: Python<'py>,
        obs: Vec<f32>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        PyArray1::from_vec(py, obs).reshape([self.inner.n_fish(), self.inner.obs_dim()])
    }

    /// Each fish's info: the single-fish env's (with `water` at a reset in disturbed
    /// water, as the single env's reset info), then the school's keys; `reward_terminal` is
    /// the school's terminal term (a fish collision's penalty replaces the single-fish one).
    fn infos<'py>(&self, py: Python<'py>, reset: bool) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for (i, (fish, school)) in self.inner.fish().iter().zip(self.inner.infos()).enumerate() {
            let step = fish.last_info().expect("reset sets info");
            let d = info_dict(py, fish, step)?;
            if reset && !fish.water().calm {
                d.set_item(intern!(py, "water"), water_dict(py, fish.water())?)?;
            }
            d.set_item(intern!(py, "reward_terminal"), self.inner.terminal_reward(i))?;
            // Interned keys: made once per process, not once per fish and step.
            d.set_item(intern!(py, "formation_error"), school.formation_error)?;
            d.set_item(intern!(py, "nearest_fish_distance"), school.nearest_fish_distance)?;
            d.set_item(intern!(py, "fish_collision"), school.fish_collision)?;
            d.set_item(intern!(py, "fish_safety_violation"), school.fish_safety_violation)?;
            d.set_item(intern!(py, "fish_safety_violations"), school.fish_safety_violations)?;
            d.set_item(intern!(py, "formation_reward"), school.formation_reward)?;
            d.set_item(intern!(py, "school_reward"), school.reward)?;
            let reason = school.end_reason.map_or("", |r| EndReason::NAMES[r as usize]);
            d.set_item(intern!(py, "end_reason"), reason)?;
            list.append(d)?;
        }
        Ok(list)
    }
}

#[pymethods]
impl PySchoolEnv {
    /// `SchoolEnvCore(preset, school=None, config=None)`: `school`'s keywords
    /// (`school_keys()`) on the preset's scenario with `config`'s applied to every fish.
    #[new]
    #[pyo3(signature = (preset, school = None, config = None))]
    fn new(
        py: Python<'_>,
        preset: &str,
        school: Option<&Bound<'_, PyDict>>,
        config: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        guard(|| {
            let school = school_config(school)?;
            let config = scenario_config(preset, config)?;
            let inner = SchoolEnv::new(config, school).map_err(|e| to_py(py, e))?;
            Ok(PySchoolEnv { inner })
        })
    }

    /// Pickle support: the school as versioned bytes, restored by `_core._restore_school`.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<super::Reduced<'py>> {
        guard(|| super::reduce(py, "_restore_school", &self.inner.snapshot()))
    }

    /// Number of fish.
    #[getter]
    fn n_fish(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.n_fish()))
    }

    /// Entries of one fish's observation.
    #[getter]
    fn obs_dim(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.obs_dim()))
    }

    /// Entries of the global state.
    #[getter]
    fn state_dim(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.state_dim()))
    }

    /// Sampling time T (s).
    #[getter]
    fn dt(&self) -> PyResult<f64> {
        guard(|| Ok(self.inner.fish()[0].config().dt))
    }

    /// The step limit of every fish's episode.
    #[getter]
    fn step_limit(&self) -> PyResult<usize> {
        guard(|| Ok(self.inner.step_limit()))
    }

    /// Each fish's (along, across) slot offset (m).
    #[getter]
    fn offsets(&self) -> PyResult<Vec<[f64; 2]>> {
        guard(|| Ok(self.inner.offsets().to_vec()))
    }

    /// The school's settings, every keyword (`school_keys()`) and its value.
    fn school_config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let d = PyDict::new(py);
            for k in KEYWORDS {
                if let Some(v) = k.get(self.inner.school()) {
                    d.set_item(k.name, super::config::value_to_py(py, k, v)?)?;
                }
            }
            Ok(d)
        })
    }

    /// (low, high) of one fish's observation (float32).
    fn observation_bounds<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyTuple>> {
        guard(|| {
            let (low, high) = self.inner.observation_bounds();
            PyTuple::new(py, [PyArray1::from_vec(py, low), PyArray1::from_vec(py, high)])
        })
    }

    /// Whether each fish is still swimming.
    #[getter]
    fn swimming(&self) -> PyResult<Vec<bool>> {
        guard(|| Ok(self.inner.swimming().to_vec()))
    }

    /// Keep each fish's trail for rendering.
    fn record_trail(&mut self, on: bool) -> PyResult<()> {
        guard(|| {
            self.inner.record_trail(on);
            Ok(())
        })
    }

    /// `reset(seed)` -> (observations (n_fish, obs_dim) float32, infos: one dict per fish).
    #[pyo3(signature = (seed = None))]
    fn reset<'py>(&mut self, py: Python<'py>, seed: Option<u64>) -> PyResult<Bound<'py, PyTuple>> {
        guard(|| {
            let mut obs = vec![0.0f32; self.inner.n_fish() * self.inner.obs_dim()];
            let inner = &mut self.inner;
            py.detach(|| inner.reset(seed, &mut obs)).map_err(|e| to_py(py, e))?;
            let obs = self.observations(py, obs)?;
            PyTuple::new(py, [obs.into_any(), self.infos(py, true)?.into_any()])
        })
    }

    /// `step(actions)` with `actions` an (n_fish, 2) float64 array (a finished fish's row is
    /// ignored) -> (observations, rewards (n_fish,), terminated, truncated (n_fish,) bool,
    /// infos). A rejected call raises `ValueError` and leaves the school unchanged.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
    ) -> PyResult<Bound<'py, PyTuple>> {
        guard(|| {
            let n = self.inner.n_fish();
            let view = actions.as_array();
            if view.shape() != [n, 2] {
                return Err(PyValueError::new_err(format!(
                    "invalid `actions`: must have shape ({n}, 2), got {:?}",
                    view.shape()
                )));
            }
            let actions: Vec<[f64; 2]> = view.rows().into_iter().map(|r| [r[0], r[1]]).collect();
            let mut obs = vec![0.0f32; n * self.inner.obs_dim()];
            let inner = &mut self.inner;
            py.detach(|| inner.step(&actions, &mut obs)).map_err(|e| to_py(py, e))?;
            let infos = self.inner.infos();
            let rewards: Vec<f64> = infos.iter().map(|i| i.reward).collect();
            let truncated: Vec<bool> =
                infos.iter().map(|i| i.end_reason == Some(EndReason::TimeLimit)).collect();
            let terminated: Vec<bool> = infos
                .iter()
                .map(|i| i.end_reason.is_some_and(|r| r != EndReason::TimeLimit))
                .collect();
            PyTuple::new(
                py,
                [
                    self.observations(py, obs)?.into_any(),
                    PyArray1::from_vec(py, rewards).into_any(),
                    PyArray1::from_vec(py, terminated).into_any(),
                    PyArray1::from_vec(py, truncated).into_any(),
                    self.infos(py, false)?.into_any(),
                ],
            )
        })
    }

    /// The global state (float64, `state_dim` entries): per fish u, v, ψ, X, Y, the slot's
    /// point, swimming; then each obstacle slot's centre and radius. `ResetNeeded` before
    /// the first reset.
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guard(|| {
            let state = self.inner.state().map_err(|e| to_py(py, e))?;
            Ok(PyArray1::from_vec(py, state))
        })
    }

    /// Fish `i`'s true state [u, v, ψ, X, Y] (`i` in [0, n_fish), else a `ValueError`).
    fn fish_state<'py>(
        &self,
        py: Python<'py>,
        i: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        guard(|| {
            let i = index_arg("i", i, self.inner.n_fish())?;
            Ok(PyArray1::from_slice(py, self.inner.fish()[i].state().as_slice()))
        })
    }

    /// The school's frame as a (height, width, 3) uint8 array.
    #[pyo3(signature = (width = 480, height = 480))]
    fn render<'py>(
        &self,
        py: Python<'py>,
        width: i64,
        height: i64,
    ) -> PyResult<Bound<'py, numpy::PyArray3<u8>>> {
        guard(|| {
            let (width, height) = frame_size_args(width, height)?;
            let canvas = self.inner.render(width, height).map_err(|e| to_py(py, e))?;
            PyArray1::from_vec(py, canvas.pixels).reshape([height, width, 3])
        })
    }
}

/// A distributed controller restored from `SchoolControllerCore.__reduce__`'s bytes (pickle,
/// deepcopy); bytes that decode to agents breaking their `validate` are refused.
#[pyfunction]
pub(crate) fn _restore_school_controller(
    py: Python<'_>,
    state: &[u8],
) -> PyResult<PySchoolController> {
    guard(|| {
        let inner: SchoolController<AnyAgent> =
            SchoolController::from_snapshot(state).map_err(|e| to_py(py, e))?;
        let kind = inner.agents()[0].kind();
        if inner.agents().iter().any(|a| a.kind() != kind) {
            let e = crate::Error::config("agents", "must all be of one kind");
            let e = e.inside("state", "damaged SchoolController snapshot");
            return Err(to_py(py, e));
        }
        Ok(PySchoolController { inner, kind })
    })
}

/// The distributed controller of a school: one agent of `kind` per fish.
#[pyclass(name = "SchoolControllerCore", module = "fishenv._core")]
pub struct PySchoolController {
    inner: SchoolController<AnyAgent>,
    kind: &'static str,
}

#[pymethods]
impl PySchoolController {
    /// `SchoolControllerCore(kind, n_fish, config=None)`: kind "nmpc", "dwa" or
    /// "pure_pursuit", each fish's agent built from `config` (the kind's keywords).
    #[new]
    #[pyo3(signature = (kind, n_fish, config = None))]
    fn new(
        py: Python<'_>,
        kind: &str,
        n_fish: usize,
        config: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        guard(|| {
            if !(1..=crate::school::config::MAX_FISH).contains(&n_fish) {
                return Err(PyValueError::new_err(format!(
                    "invalid `n_fish`: must be in [1, {}], got {n_fish}",
                    crate::school::config::MAX_FISH
                )));
            }
            // Any registered agent built from keywords alone (a learned policy needs weights).
            let kinds: Vec<String> = crate::agents::KINDS
                .iter()
                .filter(|k| !k.takes_weights)
                .map(|k| format!("{:?}", k.kind))
                .collect();
            let Some(spec) = registry::find(kind).filter(|k| !k.takes_weights) else {
                return Err(PyValueError::new_err(format!(
                    "invalid `kind`: must be one of {}, got {kind:?}",
                    kinds.join(", ")
                )));
            };
            let agents = build_agents(py, spec.kind, config, None, n_fish)?;
            let (inner, kind) = (SchoolController::new(agents), spec.kind);
            Ok(PySchoolController { inner, kind })
        })
    }

    /// Pickle support: the agents, their last plans and actions as versioned bytes,
    /// restored by `_core._restore_school_controller` (continues bit for bit).
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<super::Reduced<'py>> {
        guard(|| super::reduce(py, "_restore_school_controller", &self.inner.snapshot()))
    }

    /// The agent kind.
    #[getter]
    fn kind(&self) -> &'static str {
        self.kind
    }

    /// Resets every fish's agent on the school (after the school's reset).
    fn reset(&mut self, py: Python<'_>, school: PyRef<'_, PySchoolEnv>) -> PyResult<()> {
        guard(|| {
            let school = &school.inner;
            let inner = &mut self.inner;
            py.detach(|| inner.reset(school)).map_err(|e| to_py(py, e))
        })
    }

    /// Every fish's action, (n_fish, 2) float64 (a finished fish's is 0): one step of the
    /// distributed controller, the GIL released.
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        school: PyRef<'_, PySchoolEnv>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard(|| {
            let school = &school.inner;
            let inner = &mut self.inner;
            let actions =
                py.detach(|| inner.act(school).map(|a| a.to_vec())).map_err(|e| to_py(py, e))?;
            let flat: Vec<f64> = actions.iter().flatten().copied().collect();
            PyArray1::from_vec(py, flat).reshape([actions.len(), 2])
        })
    }

    /// Fish `i`'s last communicated plan, (k, 2) positions (m); empty before its first
    /// (`i` in [0, n_fish), else a `ValueError`).
    fn plan<'py>(
        &self,
        py: Python<'py>,
        i: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard(|| {
            let i = index_arg("i", i, self.inner.agents().len())?;
            let plan: Vec<f64> = self.inner.plan(i).iter().flatten().copied().collect();
            let rows = plan.len() / 2;
            PyArray1::from_vec(py, plan).reshape([rows, 2])
        })
    }

    /// Each fish's last act: (wall-clock solve time in s, iterations, fallback).
    fn reports(&self) -> Vec<(f64, usize, bool)> {
        self.inner
            .agents()
            .iter()
            .map(|a| {
                let r = a.last_report();
                (r.solve_time, r.iterations, r.fallback)
            })
            .collect()
    }
}
