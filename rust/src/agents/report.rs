//! What an agent's last `act` did, in one type for every agent: [`Report`].
//!
//! Each agent names its outcomes with its own status enum ([`SolveStatus`] of NMPC,
//! [`PurePursuitStatus`], [`DwaStatus`], [`MlpStatus`], each an [`AgentStatus`]); [`Status`]
//! holds any of them by name, and [`Detail`]s carry what is particular to one agent. The details particular
//! to one agent (NMPC's QP status and slack, DWA's sample counts and cost, Pure Pursuit's arc)
//! stay on that agent.

pub use super::dwa::DwaStatus;
pub use super::mlp::MlpStatus;
pub use super::nmpc::SolveStatus;
pub use super::pure_pursuit::PurePursuitStatus;

/// An agent's own status enum: each names its outcomes.
pub trait AgentStatus: Copy {
    /// The name reported to Python (`last_solve["status"]`).
    fn name(self) -> &'static str;
}

/// The outcome of the last `act`, in the vocabulary of the agent that ran it (its own
/// [`AgentStatus`], by name): any agent's status without an arm per agent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Status(&'static str);

impl Status {
    /// The name reported to Python (`last_solve["status"]`).
    pub fn name(self) -> &'static str {
        self.0
    }
}

impl<S: AgentStatus> From<S> for Status {
    fn from(status: S) -> Self {
        Status(status.name())
    }
}

/// One of an agent's own details of its last `act` (`last_solve`'s other keys).
#[derive(Debug, Clone, PartialEq)]
pub enum Detail {
    /// A number.
    Real(f64),
    /// A count.
    Count(usize),
    /// A flag.
    Flag(bool),
    /// A pair, e.g. a world-frame vector.
    Pair([f64; 2]),
    /// A name.
    Name(String),
}

/// What the last `act` did, common to every agent.
#[derive(Debug, Clone, Copy, PartialEq)]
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
