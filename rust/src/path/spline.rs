//! C2 cubic splines through waypoints.
//!
//! Parameterisation: chord length (`t_0 = 0`, `t_{i+1} = t_i + |P_{i+1} - P_i|`), so the spline's
//! parameter is close to its arc length. Each coordinate is an interpolating cubic spline in
//! `t` with second derivatives `M_i` at the knots solving the usual tridiagonal system
//! `h_{i-1} M_{i-1} + 2 (h_{i-1} + h_i) M_i + h_i M_{i+1} = 6 (d_i - d_{i-1})`,
//! `d_i = (y_{i+1} - y_i) / h_i`. Open splines use natural end conditions (`M = 0` at both ends:
//! zero curvature at the ends); closed splines are periodic (the system is cyclic and the path
//! is C2 across the start point too).

use super::{norm2, Path, DEFAULT_SPACING};
use crate::error::{Error, Result};

/// Consecutive waypoints closer than this (m) count as equal.
const MIN_CHORD: f64 = 1e-9;

/// A planar cubic spline in the chord-length parameter.
#[derive(Debug, Clone)]
pub(crate) struct CubicSpline {
    /// Knot parameters, `points.len()` entries for an open spline, `points.len() + 1` for a
    /// closed one (the last knot closes the loop back to the first point).
    pub(crate) knots: Vec<f64>,
    /// Knot positions (closed splines repeat the first point at the end).
    points: Vec<[f64; 2]>,
    /// Second derivatives at the knots, per coordinate (same length as `points`).
    m: Vec<[f64; 2]>,
}

/// Thomas algorithm for a tridiagonal system (sub `a`, diagonal `b`, super `c`); `a[0]` and
/// `c[n-1]` are ignored. The systems here are strictly diagonally dominant, so no pivoting.
fn solve_tridiagonal(a: &[f64], b: &[f64], c: &[f64], r: &[f64]) -> Vec<f64> {
    let n = b.len();
    let mut cp = vec![0.0; n];
    let mut x = vec![0.0; n];
    if n == 0 {
        return x;
    }
    let mut denom = b[0];
    cp[0] = c[0] / denom;
    x[0] = r[0] / denom;
    for i in 1..n {
        denom = b[i] - a[i] * cp[i - 1];
        cp[i] = c[i] / denom;
        x[i] = (r[i] - a[i] * x[i - 1]) / denom;
    }
    for i in (0..n - 1).rev() {
        x[i] -= cp[i] * x[i + 1];
    }
    x
}

/// Cyclic tridiagonal system (Sherman-Morrison): like [`solve_tridiagonal`] plus the corner
/// entries `beta = A[0][n-1]` and `alpha = A[n-1][0]`. Needs n >= 3.
fn solve_cyclic(a: &[f64], b: &[f64], c: &[f64], alpha: f64, beta: f64, r: &[f64]) -> Vec<f64> {
    let n = b.len();
    let gamma = -b[0];
    let mut bb = b.to_vec();
    bb[0] = b[0] - gamma;
    bb[n - 1] = b[n - 1] - alpha * beta / gamma;
    let x = solve_tridiagonal(a, &bb, c, r);
    let mut u = vec![0.0; n];
    u[0] = gamma;
    u[n - 1] = alpha;
    let z = solve_tridiagonal(a, &bb, c, &u);
    let fact = (x[0] + beta * x[n - 1] / gamma) / (1.0 + z[0] + beta * z[n - 1] / gamma);
    x.iter().zip(&z).map(|(xi, zi)| xi - fact * zi).collect()
}

impl CubicSpline {
    /// Validates the waypoints (field "waypoints") and solves for the spline.
    ///
    /// For a closed spline a last waypoint equal to the first is accepted and dropped (the
    /// loop closes by itself).
    pub(crate) fn new(waypoints: &[[f64; 2]], closed: bool) -> Result<CubicSpline> {
        if let Some(i) = waypoints.iter().position(|p| !(p[0].is_finite() && p[1].is_finite())) {
            return Err(Error::config(
                "waypoints",
                format!("waypoint {i} is not finite: {:?}", waypoints[i]),
            ));
        }
        let mut pts: Vec<[f64; 2]> = waypoints.to_vec();
        if closed && pts.len() >= 2 {
            let (f, l) = (pts[0], pts[pts.len() - 1]);
            if norm2([l[0] - f[0], l[1] - f[1]]) < MIN_CHORD {
                pts.pop();
            }
        }
        let min = if closed { 3 } else { 2 };
        if pts.len() < min {
            return Err(Error::config(
                "waypoints",
                format!(
                    "a {} spline needs at least {min} distinct waypoints, got {}",
                    if closed { "closed" } else { "open" },
                    waypoints.len()
                ),
            ));
        }
        let n = pts.len();
        let n_seg = if closed { n } else { n - 1 };
        let mut h = Vec::with_capacity(n_seg);
        for i in 0..n_seg {
            let (p, q) = (pts[i], pts[(i + 1) % n]);
            let d = norm2([q[0] - p[0], q[1] - p[1]]);
            if !d.is_finite() {
                return Err(Error::config(
                    "waypoints",
                    format!("waypoints {i} and {} are too far apart", (i + 1) % n),
                ));
            }
            if d < MIN_CHORD {
                return Err(Error::config(
                    "waypoints",
                    format!("consecutive waypoints {i} and {} coincide at {:?}", (i + 1) % n, p),
                ));
            }
            h.push(d);
        }
        let mut knots = Vec::with_capacity(n_seg + 1);
        knots.push(0.0);
        let mut acc = 0.0;
        for &d in &h {
            acc += d;
            knots.push(acc);
        }
        if !acc.is_finite() {
            return Err(Error::config("waypoints", "the waypoints span too far"));
        }

        let mut m = vec![[0.0; 2]; n];
        if closed {
            // Unknowns M_0..M_{n-1}; row i couples M_{i-1}, M_i, M_{i+1} (indices mod n).
            let a: Vec<f64> = (0..n).map(|i| h[(i + n - 1) % n]).collect();
            let b: Vec<f64> = (0..n).map(|i| 2.0 * (h[(i + n - 1) % n] + h[i])).collect();
            let c: Vec<f64> = h.clone();
            for dim in 0..2 {
                let r: Vec<f64> = (0..n)
                    .map(|i| {
                        let ip = (i + 1) % n;
                        let im = (i + n - 1) % n;
                        6.0 * ((pts[ip][dim] - pts[i][dim]) / h[i]
                            - (pts[i][dim] - pts[im][dim]) / h[im])
                    })
                    .collect();
                let x = solve_cyclic(&a, &b, &c, c[n - 1], a[0], &r);
                for i in 0..n {
                    m[i][dim] = x[i];
                }
            }
            pts.push(pts[0]);
            m.push(m[0]);
        } else if n > 2 {
            // Natural: M_0 = M_{n-1} = 0; unknowns M_1..M_{n-2}.
            let k = n - 2;
            let a: Vec<f64> = (0..k).map(|j| h[j]).collect();
            let b: Vec<f64> = (0..k).map(|j| 2.0 * (h[j] + h[j + 1])).collect();
            let c: Vec<f64> = (0..k).map(|j| h[j + 1]).collect();
            for dim in 0..2 {
                let r: Vec<f64> = (0..k)
                    .map(|j| {
                        let i = j + 1;
                        6.0 * ((pts[i + 1][dim] - pts[i][dim]) / h[i]
                            - (pts[i][dim] - pts[i - 1][dim]) / h[i - 1])
                    })
                    .collect();
                let x = solve_tridiagonal(&a, &b, &c, &r);
                for j in 0..k {
                    m[j + 1][dim] = x[j];
                }
            }
        }
        if m.iter().any(|v| !(v[0].is_finite() && v[1].is_finite())) {
            return Err(Error::config(
                "waypoints",
                "the spline system could not be solved (degenerate waypoints)",
            ));
        }
        Ok(CubicSpline { knots, points: pts, m })
    }

    /// Parameter range end (the start is 0).
    pub(crate) fn t_max(&self) -> f64 {
        self.knots.last().copied().unwrap_or(0.0)
    }

    /// The segment i of parameter `t` (clamped to the knot range), its length h and the
    /// weights a = (t_{i+1} − t)/h, b = (t − t_i)/h.
    fn segment(&self, t: f64) -> (usize, f64, f64, f64) {
        let n_seg = self.knots.len() - 1;
        let t = t.clamp(0.0, self.t_max());
        let i = self.knots.partition_point(|&k| k <= t).saturating_sub(1).min(n_seg - 1);
        let (t0, t1) = (self.knots[i], self.knots[i + 1]);
        let h = t1 - t0;
        (i, h, (t1 - t) / h, (t - t0) / h)
    }

    /// Position, first and second derivative at parameter `t` (clamped to the knot range).
    pub(crate) fn eval(&self, t: f64) -> ([f64; 2], [f64; 2], [f64; 2]) {
        let (i, h, a, b) = self.segment(t);
        let (p0, p1) = (self.points[i], self.points[i + 1]);
        let (m0, m1) = (self.m[i], self.m[i + 1]);
        let mut pos = [0.0; 2];
        let mut d1 = [0.0; 2];
        let mut d2 = [0.0; 2];
        for k in 0..2 {
            pos[k] = a * p0[k]
                + b * p1[k]
                + ((a * a * a - a) * m0[k] + (b * b * b - b) * m1[k]) * h * h / 6.0;
            d1[k] = (p1[k] - p0[k]) / h - (3.0 * a * a - 1.0) / 6.0 * h * m0[k]
                + (3.0 * b * b - 1.0) / 6.0 * h * m1[k];
            d2[k] = a * m0[k] + b * m1[k];
        }
        (pos, d1, d2)
    }

    /// The parametric speed |c'(t)|: the norm of [`CubicSpline::eval`]'s first derivative,
    /// computed by the same operations (so bit for bit the same) without the position and
    /// second derivative, which the arc-length quadrature does not need.
    pub(crate) fn speed(&self, t: f64) -> f64 {
        let (i, h, a, b) = self.segment(t);
        let (p0, p1) = (self.points[i], self.points[i + 1]);
        let (m0, m1) = (self.m[i], self.m[i + 1]);
        let mut d1 = [0.0; 2];
        for k in 0..2 {
            d1[k] = (p1[k] - p0[k]) / h - (3.0 * a * a - 1.0) / 6.0 * h * m0[k]
                + (3.0 * b * b - 1.0) / 6.0 * h * m1[k];
        }
        norm2(d1)
    }

    /// Samples the spline's curvature and position at `per_segment` points per knot
    /// interval: returns (largest |curvature|, bounding box [xmin, ymin, xmax, ymax]).
    pub(crate) fn scan(&self, per_segment: usize) -> (f64, [f64; 4]) {
        let mut kmax: f64 = 0.0;
        let mut bb = [f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::NEG_INFINITY];
        let per = per_segment.max(1);
        for w in self.knots.windows(2) {
            for j in 0..=per {
                let t = w[0] + (w[1] - w[0]) * j as f64 / per as f64;
                let (p, d, dd) = self.eval(t);
                let sp = norm2(d);
                if sp > 0.0 {
                    kmax = kmax.max(((d[0] * dd[1] - d[1] * dd[0]) / (sp * sp * sp)).abs());
                }
                bb[0] = bb[0].min(p[0]);
                bb[1] = bb[1].min(p[1]);
                bb[2] = bb[2].max(p[0]);
                bb[3] = bb[3].max(p[1]);
            }
        }
        (kmax, bb)
    }

    /// The arc-length resampled path.
    pub(crate) fn to_path(&self, closed: bool, spacing: f64) -> Result<Path> {
        let (curve, speed) = (|t| self.eval(t), |t| self.speed(t));
        Path::from_parametric_pieces_with_speed(curve, speed, &self.knots, closed, spacing)
    }
}

impl Path {
    /// A C2 cubic spline through `waypoints` (chord-length parameterisation; natural end
    /// conditions for an open path, periodic for a closed one), resampled every
    /// [`DEFAULT_SPACING`] = 0.02 m. The path passes through every waypoint (within the
    /// polyline's sampling tolerance) and starts at the first one.
    ///
    /// For a closed path the loop runs through the waypoints in order and back to the first;
    /// a last waypoint equal to the first is accepted and ignored.
    ///
    /// Errors (field "waypoints"): fewer than 2 points (3 distinct points for a closed path),
    /// non-finite coordinates, two consecutive equal points (closer than 1e-9 m).
    pub fn spline(waypoints: &[[f64; 2]], closed: bool) -> Result<Path> {
        Path::spline_with_spacing(waypoints, closed, DEFAULT_SPACING)
    }

    /// [`Path::spline`] with an explicit sample spacing (m, field "spacing", (0, 1000]).
    pub fn spline_with_spacing(waypoints: &[[f64; 2]], closed: bool, spacing: f64) -> Result<Path> {
        CubicSpline::new(waypoints, closed)?.to_path(closed, spacing)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cyclic_solver_matches_dense() {
        // 4x4 cyclic system, checked by multiplying back.
        let a = [1.0, 0.5, 0.7, 0.3];
        let b = [4.0, 3.0, 5.0, 4.5];
        let c = [0.2, 0.9, 0.4, 0.6];
        let (alpha, beta) = (c[3], a[0]);
        let r = [1.0, -2.0, 0.5, 3.0];
        let x = solve_cyclic(&a, &b, &c, alpha, beta, &r);
        let n = 4;
        for i in 0..n {
            let lhs = a[i] * x[(i + n - 1) % n] + b[i] * x[i] + c[i] * x[(i + 1) % n];
            assert!((lhs - r[i]).abs() < 1e-12, "row {i}: {lhs} vs {}", r[i]);
        }
    }

    /// The arc-length resampling through `speed` is the generic one through `eval`, bit for
    /// bit (random tracks' golden rollouts depend on it).
    #[test]
    fn the_speed_shortcut_resamples_bit_for_bit_as_eval_does() {
        let tracks = [
            (vec![[0.0, 0.0], [3.0, 1.0], [6.0, 0.0], [9.0, 1.0]], false),
            (vec![[1.0, 1.0], [4.0, 0.5], [6.0, 3.0], [3.0, 5.0], [0.5, 3.0]], true),
            (vec![[0.2, 9.1], [2.4, 7.7], [1.1, 5.0], [3.9, 4.2], [6.0, 6.6], [8.8, 5.1]], false),
        ];
        for (w, closed) in tracks {
            let s = CubicSpline::new(&w, closed).unwrap();
            for t in [0.0, 0.37, s.knots[1], 0.5 * s.t_max(), s.t_max()] {
                assert_eq!(s.speed(t).to_bits(), norm2(s.eval(t).1).to_bits());
            }
            let generic = Path::from_parametric_pieces(|t| s.eval(t), &s.knots, closed, 0.02);
            assert_eq!(s.to_path(closed, 0.02).unwrap(), generic.unwrap());
        }
    }

    #[test]
    fn spline_interpolates_knots() {
        let w = [[0.0, 0.0], [1.0, 1.0], [2.0, 0.0], [3.0, 1.0]];
        for closed in [false, true] {
            let s = CubicSpline::new(&w, closed).unwrap();
            for (i, p) in w.iter().enumerate() {
                let (q, _, _) = s.eval(s.knots[i]);
                assert!((q[0] - p[0]).abs() < 1e-12 && (q[1] - p[1]).abs() < 1e-12);
            }
        }
    }
}
