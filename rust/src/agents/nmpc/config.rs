//! NMPC settings: one documented field each, with units, defaults and `validate()`.

use crate::agents::estimator::{current_model_keyword, CurrentModel, EstimatorConfig};
use crate::agents::situation::predict_obstacles_keyword;
use crate::error::{Error, Range, Result};
use crate::schema::{self, field, Keyword};
use serde::{Deserialize, Serialize};

/// Settings of [`super::Nmpc`]. `None` fields are adopted from the scenario at `reset`:
/// the paper's horizons (Np = 5, Nc = 3 without obstacles; Np = 10, Nc = 3 with them) and
/// the env's sampling time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NmpcConfig {
    /// Prediction horizon Np (steps), [1, 200]. Default: from the scenario.
    pub prediction_horizon: Option<usize>,
    /// Control horizon Nc (steps), [1, Np]; inputs are held after Nc. Default: 3.
    pub control_horizon: Option<usize>,
    /// Prediction sampling time T (s). Default: the env's `dt`.
    pub dt: Option<f64>,
    /// Q of Eq. 20: weight on the squared position error to the reference (1/m²). Default 100.
    pub position_weight: f64,
    /// Weight on the squared world-velocity error to the reference velocity (s²/m²); 0 is the
    /// paper's cost. Default 1.
    pub velocity_weight: f64,
    /// R of Eq. 20: weight on the squared acceleration (s⁴/m²). Default 1e-3.
    pub control_weight: f64,
    /// S_obs of Eq. 19: gain of the speed-weighted obstacle penalty (m² · s²/m² = s²). Default 0.05.
    pub obstacle_weight: f64,
    /// ζ of Eq. 19 (m²): keeps the penalty finite at zero distance. Default 0.01 m².
    pub obstacle_zeta: f64,
    /// Extra distance added to the scenario's safety distance in the clearance constraint (m).
    /// Default 0.02 m.
    pub clearance_margin: f64,
    /// Obstacles (nearest first) that get clearance constraints, [0, 32]. Default 3.
    pub constrained_obstacles: usize,
    /// Linear weight on the clearance slack (1/m): exact-penalty part. Default 1e4.
    pub slack_weight: f64,
    /// Quadratic weight on the clearance slack (1/m²). Default 1e6.
    pub slack_weight_quadratic: f64,
    /// Levenberg–Marquardt damping on the normalised step (dimensionless). Default 1e-6.
    pub step_damping: f64,
    /// Largest number of SQP iterations per control step, [1, 50]; 1 is the real-time
    /// iteration. Iterations stop earlier once a step is below `sqp_tolerance` and the
    /// simulated plan keeps its clearance. Default 3.
    pub sqp_iterations: usize,
    /// An SQP step whose largest normalised input change (Δa / a_max) is at most this ends
    /// the iterations, [0, 1]. Default 0.02.
    pub sqp_tolerance: f64,
    /// The QP solver of each SQP iteration: clarabel's interior point (default, the
    /// original) or the dense dual active set (Goldfarb–Idnani), ~10× faster on these QPs.
    pub qp_solver: QpSolver,
    /// Iteration limit of each QP, [1, 1000]: clarabel's interior-point iterations, or the
    /// active set's changes (additions and drops). Default 50.
    pub qp_max_iterations: u32,
    /// Each QP's tolerance: clarabel's gap and feasibility tolerance, or the active set's
    /// largest constraint violation over its row norm. Default 1e-7.
    pub qp_tolerance: f64,
    /// The disturbance in the prediction: none (calm water, the paper's; default), the
    /// estimated current and acceleration bias (offset-free) or the true current (oracle).
    pub current_model: CurrentModel,
    /// The disturbance estimator's noise model (`current_model = estimated`).
    pub estimator: EstimatorConfig,
    /// Predict each sensed obstacle at its current velocity over the horizon (the clearance
    /// at stage k is to its centre at t + kT); false: every obstacle stays where it is now.
    /// Default true (obstacles at rest are the same either way).
    pub predict_obstacles: bool,
}

impl Default for NmpcConfig {
    fn default() -> Self {
        NmpcConfig {
            prediction_horizon: None,
            control_horizon: None,
            dt: None,
            position_weight: 100.0,
            velocity_weight: 1.0,
            control_weight: 1e-3,
            obstacle_weight: 0.05,
            obstacle_zeta: 0.01,
            clearance_margin: 0.02,
            constrained_obstacles: 3,
            slack_weight: 1e4,
            slack_weight_quadratic: 1e6,
            step_damping: 1e-6,
            sqp_iterations: 3,
            sqp_tolerance: 0.02,
            qp_solver: QpSolver::Clarabel,
            qp_max_iterations: 50,
            qp_tolerance: 1e-7,
            current_model: CurrentModel::None,
            estimator: EstimatorConfig::default(),
            predict_obstacles: true,
        }
    }
}

/// Every `NMPC(**config)` keyword: the one statement of its unit, range and doc, from which
/// parsing, validation and `fishenv.agents.nmpc_keys()` come.
pub static KEYWORDS: &[Keyword<NmpcConfig>] = &[
    field!(
        OptionalInt,
        "prediction_horizon",
        "steps",
        HORIZON,
        "Np; None: the paper's, 5 without obstacles and 10 with them",
        |c| c.prediction_horizon
    ),
    field!(
        OptionalInt,
        "control_horizon",
        "steps",
        HORIZON,
        "Nc, at most Np; inputs are held after Nc; None: the paper's 3",
        |c| c.control_horizon
    ),
    field!(
        OptionalReal,
        "dt",
        "s",
        Range::open_closed(0.0, 1.0),
        "prediction sampling time; None: the env's dt",
        |c| c.dt
    ),
    field!(
        Real,
        "position_weight",
        "1/m²",
        WEIGHT,
        "Q of Eq. 20, on the squared position error",
        |c| c.position_weight
    ),
    field!(
        Real,
        "velocity_weight",
        "s²/m²",
        WEIGHT,
        "on the squared world-velocity error to the reference velocity (0: the paper's cost)",
        |c| c.velocity_weight
    ),
    field!(
        Real,
        "control_weight",
        "s⁴/m²",
        WEIGHT,
        "R of Eq. 20, on the squared acceleration",
        |c| c.control_weight
    ),
    field!(
        Real,
        "obstacle_weight",
        "s²",
        WEIGHT,
        "S_obs of Eq. 19, the speed-weighted obstacle penalty",
        |c| c.obstacle_weight
    ),
    field!(
        Real,
        "obstacle_zeta",
        "m²",
        Range::open_closed(0.0, 1e3),
        "zeta of Eq. 19: keeps the penalty finite at zero distance",
        |c| c.obstacle_zeta
    ),
    field!(
        Real,
        "clearance_margin",
        "m",
        Range::closed(0.0, 10.0),
        "added to the safety distance in the clearance constraint",
        |c| c.clearance_margin
    ),
    field!(
        Int,
        "constrained_obstacles",
        "",
        Range::closed(0.0, 32.0),
        "nearest obstacles that get a clearance constraint",
        |c| c.constrained_obstacles
    ),
    field!(
        Real,
        "slack_weight",
        "1/m",
        Range::closed(0.0, 1e12),
        "linear weight on the clearance slack (exact penalty)",
        |c| c.slack_weight
    ),
    field!(
        Real,
        "slack_weight_quadratic",
        "1/m²",
        Range::open_closed(0.0, 1e12),
        "quadratic weight on the clearance slack",
        |c| c.slack_weight_quadratic
    ),
    field!(
        Real,
        "step_damping",
        "",
        Range::closed(0.0, 1e6),
        "Levenberg–Marquardt damping on the normalised step",
        |c| c.step_damping
    ),
    field!(
        Int,
        "sqp_iterations",
        "",
        Range::closed(1.0, 50.0),
        "most SQP iterations per step; 1 is the real-time iteration",
        |c| c.sqp_iterations
    ),
    field!(
        Real,
        "sqp_tolerance",
        "",
        Range::closed(0.0, 1.0),
        "largest normalised input change of a step that ends the SQP iterations",
        |c| c.sqp_tolerance
    ),
    Keyword::<NmpcConfig> {
        name: "qp_solver",
        unit: "",
        doc: "the QP solver of each SQP iteration: \"clarabel\" (sparse interior point, the \
              default) or \"active_set\" (dense dual active set, Goldfarb–Idnani)",
        kind: schema::Kind::Choice(QpSolver::NAMES),
        track_field: None,
        get: |c| Some(schema::Value::Str(c.qp_solver.name().to_string())),
        set: |c, value| {
            c.qp_solver = match value {
                schema::Value::Str(name) => QpSolver::parse(&name)?,
                other => {
                    return Err(Error::config("qp_solver", format!("must be a str, got {other:?}")))
                }
            };
            Ok(())
        },
    },
    field!(
        Int,
        "qp_max_iterations",
        "",
        Range::closed(1.0, 1000.0),
        "iteration limit per QP: clarabel's interior-point iterations or the active set's changes",
        |c| c.qp_max_iterations
    ),
    field!(
        Real,
        "qp_tolerance",
        "",
        Range::open_closed(0.0, 1e-1),
        "clarabel's gap and feasibility tolerance, or the active set's scaled violation",
        |c| c.qp_tolerance
    ),
    current_model_keyword!(NmpcConfig),
    predict_obstacles_keyword!(NmpcConfig),
    field!(
        Real,
        "estimator_current_noise",
        "m/s/√s",
        EstimatorConfig::PROCESS_NOISE,
        "random-walk intensity of the estimated current (current_model=\"estimated\")",
        |c| c.estimator.current_noise
    ),
    field!(
        Real,
        "estimator_bias_noise",
        "m/s²/√s",
        EstimatorConfig::PROCESS_NOISE,
        "random-walk intensity of the estimated body-acceleration bias",
        |c| c.estimator.bias_noise
    ),
    field!(
        Real,
        "estimator_position_noise",
        "m",
        EstimatorConfig::MEASUREMENT_NOISE,
        "standard deviation of a measured position, for the estimator",
        |c| c.estimator.position_noise
    ),
    field!(
        Real,
        "estimator_speed_noise",
        "m/s",
        EstimatorConfig::MEASUREMENT_NOISE,
        "standard deviation of a measured body speed, for the estimator",
        |c| c.estimator.speed_noise
    ),
];

/// The QP solver of the SQP iterations (the `qp_solver` keyword).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum QpSolver {
    /// clarabel's sparse interior point, built once per episode and updated (default).
    #[default]
    Clarabel,
    /// The dense dual active-set method (`active_set.rs`): no allocation, a few µs per QP.
    ActiveSet,
}

impl QpSolver {
    /// The keyword's names.
    pub const NAMES: &'static [&'static str] = &["clarabel", "active_set"];

    /// Parses "clarabel" or "active_set" (case-insensitive).
    pub fn parse(name: &str) -> Result<Self> {
        match name.to_ascii_lowercase().as_str() {
            "clarabel" => Ok(QpSolver::Clarabel),
            "active_set" => Ok(QpSolver::ActiveSet),
            _ => Err(Error::config(
                "qp_solver",
                format!("must be \"clarabel\" or \"active_set\", got {name:?}"),
            )),
        }
    }

    /// The keyword spelling.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }
}

/// Allowed cost weights.
const WEIGHT: Range = Range::closed(0.0, 1e9);
/// Allowed horizons (steps).
const HORIZON: Range = Range::closed(1.0, 200.0);

impl NmpcConfig {
    /// The paper's control horizon Nc (both scenario kinds).
    pub const PAPER_CONTROL_HORIZON: usize = 3;

    /// The paper's prediction horizon Np: 10 with obstacles (section 4.2), else 5.
    pub fn paper_prediction_horizon(with_obstacles: bool) -> usize {
        if with_obstacles {
            10
        } else {
            5
        }
    }

    /// (Np, Nc) of an episode with or without obstacles: the configured horizons, else the
    /// paper's; an error if a configured Nc exceeds that Np.
    /// How far ahead (s) the obstacles are predicted at stage `k` of step `dt`: k·dt, or 0
    /// with `predict_obstacles` off.
    #[inline]
    pub(super) fn lead(&self, k: usize, dt: f64) -> f64 {
        if self.predict_obstacles {
            k as f64 * dt
        } else {
            0.0
        }
    }

    pub(super) fn horizons(&self, with_obstacles: bool) -> Result<(usize, usize)> {
        let np = self.prediction_horizon.unwrap_or(Self::paper_prediction_horizon(with_obstacles));
        let nc = self.control_horizon.unwrap_or(Self::PAPER_CONTROL_HORIZON).min(np);
        if let Some(nc_given) = self.control_horizon {
            if nc_given > np {
                return Err(Error::config(
                    "control_horizon",
                    format!("must be at most the prediction horizon {np}, got {nc_given}"),
                ));
            }
        }
        Ok((np, nc))
    }

    /// Checks every field, naming the first one at fault.
    pub fn validate(&self) -> Result<()> {
        schema::check_ranges(KEYWORDS, self)?;
        if let (Some(nc), np) = (self.control_horizon, self.prediction_horizon.unwrap_or(200)) {
            if nc > np {
                return Err(Error::config(
                    "control_horizon",
                    format!("must be an integer in [1, {np}], got {nc}"),
                ));
            }
        }
        if self.position_weight + self.velocity_weight + self.control_weight <= 0.0 {
            return Err(Error::config(
                "position_weight",
                "position_weight, velocity_weight and control_weight cannot all be 0",
            ));
        }
        Ok(())
    }
}
