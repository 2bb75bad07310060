//! The reference agents as Python objects (wrapped by `fishenv.agents`), and closed-loop
//! episodes run in Rust.

use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::config::{integer, nonneg_usize, real};
use super::env::PyFishEnv;
use super::episode::episode_dict;
use super::errors::{guard, to_py};
use crate::agents::dwa::{Dwa, DwaConfig};
use crate::agents::nmpc::{Nmpc, NmpcConfig};
use crate::agents::pure_pursuit::{PurePursuit, PurePursuitConfig};
use crate::agents::{Agent, Report};
use crate::rollout::run_episode;
use crate::snapshot;

/// Keywords of `NMPC(**config)` with units.
const NMPC_KEYS: &[(&str, &str)] = &[
    ("prediction_horizon", "int Np, [1, 200]; default 5 (10 with obstacles)"),
    ("control_horizon", "int Nc, [1, Np]; default 3"),
    ("dt", "s, prediction sampling time; default the env's dt"),
    ("position_weight", "Q, 1/m²"),
    ("velocity_weight", "s²/m² (0: the paper's cost)"),
    ("control_weight", "R, s⁴/m²"),
    ("obstacle_weight", "S_obs of Eq. 19, s²"),
    ("obstacle_zeta", "zeta of Eq. 19, m²"),
    ("clearance_margin", "m, added to the safety distance"),
    ("constrained_obstacles", "int, nearest obstacles with a clearance constraint"),
    ("slack_weight", "1/m, linear slack penalty"),
    ("slack_weight_quadratic", "1/m², quadratic slack penalty"),
    ("step_damping", "Levenberg–Marquardt damping"),
    ("sqp_iterations", "int, [1, 50], most SQP iterations per step; 1 = real-time iteration"),
    ("sqp_tolerance", "largest normalised step that ends the SQP iterations, [0, 1]"),
    ("qp_max_iterations", "int, [1, 1000], clarabel's iteration limit"),
    ("qp_tolerance", "clarabel's gap/feasibility tolerance"),
];

fn nmpc_config(config: Option<&Bound<'_, PyDict>>) -> PyResult<NmpcConfig> {
    let mut c = NmpcConfig::default();
    for (key, value) in keyword_items(config)? {
        let (k, v) = (key.as_str(), &value);
        let optional = v.is_none();
        match k {
            "prediction_horizon" => {
                c.prediction_horizon = if optional { None } else { Some(nonneg_usize(k, v)?) }
            }
            "control_horizon" => {
                c.control_horizon = if optional { None } else { Some(nonneg_usize(k, v)?) }
            }
            "dt" => c.dt = if optional { None } else { Some(real(k, v)?) },
            "position_weight" => c.position_weight = real(k, v)?,
            "velocity_weight" => c.velocity_weight = real(k, v)?,
            "control_weight" => c.control_weight = real(k, v)?,
            "obstacle_weight" => c.obstacle_weight = real(k, v)?,
            "obstacle_zeta" => c.obstacle_zeta = real(k, v)?,
            "clearance_margin" => c.clearance_margin = real(k, v)?,
            "constrained_obstacles" => c.constrained_obstacles = nonneg_usize(k, v)?,
            "slack_weight" => c.slack_weight = real(k, v)?,
            "slack_weight_quadratic" => c.slack_weight_quadratic = real(k, v)?,
            "step_damping" => c.step_damping = real(k, v)?,
            "sqp_iterations" => c.sqp_iterations = nonneg_usize(k, v)?,
            "sqp_tolerance" => c.sqp_tolerance = real(k, v)?,
            "qp_max_iterations" => {
                let n = integer(k, v)?;
                c.qp_max_iterations = u32::try_from(n).map_err(|_| {
                    PyValueError::new_err(format!(
                        "invalid `{k}`: must be an integer in [1, 1000], got {n}"
                    ))
                })?
            }
            "qp_tolerance" => c.qp_tolerance = real(k, v)?,
            _ => return Err(unknown("NMPC", k, NMPC_KEYS)),
        }
    }
    Ok(c)
}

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

/// Keywords of `PurePursuit(**config)` with units.
const PP_KEYS: &[(&str, &str)] = &[
    ("lookahead_gain", "k in L = k·V + L0, s (paper: 0.1)"),
    ("lookahead_distance", "L0, m (paper: 1)"),
    ("speed_gain", "tangential acceleration per speed error, 1/s"),
    ("lag_gain", "speed added per metre of lag behind the reference, 1/s"),
];

/// Keywords of `DWA(**config)` with units.
const DWA_KEYS: &[(&str, &str)] = &[
    ("samples_per_axis", "int n (n × n samples), [2, 101]"),
    ("horizon", "s, prediction horizon"),
    ("rollout_dt", "s, rollout step"),
    ("goal_weight", "per m from the reference at t + T"),
    ("heading_weight", "on (1 − cos θ)/2 of the direction error θ"),
    ("clearance_weight", "on the unused fraction of the clearance cap"),
    ("clearance_cap", "m, clearance beyond which obstacles no longer matter"),
    ("speed_weight", "per m/s of speed error"),
    ("clearance_margin", "m, added to the required clearance"),
    ("stuck_progress", "m, progress below which the fish is stuck"),
    ("stuck_time", "s, window of the stuck test"),
    ("escape_time", "s, duration of an escape"),
    ("escape_offset", "m, lateral offset of the escape goal"),
];

fn unknown(kind: &str, key: &str, keys: &[(&str, &str)]) -> PyErr {
    let known: Vec<&str> = keys.iter().map(|(n, _)| *n).collect();
    PyValueError::new_err(format!("unknown {kind} keyword `{key}`; accepted: {}", known.join(", ")))
}

fn keyword_items<'py>(
    config: Option<&Bound<'py, PyDict>>,
) -> PyResult<Vec<(String, Bound<'py, PyAny>)>> {
    let mut out = Vec::new();
    if let Some(config) = config {
        for (key, value) in config.iter() {
            let key: String =
                key.extract().map_err(|_| PyTypeError::new_err("keyword names must be strings"))?;
            out.push((key, value));
        }
    }
    Ok(out)
}

fn pp_config(config: Option<&Bound<'_, PyDict>>) -> PyResult<PurePursuitConfig> {
    let mut c = PurePursuitConfig::default();
    for (k, v) in keyword_items(config)? {
        let k = k.as_str();
        match k {
            "lookahead_gain" => c.lookahead_gain = real(k, &v)?,
            "lookahead_distance" => c.lookahead_distance = real(k, &v)?,
            "speed_gain" => c.speed_gain = real(k, &v)?,
            "lag_gain" => c.lag_gain = real(k, &v)?,
            _ => return Err(unknown("PurePursuit", k, PP_KEYS)),
        }
    }
    Ok(c)
}

fn dwa_config(config: Option<&Bound<'_, PyDict>>) -> PyResult<DwaConfig> {
    let mut c = DwaConfig::default();
    for (k, v) in keyword_items(config)? {
        let k = k.as_str();
        match k {
            "samples_per_axis" => c.samples_per_axis = nonneg_usize(k, &v)?,
            "horizon" => c.horizon = real(k, &v)?,
            "rollout_dt" => c.rollout_dt = real(k, &v)?,
            "goal_weight" => c.goal_weight = real(k, &v)?,
            "heading_weight" => c.heading_weight = real(k, &v)?,
            "clearance_weight" => c.clearance_weight = real(k, &v)?,
            "clearance_cap" => c.clearance_cap = real(k, &v)?,
            "speed_weight" => c.speed_weight = real(k, &v)?,
            "clearance_margin" => c.clearance_margin = real(k, &v)?,
            "stuck_progress" => c.stuck_progress = real(k, &v)?,
            "stuck_time" => c.stuck_time = real(k, &v)?,
            "escape_time" => c.escape_time = real(k, &v)?,
            "escape_offset" => c.escape_offset = real(k, &v)?,
            _ => return Err(unknown("DWA", k, DWA_KEYS)),
        }
    }
    Ok(c)
}

/// The accepted keywords of an agent kind ("nmpc", "pure_pursuit", "dwa").
#[pyfunction]
pub(crate) fn agent_keys(kind: &str) -> PyResult<Vec<(&'static str, &'static str)>> {
    match kind {
        "nmpc" => Ok(NMPC_KEYS.to_vec()),
        "pure_pursuit" => Ok(PP_KEYS.to_vec()),
        "dwa" => Ok(DWA_KEYS.to_vec()),
        _ => Err(PyValueError::new_err(format!(
            "unknown agent kind {kind:?}; expected \"nmpc\", \"pure_pursuit\" or \"dwa\""
        ))),
    }
}

/// One of the Rust agents (serialisable for pickle).
#[derive(serde::Serialize, serde::Deserialize)]
enum AnyAgent {
    Nmpc(Box<Nmpc>),
    PurePursuit(PurePursuit),
    Dwa(Dwa),
}

impl AnyAgent {
    fn agent(&mut self) -> &mut dyn Agent {
        match self {
            AnyAgent::Nmpc(a) => a.as_mut(),
            AnyAgent::PurePursuit(a) => a,
            AnyAgent::Dwa(a) => a,
        }
    }

    fn report(&self) -> Report {
        match self {
            AnyAgent::Nmpc(a) => a.last_report(),
            AnyAgent::PurePursuit(a) => a.last_report(),
            AnyAgent::Dwa(a) => a.last_report(),
        }
    }
}

/// An agent restored from `AgentCore.__reduce__`'s bytes (pickle, deepcopy).
#[pyfunction]
pub(crate) fn _restore_agent(py: Python<'_>, state: &[u8]) -> PyResult<PyAgent> {
    guard(|| {
        let inner: AnyAgent = snapshot::from_bytes("AgentCore", state).map_err(|e| to_py(py, e))?;
        let kind = match &inner {
            AnyAgent::Nmpc(_) => "nmpc",
            AnyAgent::PurePursuit(_) => "pure_pursuit",
            AnyAgent::Dwa(_) => "dwa",
        };
        Ok(PyAgent { inner, kind })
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
    /// `AgentCore(kind, config)` with kind "nmpc", "pure_pursuit" or "dwa".
    #[new]
    #[pyo3(signature = (kind, config = None))]
    fn new(py: Python<'_>, kind: &str, config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        guard(|| {
            let (inner, kind) = match kind {
                "nmpc" => {
                    let agent = Nmpc::new(nmpc_config(config)?).map_err(|e| to_py(py, e))?;
                    (AnyAgent::Nmpc(Box::new(agent)), "nmpc")
                }
                "pure_pursuit" => {
                    let agent = PurePursuit::new(pp_config(config)?).map_err(|e| to_py(py, e))?;
                    (AnyAgent::PurePursuit(agent), "pure_pursuit")
                }
                "dwa" => {
                    let agent = Dwa::new(dwa_config(config)?).map_err(|e| to_py(py, e))?;
                    (AnyAgent::Dwa(agent), "dwa")
                }
                _ => {
                    agent_keys(kind)?;
                    unreachable!("agent_keys rejects unknown kinds")
                }
            };
            Ok(PyAgent { inner, kind })
        })
    }

    /// Pickle support: the agent as versioned bytes, restored by `_core._restore_agent`.
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<super::Reduced<'py>> {
        guard(|| super::reduce(py, "_restore_agent", &snapshot::to_bytes("AgentCore", &self.inner)))
    }

    /// The agent kind.
    #[getter]
    fn kind(&self) -> &'static str {
        self.kind
    }

    /// Prepares for an episode on `env` (after `env.reset()`), from the env's situation.
    fn reset(&mut self, py: Python<'_>, env: PyRef<'_, PyFishEnv>) -> PyResult<()> {
        guard(|| {
            let situation = env.inner.situation().map_err(|e| to_py(py, e))?;
            self.inner.agent().reset(&situation).map_err(|e| to_py(py, e))
        })
    }

    /// The normalised action for the env's current situation (float32, shape (2,)).
    fn act<'py>(
        &mut self,
        py: Python<'py>,
        env: PyRef<'py, PyFishEnv>,
    ) -> PyResult<Bound<'py, PyArray1<f32>>> {
        guard(|| {
            let agent = self.inner.agent();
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
        let d = PyDict::new(py);
        let report = self.inner.report();
        match &self.inner {
            AnyAgent::Nmpc(a) => {
                let r = a.last_solve();
                d.set_item("status", report.status.name())?;
                d.set_item("qp_status", format!("{:?}", r.qp_status))?;
                d.set_item("sqp_iterations", r.sqp_iterations)?;
                d.set_item("qp_iterations", r.qp_iterations)?;
                d.set_item("solve_time", r.solve_time)?;
                d.set_item("max_slack", r.max_slack)?;
                d.set_item("fallback", r.fallback)?;
            }
            AnyAgent::PurePursuit(a) => {
                let (curvature, lookahead) = a.last_arc();
                d.set_item("status", report.status.name())?;
                d.set_item("solve_time", report.solve_time)?;
                d.set_item("fallback", report.fallback)?;
                d.set_item("curvature", curvature)?;
                d.set_item("lookahead_point", (lookahead[0], lookahead[1]))?;
            }
            AnyAgent::Dwa(a) => {
                let r = a.last_solve();
                d.set_item("status", report.status.name())?;
                d.set_item("solve_time", r.solve_time)?;
                d.set_item("fallback", r.fallback)?;
                d.set_item("samples", r.samples)?;
                d.set_item("admissible", r.admissible)?;
                d.set_item("escaping", r.escaping)?;
                d.set_item("cost", r.cost)?;
            }
        }
        d.set_item("iterations", report.iterations)?;
        Ok(d)
    }

    /// NMPC: predicted states of the last plan, shape (Np + 1, 5); other agents: (0, 5).
    #[getter]
    fn predicted_trajectory<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows = match &self.inner {
            AnyAgent::Nmpc(a) => a.predicted(),
            _ => &[],
        };
        let flat: Vec<f64> = rows.iter().flat_map(|s| s.iter().copied()).collect();
        PyArray1::from_vec(py, flat).reshape([rows.len(), 5])
    }

    /// NMPC: (Np, Nc, T) in use after `reset`; other agents: None.
    #[getter]
    fn horizons(&self) -> Option<(usize, usize, f64)> {
        match &self.inner {
            AnyAgent::Nmpc(a) => a.horizons(),
            _ => None,
        }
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
        guard(|| run_in_rust(py, &mut env, self.inner.agent(), seed, max_steps, reset))
    }
}
