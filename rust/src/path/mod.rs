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
mod curves;
mod random;
mod slot;
mod spline;
mod timing;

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
const GL_X: [f64; 5] = [
    -0.906_179_845_938_664,
    -0.538_469_310_105_683_1,
    0.0,
    0.538_469_310_105_683_1,
    0.906_179_845_938_664,
];
const GL_W: [f64; 5] = [
    0.236_926_885_056_189_1,
    0.478_628_670_499_366_5,
    0.568_888_888_888_888_9,
    0.478_628_670_499_366_5,
    0.236_926_885_056_189_1,
];

/// Taylor coefficients of sin x / x and cos x in x²: −1/3!, 1/5!, −1/7!, 1/9! and −1/2!, 1/4!,
/// −1/6!, 1/8!, −1/10!.
const SIN_TAYLOR: [f64; 4] = [-1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362_880.0];
const COS_TAYLOR: [f64; 5] = [-0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40_320.0, -1.0 / 3_628_800.0];

#[inline]
pub(super) fn norm2(v: [f64; 2]) -> f64 {
    // Not `hypot`: its overflow guard costs ~4x, and path coordinates are bounded.
    (v[0] * v[0] + v[1] * v[1]).sqrt()
}

impl Path {
    /// From a parametric curve `c(t)`, `t` in `[t0, t1]`, given as a closure returning
    /// `(position, first derivative, second derivative)` with respect to `t`.
    ///
    /// The arc length `s(t) = integral of |c'(t)| dt` is computed with a composite five-point
    /// Gauss-Legendre rule, and the curve is resampled at `n + 1` points uniformly spaced in
    /// arc length, `n = max(1, round(length / spacing))` (so the spacing is `length / n`, close
    /// to `spacing`), by solving `s(t) = k * length / n` for `t` with safeguarded Newton
    /// steps. Each sample stores the exact position `c(t)`, the heading `atan2(y', x')` and the
    /// curvature `(x' y'' - y' x'') / |c'|^3`. Where `c'` vanishes (a non-regular point) the
    /// heading is taken from `c''` and the curvature is set to 0.
    ///
    /// If `closed`, `c(t0) == c(t1)` is expected: an error (field "closed") is returned if the
    /// gap exceeds `1e-6 * length`; the last sample is then made an exact copy of the first.
    ///
    /// Errors: "t0"/"t1" non-finite or `t1 <= t0`; "spacing" not in (0, 1000] m or giving more
    /// than [`MAX_SEGMENTS`] segments; "curve" when the closure returns non-finite values or the
    /// curve has zero length; "closed" as above.
    pub fn from_parametric<F: Fn(f64) -> ([f64; 2], [f64; 2], [f64; 2])>(
        curve: F,
        t0: f64,
        t1: f64,
        closed: bool,
        spacing: f64,
    ) -> Result<Path> {
        if !t0.is_finite() {
            return Err(Error::config("t0", format!("must be finite, got {t0}")));
        }
        if !t1.is_finite() || t1 <= t0 {
            return Err(Error::config(
                "t1",
                format!("must be finite and greater than t0 = {t0}, got {t1}"),
            ));
        }
        Self::from_parametric_pieces(curve, &[t0, t1], closed, spacing)
    }

    /// Like [`Path::from_parametric`], with the parameter range split at `breaks` (increasing,
    /// at least 2 entries) so that the quadrature never straddles a point where the curve is
    /// less smooth (the knots of a spline).
    pub(crate) fn from_parametric_pieces<F: Fn(f64) -> ([f64; 2], [f64; 2], [f64; 2])>(
        curve: F,
        breaks: &[f64],
        closed: bool,
        spacing: f64,
    ) -> Result<Path> {
        let speed = |t: f64| norm2(curve(t).1);
        Self::from_parametric_pieces_with_speed(&curve, speed, breaks, closed, spacing)
    }

    /// [`Path::from_parametric_pieces`] given the parametric speed `|c'(t)|` too, which must be
    /// `norm2(curve(t).1)` bit for bit (a curve that computes it alone saves the position and
    /// second derivative at each of the quadrature's nodes).
    pub(crate) fn from_parametric_pieces_with_speed<F, S>(
        curve: F,
        speed: S,
        breaks: &[f64],
        closed: bool,
        spacing: f64,
    ) -> Result<Path>
    where
        F: Fn(f64) -> ([f64; 2], [f64; 2], [f64; 2]),
        S: Fn(f64) -> f64,
    {
        check_positive("spacing", spacing, MAX_SPACING, "m")?;
        let (t0, t1) = match (breaks.first(), breaks.last()) {
            (Some(&a), Some(&b))
                if breaks.len() >= 2 && a.is_finite() && b.is_finite() && b > a =>
            {
                (a, b)
            }
            _ => return Err(Error::config("t1", "the parameter range is empty")),
        };
        let gl = |a: f64, b: f64| -> f64 {
            let m = 0.5 * (a + b);
            let h = 0.5 * (b - a);
            let mut acc = 0.0;
            for k in 0..5 {
                acc += GL_W[k] * speed(m + h * GL_X[k]);
            }
            acc * h
        };
        let bad_curve =
            || Error::config("curve", "the curve or its derivatives returned a non-finite value");

        // Pass 1: rough length of each piece.
        const PASS1: usize = 32;
        let mut piece_len = Vec::with_capacity(breaks.len() - 1);
        for w in breaks.windows(2) {
            let (a, b) = (w[0], w[1]);
            if b.is_nan() || b <= a || !b.is_finite() {
                return Err(Error::config("t1", "the parameter breaks must increase"));
            }
            let h = (b - a) / PASS1 as f64;
            let mut l = 0.0;
            for j in 0..PASS1 {
                l += gl(a + h * j as f64, a + h * (j + 1) as f64);
            }
            if !l.is_finite() {
                return Err(bad_curve());
            }
            piece_len.push(l);
        }
        let rough: f64 = piece_len.iter().sum();
        if !rough.is_finite() {
            return Err(bad_curve());
        }
        if rough <= 0.0 {
            return Err(Error::config("curve", "the curve has zero length"));
        }
        if rough / spacing > MAX_SEGMENTS as f64 {
            return Err(Error::config(
                "spacing",
                format!("{spacing} m gives more than {MAX_SEGMENTS} segments on a {rough} m path"),
            ));
        }

        // Pass 2: quadrature intervals of about two spacings of arc length each, with the
        // parametric speed at every break for the Hermite inversion below.
        let mut taus: Vec<f64> = Vec::new();
        let mut cum: Vec<f64> = Vec::new();
        let mut speeds: Vec<f64> = Vec::new();
        taus.push(t0);
        cum.push(0.0);
        speeds.push(speed(t0));
        let mut total = 0.0;
        for (w, &l) in breaks.windows(2).zip(&piece_len) {
            let (a, b) = (w[0], w[1]);
            let m = ((0.5 * l / spacing).ceil() as usize).clamp(4, 2 * MAX_SEGMENTS);
            let h = (b - a) / m as f64;
            for j in 0..m {
                let lo = a + h * j as f64;
                let hi = if j + 1 == m { b } else { a + h * (j + 1) as f64 };
                total += gl(lo, hi);
                taus.push(hi);
                cum.push(total);
                speeds.push(speed(hi));
            }
        }
        let length = total;
        if !length.is_finite() {
            return Err(bad_curve());
        }
        if length <= 0.0 {
            return Err(Error::config("curve", "the curve has zero length"));
        }

        let (p0, _, _) = curve(t0);
        let (p1, _, _) = curve(t1);
        if !(p0[0].is_finite() && p0[1].is_finite() && p1[0].is_finite() && p1[1].is_finite()) {
            return Err(bad_curve());
        }
        if closed {
            let gap = norm2([p1[0] - p0[0], p1[1] - p0[1]]);
            if gap.is_nan() || gap > 1e-6 * length {
                return Err(Error::config(
                    "closed",
                    format!(
                        "a closed path needs c(t0) == c(t1); the gap is {gap} m on a {length} m curve"
                    ),
                ));
            }
        }

        let min_segments = if closed { 3 } else { 1 };
        let n = ((length / spacing).round() as usize).clamp(min_segments, MAX_SEGMENTS);
        let ds = length / n as f64;
        let avg_speed = length / (t1 - t0);
        let tiny_speed = 1e-9 * avg_speed;

        let mut samples: Vec<Sample> = Vec::with_capacity(n + 1);
        let mut j = 0usize; // quadrature interval holding the current target
        let last_interval = taus.len() - 2;
        let mut prev_heading = 0.0;
        for k in 0..=n {
            let t = if k == 0 {
                t0
            } else if k == n {
                t1
            } else {
                let target = ds * k as f64;
                while j < last_interval && cum[j + 1] < target {
                    j += 1;
                }
                let (lo, hi) = (taus[j], taus[j + 1]);
                let (s_lo, s_hi) = (cum[j], cum[j + 1]);
                // s(t) on the interval as the cubic Hermite of its end values and slopes (the
                // speeds): O(h⁴) accurate, inverted by safeguarded Newton without curve calls.
                let h = hi - lo;
                let (m0, m1) = (speeds[j] * h, speeds[j + 1] * h);
                let hermite = |u: f64| {
                    let (u2, u3) = (u * u, u * u * u);
                    let value = (2.0 * u3 - 3.0 * u2 + 1.0) * s_lo
                        + (u3 - 2.0 * u2 + u) * m0
                        + (-2.0 * u3 + 3.0 * u2) * s_hi
                        + (u3 - u2) * m1;
                    let slope = (6.0 * u2 - 6.0 * u) * (s_lo - s_hi)
                        + (3.0 * u2 - 4.0 * u + 1.0) * m0
                        + (3.0 * u2 - 2.0 * u) * m1;
                    (value, slope)
                };
                let (mut a, mut b) = (0.0, 1.0);
                let mut u = if s_hi > s_lo {
                    ((target - s_lo) / (s_hi - s_lo)).clamp(0.0, 1.0)
                } else {
                    0.5
                };
                for _ in 0..20 {
                    let (value, slope) = hermite(u);
                    let g = value - target;
                    if !g.is_finite() {
                        return Err(bad_curve());
                    }
                    if g.abs() <= 1e-12 * (1.0 + length) {
                        break;
                    }
                    if g > 0.0 {
                        b = u;
                    } else {
                        a = u;
                    }
                    let newton = u - g / slope;
                    u = if slope > 0.0 && newton > a && newton < b {
                        newton
                    } else {
                        0.5 * (a + b)
                    };
                }
                lo + h * u
            };
            let (p, d, dd) = curve(t);
            let sp = norm2(d);
            let (heading, curvature) = if sp > tiny_speed {
                (d[1].atan2(d[0]), (d[0] * dd[1] - d[1] * dd[0]) / (sp * sp * sp))
            } else if norm2(dd) > 0.0 {
                (dd[1].atan2(dd[0]), 0.0)
            } else {
                (prev_heading, 0.0)
            };
            if !(p[0].is_finite()
                && p[1].is_finite()
                && heading.is_finite()
                && curvature.is_finite())
            {
                return Err(bad_curve());
            }
            prev_heading = heading;
            samples.push(Sample::new(p[0], p[1], heading, curvature));
        }
        if closed {
            samples[n] = samples[0];
        }
        for i in 0..n {
            samples[i] = samples[i].linked(&samples[i + 1]);
        }
        Ok(Path { samples, ds, inv_ds: 1.0 / ds, length, closed })
    }

    /// Checks the invariants every constructor guarantees (a path restored from a snapshot
    /// must hold them too; lookups and projections rely on them): 2 to [`MAX_SEGMENTS`] + 1
    /// samples; a finite positive spacing and its inverse; the length the segments times the
    /// spacing; finite positions and curvatures, headings in [-π, π]; the fields derived from
    /// them as the constructors derive them (the heading's sine and cosine, the heading change
    /// and inverse squared chord to the next sample); a closed path's last sample a copy of
    /// its first, after at least 3 segments. Errors name `samples`, `spacing`, `length` or
    /// `closed`.
    pub fn validate(&self) -> Result<()> {
        let n = self.samples.len().saturating_sub(1);
        if !(1..=MAX_SEGMENTS).contains(&n) {
            return Err(Error::config(
                "samples",
                format!("must be 2 to {} samples, got {}", MAX_SEGMENTS + 1, self.samples.len()),
            ));
        }
        let ds = self.ds;
        if !(ds.is_finite() && ds > 0.0 && self.inv_ds == 1.0 / ds) {
            return Err(Error::config(
                "spacing",
                format!(
                    "must be finite and positive, stored with its inverse, got {ds} m and {} 1/m",
                    self.inv_ds
                ),
            ));
        }
        // ds = length / n, rounded once: n · ds is within a few ulps of the length.
        let expected = ds * n as f64;
        let off = (self.length - expected).abs();
        if off.is_nan() || off > 1e-12 * expected {
            return Err(Error::config(
                "length",
                format!(
                    "must be the {n} segments times the spacing {ds} m = {expected} m, got {} m",
                    self.length
                ),
            ));
        }
        for (i, sample) in self.samples.iter().enumerate() {
            let &Sample { x, y, heading, curvature, .. } = sample;
            let finite = [x, y, heading, curvature].iter().all(|v| v.is_finite());
            if !finite || heading.abs() > std::f64::consts::PI {
                return Err(Error::config(
                    "samples",
                    format!(
                        "sample {i} must have a finite position and curvature and a heading in \
                         [-π, π] rad, got ({x}, {y}) m, {heading} rad, {curvature} 1/m"
                    ),
                ));
            }
            let unlinked = Sample::new(x, y, heading, curvature);
            let derived = match self.samples.get(i + 1) {
                Some(next) => unlinked.linked(next),
                None => unlinked,
            };
            if derived != *sample {
                return Err(Error::config(
                    "samples",
                    format!(
                        "sample {i}: the heading's sine and cosine, the heading change or the \
                         inverse squared chord to the next sample are not those its position \
                         and heading give"
                    ),
                ));
            }
        }
        let (first, last) = (&self.samples[0], &self.samples[n]);
        if self.closed
            && (n < 3 || last != &Sample::new(first.x, first.y, first.heading, first.curvature))
        {
            return Err(Error::config(
                "closed",
                "a closed path's last sample must repeat its first, after at least 3 segments",
            ));
        }
        Ok(())
    }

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

    /// Squared distance from `p` to segment `i` and the fraction of the nearest point.
    #[inline]
    fn segment_nearest(&self, i: usize, p: [f64; 2]) -> (f64, f64) {
        let a = &self.samples[i];
        let b = &self.samples[i + 1];
        let ex = b.x - a.x;
        let ey = b.y - a.y;
        let px = p[0] - a.x;
        let py = p[1] - a.y;
        let t = ((px * ex + py * ey) * a.inv_chord2).clamp(0.0, 1.0);
        let dx = px - t * ex;
        let dy = py - t * ey;
        (dx * dx + dy * dy, t)
    }

    #[inline]
    fn make_projection(&self, i: usize, f: f64, d2: f64, p: [f64; 2]) -> Projection {
        let point = self.interpolate(i, f);
        let a = &self.samples[i];
        let b = &self.samples[i + 1];
        let cross =
            (b.x - a.x) * (p[1] - point.position[1]) - (b.y - a.y) * (p[0] - point.position[0]);
        let distance = d2.sqrt();
        let s = ((i as i64 as f64 + f) * self.ds).min(self.length);
        let s = if self.closed && s >= self.length { 0.0 } else { s };
        Projection {
            s,
            point,
            distance,
            signed_distance: if cross < 0.0 { -distance } else { distance },
            tangent: self.tangent(i, f),
        }
    }

    /// (cos, sin) of the heading at fraction `f` of segment `i` (the heading `interpolate`
    /// gives): sample i's stored (cos, sin) rotated by δ = f · dheading.
    #[inline]
    fn tangent(&self, i: usize, f: f64) -> [f64; 2] {
        let a = &self.samples[i];
        let delta = f * a.dheading;
        // Samples 0.02 m apart turn by |δ| <= 0.03 rad at the curvatures of a trackable path;
        // there the series below (to δ⁹ and δ¹⁰) is exact to below 1e-18. Sharper turns
        // between samples take `sin_cos`.
        let (sin_d, cos_d) = if delta.abs() < 0.1 {
            let d2 = delta * delta;
            let sin = delta
                * (1.0
                    + d2 * (SIN_TAYLOR[0]
                        + d2 * (SIN_TAYLOR[1] + d2 * (SIN_TAYLOR[2] + d2 * SIN_TAYLOR[3]))));
            let cos = 1.0
                + d2 * (COS_TAYLOR[0]
                    + d2 * (COS_TAYLOR[1]
                        + d2 * (COS_TAYLOR[2] + d2 * (COS_TAYLOR[3] + d2 * COS_TAYLOR[4]))));
            (sin, cos)
        } else {
            delta.sin_cos()
        };
        [
            a.cos_heading * cos_d - a.sin_heading * sin_d,
            a.sin_heading * cos_d + a.cos_heading * sin_d,
        ]
    }

    /// Global nearest point: scans every segment of the polyline (O(n_segments)). Ties go to
    /// the smallest arc length. A non-finite `position` gives a projection onto s = 0 with NaN
    /// distances.
    pub fn project(&self, position: [f64; 2]) -> Projection {
        let n = self.samples.len() - 1;
        let (mut best_d2, mut best_t) = self.segment_nearest(0, position);
        let mut best_i = 0;
        for i in 1..n {
            let (d2, t) = self.segment_nearest(i, position);
            if d2 < best_d2 {
                best_d2 = d2;
                best_t = t;
                best_i = i;
            }
        }
        self.make_projection(best_i, best_t, best_d2, position)
    }

    /// Nearest point found by local descent from arc length `s_hint` (wrapped or clamped as in
    /// [`Path::at`]): starting from the segment holding `s_hint`, walk segment by segment
    /// forward while the distance strictly decreases, otherwise backward while it strictly
    /// decreases (wrapping on closed paths), and return the nearest point of the last segment.
    ///
    /// The result is a local minimum of the distance along the path, the one reached from the
    /// hint: it stays on the branch the fish follows where the path crosses itself (the
    /// cloverleaf centre) and costs O(segments walked), so calling it every step with the
    /// previous projection's `s` as hint is cheap. No allocation. A non-finite `position` gives
    /// the hint's point with NaN distances.
    pub fn project_near(&self, position: [f64; 2], s_hint: f64) -> Projection {
        let n = self.samples.len() - 1;
        let (mut i, _) = self.locate(s_hint);
        let (mut d2, mut t) = self.segment_nearest(i, position);
        if !d2.is_finite() {
            let (_, f) = self.locate(s_hint);
            return self.make_projection(i, f, d2, position);
        }
        let next = |k: usize| -> Option<usize> {
            if k + 1 < n {
                Some(k + 1)
            } else if self.closed {
                Some(0)
            } else {
                None
            }
        };
        let prev = |k: usize| -> Option<usize> {
            if k > 0 {
                Some(k - 1)
            } else if self.closed {
                Some(n - 1)
            } else {
                None
            }
        };
        let mut moved = false;
        let mut steps = 0usize;
        while steps < n {
            let Some(j) = next(i) else { break };
            let (dj, tj) = self.segment_nearest(j, position);
            if dj < d2 {
                i = j;
                d2 = dj;
                t = tj;
                moved = true;
                steps += 1;
            } else {
                break;
            }
        }
        if !moved {
            while steps < n {
                let Some(j) = prev(i) else { break };
                let (dj, tj) = self.segment_nearest(j, position);
                if dj < d2 {
                    i = j;
                    d2 = dj;
                    t = tj;
                    steps += 1;
                } else {
                    break;
                }
            }
        }
        self.make_projection(i, t, d2, position)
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
