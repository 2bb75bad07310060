//! The outcome of one NMPC step: [`SolveStatus`] (how the action was chosen) and
//! [`SolveReport`] (the status with the solver's counts, time and largest slack).

use clarabel::solver::SolverStatus;
use serde::{Deserialize, Serialize};

/// How the last action was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SolveStatus {
    /// Every QP solved; the action is the optimised plan's first input.
    Solved,
    /// A QP failed (or gave a non-finite solution) after at least one successful SQP
    /// iteration in this step: the last good iterate is used.
    Partial,
    /// No QP succeeded: the previous plan, shifted by one step, is used.
    ShiftedPlan,
    /// No QP succeeded and no previous plan exists: the safe braking action is used.
    SafeAction,
    /// `act` has not run since `reset`.
    NotRun,
}

impl SolveStatus {
    /// The name reported to Python.
    pub fn name(self) -> &'static str {
        match self {
            SolveStatus::Solved => "solved",
            SolveStatus::Partial => "partial",
            SolveStatus::ShiftedPlan => "fallback_shifted_plan",
            SolveStatus::SafeAction => "fallback_safe_action",
            SolveStatus::NotRun => "not_run",
        }
    }
}

/// What the last `act` did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    /// Outcome.
    pub status: SolveStatus,
    /// clarabel's status of the last QP solved in this step.
    #[serde(with = "SolverStatusDef")]
    pub qp_status: SolverStatus,
    /// SQP iterations run (QPs attempted).
    pub sqp_iterations: usize,
    /// Interior-point iterations summed over the QPs.
    pub qp_iterations: u32,
    /// Wall-clock time of the whole `act` (s).
    pub solve_time: f64,
    /// Largest clearance slack of the accepted plan (m); 0 when the constraint holds.
    pub max_slack: f64,
    /// Whether the action came from a fallback.
    pub fallback: bool,
}

impl Default for SolveReport {
    fn default() -> Self {
        SolveReport {
            status: SolveStatus::NotRun,
            qp_status: SolverStatus::Unsolved,
            sqp_iterations: 0,
            qp_iterations: 0,
            solve_time: 0.0,
            max_slack: 0.0,
            fallback: false,
        }
    }
}

/// Mirror of clarabel's `SolverStatus` for serde (clarabel does not derive it).
#[derive(Serialize, Deserialize)]
#[serde(remote = "SolverStatus")]
enum SolverStatusDef {
    Unsolved,
    Solved,
    PrimalInfeasible,
    DualInfeasible,
    AlmostSolved,
    AlmostPrimalInfeasible,
    AlmostDualInfeasible,
    MaxIterations,
    MaxTime,
    NumericalError,
    InsufficientProgress,
    CallbackTerminated,
}
