//! The outcome of one NMPC step: [`SolveStatus`] (how the action was chosen) and
//! [`SolveReport`] (the status with the solver's counts, time and largest slack).

use clarabel::solver::SolverStatus;
use serde::{Deserialize, Serialize};

use super::NmpcConfig;
use crate::error::{num, Error, Result};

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
    /// Speed-bound slack of the accepted plan (m/s); 0 when the bound holds or is absent.
    pub speed_slack: f64,
    /// The world-frame current (m/s) the step predicted with (`current_model`).
    pub current: [f64; 2],
    /// The body-frame acceleration bias (m/s²) the step predicted with ("estimated" only).
    pub bias: [f64; 2],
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
            speed_slack: 0.0,
            current: [0.0; 2],
            bias: [0.0; 2],
        }
    }
}

impl SolveReport {
    /// Checks the report is one `act` under `config` writes (or the default before it):
    /// 1 to `sqp_iterations` iterations, a fallback exactly for the fallback statuses, a
    /// finite non-negative time and a non-negative slack. Errors name `last_solve.<field>`.
    pub(super) fn validate(&self, config: &NmpcConfig) -> Result<()> {
        let bad = |field: &str, message: String| {
            Err(Error::config(format!("last_solve.{field}"), message))
        };
        if self.status == SolveStatus::NotRun {
            if *self != SolveReport::default() {
                return bad("status", "not_run must come with an empty report".into());
            }
            return Ok(());
        }
        let most = config.sqp_iterations;
        if !(1..=most).contains(&self.sqp_iterations) {
            return bad(
                "sqp_iterations",
                format!("must be in [1, {most}] after an act, got {}", self.sqp_iterations),
            );
        }
        let fallback = matches!(self.status, SolveStatus::ShiftedPlan | SolveStatus::SafeAction);
        if self.fallback != fallback {
            return bad(
                "fallback",
                format!(
                    "must be {fallback} with status {}, got {}",
                    self.status.name(),
                    self.fallback
                ),
            );
        }
        if !(self.solve_time.is_finite() && self.solve_time >= 0.0) {
            return bad(
                "solve_time",
                format!("must be finite and >= 0 s, got {}", num(self.solve_time)),
            );
        }
        if self.max_slack.is_nan() || self.max_slack < 0.0 {
            return bad("max_slack", format!("must be >= 0 m, got {}", num(self.max_slack)));
        }
        if self.speed_slack.is_nan() || self.speed_slack < 0.0 {
            return bad("speed_slack", format!("must be >= 0 m/s, got {}", num(self.speed_slack)));
        }
        if !self.current.iter().chain(&self.bias).all(|x| x.is_finite()) {
            return bad("current", "the disturbance predicted with must be finite".into());
        }
        Ok(())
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

impl crate::agents::AgentStatus for SolveStatus {
    fn name(self) -> &'static str {
        SolveStatus::name(self)
    }
}
