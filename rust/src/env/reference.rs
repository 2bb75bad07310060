//! The time-indexed reference as the observation sees it, and a per-step table of it for
//! fixed paths.
//!
//! On a fixed path the reference depends on time alone, and time on the step count alone
//! (`time` is `dt` added once per step since reset), so every env of a batch, in every
//! episode, looks up the same values at the same step. [`ReferenceTable`] computes them once
//! per config, with the same code and the same time accumulation as a step, and is shared by
//! every clone of the env: a step reads one row instead of evaluating six path lookups.

use super::observation::{LOOKAHEAD_STEP, N_LOOKAHEAD};
use crate::scenario::Scenario;

/// Largest table kept (rows of 112 bytes): longer episodes compute their later steps directly.
const MAX_ROWS: usize = 16_384;

/// The reference at one time t.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ReferencePoints {
    /// s_ref(t): arc length of the reference (m), clamped to an open path's length.
    pub arc_length: f64,
    /// p_ref(t) (m).
    pub position: [f64; 2],
    /// p_ref(t + k·LOOKAHEAD_STEP), k = 1..=N_LOOKAHEAD (m).
    pub lookahead: [[f64; 2]; N_LOOKAHEAD],
}

/// Arc length of the time-indexed reference at time `t` (clamped on open paths).
#[inline]
pub(crate) fn reference_arc_length(scenario: &Scenario, t: f64) -> f64 {
    crate::path::reference_arc_length(&scenario.path, &scenario.timing, scenario.slot.as_deref(), t)
}

impl ReferencePoints {
    /// The reference of `scenario` at time `t`.
    pub(crate) fn at(scenario: &Scenario, t: f64) -> Self {
        let path = &scenario.path;
        let arc_length = reference_arc_length(scenario, t);
        let mut lookahead = [[0.0; 2]; N_LOOKAHEAD];
        for (k, point) in lookahead.iter_mut().enumerate() {
            *point = path
                .position_at(reference_arc_length(scenario, t + (k + 1) as f64 * LOOKAHEAD_STEP));
        }
        ReferencePoints { arc_length, position: path.position_at(arc_length), lookahead }
    }
}

/// [`ReferencePoints`] at each step of an episode on a fixed path, keyed by the step count
/// and the time it reached.
pub(crate) struct ReferenceTable {
    rows: Vec<(f64, ReferencePoints)>,
}

impl std::fmt::Debug for ReferenceTable {
    // Thousands of rows: a printed env shows how many, not each.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReferenceTable").field("rows", &self.rows.len()).finish()
    }
}

impl ReferenceTable {
    /// The rows for steps 0..=max_episode_steps (at most [`MAX_ROWS`]) of `scenario`, with
    /// time accumulated exactly as a step accumulates it.
    pub(crate) fn new(scenario: &Scenario) -> Self {
        let n = (scenario.max_episode_steps + 1).min(MAX_ROWS);
        let mut rows = Vec::with_capacity(n);
        let mut time = 0.0;
        for _ in 0..n {
            rows.push((time, ReferencePoints::at(scenario, time)));
            time += scenario.config.dt;
        }
        ReferenceTable { rows }
    }

    /// Heap bytes of the rows.
    pub(crate) fn heap_bytes(&self) -> usize {
        self.rows.capacity() * std::mem::size_of::<(f64, ReferencePoints)>()
    }

    /// The row of step `steps` if it was computed for this exact `time` (else `None`: compute).
    #[inline]
    pub(crate) fn get(&self, steps: usize, time: f64) -> Option<&ReferencePoints> {
        match self.rows.get(steps) {
            Some((t, points)) if *t == time => Some(points),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::FishEnv;
    use crate::scenario::ScenarioConfig;

    /// Every step of an episode finds its row (time accumulated as the table accumulates it),
    /// and the row is what the direct computation gives, bit for bit.
    #[test]
    fn every_step_of_a_fixed_path_episode_reads_its_row() {
        for name in ["SCurve", "Cloverleaf", "CircleObstacles", "Track"] {
            let mut env = FishEnv::new(ScenarioConfig::preset(name).unwrap()).unwrap();
            let table = env.reference_table.clone().expect("fixed paths get a table");
            let mut obs = [0.0f32; crate::env::OBS_DIM];
            env.reset(Some(1)).unwrap();
            let mut steps = 0;
            loop {
                let scenario = env.scenario().unwrap();
                let row = table.get(env.steps(), env.time());
                assert_eq!(row, Some(&ReferencePoints::at(scenario, env.time())), "{name} {steps}");
                let info = env.step([0.3, 0.0], &mut obs).unwrap();
                steps += 1;
                if info.end_reason.is_some() {
                    break;
                }
            }
            assert!(steps > 50, "{name}: {steps} steps");
        }
        let random = FishEnv::new(ScenarioConfig::preset("RandomTrack").unwrap()).unwrap();
        assert!(random.reference_table.is_none(), "a random track changes every reset");
    }

    #[test]
    fn a_restored_env_has_its_table_again() {
        let mut env = FishEnv::new(ScenarioConfig::preset("Cloverleaf").unwrap()).unwrap();
        for reset in [false, true] {
            if reset {
                env.reset(Some(0)).unwrap();
            }
            let copy = FishEnv::from_snapshot(&env.snapshot()).unwrap();
            let (table, original) = (copy.reference_table.unwrap(), env.reference_table.clone());
            assert_eq!(table.rows, original.unwrap().rows, "after reset: {reset}");
        }
    }

    #[test]
    fn a_row_kept_for_another_time_is_not_used() {
        let env = FishEnv::new(ScenarioConfig::preset("SCurve").unwrap()).unwrap();
        let table = env.reference_table.unwrap();
        assert!(table.get(0, 0.0).is_some());
        assert!(table.get(1, 0.0).is_none());
        assert!(table.get(usize::MAX, 0.0).is_none());
    }
}
