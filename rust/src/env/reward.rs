//! The reward: its terms and their weights.

use super::termination::EndReason;
use crate::scenario::RewardConfig;
use serde::{Deserialize, Serialize};

/// The reward of one step and its terms; `total` is their sum.
///
/// ```text
/// r = − w_track·e_ref² − w_effort·‖a/a_max‖² − w_obs·Σ_o S_obs (u² + v²)/(d_o² + ζ)
///     + w_progress·Δs − collision_penalty·[collision] − lost_track_penalty·[lost] + goal_bonus·[goal]
/// ```
/// with e_ref the distance to the time-indexed reference (m), d_o the distance to obstacle o's
/// centre (m) and Δs the progress along the path in this step (m). The obstacle term is the
/// paper's Eq. 19 with v_i = u² + v².
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct RewardTerms {
    /// − w_track · e_ref².
    pub tracking: f64,
    /// − w_effort · ‖a/a_max‖².
    pub effort: f64,
    /// − w_obs · Σ J_obs.
    pub obstacle: f64,
    /// w_progress · Δs.
    pub progress: f64,
    /// The terminal penalty or bonus.
    pub terminal: f64,
    /// The sum of the terms.
    pub total: f64,
}

impl RewardTerms {
    /// The paper's obstacle penalty J_obs (Eq. 19) of one obstacle at centre distance `d`
    /// (m), times its gain: S_obs (u² + v²) / (d² + ζ).
    #[inline]
    pub fn obstacle_penalty(weights: &RewardConfig, speed_sq: f64, d: f64) -> f64 {
        weights.obstacle_gain * speed_sq / (d * d + weights.obstacle_zeta)
    }

    /// The terms for one step.
    pub fn new(
        weights: &RewardConfig,
        tracking_error: f64,
        effort: f64,
        obstacle_penalty: f64,
        progress_delta: f64,
        end: Option<EndReason>,
    ) -> Self {
        let mut tracking = -weights.tracking * tracking_error * tracking_error;
        let mut effort = -weights.effort * effort;
        let mut obstacle = -weights.obstacle * obstacle_penalty;
        let mut progress = weights.progress * progress_delta;
        let terminal = match end {
            Some(EndReason::Collision) => -weights.collision_penalty,
            Some(EndReason::LostTrack) | Some(EndReason::Diverged) => -weights.lost_track_penalty,
            Some(EndReason::Goal) => weights.goal_bonus,
            Some(EndReason::TimeLimit) | None => 0.0,
        };
        // The ranges of the weights and of ζ keep every term finite for a finite state; a
        // state that is not (`Diverged`) gets zero terms, so the reward stays finite and
        // still equals their sum.
        if !(tracking + effort + obstacle + progress).is_finite() {
            (tracking, effort, obstacle, progress) = (0.0, 0.0, 0.0, 0.0);
        }
        let total = tracking + effort + obstacle + progress + terminal;
        RewardTerms { tracking, effort, obstacle, progress, terminal, total }
    }
}
