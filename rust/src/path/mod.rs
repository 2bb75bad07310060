//! Reference paths: arc-length parameterised planar curves, open or closed.
//!
//! A [`Path`] is stored as samples uniformly spaced in arc length `s` (spacing
//! [`Path::spacing`], default [`DEFAULT_SPACING`] = 0.02 m). Each sample holds the exact
//! position of the underlying curve at its arc length and the analytic heading and signed
//! curvature there (computed from the curve's first and second derivatives, not from finite
//! differences). Between samples, [`Path::at`] interpolates linearly, so the path as seen by
//! every consumer (lookup, projection, rendering) is the polyline through the samples; with
//! 0.02 m spacing and |curvature| <= 1.5 1/m that polyline lies within
//! `kappa * ds^2 / 8 < 1e-4` m of the true curve.
//!
//! Conventions: positions in metres in the world frame, `heading` in radians in (-pi, pi]
//! (`atan2` of the tangent), `curvature` in 1/m, positive when the path turns left
//! (counter-clockwise). A position's `signed_distance` to the path is positive when it lies
//! left of the direction of travel.
//!
//! Constructors: [`Path::from_parametric`] (any smooth parametric curve), [`Path::spline`]
//! (C2 cubic spline through waypoints), the paper presets [`Path::s_curve`],
//! [`Path::cloverleaf`], [`Path::circle`] (see `curves.rs` for their equations) and
//! [`Path::random_track`] (seeded random tracks, see [`RandomTrackConfig`]). [`Timing`] turns a
//! path into a time-indexed reference `s(t)`.
//!
//! `at` and `project_near` are O(1) / O(segments walked) and allocate nothing, so an
//! environment can call them every step.

use serde::{Deserialize, Serialize};
mod build;
mod curves;
mod project;
mod random;
mod slot;
mod spline;
mod timing;

use build::{GL_W, GL_X};
pub use random::RandomTrackConfig;
pub use slot::Slot;
pub use timing::Timing;

use crate::angle::{wrap_always, wrap_once};
use crate::error::{check_positive, Error, Result};

/// Default arc-length spacing of the samples (m), used by the presets, [`Path::spline`] and
/// [`RandomTrackConfig::default`].
pub const DEFAULT_SPACING: f64 = 0.02;

/// Largest number of segments a path may have (guards against absurdly small spacings).
pub const MAX_SEGMENTS: usize = 1_000_000;

/// Largest accepted spacing (m).
const MAX_SPACING: f64 = 1.0e3;

/// s_ref(t): arc length of the time-indexed reference on `path` at time `t` (m): `timing`'s,
/// clamped to an open path's length; for a formation slot, the slot's clock at it
/// ([`Slot::arc_length`]).
#[inline]
pub fn reference_arc_length(path: &Path, timing: &Timing, slot: Option<&Slot>, t: f64) -> f64 {
    let s = timing.arc_length_at(t);
    match slot {
        Some(slot) => slot.arc_length(s),
        None if path.is_closed() => s,
        None => s.min(path.length()),
    }
}

/// ṡ_ref(t): the reference's speed along `path` at time `t` (m/s): `timing`'s, times a
/// formation slot's [`Slot::rate`]; 0 once an open path's reference has stopped at its end.
#[inline]
pub fn reference_speed(path: &Path, timing: &Timing, slot: Option<&Slot>, t: f64) -> f64 {
    let s = reference_arc_length(path, timing, slot, t);
    if !path.is_closed() && s >= path.length() {
        return 0.0;
    }
    match slot {
        Some(slot) => timing.speed_at(t) * slot.rate(timing.arc_length_at(t)),
        None => timing.speed_at(t),
    }
}

/// A point of the path at arc length s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// Position (m).
    pub position: [f64; 2],
    /// Tangent direction (rad, in (-pi, pi], `atan2(dy, dx)`).
    pub heading: f64,
    /// Signed curvature (1/m), > 0 when turning left (counter-clockwise).
    pub curvature: f64,
}

/// Result of projecting a position onto the path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Arc length of the nearest point, in [0, length] (closed paths: [0, length)).
    pub s: f64,
    /// The nearest point of the path.
    pub point: PathPoint,
    /// Distance from the position to `point` (m, >= 0).
    pub distance: f64,
    /// `distance` with a sign: > 0 when the position lies left of the direction of travel.
    pub signed_distance: f64,
    /// (cos, sin) of `point.heading`: the unit tangent there (within a few ulps of
    /// `point.heading.sin_cos()`, without computing it).
    pub tangent: [f64; 2],
}

/// One stored sample (64 bytes: one cache line). `dheading` is the shortest signed heading
/// change to the next sample, `inv_chord2` is 1 / |p_{i+1} - p_i|^2 (0 for a degenerate
/// chord) and (`sin_heading`, `cos_heading`) the heading's sine and cosine, all precomputed so
/// that lookups and projections do no trigonometry and no division.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Sample {
    x: f64,
    y: f64,
    heading: f64,
    dheading: f64,
    curvature: f64,
    inv_chord2: f64,
    sin_heading: f64,
    cos_heading: f64,
}

impl Sample {
    /// A sample at (x, y) with its heading and curvature, not yet linked to the next.
    fn new(x: f64, y: f64, heading: f64, curvature: f64) -> Self {
        let (sin_heading, cos_heading) = heading.sin_cos();
        Sample {
            x,
            y,
            heading,
            dheading: 0.0,
            curvature,
            inv_chord2: 0.0,
            sin_heading,
            cos_heading,
        }
    }

    /// This sample with the heading change and the inverse squared chord of its segment to
    /// `next`.
    fn linked(self, next: &Sample) -> Self {
        let (ex, ey) = (next.x - self.x, next.y - self.y);
        let c2 = ex * ex + ey * ey;
        Sample {
            dheading: wrap_always(next.heading - self.heading),
            inv_chord2: if c2 > 0.0 { 1.0 / c2 } else { 0.0 },
            ..self
        }
    }
}

/// An arc-length parameterised planar curve, open or closed, stored as samples uniformly
/// spaced in arc length.
///
/// Invariants ([`Path::validate`]): at least 2 samples; sample `i` lies at arc length
/// `i * spacing`; the last sample lies at `length`; for a closed path the last sample is an
/// exact copy of the first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Path {
    samples: Vec<Sample>,
    ds: f64,
    inv_ds: f64,
    length: f64,
    closed: bool,
}

// Five-point Gauss-Legendre rule on [-1, 1].
#[inline]
pub(super) fn norm2(v: [f64; 2]) -> f64 {
    // Not `hypot`: its overflow guard costs ~4x, and path coordinates are bounded.
    (v[0] * v[0] + v[1] * v[1]).sqrt()
}

impl Path {
    /// Total arc length (m).
    #[inline]
    pub fn length(&self) -> f64 {
        self.length
    }

    /// Whether the path is a closed loop (arc lengths wrap modulo [`Path::length`]).
    #[inline]
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// Arc-length spacing of the samples (m).
    #[inline]
    pub fn spacing(&self) -> f64 {
        self.ds
    }

    /// Number of segments between samples (`positions().count() - 1`).
    #[inline]
    pub fn n_segments(&self) -> usize {
        self.samples.len() - 1
    }

    /// The samples' positions (for rendering and plots); sample `i` lies at arc length
    /// `i * spacing()`. A closed path repeats its first position at the end.
    pub fn positions(&self) -> impl Iterator<Item = [f64; 2]> + '_ {
        self.samples.iter().map(|s| [s.x, s.y])
    }

    /// Heap memory of the samples (bytes).
    pub fn heap_bytes(&self) -> usize {
        self.samples.capacity() * std::mem::size_of::<Sample>()
    }

    /// Largest |curvature| over the samples (1/m).
    pub fn max_curvature(&self) -> f64 {
        self.samples.iter().fold(0.0, |m: f64, s| m.max(s.curvature.abs()))
    }

    /// Maps an arc length to (segment index, fraction in [0, 1]).
    #[inline]
    fn locate(&self, s: f64) -> (usize, f64) {
        let n = self.samples.len() - 1;
        let s = if s.is_finite() { s } else { 0.0 };
        let s = if self.closed {
            // Cheap wraps for the common cases (at most one lap off), `rem_euclid` otherwise.
            if s >= 0.0 && s < self.length {
                s
            } else if s >= self.length && s < 2.0 * self.length {
                s - self.length
            } else if s < 0.0 && s >= -self.length {
                s + self.length
            } else {
                s.rem_euclid(self.length)
            }
        } else {
            s.clamp(0.0, self.length)
        };
        let x = s * self.inv_ds;
        // Through i64, not usize: x86-64 converts f64 <-> i64 in one instruction, f64 <-> u64 in
        // ~15. The cast saturates (0 <= x <= MAX_SEGMENTS here); `min` keeps s == length in the
        // last segment.
        let i = (x as i64).min(n as i64 - 1);
        let f = (x - i as f64).clamp(0.0, 1.0);
        let i = i as usize;
        (i, f)
    }

    /// Point at fraction `f` of segment `i` (caller guarantees `i < n_segments()`).
    #[inline]
    fn interpolate(&self, i: usize, f: f64) -> PathPoint {
        let a = &self.samples[i];
        let b = &self.samples[i + 1];
        PathPoint {
            position: [a.x + f * (b.x - a.x), a.y + f * (b.y - a.y)],
            heading: wrap_once(a.heading + f * a.dheading),
            curvature: a.curvature + f * (b.curvature - a.curvature),
        }
    }

    /// Point at arc length `s`: open paths clamp `s` to `[0, length]`, closed paths wrap it
    /// modulo `length`; a non-finite `s` is treated as 0. Position and curvature are
    /// interpolated linearly between the two neighbouring samples, heading along the shorter
    /// angle. O(1), no allocation.
    #[inline]
    pub fn at(&self, s: f64) -> PathPoint {
        let (i, f) = self.locate(s);
        self.interpolate(i, f)
    }

    /// Position at arc length `s` (m): [`Path::at`]'s position without its heading and
    /// curvature, for callers that need only where the path is.
    #[inline(always)]
    pub fn position_at(&self, s: f64) -> [f64; 2] {
        let (i, f) = self.locate(s);
        let a = &self.samples[i];
        let b = &self.samples[i + 1];
        [a.x + f * (b.x - a.x), a.y + f * (b.y - a.y)]
    }

    /// First point (s = 0).
    pub fn start(&self) -> PathPoint {
        self.at(0.0)
    }

    /// Last point (s = length; for a closed path the same as [`Path::start`]).
    pub fn end(&self) -> PathPoint {
        self.interpolate(self.samples.len() - 2, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_line() {
        let p = Path::from_parametric(|t| ([t, 0.0], [1.0, 0.0], [0.0, 0.0]), 0.0, 1.0, false, 0.1)
            .unwrap();
        assert_eq!(p.n_segments(), 10);
        assert!((p.length() - 1.0).abs() < 1e-12);
        let q = p.at(0.55);
        assert!((q.position[0] - 0.55).abs() < 1e-12);
        assert_eq!(p.at(f64::NAN).position, [0.0, 0.0]);
        assert_eq!(p.at(5.0).position, [1.0, 0.0]);
        let pr = p.project_near([0.3, -0.2], 0.9);
        assert!((pr.s - 0.3).abs() < 1e-12);
        assert!((pr.signed_distance + 0.2).abs() < 1e-12);
    }

    use crate::error::field_of;

    #[test]
    fn constructed_paths_validate() {
        let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(5);
        let random = Path::random_track(&mut rng, &RandomTrackConfig::default()).unwrap();
        let spline = Path::spline(&[[0.0, 0.0], [3.0, 1.0], [6.0, 0.0]], false).unwrap();
        let circle = Path::circle([5.0, 5.0], 3.0).unwrap();
        for path in [Path::s_curve(), Path::cloverleaf(), circle, spline, random] {
            path.validate().unwrap();
        }
    }

    /// What a damaged snapshot can hold, each refused naming the field.
    #[test]
    fn broken_invariants_are_refused_naming_the_field() {
        let good = Path::circle([0.0, 0.0], 1.0).unwrap();
        let broken = |change: &dyn Fn(&mut Path)| {
            let mut path = good.clone();
            change(&mut path);
            field_of(path.validate())
        };
        assert_eq!(broken(&|p| p.samples.truncate(1)), "samples");
        assert_eq!(broken(&|p| p.samples.clear()), "samples");
        assert_eq!(broken(&|p| p.samples[3].x = f64::NAN), "samples");
        assert_eq!(broken(&|p| p.samples[3].heading = 4.0), "samples");
        assert_eq!(broken(&|p| p.samples[3].sin_heading += 1e-3), "samples");
        assert_eq!(broken(&|p| p.samples[3].dheading = 0.5), "samples");
        assert_eq!(broken(&|p| p.samples[3].y += 1e-9), "samples");
        assert_eq!(broken(&|p| p.ds = -p.ds), "spacing");
        assert_eq!(broken(&|p| p.inv_ds *= 2.0), "spacing");
        assert_eq!(broken(&|p| p.length *= 1.001), "length");
        assert_eq!(broken(&|p| p.length = f64::NAN), "length");
        // An open path flagged closed: its last sample is not its first.
        let mut open = Path::s_curve();
        open.closed = true;
        assert_eq!(field_of(open.validate()), "closed");
    }
}
