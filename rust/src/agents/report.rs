//! What an agent's last `act` did, in one type for every agent: [`Report`].
//!
//! Each agent names its outcomes with its own status enum ([`SolveStatus`] of NMPC,
//! [`PurePursuitStatus`], [`DwaStatus`], [`MlpStatus`]); [`Status`] holds any of them. The details particular
//! to one agent (NMPC's QP status and slack, DWA's sample counts and cost, Pure Pursuit's arc)
//! stay on that agent.

use serde::{Deserialize, Serialize};

pub use super::dwa::DwaStatus;
pub use super::mlp::MlpStatus;
pub use super::nmpc::SolveStatus;
pub use super::pure_pursuit::PurePursuitStatus;

/// The outcome of the last `act`, in the vocabulary of the agent that ran it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Status {
    /// NMPC's outcome.
    Nmpc(SolveStatus),
    /// Pure Pursuit's outcome.
    PurePursuit(PurePursuitStatus),
    /// DWA's outcome.
    Dwa(DwaStatus),
    /// The learned policy's outcome.
    Mlp(MlpStatus),
}

impl Status {
    /// The name reported to Python (`last_solve["status"]`).
    pub fn name(self) -> &'static str {
        match self {
            Status::Nmpc(s) => s.name(),
            Status::PurePursuit(s) => s.name(),
            Status::Dwa(s) => s.name(),
            Status::Mlp(s) => s.name(),
        }
    }
}

/// What the last `act` did, common to every agent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// The outcome.
    pub status: Status,
    /// Work done: NMPC's SQP iterations (QPs attempted), DWA's samples rolled out, Pure
    /// Pursuit's 1 (one closed-form evaluation); 0 before the first `act`.
    pub iterations: usize,
    /// Wall-clock time of the `act` (s).
    pub solve_time: f64,
    /// Whether the action came from a fallback rather than the agent's normal way of choosing.
    pub fallback: bool,
}
