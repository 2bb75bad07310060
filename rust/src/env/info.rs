//! The step-info schema: what a step reports besides the observation, declared once.
//!
//! [`StepInfo`] holds one step's values; [`COLUMNS`] names each column with its dtype, unit and
//! doc, and [`StepInfo::f64_row`] / [`StepInfo::bool_row`] / [`StepInfo::int_row`] give the
//! values in that order. The single env's `info` dict, the vector env's info arrays (one
//! (n, width) block per dtype, a column view per key), `run_episode`'s record and the
//! harness's record are all built by walking these, so adding a column is one line in
//! `info_schema!` plus its computation.

use serde::{Deserialize, Serialize};

use super::reward::RewardTerms;
use super::termination::EndReason;

/// What one step reports besides the observation.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StepInfo {
    /// Simulation time since reset (s).
    pub time: f64,
    /// Distance from the fish to the time-indexed reference point p_ref(t) (m).
    pub tracking_error: f64,
    /// Signed distance to the path (> 0: left of the direction of travel) (m).
    pub cross_track_error: f64,
    /// s_fish − s_ref(t) along the path (m).
    pub along_track_error: f64,
    /// Arc length travelled along the path since reset (m), unwrapped on closed paths.
    pub progress: f64,
    /// Smallest fish-centre-to-obstacle-centre distance (m); +inf without obstacles.
    pub min_obstacle_distance: f64,
    /// The fish is inside the safety distance of some obstacle this step.
    pub safety_violation: bool,
    /// Steps with a safety violation since reset.
    pub safety_violations: u32,
    /// The reward and its terms.
    pub reward: RewardTerms,
    /// Why the episode ended, if it did at this step.
    pub end_reason: Option<EndReason>,
    /// The (clipped) acceleration commanded (m/s²).
    pub acceleration: [f64; 2],
    /// The water's velocity at the fish (world frame, m/s); [0, 0] in calm water.
    pub current: [f64; 2],
}

impl StepInfo {
    /// The constraint cost of safe RL: 1 on a safety violation, else 0.
    pub fn cost(&self) -> f64 {
        if self.safety_violation {
            1.0
        } else {
            0.0
        }
    }

    /// (terminated, truncated) in Gymnasium's sense.
    pub fn flags(&self) -> (bool, bool) {
        match self.end_reason {
            Some(reason) => (reason.is_termination(), !reason.is_termination()),
            None => (false, false),
        }
    }
}

/// The numpy dtype of an info column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dtype {
    /// float64.
    F64,
    /// bool.
    Bool,
    /// int64.
    I64,
    /// A name (str; the vector env keeps a uint8 code beside it).
    Str,
}

impl Dtype {
    /// numpy's name of the dtype ("str" for names: a str per step, an object array of them in
    /// a vector env).
    pub fn name(self) -> &'static str {
        match self {
            Dtype::F64 => "float64",
            Dtype::Bool => "bool",
            Dtype::I64 => "int64",
            Dtype::Str => "str",
        }
    }
}

/// How many values a column has per step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Width {
    /// One.
    One,
    /// One per obstacle slot ([`crate::scenario::ScenarioConfig::obstacle_slots`]).
    PerObstacle,
    /// Two (x, y) per obstacle slot, present only when obstacles can move
    /// ([`crate::scenario::ScenarioConfig::has_moving_obstacles`]).
    PerMovingObstacle,
}

impl Width {
    /// Its name in `info_columns()`: "one", "per_obstacle", "per_moving_obstacle".
    pub fn name(self) -> &'static str {
        match self {
            Width::One => "one",
            Width::PerObstacle => "per_obstacle",
            Width::PerMovingObstacle => "per_moving_obstacle",
        }
    }
}

/// One info column.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Column {
    /// The `info` key.
    pub name: &'static str,
    /// Its dtype.
    pub dtype: Dtype,
    /// Values per step.
    pub width: Width,
    /// Unit ("" when dimensionless).
    pub unit: &'static str,
    /// What it is.
    pub doc: &'static str,
}

/// Declares the scalar columns of each dtype once: names, docs and the value of each.
macro_rules! info_schema {
    (
        f64 { $($f:ident [$fu:literal] $fd:literal = |$fi:ident| $fe:expr;)* }
        bool { $($b:ident [$bu:literal] $bd:literal = |$bi:ident| $be:expr;)* }
        int { $($n:ident [$nu:literal] $nd:literal = |$ni:ident| $ne:expr;)* }
    ) => {
        /// Names of the float64 columns, in [`StepInfo::f64_row`] order.
        pub const F64_NAMES: &[&str] = &[$(stringify!($f)),*];
        /// Names of the bool columns, in [`StepInfo::bool_row`] order.
        pub const BOOL_NAMES: &[&str] = &[$(stringify!($b)),*];
        /// Names of the int64 columns, in [`StepInfo::int_row`] order.
        pub const INT_NAMES: &[&str] = &[$(stringify!($n)),*];
        /// Number of float64 columns.
        pub const N_F64: usize = F64_NAMES.len();
        /// Number of bool columns.
        pub const N_BOOL: usize = BOOL_NAMES.len();
        /// Number of int64 columns.
        pub const N_INT: usize = INT_NAMES.len();

        /// Every info column: the scalar ones by dtype, then the per-obstacle distances, the
        /// moving obstacles' positions and velocities, and the end reason.
        pub const COLUMNS: &[Column] = &[
            $(Column { name: stringify!($f), dtype: Dtype::F64, width: Width::One, unit: $fu, doc: $fd },)*
            $(Column { name: stringify!($b), dtype: Dtype::Bool, width: Width::One, unit: $bu, doc: $bd },)*
            $(Column { name: stringify!($n), dtype: Dtype::I64, width: Width::One, unit: $nu, doc: $nd },)*
            Column {
                name: "obstacle_distances",
                dtype: Dtype::F64,
                width: Width::PerObstacle,
                unit: "m",
                doc: "distance from the fish to each obstacle centre, one entry per obstacle \
                      slot (+inf for unused slots)",
            },
            Column {
                name: "obstacle_positions",
                dtype: Dtype::F64,
                width: Width::PerMovingObstacle,
                unit: "m",
                doc: "where each obstacle's centre is (x, y), one row per obstacle slot (+inf \
                      for unused slots); only when obstacles can move",
            },
            Column {
                name: "obstacle_velocities",
                dtype: Dtype::F64,
                width: Width::PerMovingObstacle,
                unit: "m/s",
                doc: "each obstacle centre's velocity (vx, vy), one row per obstacle slot (0 \
                      for unused slots); only when obstacles can move",
            },
            Column {
                name: "end_reason",
                dtype: Dtype::Str,
                width: Width::One,
                unit: "",
                doc: "why the episode ended at this step: collision, goal, lost_track, \
                      diverged, time_limit (\"\" while running)",
            },
        ];

        impl StepInfo {
            /// The float64 columns' values, in [`F64_NAMES`] order.
            #[inline]
            pub fn f64_row(&self) -> [f64; N_F64] {
                [$({ let $fi = self; $fe }),*]
            }

            /// The bool columns' values, in [`BOOL_NAMES`] order.
            #[inline]
            pub fn bool_row(&self) -> [bool; N_BOOL] {
                [$({ let $bi = self; $be }),*]
            }

            /// The int64 columns' values, in [`INT_NAMES`] order.
            #[inline]
            pub fn int_row(&self) -> [i64; N_INT] {
                [$({ let $ni = self; $ne }),*]
            }
        }
    };
}

info_schema! {
    f64 {
        tracking_error ["m"] "distance from the fish to the time-indexed reference p_ref(t)"
            = |i| i.tracking_error;
        cross_track_error ["m"] "signed distance to the path (> 0: left of the direction of travel)"
            = |i| i.cross_track_error;
        along_track_error ["m"] "s_fish - s_ref(t) along the path (> 0: ahead)"
            = |i| i.along_track_error;
        progress ["m"] "arc length travelled along the path since reset, unwrapped on loops"
            = |i| i.progress;
        time ["s"] "simulation time since reset" = |i| i.time;
        cost [""] "1 on a safety violation, else 0: the constraint cost of safe RL"
            = |i| i.cost();
        reward_tracking [""] "the reward's tracking term, -w_track e_ref²"
            = |i| i.reward.tracking;
        reward_effort [""] "the reward's effort term, -w_effort |a/a_max|²"
            = |i| i.reward.effort;
        reward_obstacle [""] "the reward's obstacle term, -w_obs sum J_obs (Eq. 19)"
            = |i| i.reward.obstacle;
        reward_progress [""] "the reward's progress term, w_progress ds"
            = |i| i.reward.progress;
        reward_terminal [""] "the terminal penalty or bonus" = |i| i.reward.terminal;
        current_x ["m/s"] "the water's velocity at the fish, world X component (0 in calm water)"
            = |i| i.current[0];
        current_y ["m/s"] "the water's velocity at the fish, world Y component (0 in calm water)"
            = |i| i.current[1];
    }
    bool {
        safety_violation [""] "the fish is inside the safety distance of some obstacle"
            = |i| i.safety_violation;
    }
    int {
        safety_violations [""] "steps with a safety violation since reset"
            = |i| i.safety_violations as i64;
    }
}

/// The column called `name`.
pub fn column(name: &str) -> Option<&'static Column> {
    COLUMNS.iter().find(|c| c.name == name)
}

/// One column of the per-obstacle info block: its `info` key and where its numbers sit in
/// each slot's row.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct BlockColumn {
    /// The `info` key (a [`COLUMNS`] entry).
    pub name: &'static str,
    /// The first of its numbers in a slot's row.
    pub offset: usize,
    /// Its numbers per slot: 1, or 2 for (x, y).
    pub len: usize,
}

/// The per-obstacle info block's layout, one row per obstacle slot: the distance (m) and,
/// when obstacles can move, the centre (x, y, m) and velocity (vx, vy, m/s). Every view of
/// the block (the single env's info, episode records, the vector env's arrays and its final
/// infos) reads the offsets from here.
pub const OBSTACLE_BLOCK: &[BlockColumn] = &[
    BlockColumn { name: "obstacle_distances", offset: 0, len: 1 },
    BlockColumn { name: "obstacle_positions", offset: 1, len: 2 },
    BlockColumn { name: "obstacle_velocities", offset: 3, len: 2 },
];

/// Numbers per obstacle slot in the info block when obstacles can move.
pub const MOVING_OBSTACLE_INFO: usize = 5;

/// The block's columns at `width` numbers per slot (1: the distance alone; obstacles at rest).
pub fn obstacle_block(width: usize) -> impl Iterator<Item = &'static BlockColumn> {
    OBSTACLE_BLOCK.iter().filter(move |c| c.offset + c.len <= width)
}

/// Column `column`'s numbers of every row of `block` (rows of `width`), flattened.
pub fn block_part(block: &[f64], width: usize, column: &BlockColumn) -> Vec<f64> {
    let range = column.offset..column.offset + column.len;
    block.chunks_exact(width).flat_map(|r| r[range.clone()].iter().copied()).collect()
}

#[cfg(test)]
mod block_tests {
    use super::*;

    #[test]
    fn the_obstacle_block_tiles_its_rows_and_names_schema_columns() {
        let mut next = 0;
        for c in OBSTACLE_BLOCK {
            assert_eq!(c.offset, next, "{c:?}");
            assert!(column(c.name).is_some(), "{} is no info column", c.name);
            next += c.len;
        }
        assert_eq!(next, MOVING_OBSTACLE_INFO);
        assert_eq!(obstacle_block(1).count(), 1);
    }
}
