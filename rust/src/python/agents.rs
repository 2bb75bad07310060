//! The reference agents as Python objects (wrapped by `fishenv.agents`), and closed-loop
//! episodes run in Rust.

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::config::{describe_keywords, value_of};
use super::env::PyFishEnv;
use super::episode::episode_dict;
use super::errors::{guard, to_py};
use crate::agents::mlp::{self, DenseLayer, MlpWeights, FEATURE_DIM};
use crate::agents::nmpc;
use crate::agents::registry::{self, Visitor};
use crate::agents::{Agent, AnyAgent, Detail, RegisteredAgent};
use crate::rollout::run_episode;
use crate::schema::{self, Keyword};
use crate::snapshot;

/// Runs `agent` for one episode on `env` in Rust, with the GIL released.
pub(crate) fn run_in_rust<'py>(
    py: Python<'py>,
    env: &mut PyFishEnv,
    agent: &mut dyn Agent,
    seed: Option<u64>,
    max_steps: Option<usize>,
    reset_env: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let inner = &mut env.inner;
    let episode = py
        .detach(|| run_episode(inner, agent, seed, max_steps, reset_env))
        .map_err(|e| to_py(py, e))?;
    episode_dict(py, &episode, env.inner.config().obstacle_slots())
}

/// `config`'s keywords applied to `C::default()` through `table` (unknown names and wrong
/// Python types are errors naming them; ranges are checked by the agent's or school's `new`).
pub(crate) fn agent_config<C: Default>(
    kind: &str,
    table: &'static [Keyword<C>],
    config: Option<&Bound<'_, PyDict>>,
) -> PyResult<C> {
    let mut values = Vec::new();
    for (key, value) in config.into_iter().flat_map(|c| c.iter()) {
        let key: String =
            key.extract().map_err(|_| PyTypeError::new_err("keyword names must be strings"))?;
        let Some(keyword) = table.iter().find(|k| k.name == key) else {
            let known: Vec<&str> = table.iter().map(|k| k.name).collect();
            return Err(PyValueError::new_err(format!(
                "unknown {kind} keyword `{key}`; accepted: {}",
                known.join(", ")
            )));
        };
        values.push((key, value_of(keyword, &value)?));
    }
    let mut c = C::default();
    schema::apply_in(table, &mut c, values).map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(c)
}

/// The keywords of a registered agent kind ([`crate::agents::KINDS`]), described as
/// `fishenv.config_keys()` describes the scenario's.
#[pyfunction]
pub(crate) fn agent_keys<'py>(py: Python<'py>, kind: &str) -> PyResult<Bound<'py, PyDict>> {
    struct Describe<'py>(Python<'py>);
    impl<'py> Visitor for Describe<'py> {
        type Output = PyResult<Bound<'py, PyDict>>;
        fn visit<A: RegisteredAgent + Into<AnyAgent>>(self) -> Self::Output {
            describe_keywords(self.0, A::KEYWORDS, |k| k.default_value())
        }
    }
    guard(|| registry::visit(kind, Describe(py)).map_err(|e| to_py(py, e))?)
}

/// Every registered agent kind, in order: a dict of `kind`, `class` (its `fishenv.agents`
/// class), `summary` and `takes_weights` (a learned policy, built from weights).
#[pyfunction]
pub(crate) fn agent_kinds(py: Python<'_>) -> PyResult<Vec<Bound<'_, PyDict>>> {
    guard(|| {
        crate::agents::KINDS
            .iter()
            .map(|k| {
                let d = PyDict::new(py);
                d.set_item("kind", k.kind)?;
                d.set_item("class", k.class)?;
                d.set_item("summary", k.summary)?;
                d.set_item("takes_weights", k.takes_weights)?;
                Ok(d)
            })
            .collect()
    })
}

/// `n` agents of the registered `kind`, each built from `config` (its keywords; unknown
/// names and wrong types are errors naming them) and, for a learned policy, `weights`:
/// `AgentCore` and the school's controller build through this one path.
pub(crate) fn build_agents(
    py: Python<'_>,
    kind: &str,
    config: Option<&Bound<'_, PyDict>>,
    weights: Option<MlpWeights>,
    n: usize,
) -> PyResult<Vec<AnyAgent>> {
    struct Build<'a, 'py> {
        py: Python<'py>,
        config: Option<&'a Bound<'py, PyDict>>,
        weights: Option<MlpWeights>,
        n: usize,
    }
    impl Visitor for Build<'_, '_> {
        type Output = PyResult<Vec<AnyAgent>>;
        fn visit<A: RegisteredAgent + Into<AnyAgent>>(self) -> Self::Output {
            let config = agent_config(A::CLASS, A::KEYWORDS, self.config)?;
            (0..self.n)
                .map(|_| A::build(config.clone(), self.weights.clone()).map(Into::into))
                .collect::<crate::Result<Vec<AnyAgent>>>()
                .map_err(|e| to_py(self.py, e))
        }
    }
    registry::visit(kind, Build { py, config, weights, n }).map_err(|e| to_py(py, e))?
}

/// An agent restored from `AgentCore.__reduce__`'s bytes (pickle, deepcopy); bytes that
/// decode to an agent breaking its `validate` are refused.
#[pyfunction]
pub(crate) fn _restore_agent(py: Python<'_>, state: &[u8]) -> PyResult<PyAgent> {
    guard(|| {
        let inner: AnyAgent = snapshot::from_bytes("AgentCore", state).map_err(|e| to_py(py, e))?;
        Ok(PyAgent { kind: inner.kind(), inner })
    })
}

/// A Rust reference agent; `fishenv.agents.NMPC`, `PurePursuit` and `DWA` wrap it.
#[pyclass(name = "AgentCore", module = "fishenv._core")]
pub struct PyAgent {
    inner: AnyAgent,
    kind: &'static str,
}

#[pymethods]
impl PyAgent {
    /// `AgentCore(kind, config, weights=None)` with kind "nmpc", "pure_pursuit", "dwa" or
    /// "mlp"; "mlp" takes `weights` = (layers, feature_mean, feature_scale, output_frame),
    /// `layers` a list of (W (out, in), b (out,)) float32 arrays, `output_frame` "body" or
    /// "path".
    #[new]
    #[pyo3(signature = (kind, config = None, weights = None))]
    fn new(
        py: Python<'_>,
        kind: &str,
        config: Option<&Bound<'_, PyDict>>,
        weights: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        guard(|| {
            if registry::find(kind).is_some_and(|k| weights.is_some() != k.takes_weights) {
                let learned: Vec<String> = crate::agents::KINDS
                    .iter()
                    .filter(|k| k.takes_weights)
                    .map(|k| format!("{:?}", k.kind))
                    .collect();
                return Err(PyValueError::new_err(format!(
                    "`weights` must be given for kind {} and only for it",
                    learned.join(", ")
                )));
            }
            let weights = weights.map(mlp_weights).transpose()?;
            let inner = build_agents(py, kind, config, weights, 1)?.remove(0);
            Ok(PyAgent { kind: inner.kind(), inner })
        })
    }

    /// Pickle support: the agent as versioned bytes, restored by `_core._restore_agent`.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<super::Reduced<'py>> {
        guard(|| super::reduce(py, "_restore_agent", &snapshot::to_bytes("AgentCore", &self.inner)))
    }

    /// The agent kind.
    #[getter]
    fn kind(&self) -> PyResult<&'static str> {
        guard(|| Ok(self.kind))
    }

    /// Prepares for an episode on `env` (after `env.reset()`), from the env's situation.
    fn reset(&mut self, py: Python<'_>, env: PyRef<'_, PyFishEnv>) -> PyResult<()> {
        guard(|| {
            let situation = env.inner.situation().map_err(|e| to_py(py, e))?;
            self.inner.reset(&situation).map_err(|e| to_py(py, e))
        })
    }

    /// The normalised action for the env's current situation (float32, shape (2,)).
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        env: PyRef<'py, PyFishEnv>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        guard(|| {
            let agent = &mut self.inner;
            let env_inner = &env.inner;
            let action =
                py.detach(|| agent.act(&env_inner.situation()?)).map_err(|e| to_py(py, e))?;
            Ok(PyArray1::from_slice(py, &[action[0] as f32, action[1] as f32]))
        })
    }

    /// What the last `act` did: the common report (status, iterations, solve time in s,
    /// fallback) and per-agent details.
    #[getter]
    fn last_solve<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let d = PyDict::new(py);
            let report = self.inner.last_report();
            d.set_item("status", report.status.name())?;
            d.set_item("solve_time", report.solve_time)?;
            d.set_item("fallback", report.fallback)?;
            for (key, detail) in self.inner.details() {
                match detail {
                    Detail::Real(x) => d.set_item(key, x)?,
                    Detail::Count(n) => d.set_item(key, n)?,
                    Detail::Flag(b) => d.set_item(key, b)?,
                    Detail::Pair([x, y]) => d.set_item(key, (x, y))?,
                    Detail::Name(name) => d.set_item(key, name)?,
                }
            }
            d.set_item("iterations", report.iterations)?;
            Ok(d)
        })
    }

    /// NMPC: predicted states of the last plan, shape (Np + 1, 5); other agents: (0, 5).
    #[getter]
    fn predicted_trajectory<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        guard(|| {
            let rows = self.inner.planned_states();
            let flat: Vec<f64> = rows.iter().flat_map(|s| s.iter().copied()).collect();
            PyArray1::from_vec(py, flat).reshape([rows.len(), 5])
        })
    }

    /// The world-frame current (m/s) the last `act` predicted with: the estimate
    /// (`current_model="estimated"`), the true current ("oracle"), else (0, 0); Pure Pursuit
    /// always (0, 0).
    #[getter]
    fn current_estimate(&self) -> PyResult<(f64, f64)> {
        guard(|| {
            let c = self.inner.current_estimate();
            Ok((c[0], c[1]))
        })
    }

    /// What the last `act` intends, as a dict for `FishEnvCore.render(overlay=...)`:
    /// "plans" (a list of (N, 2) world positions, m: NMPC's predicted positions over the
    /// horizon, DWA's applied rollout), "candidates" (with `candidates=True`: DWA's
    /// admissible rollouts; else an empty list), "markers" ((K, 2): Pure Pursuit's lookahead
    /// point), "highlighted" ((M, 3) x, y, radius: NMPC's constrained obstacles). Empty
    /// before the first `act` after a reset, and for the MLP.
    #[pyo3(signature = (candidates = false))]
    fn overlay<'py>(&self, py: Python<'py>, candidates: bool) -> PyResult<Bound<'py, PyDict>> {
        guard(|| {
            let mut overlay = self.inner.overlay();
            if !candidates {
                overlay.candidates.clear();
            }
            super::overlay::overlay_to_py(py, &overlay)
        })
    }

    /// NMPC: (Np, Nc, T) in use after `reset`; other agents: None.
    #[getter]
    fn horizons(&self) -> PyResult<Option<(usize, usize, f64)>> {
        guard(|| Ok(self.inner.horizons_in_use()))
    }

    /// Resets `env` (with `seed`; skipped with `reset=False`, after the caller's own reset)
    /// and the agent, and runs one closed-loop episode in Rust.
    #[pyo3(signature = (env, seed = None, max_steps = None, reset = true))]
    fn run_episode<'py>(
        &mut self,
        py: Python<'py>,
        mut env: PyRefMut<'py, PyFishEnv>,
        seed: Option<u64>,
        max_steps: Option<usize>,
        reset: bool,
    ) -> PyResult<Bound<'py, PyDict>> {
        guard(|| run_in_rust(py, &mut env, &mut self.inner, seed, max_steps, reset))
    }
}

/// `(layers, feature_mean, feature_scale, output_frame)` from Python into checked
/// [`MlpWeights`]; errors name the array.
fn mlp_weights(weights: &Bound<'_, PyAny>) -> PyResult<MlpWeights> {
    let type_error = || {
        PyTypeError::new_err(
            "invalid `weights`: must be (layers, feature_mean, feature_scale, output_frame): a \
             list of (W, b) float32 arrays, two float32 arrays and \"body\" or \"path\" \
             (`fishenv.agents.load_weights` reads a file into it)",
        )
    };
    type Parts<'py> =
        (Vec<(Bound<'py, PyAny>, Bound<'py, PyAny>)>, Bound<'py, PyAny>, Bound<'py, PyAny>, String);
    let (layers, mean, scale, frame): Parts<'_> = weights.extract().map_err(|_| type_error())?;
    let output_frame = crate::agents::mlp::OutputFrame::parse(&frame)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    // Each array exactly float32 of its dimensions: no conversion, so a complex array is
    // refused rather than read without its imaginary part.
    let vector = |value: &Bound<'_, PyAny>, name: &str| -> PyResult<Vec<f32>> {
        let array: numpy::PyReadonlyArray1<'_, f32> = value.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "invalid `{name}`: must be a 1-d float32 array, got {}",
                described(value)
            ))
        })?;
        Ok(array.as_array().iter().copied().collect())
    };
    let mut dense = Vec::with_capacity(layers.len());
    for (i, (w, b)) in layers.iter().enumerate() {
        let w: numpy::PyReadonlyArray2<'_, f32> = w.extract().map_err(|_| {
            PyTypeError::new_err(format!(
                "invalid `weights.layers[{i}].weight`: must be a 2-d float32 array, got {}",
                described(w)
            ))
        })?;
        let bias = vector(b, &format!("weights.layers[{i}].bias"))?;
        let w = w.as_array();
        let (outputs, inputs) = w.dim();
        let weight = w.iter().copied().collect();
        dense.push(DenseLayer { inputs, outputs, weight, bias });
    }
    let weights = MlpWeights {
        output_frame,
        layers: dense,
        feature_mean: vector(&mean, "weights.feature_mean")?,
        feature_scale: vector(&scale, "weights.feature_scale")?,
    };
    weights.validate().map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(weights)
}

/// What `value` is, for an error: "a 2-d complex128 array", or its type's name.
fn described(value: &Bound<'_, PyAny>) -> String {
    let array = (value.getattr("dtype"), value.getattr("ndim"));
    match array {
        (Ok(dtype), Ok(ndim)) => format!("a {ndim}-d {dtype} array"),
        _ => format!("a {}", super::errors::type_name(value)),
    }
}

/// The names of the learned policy's features, in index order.
#[pyfunction]
pub(crate) fn mlp_feature_names() -> PyResult<Vec<String>> {
    guard(|| Ok(mlp::feature_names()))
}

/// DAgger's rollouts (`crate::imitation`): episode i on a clone of `envs[i]` reset with
/// `seeds[i]`, the `learner` (an "mlp" AgentCore, or None) driving, the NMPC `expert`
/// (its keywords; None: no labels) labelling and driving with probability `beta` (`beta_near`
/// within `near_gap` m of an obstacle's clearance); in parallel over `threads`, with the GIL
/// released. Returns the features (N, 34), the expert's
/// actions (N, 2), each row's episode, and per-episode summaries.
#[pyfunction]
#[pyo3(signature = (envs, seeds, learner = None, expert = None, beta = 1.0, mix_seed = 0,
                    max_steps = None, threads = 1, current_model = "estimated",
                    beta_near = None, near_gap = 0.0))]
#[allow(clippy::too_many_arguments)]
pub(crate) fn imitation_rollouts<'py>(
    py: Python<'py>,
    envs: Vec<PyRef<'py, PyFishEnv>>,
    seeds: Vec<u64>,
    learner: Option<PyRef<'py, PyAgent>>,
    expert: Option<&Bound<'py, PyDict>>,
    beta: f64,
    mix_seed: u64,
    max_steps: Option<usize>,
    threads: usize,
    current_model: &str,
    beta_near: Option<f64>,
    near_gap: f64,
) -> PyResult<Bound<'py, PyDict>> {
    use crate::imitation::{rollouts, RolloutSettings};
    guard(|| {
        let learner_weights = match &learner {
            None => None,
            Some(agent) => match agent.inner.weights() {
                Some(weights) => Some(weights.clone()),
                None => {
                    return Err(PyTypeError::new_err(format!(
                        "`learner` must be an MLP agent, got a {} agent",
                        agent.kind
                    )))
                }
            },
        };
        let expert_config = match expert {
            Some(c) => Some(agent_config("NMPC", nmpc::KEYWORDS, Some(c))?),
            None => None,
        };
        let features_config = crate::agents::mlp::MlpConfig {
            current_model: crate::agents::estimator::CurrentModel::parse(current_model)
                .map_err(|e| PyValueError::new_err(e.to_string()))?,
        };
        let label = expert_config.is_some();
        let beta_near = beta_near.unwrap_or(beta);
        let settings = RolloutSettings { beta, beta_near, near_gap, mix_seed, label, max_steps };
        let cores: Vec<crate::env::FishEnv> = envs.iter().map(|e| e.inner.clone()).collect();
        drop(envs);
        let records = py
            .detach(|| {
                rollouts(
                    &cores,
                    &seeds,
                    learner_weights.as_ref(),
                    features_config,
                    expert_config.as_ref(),
                    &settings,
                    threads,
                )
            })
            .map_err(|e| to_py(py, e))?;
        let rows: usize = records.iter().map(|r| r.features.len()).sum();
        let mut features: Vec<f32> = Vec::with_capacity(rows * FEATURE_DIM);
        let mut actions: Vec<f32> = Vec::with_capacity(rows * 2);
        let mut episode = Vec::with_capacity(rows);
        for (i, r) in records.iter().enumerate() {
            features.extend(r.features.iter().flatten());
            actions.extend(r.expert_actions.iter().flatten());
            episode.extend(std::iter::repeat_n(i as i64, r.features.len()));
        }
        let d = PyDict::new(py);
        d.set_item("features", PyArray1::from_vec(py, features).reshape([rows, FEATURE_DIM])?)?;
        let labelled = if settings.label { rows } else { 0 };
        d.set_item("expert_actions", PyArray1::from_vec(py, actions).reshape([labelled, 2])?)?;
        d.set_item("episode", PyArray1::from_vec(py, episode))?;
        let column = |f: &dyn Fn(&crate::imitation::RolloutSummary) -> f64| -> Vec<f64> {
            records.iter().map(|r| f(&r.summary)).collect()
        };
        let names: Vec<&str> = records
            .iter()
            .map(|r| {
                crate::env::EndReason::NAMES
                    [crate::env::EndReason::code(r.summary.end_reason) as usize]
            })
            .collect();
        d.set_item("end_reason", names)?;
        d.set_item("steps", PyArray1::from_vec(py, column(&|s| s.steps as f64)))?;
        d.set_item("expert_steps", PyArray1::from_vec(py, column(&|s| s.expert_steps as f64)))?;
        d.set_item(
            "max_cross_track_error",
            PyArray1::from_vec(py, column(&|s| s.max_cross_track_error)),
        )?;
        d.set_item(
            "rms_tracking_error",
            PyArray1::from_vec(py, column(&|s| s.rms_tracking_error)),
        )?;
        d.set_item(
            "min_obstacle_distance",
            PyArray1::from_vec(py, column(&|s| s.min_obstacle_distance)),
        )?;
        d.set_item(
            "safety_violations",
            PyArray1::from_vec(py, column(&|s| s.safety_violations as f64)),
        )?;
        Ok(d)
    })
}
