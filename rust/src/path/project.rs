//! Projecting a position onto a [`Path`]: globally ([`Path::project`]), or by local descent
//! from a hint ([`Path::project_near`], which keeps the branch where a path crosses itself).

use super::*;

/// Taylor coefficients of sin x / x and cos x in x²: −1/3!, 1/5!, −1/7!, 1/9! and −1/2!, 1/4!,
/// −1/6!, 1/8!, −1/10!.
const SIN_TAYLOR: [f64; 4] = [-1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362_880.0];
const COS_TAYLOR: [f64; 5] = [-0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40_320.0, -1.0 / 3_628_800.0];

impl Path {
    /// Squared distance from `p` to segment `i` and the fraction of the nearest point.
    #[inline]
    pub(super) fn segment_nearest(&self, i: usize, p: [f64; 2]) -> (f64, f64) {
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
    pub(super) fn make_projection(&self, i: usize, f: f64, d2: f64, p: [f64; 2]) -> Projection {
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
    pub(super) fn tangent(&self, i: usize, f: f64) -> [f64; 2] {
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
