//! The reward and the reasons an episode ends.

use crate::scenario::RewardConfig;
use serde::{Deserialize, Serialize};

/// Why an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum EndReason {
    /// The fish's centre came within an obstacle's radius plus the body radius (terminated).
    Collision,
    /// The fish reached the end of the reference (terminated).
    Goal,
    /// The cross-track distance exceeded `lose_track_distance` (terminated).
    LostTrack,
    /// The state became non-finite (terminated; the regularised model should never get here).
    Diverged,
    /// `max_episode_steps` reached (truncated).
    TimeLimit,
}

impl EndReason {
    /// The name reported in `info["end_reason"]`.
    pub fn name(self) -> &'static str {
        match self {
            EndReason::Collision => "collision",
            EndReason::Goal => "goal",
            EndReason::LostTrack => "lost_track",
            EndReason::Diverged => "diverged",
            EndReason::TimeLimit => "time_limit",
        }
    }

    /// Whether this end is a termination (the MDP's end) rather than a truncation.
    pub fn is_termination(self) -> bool {
        !matches!(self, EndReason::TimeLimit)
    }
}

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
    /// The info keys of the five terms, in [`RewardTerms::terms`] order.
    pub const KEYS: [&'static str; 5] = [
        "reward_tracking",
        "reward_effort",
        "reward_obstacle",
        "reward_progress",
        "reward_terminal",
    ];

    /// The five terms (not the total), in [`RewardTerms::KEYS`] order.
    pub fn terms(&self) -> [f64; 5] {
        [self.tracking, self.effort, self.obstacle, self.progress, self.terminal]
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
        let tracking = -weights.tracking * tracking_error * tracking_error;
        let effort = -weights.effort * effort;
        let obstacle = -weights.obstacle * obstacle_penalty;
        let progress = weights.progress * progress_delta;
        let terminal = match end {
            Some(EndReason::Collision) => -weights.collision_penalty,
            Some(EndReason::LostTrack) | Some(EndReason::Diverged) => -weights.lost_track_penalty,
            Some(EndReason::Goal) => weights.goal_bonus,
            Some(EndReason::TimeLimit) | None => 0.0,
        };
        let mut total = tracking + effort + obstacle + progress + terminal;
        if !total.is_finite() {
            // Keep the reward finite whatever the state did; `Diverged` reports why.
            total = -weights.lost_track_penalty;
        }
        RewardTerms { tracking, effort, obstacle, progress, terminal, total }
    }
}
