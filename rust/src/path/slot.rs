//! A formation slot: the path a fish of a school follows, offset from the school's path, and
//! the clock that keeps it in formation.
//!
//! The school's reference point runs along the base path `P(s)` at `s_ref(t)` ([`Timing`]).
//! A slot with offset (`along`, `across`) in the path frame is the point
//!
//! ```text
//! Q(s_ref(t) + along),   Q(u) = P(u) + across · n(u)      (n: the left normal of P)
//! ```
//!
//! a virtual structure laid along the path: the slot stays `across` to the side of the point
//! `along` ahead of the reference (behind, when negative), through every bend. The slot's own
//! path is `Q` over `u` in [`along`, `along` + L] (on an open path `P` is continued straight
//! beyond its ends), parameterised by its own arc length σ, with σ(u) = ∫ (1 − across·κ(u)) du:
//! a slot on the inside of a bend covers less ground than the reference, one outside more.
//! [`Slot::arc_length`] is σ(`along` + s), the slot's time-indexed reference for a given
//! `s_ref`, and [`Slot::rate`] its dσ/ds, so the slot's reference speed is
//! `rate · ṡ_ref`. Every fish of a school then reaches the end of its own path together.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use super::{Path, PathPoint, GL_W, GL_X};
use crate::error::{num, num_to, Error, Result};

/// Smallest 1 − across·κ accepted along a slot's path: at 0 the offset curve has a cusp, so
/// the bend's radius must exceed |across| by a fifth at least.
const MIN_STRETCH: f64 = 0.2;

/// A formation slot's path and clock (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Slot {
    /// Offset along the path (m; > 0 ahead of the reference).
    pub along: f64,
    /// Offset across the path (m; > 0 to the left of the direction of travel).
    pub across: f64,
    /// The slot's own path, parameterised by its arc length σ.
    pub path: Arc<Path>,
    /// σ at u = `along` + j·`step`, j = 0..: the clock, linear in between.
    clock: Vec<f64>,
    step: f64,
    /// Length of the base path (m) and whether it is closed.
    base_length: f64,
    base_closed: bool,
}

/// The base path at `u`, continued along its end tangents beyond an open path's ends.
fn base_at(base: &Path, u: f64) -> PathPoint {
    let length = base.length();
    if base.is_closed() || (0.0..=length).contains(&u) {
        return base.at(u);
    }
    let (end, beyond) = if u < 0.0 { (base.start(), u) } else { (base.end(), u - length) };
    let (sin, cos) = end.heading.sin_cos();
    PathPoint {
        position: [end.position[0] + beyond * cos, end.position[1] + beyond * sin],
        heading: end.heading,
        curvature: 0.0,
    }
}

impl Slot {
    /// Largest |across| · κ a slot may meet: |across| below 0.8 bend radii.
    pub const MAX_BEND: f64 = 1.0 - MIN_STRETCH;

    /// The slot (`along`, `across`) (m) of `base`. Errors: a non-finite offset (field
    /// "formation"), or `across` too wide for the path's bends (its radius of curvature must
    /// exceed |`across`| / 0.8 everywhere, else the offset path folds over itself).
    pub fn new(base: &Path, along: f64, across: f64) -> Result<Slot> {
        if !(along.is_finite() && across.is_finite()) {
            return Err(Error::config(
                "formation",
                format!("offsets must be finite, got ({}, {}) m", num(along), num(across)),
            ));
        }
        let stretch = |u: f64| 1.0 - across * base_at(base, u).curvature;
        let length = base.length();
        let step = base.spacing();
        let n = base.n_segments();
        let worst = (0..=n)
            .map(|j| (along + j as f64 * step, stretch(along + j as f64 * step)))
            .fold((0.0, f64::INFINITY), |best, (u, k)| if k < best.1 { (u, k) } else { best });
        if worst.1 < MIN_STRETCH {
            let kappa = base_at(base, worst.0).curvature;
            return Err(Error::config(
                "formation",
                format!(
                    "the across offset {} m is too wide for this path: it bends with a \
                     radius of {} m at arc length {} m, and a slot needs a radius above \
                     |across| / {}",
                    num(across),
                    num_to(1.0 / kappa.abs(), 4),
                    num_to(worst.0.rem_euclid(length.max(f64::MIN_POSITIVE)), 4),
                    num(1.0 - MIN_STRETCH)
                ),
            ));
        }
        let curve = |u: f64| {
            let p = base_at(base, u);
            let (sin, cos) = p.heading.sin_cos();
            let k = 1.0 - across * p.curvature;
            (
                [p.position[0] - across * sin, p.position[1] + across * cos],
                [k * cos, k * sin],
                [-k * p.curvature * sin, k * p.curvature * cos],
            )
        };
        let path = Path::from_parametric(curve, along, along + length, base.is_closed(), step)?;
        // σ(u) by the same rule the path's own length uses, scaled onto it exactly.
        let mut clock = Vec::with_capacity(n + 1);
        let mut sigma = 0.0;
        clock.push(0.0);
        for j in 0..n {
            let (a, b) = (along + j as f64 * step, along + (j + 1) as f64 * step);
            let (m, h) = (0.5 * (a + b), 0.5 * (b - a));
            sigma += h * GL_X.iter().zip(GL_W).map(|(x, w)| w * stretch(m + h * x)).sum::<f64>();
            clock.push(sigma);
        }
        let scale = path.length() / sigma;
        clock.iter_mut().for_each(|c| *c *= scale);
        Ok(Slot {
            along,
            across,
            path: Arc::new(path),
            clock,
            step,
            base_length: length,
            base_closed: base.is_closed(),
        })
    }

    /// The clock's segment and fraction at reference arc length `s` (within one lap).
    #[inline]
    fn locate(&self, s: f64) -> (usize, f64) {
        let x = (s / self.step).max(0.0);
        let last = self.clock.len() - 2;
        let j = (x as usize).min(last);
        (j, (x - j as f64).min(1.0))
    }

    /// σ: the slot's reference arc length on its own path (m) when the school's reference is
    /// at `s` on the base path (an open path's clamped to its end; unwrapped on a closed one).
    #[inline]
    pub fn arc_length(&self, s: f64) -> f64 {
        let (laps, s) = if self.base_closed {
            let laps = (s / self.base_length).floor();
            (laps, s - laps * self.base_length)
        } else {
            (0.0, s.min(self.base_length))
        };
        let (j, f) = self.locate(s);
        let sigma = self.clock[j] + f * (self.clock[j + 1] - self.clock[j]);
        laps * self.path.length() + sigma
    }

    /// dσ/ds at reference arc length `s`: the slot's speed over the reference's.
    #[inline]
    pub fn rate(&self, s: f64) -> f64 {
        let s = if self.base_closed { s.rem_euclid(self.base_length) } else { s };
        let (j, _) = self.locate(s);
        (self.clock[j + 1] - self.clock[j]) / self.step
    }

    /// Checks a decoded slot: a valid path and a clock of one increasing entry per base
    /// sample ending at the path's length.
    pub fn validate(&self) -> Result<()> {
        self.path.validate()?;
        let ok = self.clock.len() >= 2
            && self.step > 0.0
            && self.base_length > 0.0
            && self.clock[0] == 0.0
            && self.clock.windows(2).all(|w| w[1] > w[0])
            && (self.clock[self.clock.len() - 1] - self.path.length()).abs()
                <= 1e-9 * self.path.length();
        match ok && self.along.is_finite() && self.across.is_finite() {
            true => Ok(()),
            false => Err(Error::config("slot", "the clock does not fit the slot's path")),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_slot_inside_a_circle_is_a_smaller_circle_on_the_same_clock() {
        let base = Path::circle([5.0, 5.0], 3.0).unwrap();
        let slot = Slot::new(&base, -0.5, 1.0).unwrap();
        let expected = 2.0 * std::f64::consts::PI * 2.0;
        assert!((slot.path.length() - expected).abs() < 1e-3, "{}", slot.path.length());
        for s in [0.0, 1.0, 7.5, 18.0, 30.0] {
            // The slot's point sits `across` inside the point `along` ahead of the reference.
            let u = s - 0.5;
            let p = base.at(u);
            let (sin, cos) = p.heading.sin_cos();
            let want = [p.position[0] - sin, p.position[1] + cos];
            let got = slot.path.at(slot.arc_length(s)).position;
            let err = (got[0] - want[0]).hypot(got[1] - want[1]);
            assert!(err < 1e-3, "s = {s}: {got:?} vs {want:?}");
            assert!((slot.rate(s) - 2.0 / 3.0).abs() < 1e-6, "{}", slot.rate(s));
        }
    }

    #[test]
    fn an_open_path_is_continued_straight_for_a_slot_ahead_or_behind() {
        let base = Path::s_curve();
        for along in [-1.0, 0.7] {
            let slot = Slot::new(&base, along, 0.2).unwrap();
            assert_eq!(slot.arc_length(0.0), 0.0);
            let end = slot.arc_length(base.length());
            assert!((end - slot.path.length()).abs() < 1e-9);
            assert_eq!(slot.arc_length(base.length() + 5.0), end, "clamped at the end");
        }
    }

    #[test]
    fn too_wide_an_offset_for_the_bends_is_refused_by_name() {
        let base = Path::circle([0.0, 0.0], 1.0).unwrap();
        let err = Slot::new(&base, 0.0, 0.9).unwrap_err().to_string();
        assert!(err.contains("formation") && err.contains("radius"), "{err}");
        assert!(Slot::new(&base, 0.0, -3.0).is_ok(), "outside a bend is always fine");
        assert!(Slot::new(&base, f64::NAN, 0.0).is_err());
    }
}
