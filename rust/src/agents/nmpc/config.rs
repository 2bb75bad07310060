//! NMPC settings: one documented field each, with units, defaults and `validate()`.

use crate::error::{check_positive, check_range, Error, Range, Result};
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
    /// Interior-point iteration limit of each clarabel QP, [1, 1000]. Default 50.
    pub qp_max_iterations: u32,
    /// Gap and feasibility tolerance of each QP. Default 1e-7.
    pub qp_tolerance: f64,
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
            qp_max_iterations: 50,
            qp_tolerance: 1e-7,
        }
    }
}

/// Checks an integer setting against [lo, hi], naming it.
fn count(field: &str, value: usize, lo: usize, hi: usize) -> Result<()> {
    Range::closed(lo as f64, hi as f64).check_integer(field, value)
}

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

    /// Checks every field, naming the first one at fault.
    pub fn validate(&self) -> Result<()> {
        if let Some(np) = self.prediction_horizon {
            count("prediction_horizon", np, 1, 200)?;
        }
        if let Some(nc) = self.control_horizon {
            count("control_horizon", nc, 1, self.prediction_horizon.unwrap_or(200))?;
        }
        if let Some(dt) = self.dt {
            check_positive("dt", dt, 1.0, "s")?;
        }
        check_range("position_weight", self.position_weight, 0.0, 1e9, "1/m²")?;
        check_range("velocity_weight", self.velocity_weight, 0.0, 1e9, "s²/m²")?;
        check_range("control_weight", self.control_weight, 0.0, 1e9, "s⁴/m²")?;
        check_range("obstacle_weight", self.obstacle_weight, 0.0, 1e9, "s²")?;
        check_positive("obstacle_zeta", self.obstacle_zeta, 1e3, "m²")?;
        check_range("clearance_margin", self.clearance_margin, 0.0, 10.0, "m")?;
        count("constrained_obstacles", self.constrained_obstacles, 0, 32)?;
        check_range("slack_weight", self.slack_weight, 0.0, 1e12, "1/m")?;
        check_positive("slack_weight_quadratic", self.slack_weight_quadratic, 1e12, "1/m²")?;
        check_range("step_damping", self.step_damping, 0.0, 1e6, "")?;
        count("sqp_iterations", self.sqp_iterations, 1, 50)?;
        check_range("sqp_tolerance", self.sqp_tolerance, 0.0, 1.0, "")?;
        count("qp_max_iterations", self.qp_max_iterations as usize, 1, 1000)?;
        check_positive("qp_tolerance", self.qp_tolerance, 1e-1, "")?;
        if self.position_weight + self.velocity_weight + self.control_weight <= 0.0 {
            return Err(Error::config(
                "position_weight",
                "position_weight, velocity_weight and control_weight cannot all be 0",
            ));
        }
        Ok(())
    }
}
