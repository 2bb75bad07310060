//! [`DwaConfig`]: the settings of [`super::Dwa`] and their keyword table.

use serde::{Deserialize, Serialize};

use crate::agents::estimator::{current_model_keyword, CurrentModel};
use crate::agents::situation::predict_obstacles_keyword;
use crate::error::{Error, Range, Result};
use crate::schema::{self, field, Keyword};

/// Settings of [`Dwa`], each with its unit and default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DwaConfig {
    /// Samples per acceleration axis (n × n in all), [2, 101]. Default 21.
    pub samples_per_axis: usize,
    /// Prediction horizon T (s), (0, 10]. Default 1 s.
    pub horizon: f64,
    /// Step of the rollouts (s), (0, 1]. Default 0.1 s: ten model steps per sample keep a
    /// 21 × 21 window within the 200 µs budget (each step costs a sin/cos).
    pub rollout_dt: f64,
    /// w_goal, per metre from the time-indexed reference at t + T. Default 1.
    pub goal_weight: f64,
    /// w_heading, on (1 − cos θ)/2 of the direction error θ. Default 0.3.
    pub heading_weight: f64,
    /// w_clearance, on the unused fraction of the clearance cap. Default 0.5.
    pub clearance_weight: f64,
    /// c_cap: clearance beyond which an obstacle no longer matters (m). Default 1 m.
    pub clearance_cap: f64,
    /// w_speed, per m/s of speed error at T. Default 0.3.
    pub speed_weight: f64,
    /// Added to the required clearance (m). Default 0.02 m.
    pub clearance_margin: f64,
    /// Progress below which the fish counts as stuck (m). Default 0.05 m.
    pub stuck_progress: f64,
    /// Window over which progress is measured for the stuck test (s). Default 2 s.
    pub stuck_time: f64,
    /// How long an escape lasts (s). Default 3 s.
    pub escape_time: f64,
    /// Lateral offset of the escape goal beyond the obstacle's clearance (m). Default 0.3 m.
    pub escape_offset: f64,
    /// The disturbance the rollouts drift with: none (default, the textbook DWA), the
    /// estimate of [`crate::agents::estimator`] (current and bias, with its default noise
    /// model) or the true current at the fish (oracle).
    pub current_model: CurrentModel,
    /// Rollouts meet each sensed obstacle where its current velocity takes it; false: where
    /// it is now (the static assumption). Default true (obstacles at rest alike either way).
    pub predict_obstacles: bool,
}

impl Default for DwaConfig {
    fn default() -> Self {
        DwaConfig {
            samples_per_axis: 21,
            horizon: 1.0,
            rollout_dt: 0.1,
            goal_weight: 1.0,
            heading_weight: 0.3,
            clearance_weight: 0.5,
            clearance_cap: 1.0,
            speed_weight: 0.3,
            clearance_margin: 0.02,
            stuck_progress: 0.05,
            stuck_time: 2.0,
            escape_time: 3.0,
            escape_offset: 0.3,
            current_model: CurrentModel::None,
            predict_obstacles: true,
        }
    }
}

/// Allowed score weights.
const WEIGHT: Range = Range::closed(0.0, 1e6);

/// Every `DWA(**config)` keyword, with its unit, range and doc.
pub static KEYWORDS: &[Keyword<DwaConfig>] = &[
    field!(
        Int,
        "samples_per_axis",
        "",
        Range::closed(2.0, 101.0),
        "n: n x n sampled accelerations",
        |c| c.samples_per_axis
    ),
    field!(Real, "horizon", "s", Range::open_closed(0.0, 10.0), "prediction horizon T", |c| c
        .horizon),
    field!(
        Real,
        "rollout_dt",
        "s",
        Range::open_closed(0.0, 1.0),
        "step of the rollouts; horizon / rollout_dt <= 1000",
        |c| c.rollout_dt
    ),
    field!(Real, "goal_weight", "1/m", WEIGHT, "per metre from the reference at t + T", |c| c
        .goal_weight),
    field!(
        Real,
        "heading_weight",
        "",
        WEIGHT,
        "on (1 - cos θ)/2 of the direction error θ",
        |c| c.heading_weight
    ),
    field!(
        Real,
        "clearance_weight",
        "",
        WEIGHT,
        "on the unused fraction of the clearance cap",
        |c| c.clearance_weight
    ),
    field!(
        Real,
        "clearance_cap",
        "m",
        Range::open_closed(0.0, 100.0),
        "clearance beyond which an obstacle no longer matters",
        |c| c.clearance_cap
    ),
    field!(Real, "speed_weight", "s/m", WEIGHT, "per m/s of speed error at T", |c| c.speed_weight),
    field!(
        Real,
        "clearance_margin",
        "m",
        Range::closed(0.0, 10.0),
        "added to the required clearance",
        |c| c.clearance_margin
    ),
    field!(
        Real,
        "stuck_progress",
        "m",
        Range::closed(0.0, 100.0),
        "progress below which the fish counts as stuck",
        |c| c.stuck_progress
    ),
    field!(
        Real,
        "stuck_time",
        "s",
        Range::open_closed(0.0, 1e3),
        "window of the stuck test",
        |c| c.stuck_time
    ),
    field!(Real, "escape_time", "s", Range::closed(0.0, 1e3), "duration of an escape", |c| c
        .escape_time),
    field!(
        Real,
        "escape_offset",
        "m",
        Range::closed(0.0, 100.0),
        "lateral offset of the escape goal beyond the obstacle's clearance",
        |c| c.escape_offset
    ),
    current_model_keyword!(DwaConfig),
    predict_obstacles_keyword!(DwaConfig),
];

impl DwaConfig {
    /// Checks every field, naming it.
    pub fn validate(&self) -> Result<()> {
        schema::check_ranges(KEYWORDS, self)?;
        if self.horizon / self.rollout_dt > 1000.0 {
            return Err(Error::config_with(
                "rollout_dt",
                "horizon / rollout_dt must be at most 1000",
                &["horizon"],
            ));
        }
        Ok(())
    }
}
