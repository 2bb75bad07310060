//! Angles: the one wrapping into (-π, π] that the model, the paths and the agents share.

use std::f64::consts::PI;

/// Wraps any finite angle into (-π, π]; an angle already inside is returned unchanged.
#[inline]
pub fn wrap(angle: f64) -> f64 {
    if angle > -PI && angle <= PI {
        return angle;
    }
    wrap_always(angle)
}

/// [`wrap`] without its early return: the formula applied to every angle, so an angle already
/// inside comes back rounded by up to half an ulp of π (about 2e-16 rad). The path samples'
/// heading steps are built with it; using [`wrap`] there would move those last bits and with
/// them the agents' actions (pinned by `rust/tests/agent_hashes.rs`), so it stays until a
/// version bump may change them.
#[inline]
pub fn wrap_always(angle: f64) -> f64 {
    let wrapped = (angle + PI).rem_euclid(2.0 * PI) - PI;
    if wrapped <= -PI {
        wrapped + 2.0 * PI
    } else {
        wrapped
    }
}

/// [`wrap`] for an angle at most one turn outside (-π, π]: one compare and add, no division
/// (the per-step interpolation of path headings).
#[inline]
pub fn wrap_once(angle: f64) -> f64 {
    if angle > PI {
        angle - 2.0 * PI
    } else if angle <= -PI {
        angle + 2.0 * PI
    } else {
        angle
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_lands_in_range_by_whole_turns() {
        for &a in &[0.0, PI, -PI, 3.0 * PI, -3.0 * PI, 7.0, -7.0, 1e-300, 1e6] {
            let w = wrap(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            let turns = (a - w) / (2.0 * PI);
            assert!((turns - turns.round()).abs() < 1e-6, "{a} -> {w}");
        }
        assert_eq!(wrap(0.25), 0.25, "inside: unchanged, bit for bit");
        for &a in &[0.25, 3.0 * PI, -7.0, PI] {
            assert!((wrap_always(a) - wrap(a)).abs() < 1e-15, "{a}");
        }
        assert_eq!(wrap_once(PI + 0.1), PI + 0.1 - 2.0 * PI);
        assert_eq!(wrap_once(-PI), PI);
    }
}
