//! Why an episode ends: the termination and truncation rules, checked after every step in
//! this order (the first that holds is the reason).

use serde::{Deserialize, Serialize};

/// Why an episode ended. The discriminant is the vector env's `end_reason` code (0: running).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[repr(u8)]
pub enum EndReason {
    /// The fish's centre came within an obstacle's radius plus the body radius (terminated).
    Collision = 1,
    /// The fish reached the end of the reference (terminated).
    Goal = 2,
    /// The cross-track distance exceeded `lose_track_distance` (terminated).
    LostTrack = 3,
    /// The state became non-finite (terminated; the regularised model should never get here).
    Diverged = 4,
    /// The step limit was reached (truncated).
    TimeLimit = 5,
}

impl EndReason {
    /// Every reason, in code order.
    pub const ALL: [EndReason; 5] = [
        EndReason::Collision,
        EndReason::Goal,
        EndReason::LostTrack,
        EndReason::Diverged,
        EndReason::TimeLimit,
    ];

    /// The names reported in `info["end_reason"]`, indexed by code ("" at 0: running).
    pub const NAMES: [&'static str; 6] =
        ["", "collision", "goal", "lost_track", "diverged", "time_limit"];

    /// The name reported in `info["end_reason"]`.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// The vector env's code of an optional reason (0: running).
    #[inline]
    pub fn code(reason: Option<EndReason>) -> u8 {
        reason.map_or(0, |r| r as u8)
    }

    /// Whether this end is a termination (the MDP's end) rather than a truncation.
    pub fn is_termination(self) -> bool {
        !matches!(self, EndReason::TimeLimit)
    }
}

/// What the end rules look at after a step.
pub(crate) struct EndCheck {
    /// Every state entry is finite.
    pub finite: bool,
    /// The fish touches an obstacle.
    pub collision: bool,
    /// Distance to the path (m).
    pub path_distance: f64,
    /// `lose_track_distance` (m).
    pub lose_track_distance: f64,
    /// Arc length travelled (m).
    pub travelled: f64,
    /// Arc length at which the goal counts as reached (m).
    pub goal_at: f64,
    /// Steps since reset, and the limit.
    pub steps: usize,
    /// The step limit.
    pub max_steps: usize,
}

impl EndCheck {
    /// The first rule that holds: diverged, collision, lost track, goal, time limit.
    #[inline]
    pub fn reason(&self) -> Option<EndReason> {
        if !self.finite {
            Some(EndReason::Diverged)
        } else if self.collision {
            Some(EndReason::Collision)
        } else if self.path_distance > self.lose_track_distance {
            Some(EndReason::LostTrack)
        } else if self.travelled >= self.goal_at {
            Some(EndReason::Goal)
        } else if self.steps >= self.max_steps {
            Some(EndReason::TimeLimit)
        } else {
            None
        }
    }
}
