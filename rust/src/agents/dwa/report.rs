//! What DWA's last `act` did: [`DwaStatus`] and [`DwaReport`].

use serde::{Deserialize, Serialize};

use super::DwaConfig;
use crate::error::{num, Error, Result};

/// How the last action of [`Dwa`] was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum DwaStatus {
    /// `act` has not run since `reset`.
    NotRun,
    /// The best admissible sample, towards the reference.
    Ok,
    /// The best admissible sample, towards the escape goal beside the blocking obstacle.
    Escape,
    /// No sample was admissible: the one with the largest clearance (a fallback).
    FallbackNoAdmissible,
}

impl DwaStatus {
    /// The name reported to Python.
    pub fn name(self) -> &'static str {
        match self {
            DwaStatus::NotRun => "not_run",
            DwaStatus::Ok => "ok",
            DwaStatus::Escape => "escape",
            DwaStatus::FallbackNoAdmissible => "fallback_no_admissible",
        }
    }
}

/// What the last `act` did.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DwaReport {
    /// Samples simulated.
    pub samples: usize,
    /// Samples that kept the required clearance.
    pub admissible: usize,
    /// Whether the escape goal was in use.
    pub escaping: bool,
    /// Whether no sample was admissible (the largest-clearance one was applied).
    pub fallback: bool,
    /// Cost of the applied sample.
    pub cost: f64,
    /// Wall-clock time of `act` (s).
    pub solve_time: f64,
}

impl DwaReport {
    /// Checks the report is one `act` under `config` writes (or the default before it):
    /// n² samples, at most that many admissible, a fallback exactly when none is (with a NaN
    /// cost), a finite non-negative time. Errors name `last_solve.<field>`.
    pub(super) fn validate(&self, config: &DwaConfig) -> Result<()> {
        let bad = |field: &str, message: String| {
            Err(Error::config(format!("last_solve.{field}"), message))
        };
        if self.samples == 0 {
            if *self != DwaReport::default() {
                return bad("samples", "0 (not run) must come with an empty report".into());
            }
            return Ok(());
        }
        let n = config.samples_per_axis;
        if self.samples != n * n || self.admissible > self.samples {
            return bad(
                "samples",
                format!(
                    "must be {n}² with at most as many admissible, got {} and {}",
                    self.samples, self.admissible
                ),
            );
        }
        if self.fallback != (self.admissible == 0) || self.fallback != self.cost.is_nan() {
            return bad(
                "fallback",
                format!(
                    "must be set exactly when no sample is admissible (cost NaN), got {} with \
                     {} admissible and cost {}",
                    self.fallback,
                    self.admissible,
                    num(self.cost)
                ),
            );
        }
        if !(self.solve_time.is_finite() && self.solve_time >= 0.0) {
            return bad(
                "solve_time",
                format!("must be finite and >= 0 s, got {}", num(self.solve_time)),
            );
        }
        Ok(())
    }

    /// The status: not run (no sample yet), else a fallback before an escape before ok.
    pub fn status(&self) -> DwaStatus {
        if self.samples == 0 {
            DwaStatus::NotRun
        } else if self.fallback {
            DwaStatus::FallbackNoAdmissible
        } else if self.escaping {
            DwaStatus::Escape
        } else {
            DwaStatus::Ok
        }
    }
}

impl crate::agents::AgentStatus for DwaStatus {
    fn name(self) -> &'static str {
        DwaStatus::name(self)
    }
}
