//! Reference timing: a path's arc length as a function of time.

use crate::error::{Range, Result};
use serde::{Deserialize, Serialize};

/// Largest accepted reference speed (m/s).
const MAX_SPEED: f64 = 20.0;
/// Largest accepted ramp acceleration (m/s^2).
const MAX_ACCELERATION: f64 = 100.0;

/// Reference timing: turns a path into a time-indexed reference `s(t)`.
///
/// The reference speed ramps linearly from 0 at `t = 0` to `speed` with constant acceleration
/// `acceleration` (so a fish starting at rest can keep up), then stays constant:
///
/// ```text
/// T = speed / acceleration                      (ramp time, s)
/// s(t) = 0                                     t <= 0
///      = acceleration t^2 / 2                  0 < t < T
///      = speed T / 2 + speed (t - T)           t >= T
/// ```
///
/// `s(t)` is C1 (continuous with continuous speed) and unbounded; the caller clamps it to an
/// open path's length or wraps it on a closed path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Cruise speed (m/s), in (0, 20].
    pub speed: f64,
    /// Ramp acceleration (m/s^2), in (0, 100]; its configuration field is "speed_ramp".
    pub acceleration: f64,
}

impl Timing {
    /// Allowed cruise speeds (m/s); the lower end keeps the reference's duration (and the
    /// derived step limit) finite.
    pub const SPEED: Range = Range::closed(1e-3, MAX_SPEED);
    /// Allowed ramp accelerations (m/s²).
    pub const ACCELERATION: Range = Range::closed(1e-3, MAX_ACCELERATION);

    /// Validated timing. Errors: "speed" not in (0, 20] m/s, "speed_ramp" (the acceleration)
    /// not in (0, 100] m/s^2.
    pub fn new(speed: f64, acceleration: f64) -> Result<Timing> {
        let t = Timing { speed, acceleration };
        t.validate()?;
        Ok(t)
    }

    /// Checks the fields (they are public, so a struct literal may hold anything).
    pub fn validate(&self) -> Result<()> {
        // Lower bounds keep the reference's duration (and the derived step limit) finite.
        Self::SPEED.check("speed", self.speed, "m/s")?;
        Self::ACCELERATION.check("speed_ramp", self.acceleration, "m/s^2")
    }

    /// Duration of the ramp, `speed / acceleration` (s).
    pub fn ramp_time(&self) -> f64 {
        self.speed / self.acceleration
    }

    /// Arc length covered during the ramp, `speed^2 / (2 acceleration)` (m).
    pub fn ramp_length(&self) -> f64 {
        0.5 * self.speed * self.speed / self.acceleration
    }

    /// Reference arc length `s(t)` (m), see the type's docs; 0 for `t <= 0` and for NaN,
    /// `+inf` for `t = +inf`.
    pub fn arc_length_at(&self, t: f64) -> f64 {
        if t.is_nan() || t <= 0.0 {
            return 0.0;
        }
        let ramp = self.ramp_time();
        if t < ramp {
            0.5 * self.acceleration * t * t
        } else {
            self.ramp_length() + self.speed * (t - ramp)
        }
    }

    /// Reference speed `ds/dt` at time `t` (m/s): 0 for `t <= 0` (and NaN), `acceleration t`
    /// during the ramp, `speed` after it.
    pub fn speed_at(&self, t: f64) -> f64 {
        if t.is_nan() || t <= 0.0 {
            0.0
        } else {
            (self.acceleration * t).min(self.speed)
        }
    }

    /// Time at which the reference has covered arc length `s` (s), the inverse of
    /// [`Timing::arc_length_at`]: 0 for `s <= 0` (and NaN), `sqrt(2 s / acceleration)` within
    /// the ramp, `T + (s - ramp_length) / speed` after it.
    pub fn time_to_cover(&self, s: f64) -> f64 {
        if s.is_nan() || s <= 0.0 {
            return 0.0;
        }
        let ramp_len = self.ramp_length();
        if s < ramp_len {
            (2.0 * s / self.acceleration).sqrt()
        } else {
            self.ramp_time() + (s - ramp_len) / self.speed
        }
    }
}
