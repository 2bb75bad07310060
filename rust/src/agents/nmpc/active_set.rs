//! A dense dual active-set QP solver (Goldfarb–Idnani), for the NMPC's small condensed QPs.
//!
//! ```text
//! min ½ zᵀ H z + gᵀ z   s.t.   C z ≤ d        (H positive definite, n ≤ a few tens)
//! ```
//!
//! The dual method starts from the unconstrained minimiser −H⁻¹g and adds the most violated
//! constraint (scaled by its row norm) one at a time, moving primal and dual variables so
//! that every active multiplier stays ≥ 0 and dropping the one that would turn negative
//! (Goldfarb & Idnani 1983). Every step raises the dual objective, so the method ends in
//! finitely many steps; it needs no feasible start and no barrier parameters, which is what
//! makes it fast on the NMPC's QPs: a few variables (2·Nc inputs and the slacks), tens of
//! rows, and usually a handful of active ones.
//!
//! The QPs are tiny, so each step factors the active set's Schur complement afresh (with
//! H = LLᵀ and W = L⁻¹ N_A, the matrix WᵀW of at most n × n) instead of updating a
//! factorisation: simpler, exactly as stable, and well under a microsecond at these sizes.
//! All memory is sized once ([`ActiveSet::size`]); a solve allocates nothing.
//!
//! Written here rather than taken from a crate: the one pure-Rust Goldfarb–Idnani crate
//! (quadprog 0.0.x) allocates on every call and takes ≥ constraints, and the NMPC's QPs
//! (sizes fixed per episode, a solve every few microseconds) want preallocated memory.

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Outcome {
    /// Every constraint holds to the tolerance and every active multiplier is ≥ 0.
    Solved,
    /// The iteration limit was reached first; `z` is the last iterate.
    MaxIterations,
    /// A violated constraint could not be added: the constraints are infeasible.
    Infeasible,
    /// H is not positive definite (or not finite).
    NotPositiveDefinite,
}

/// A QP's data: H (row-major n × n, symmetric, positive definite), g (n), C (row-major
/// rows × n) and d (rows).
pub(super) struct Problem<'a> {
    pub(super) hessian: &'a [f64],
    pub(super) gradient: &'a [f64],
    pub(super) c: &'a [f64],
    pub(super) d: &'a [f64],
}

/// The solver's memory for one size (n variables, `rows` constraints).
#[derive(Debug, Clone, Default)]
pub(super) struct ActiveSet {
    n: usize,
    rows: usize,
    /// Cholesky factor L of H (lower, row-major n × n).
    l: Vec<f64>,
    /// Row norms of C.
    norms: Vec<f64>,
    /// The iterate.
    z: Vec<f64>,
    /// Active constraint indices and their multipliers (≥ 0), and which rows are active.
    active: Vec<usize>,
    multipliers: Vec<f64>,
    is_active: Vec<bool>,
    /// W's columns L⁻¹ n_j of the active constraints (n_j = −c_j), column-major.
    w: Vec<f64>,
    /// Cholesky factor of WᵀW (|A| × |A|, row-major with stride n).
    m: Vec<f64>,
    /// Scratch: L⁻¹ n_p, WᵀL⁻¹n_p then r (the dual direction), the primal direction.
    wp: Vec<f64>,
    r: Vec<f64>,
    dir: Vec<f64>,
}

impl ActiveSet {
    /// Memory for `n` variables and `rows` constraints (only when they change).
    pub(super) fn size(&mut self, n: usize, rows: usize) {
        if self.n == n && self.rows == rows && self.l.len() == n * n {
            return;
        }
        *self = ActiveSet {
            n,
            rows,
            l: vec![0.0; n * n],
            norms: vec![0.0; rows],
            z: vec![0.0; n],
            active: Vec::with_capacity(n),
            multipliers: Vec::with_capacity(n),
            is_active: vec![false; rows],
            w: vec![0.0; n * n],
            m: vec![0.0; n * n],
            wp: vec![0.0; n],
            r: vec![0.0; n],
            dir: vec![0.0; n],
        };
    }

    /// Whether the memory fits `n` variables and `rows` constraints.
    pub(super) fn fits(&self, n: usize, rows: usize) -> bool {
        self.n == n && self.rows == rows && self.l.len() == n * n
    }

    /// The last solve's iterate.
    pub(super) fn solution(&self) -> &[f64] {
        &self.z
    }

    /// Solves the QP `problem`; a constraint counts as held when c_iᵀz − d_i ≤
    /// `tolerance`·‖c_i‖. Returns the outcome and the active-set changes made (additions and
    /// drops).
    ///
    /// `guess` (one flag per row, or empty) names the rows expected active, such as the last
    /// QP's of an SQP: violated ones among them are added first. Any violated row may be
    /// added next, so the guess changes the path, never the solution; on a sequence of
    /// similar QPs it saves most of the drops. A solved QP writes its active set back.
    pub(super) fn solve(
        &mut self,
        problem: &Problem,
        tolerance: f64,
        max_iterations: u32,
        guess: &mut [bool],
    ) -> (Outcome, u32) {
        let Problem { hessian, gradient, c, d } = *problem;
        let n = self.n;
        debug_assert!(hessian.len() == n * n && gradient.len() == n);
        debug_assert!(c.len() == self.rows * n && d.len() == self.rows);
        self.active.clear();
        self.multipliers.clear();
        self.is_active.fill(false);
        if !cholesky(hessian, &mut self.l, n, n) {
            self.z.fill(0.0);
            return (Outcome::NotPositiveDefinite, 0);
        }
        // z = −H⁻¹ g.
        for (zi, gi) in self.z.iter_mut().zip(gradient) {
            *zi = -gi;
        }
        forward(&self.l, n, &mut self.z);
        backward(&self.l, n, &mut self.z);
        for (i, norm) in self.norms.iter_mut().enumerate() {
            *norm = dot(&c[i * n..(i + 1) * n], &c[i * n..(i + 1) * n]).sqrt();
        }
        let mut iterations = 0;
        loop {
            // The most violated constraint, by its violation over its row norm, guessed
            // rows first.
            let mut worst = [(tolerance, usize::MAX); 2];
            for i in 0..self.rows {
                let norm = self.norms[i];
                if norm == 0.0 || self.is_active[i] {
                    continue;
                }
                let violation = (dot(&c[i * n..(i + 1) * n], &self.z) - d[i]) / norm;
                let pick = &mut worst[usize::from(guess.get(i) == Some(&true))];
                if violation > pick.0 {
                    *pick = (violation, i);
                }
            }
            let p = if worst[1].1 != usize::MAX { worst[1].1 } else { worst[0].1 };
            if p == usize::MAX {
                if guess.len() == self.rows {
                    guess.copy_from_slice(&self.is_active);
                }
                return (Outcome::Solved, iterations);
            }
            let row = &c[p * n..(p + 1) * n];
            // Add p: raise its multiplier from 0, dropping active ones that would go negative.
            let mut up = 0.0;
            loop {
                if iterations >= max_iterations {
                    return (Outcome::MaxIterations, iterations);
                }
                iterations += 1;
                self.directions(row);
                let k = self.active.len();
                // Dual step: the largest t keeping every active multiplier ≥ 0.
                let mut dual = (f64::INFINITY, usize::MAX);
                for j in 0..k {
                    if self.r[j] > 0.0 {
                        let t = self.multipliers[j] / self.r[j];
                        if t < dual.0 {
                            dual = (t, j);
                        }
                    }
                }
                // Primal step: the t that makes constraint p hold with equality.
                let curvature = dot(&self.dir, row);
                let violation = dot(row, &self.z) - d[p];
                // With n active rows n_p lies in their span whatever round-off says (and
                // there is no room for another column).
                let primal = if k < n && -curvature > 1e-14 * self.norms[p] * self.norms[p] {
                    violation / -curvature
                } else {
                    f64::INFINITY // n_p lies in the span of the active normals
                };
                let t = primal.min(dual.0);
                if !t.is_finite() {
                    return (Outcome::Infeasible, iterations);
                }
                if primal.is_finite() {
                    for (zi, di) in self.z.iter_mut().zip(&self.dir) {
                        *zi += t * di;
                    }
                }
                for j in 0..k {
                    self.multipliers[j] -= t * self.r[j];
                }
                up += t;
                if t == primal {
                    self.active.push(p);
                    self.multipliers.push(up);
                    self.is_active[p] = true;
                    self.append_column();
                    break;
                }
                self.drop(dual.1);
            }
        }
    }

    /// For the constraint row c_p (normal n_p = −c_p): r = (WᵀW)⁻¹ Wᵀ L⁻¹ n_p, the dual
    /// direction, and dir = L⁻ᵀ (L⁻¹ n_p − W r), the primal one (H⁻¹ n_p with the active
    /// normals' components removed).
    fn directions(&mut self, row: &[f64]) {
        let (n, k) = (self.n, self.active.len());
        for (w, ci) in self.wp.iter_mut().zip(row) {
            *w = -ci;
        }
        forward(&self.l, n, &mut self.wp);
        for j in 0..k {
            self.r[j] = dot(&self.w[j * n..(j + 1) * n], &self.wp);
        }
        forward(&self.m, n, &mut self.r[..k]);
        backward(&self.m, n, &mut self.r[..k]);
        self.dir.copy_from_slice(&self.wp);
        for j in 0..k {
            let rj = self.r[j];
            for (di, wi) in self.dir.iter_mut().zip(&self.w[j * n..(j + 1) * n]) {
                *di -= rj * wi;
            }
        }
        backward(&self.l, n, &mut self.dir);
    }

    /// Appends W's column for the constraint just made active (row c_p; L⁻¹n_p is `wp`
    /// from its directions) and extends the factor of WᵀW by one row: L_M y = Wᵀw,
    /// δ = √(wᵀw − yᵀy).
    fn append_column(&mut self) {
        let (n, k) = (self.n, self.active.len() - 1);
        self.w[k * n..(k + 1) * n].copy_from_slice(&self.wp);
        let (old, new) = self.w.split_at(k * n);
        let col = &new[..n];
        for a in 0..k {
            let mut v = dot(&old[a * n..(a + 1) * n], col);
            for p in 0..a {
                v -= self.m[a * n + p] * self.m[k * n + p];
            }
            self.m[k * n + a] = v / self.m[a * n + a];
        }
        let y = &self.m[k * n..k * n + k];
        let diag = dot(col, col) - dot(y, y);
        if diag > 0.0 {
            self.m[k * n + k] = diag.sqrt();
        } else {
            self.refactor(); // round-off on a nearly dependent normal: factor afresh
        }
    }

    /// Drops active constraint `j` (W's columns shift down) and refactors WᵀW.
    fn drop(&mut self, j: usize) {
        let n = self.n;
        self.is_active[self.active[j]] = false;
        self.active.remove(j);
        self.multipliers.remove(j);
        let k = self.active.len();
        self.w.copy_within((j + 1) * n..(k + 1) * n, j * n);
        self.refactor();
    }

    /// The Cholesky factor of WᵀW for the active columns. Active normals are linearly
    /// independent (one is added only with a nonzero primal direction), so it exists; a
    /// round-off failure leaves a factor that the next directions tolerate.
    fn refactor(&mut self) {
        let (n, k) = (self.n, self.active.len());
        for a in 0..k {
            for b in 0..=a {
                let v = dot(&self.w[a * n..(a + 1) * n], &self.w[b * n..(b + 1) * n]);
                self.m[a * n + b] = v;
                self.m[b * n + a] = v;
            }
        }
        let scratch = &mut self.m;
        factor_in_place(scratch, k, n);
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// L with LLᵀ = `a` (the leading k × k block, stride n), into `l`; false if not positive
/// definite or not finite.
fn cholesky(a: &[f64], l: &mut [f64], k: usize, n: usize) -> bool {
    l[..a.len()].copy_from_slice(a);
    factor_in_place(l, k, n)
}

/// Cholesky in place on the leading k × k block (stride n): the lower triangle becomes L.
fn factor_in_place(l: &mut [f64], k: usize, n: usize) -> bool {
    for j in 0..k {
        let mut diag = l[j * n + j];
        for p in 0..j {
            diag -= l[j * n + p] * l[j * n + p];
        }
        if diag.is_nan() || diag <= 0.0 || diag.is_infinite() {
            return false;
        }
        let diag = diag.sqrt();
        l[j * n + j] = diag;
        for i in j + 1..k {
            let mut v = l[i * n + j];
            for p in 0..j {
                v -= l[i * n + p] * l[j * n + p];
            }
            l[i * n + j] = v / diag;
        }
    }
    true
}

/// Solves L y = b in place (L lower, stride n, order b.len()).
fn forward(l: &[f64], n: usize, b: &mut [f64]) {
    for i in 0..b.len() {
        let mut v = b[i];
        for p in 0..i {
            v -= l[i * n + p] * b[p];
        }
        b[i] = v / l[i * n + i];
    }
}

/// Solves Lᵀ x = b in place.
fn backward(l: &[f64], n: usize, b: &mut [f64]) {
    for i in (0..b.len()).rev() {
        let mut v = b[i];
        for p in i + 1..b.len() {
            v -= l[p * n + i] * b[p];
        }
        b[i] = v / l[i * n + i];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solve(h: &[f64], g: &[f64], c: &[f64], d: &[f64]) -> (Outcome, Vec<f64>) {
        let mut qp = ActiveSet::default();
        qp.size(g.len(), d.len());
        let problem = Problem { hessian: h, gradient: g, c, d };
        let (outcome, _) = qp.solve(&problem, 1e-10, 100, &mut []);
        (outcome, qp.solution().to_vec())
    }

    #[test]
    fn solves_small_qps_to_their_known_minimisers() {
        // min ½(x² + y²) + x  s.t.  x + 2y ≥ 1: (−0.6, 0.8).
        let (o, z) = solve(&[1.0, 0.0, 0.0, 1.0], &[1.0, 0.0], &[-1.0, -2.0], &[-1.0]);
        assert_eq!(o, Outcome::Solved);
        assert!((z[0] + 0.6).abs() < 1e-12 && (z[1] - 0.8).abs() < 1e-12, "{z:?}");
        // Unconstrained optimum inside the box: untouched.
        let box_rows = [1.0, 0.0, 0.0, 1.0, -1.0, 0.0, 0.0, -1.0];
        let (o, z) = solve(&[2.0, 0.0, 0.0, 2.0], &[-1.0, 0.5], &box_rows, &[1.0; 4]);
        assert_eq!(o, Outcome::Solved);
        assert!((z[0] - 0.5).abs() < 1e-12 && (z[1] + 0.25).abs() < 1e-12);
        // A box corner: min ‖z − (3, −3)‖² in [−1, 1]²: (1, −1).
        let (o, z) = solve(&[2.0, 0.0, 0.0, 2.0], &[-6.0, 6.0], &box_rows, &[1.0; 4]);
        assert_eq!(o, Outcome::Solved);
        assert!((z[0] - 1.0).abs() < 1e-12 && (z[1] + 1.0).abs() < 1e-12);
        // A constraint dropped on the way: start adds x ≤ 0, then x + y ≤ −1 makes it slack.
        // min ½‖z − (1, 1)‖²  s.t. x ≤ 0.5, x + y ≤ −1: projection onto x + y = −1 → (−0.5, −0.5).
        let (o, z) =
            solve(&[1.0, 0.0, 0.0, 1.0], &[-1.0, -1.0], &[1.0, 0.0, 1.0, 1.0], &[0.5, -1.0]);
        assert_eq!(o, Outcome::Solved);
        assert!((z[0] + 0.5).abs() < 1e-12 && (z[1] + 0.5).abs() < 1e-12, "{z:?}");
    }

    /// Degenerate rows: a repeated row and more rows through the solution than variables.
    #[test]
    fn solves_degenerate_qps() {
        let rows = [1.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 1.0, -1.0, 2.0];
        let (o, z) = solve(&[1.0, 0.0, 0.0, 1.0], &[-1.0, -1.0], &rows, &[0.0; 5]);
        assert_eq!(o, Outcome::Solved);
        assert!(z[0].abs() < 1e-12 && z[1].abs() < 1e-12, "{z:?}");
    }

    #[test]
    fn reports_infeasible_and_indefinite_problems() {
        // x ≤ −1 and −x ≤ −1 (x ≥ 1).
        let (o, _) = solve(&[1.0], &[0.0], &[1.0, -1.0], &[-1.0, -1.0]);
        assert_eq!(o, Outcome::Infeasible);
        let (o, _) = solve(&[1.0, 2.0, 2.0, 1.0], &[0.0, 0.0], &[1.0, 0.0], &[1.0]);
        assert_eq!(o, Outcome::NotPositiveDefinite);
        let (o, _) = solve(&[f64::NAN], &[0.0], &[1.0], &[1.0]);
        assert_eq!(o, Outcome::NotPositiveDefinite);
    }

    /// Random strictly convex QPs: the solution satisfies the KKT conditions (primal
    /// feasibility, multipliers ≥ 0, stationarity, complementarity) to 1e-8.
    #[test]
    fn random_qps_meet_the_kkt_conditions() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for case in 0..300 {
            let n = 1 + case % 9;
            let rows = 1 + (case * 7) % 30;
            let mut b = vec![0.0; n * n];
            b.iter_mut().for_each(|x| *x = rng.random_range(-1.0..1.0));
            let mut h = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    h[i * n + j] = (0..n).map(|p| b[i * n + p] * b[j * n + p]).sum::<f64>();
                }
                h[i * n + i] += 0.1;
            }
            let g: Vec<f64> = (0..n).map(|_| rng.random_range(-5.0..5.0)).collect();
            let c: Vec<f64> = (0..rows * n).map(|_| rng.random_range(-1.0..1.0)).collect();
            // d ≥ 0: z = 0 is feasible.
            let d: Vec<f64> = (0..rows).map(|_| rng.random_range(0.0..1.0)).collect();
            let mut qp = ActiveSet::default();
            qp.size(n, rows);
            // Every other case with a random guess of the active rows.
            let mut guess: Vec<bool> = (0..rows).map(|i| case % 2 == 0 && i % 3 == 0).collect();
            let problem = Problem { hessian: &h, gradient: &g, c: &c, d: &d };
            let (outcome, _) = qp.solve(&problem, 1e-12, 1000, &mut guess);
            assert_eq!(outcome, Outcome::Solved, "case {case}");
            let z = qp.solution();
            let mut lambda = vec![0.0; rows];
            for (&i, &u) in qp.active.iter().zip(&qp.multipliers) {
                assert!(u >= -1e-10, "case {case}: multiplier {u}");
                lambda[i] = u;
            }
            for i in 0..rows {
                let slack = d[i] - dot(&c[i * n..(i + 1) * n], z);
                assert!(slack >= -1e-9, "case {case}: row {i} violated by {slack}");
                assert!((lambda[i] * slack).abs() < 1e-8, "case {case}: complementarity");
            }
            for j in 0..n {
                let grad = dot(&h[j * n..(j + 1) * n], z)
                    + g[j]
                    + (0..rows).map(|i| lambda[i] * c[i * n + j]).sum::<f64>();
                assert!(grad.abs() < 1e-8, "case {case}: stationarity {grad}");
            }
        }
    }
}
