//! The observation vector: what a learning agent sees, in float32 with finite bounds.
//!
//! | index | content | unit | bound |
//! |---|---|---|---|
//! | 0, 1 | surge u, sway v | m/s | ±[`SPEED_BOUND`] |
//! | 2, 3 | sin, cos of heading error ψ − ψ_path (path tangent at the projection) | – | ±1 |
//! | 4 | signed cross-track error (> 0: fish left of the path) | m | ±[`ERROR_BOUND`] |
//! | 5 | along-track error s_fish − s_ref(t) (> 0: ahead of the reference) | m | ±[`ERROR_BOUND`] |
//! | 6..16 | reference points p_ref(t + k·[`LOOKAHEAD_STEP`]), k = 1..5, in the body frame (x fwd, y left) | m | ±[`POSITION_BOUND`] |
//! | 16..28 | nearest [`N_OBSTACLES`] obstacles, nearest first: centre (x, y) in the body frame, radius, present flag; padded with (POSITION_BOUND, 0, 0, 0) | m, m, m, – | see [`bounds`] |
//! | 28 | progress s_fish / path length | – | [0, 1] |
//!
//! Every entry is clipped to its bound, so the observation always lies in the space.

use crate::model::{State, U, V};
use crate::obstacles::Obstacle;
use crate::path::Projection;

/// Reference points in the observation.
pub const N_LOOKAHEAD: usize = 5;
/// Time between successive reference points in the observation (s).
pub const LOOKAHEAD_STEP: f64 = 0.4;
/// Obstacles in the observation.
pub const N_OBSTACLES: usize = 3;
/// Bound on the body speeds in the observation (m/s).
pub const SPEED_BOUND: f64 = 5.0;
/// Bound on the cross- and along-track errors in the observation (m).
pub const ERROR_BOUND: f64 = 5.0;
/// Bound on body-frame positions in the observation (m).
pub const POSITION_BOUND: f64 = 10.0;
/// Bound on an obstacle's radius in the observation (m).
pub const RADIUS_BOUND: f64 = 5.0;

/// Index of the first reference point.
pub const LOOKAHEAD_OFFSET: usize = 6;
/// Index of the first obstacle block.
pub const OBSTACLE_OFFSET: usize = LOOKAHEAD_OFFSET + 2 * N_LOOKAHEAD;
/// Index of the progress entry.
pub const PROGRESS_INDEX: usize = OBSTACLE_OFFSET + 4 * N_OBSTACLES;
/// Length of the observation vector.
pub const OBS_DIM: usize = PROGRESS_INDEX + 1;

/// One observation.
pub type Observation = [f32; OBS_DIM];

/// A block of consecutive observation entries: its first index, length, content and unit
/// (the bounds of each entry are [`BOUNDS`]). The docs' observation table is generated from
/// [`ENTRIES`] (`fishenv._core.observation_entries()`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Entry {
    /// Index of the first entry.
    pub first: usize,
    /// Number of entries.
    pub len: usize,
    /// What the entries are.
    pub content: &'static str,
    /// Their unit(s).
    pub unit: &'static str,
}

/// Every block of the observation, in index order, covering all [`OBS_DIM`] entries.
pub const ENTRIES: &[Entry] = &[
    Entry { first: 0, len: 2, content: "surge u, sway v", unit: "m/s" },
    Entry {
        first: 2,
        len: 2,
        content: "sin, cos of the heading error ψ − ψ_path (path tangent at the projection)",
        unit: "–",
    },
    Entry {
        first: 4,
        len: 1,
        content: "signed cross-track error (> 0: left of the path)",
        unit: "m",
    },
    Entry {
        first: 5,
        len: 1,
        content: "along-track error s_fish − s_ref(t) (> 0: ahead of the reference)",
        unit: "m",
    },
    Entry {
        first: LOOKAHEAD_OFFSET,
        len: 2 * N_LOOKAHEAD,
        content: "p_ref(t + 0.4 k s), k = 1…5, in the body frame (x forward, y left)",
        unit: "m",
    },
    Entry {
        first: OBSTACLE_OFFSET,
        len: 4 * N_OBSTACLES,
        content: "the 3 nearest obstacles, nearest first: centre x, y in the body frame, radius, \
                  present flag; padded with (10, 0, 0, 0)",
        unit: "m, m, m, –",
    },
    Entry {
        first: PROGRESS_INDEX,
        len: 1,
        content: "progress: arc length travelled / path length",
        unit: "–",
    },
];

/// (low, high) of every entry (f64): the space's bounds and the clip applied to each entry.
pub(crate) const BOUNDS: ([f64; OBS_DIM], [f64; OBS_DIM]) = {
    let mut low = [0.0; OBS_DIM];
    let mut high = [0.0; OBS_DIM];
    let (mut i, mut k) = (0, 0);
    while i < 2 {
        (low[i], high[i]) = (-SPEED_BOUND, SPEED_BOUND);
        (low[i + 2], high[i + 2]) = (-1.0, 1.0);
        (low[i + 4], high[i + 4]) = (-ERROR_BOUND, ERROR_BOUND);
        i += 1;
    }
    i = LOOKAHEAD_OFFSET;
    while i < OBSTACLE_OFFSET {
        (low[i], high[i]) = (-POSITION_BOUND, POSITION_BOUND);
        i += 1;
    }
    while k < N_OBSTACLES {
        let o = OBSTACLE_OFFSET + 4 * k;
        (low[o], high[o]) = (-POSITION_BOUND, POSITION_BOUND);
        (low[o + 1], high[o + 1]) = (-POSITION_BOUND, POSITION_BOUND);
        (low[o + 2], high[o + 2]) = (0.0, RADIUS_BOUND);
        (low[o + 3], high[o + 3]) = (0.0, 1.0);
        k += 1;
    }
    (low[PROGRESS_INDEX], high[PROGRESS_INDEX]) = (0.0, 1.0);
    (low, high)
};

/// (low, high) of the observation space.
pub fn bounds() -> (Observation, Observation) {
    (BOUNDS.0.map(|b| b as f32), BOUNDS.1.map(|b| b as f32))
}

/// Writes the raw entries in `range` clipped to their [`BOUNDS`] as f32; NaN becomes 0
/// (inside every bound), so the bounds always hold. Written as plain selects over fixed-size
/// arrays so the compiler turns the pass into packed min/max/convert instructions. A step
/// clips each block as soon as it is written, so its raw entries need not stay in registers
/// (or spill) while the next block is computed.
#[inline]
pub(crate) fn clip_range(
    raw: &[f64; OBS_DIM],
    obs: &mut Observation,
    range: std::ops::Range<usize>,
) {
    let (low, high) = &BOUNDS;
    for k in range {
        let v = raw[k];
        let v = if v < low[k] { low[k] } else { v };
        let v = if v > high[k] { high[k] } else { v };
        // NaN passes both selects unchanged.
        obs[k] = if v.is_nan() { 0.0 } else { v as f32 };
    }
}

/// A world-frame offset (dx, dy) expressed in the body frame of a fish with heading (sin ψ, cos ψ).
#[inline]
pub(crate) fn to_body(dx: f64, dy: f64, sin: f64, cos: f64) -> (f64, f64) {
    (cos * dx + sin * dy, -sin * dx + cos * dy)
}

/// The tracking entries 0..16: body speeds, sin/cos of the heading error (from the two
/// headings' sines and cosines: the fish's `heading` = (sin ψ, cos ψ) and the path's tangent),
/// the cross- and along-track errors and the reference points in the body frame.
#[inline]
pub(crate) fn write_tracking(
    raw: &mut [f64; OBS_DIM],
    state: &State,
    heading: (f64, f64),
    projection: &Projection,
    along_track_error: f64,
    lookahead: &[[f64; 2]; N_LOOKAHEAD],
) {
    let (sin, cos) = heading;
    raw[0] = state[U];
    raw[1] = state[V];
    let [tangent_cos, tangent_sin] = projection.tangent;
    raw[2] = sin * tangent_cos - cos * tangent_sin;
    raw[3] = cos * tangent_cos + sin * tangent_sin;
    raw[4] = projection.signed_distance;
    raw[5] = along_track_error;
    let position = [state[crate::model::X], state[crate::model::Y]];
    for (k, p) in lookahead.iter().enumerate() {
        let (bx, by) = to_body(p[0] - position[0], p[1] - position[1], sin, cos);
        (raw[LOOKAHEAD_OFFSET + 2 * k], raw[LOOKAHEAD_OFFSET + 2 * k + 1]) = (bx, by);
    }
}

/// The obstacle entries 16..28: the `nearest` (distance, index into `obstacles`; index
/// `usize::MAX` for an empty slot) in the body frame, radius, present flag; padding
/// (POSITION_BOUND, 0, 0, 0).
#[inline]
pub(crate) fn write_obstacles(
    raw: &mut [f64; OBS_DIM],
    nearest: &[(f64, usize); N_OBSTACLES],
    obstacles: &[Obstacle],
    position: [f64; 2],
    heading: (f64, f64),
) {
    let (sin, cos) = heading;
    for (k, &(_, i)) in nearest.iter().enumerate() {
        let o = OBSTACLE_OFFSET + 4 * k;
        if let Some(ob) = obstacles.get(i) {
            let (bx, by) =
                to_body(ob.centre[0] - position[0], ob.centre[1] - position[1], sin, cos);
            raw[o..o + 4].copy_from_slice(&[bx, by, ob.radius, 1.0]);
        } else {
            raw[o..o + 4].copy_from_slice(&[POSITION_BOUND, 0.0, 0.0, 0.0]);
        }
    }
}
