//! Building a [`Path`] from a parametric curve: arc length by Gauss–Legendre quadrature,
//! samples uniform in arc length with their analytic heading and curvature; and the
//! invariants every constructed (or restored) path satisfies ([`Path::validate`]).

use super::*;
use crate::error::{num, num_to};

pub(super) const GL_X: [f64; 5] = [
    -0.906_179_845_938_664,
    -0.538_469_310_105_683_1,
    0.0,
    0.538_469_310_105_683_1,
    0.906_179_845_938_664,
];

pub(super) const GL_W: [f64; 5] = [
    0.236_926_885_056_189_1,
    0.478_628_670_499_366_5,
    0.568_888_888_888_888_9,
    0.478_628_670_499_366_5,
    0.236_926_885_056_189_1,
];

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
            return Err(Error::config("t0", format!("must be finite, got {}", num(t0))));
        }
        if !t1.is_finite() || t1 <= t0 {
            return Err(Error::config(
                "t1",
                format!("must be finite and greater than t0 = {}, got {}", num(t0), num(t1)),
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
                format!(
                    "{} m gives more than {MAX_SEGMENTS} segments on a {} m path",
                    num(spacing),
                    num_to(rough, 6)
                ),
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
                        "a closed path needs c(t0) == c(t1); the gap is {} m on a {} m curve",
                        num_to(gap, 4),
                        num_to(length, 6)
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
                    "must be finite and positive, stored with its inverse, got {} m and {} 1/m",
                    num(ds),
                    num(self.inv_ds)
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
}
