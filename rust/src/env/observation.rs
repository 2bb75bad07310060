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

/// (low, high) of the observation space.
pub fn bounds() -> (Observation, Observation) {
    let mut low = [0.0f32; OBS_DIM];
    let mut high = [0.0f32; OBS_DIM];
    let mut set = |i: usize, lo: f64, hi: f64| {
        low[i] = lo as f32;
        high[i] = hi as f32;
    };
    set(0, -SPEED_BOUND, SPEED_BOUND);
    set(1, -SPEED_BOUND, SPEED_BOUND);
    set(2, -1.0, 1.0);
    set(3, -1.0, 1.0);
    set(4, -ERROR_BOUND, ERROR_BOUND);
    set(5, -ERROR_BOUND, ERROR_BOUND);
    for i in LOOKAHEAD_OFFSET..OBSTACLE_OFFSET {
        set(i, -POSITION_BOUND, POSITION_BOUND);
    }
    for k in 0..N_OBSTACLES {
        let o = OBSTACLE_OFFSET + 4 * k;
        set(o, -POSITION_BOUND, POSITION_BOUND);
        set(o + 1, -POSITION_BOUND, POSITION_BOUND);
        set(o + 2, 0.0, RADIUS_BOUND);
        set(o + 3, 0.0, 1.0);
    }
    set(PROGRESS_INDEX, 0.0, 1.0);
    (low, high)
}

/// Writes `value` clipped to ±`bound` as f32 (NaN becomes 0 so the bound always holds).
#[inline]
pub(crate) fn clipped(value: f64, bound: f64) -> f32 {
    if value.is_nan() {
        0.0
    } else {
        value.clamp(-bound, bound) as f32
    }
}

/// A world-frame offset (dx, dy) expressed in the body frame of a fish with heading (sin ψ, cos ψ).
#[inline]
pub(crate) fn to_body(dx: f64, dy: f64, sin: f64, cos: f64) -> (f64, f64) {
    (cos * dx + sin * dy, -sin * dx + cos * dy)
}
