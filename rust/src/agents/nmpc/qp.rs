//! The condensed QP of one SQP iteration and its clarabel solver.
//!
//! ```text
//! min ½ zᵀ P z + qᵀ z   s.t.   A z + s = b,  s ≥ 0
//! ```
//!
//! over z = (Δā_0 … Δā_{Nc−1}, σ_1 … σ_m) (normalised input corrections, then slacks). P is
//! stored as its upper triangle in compressed sparse columns (dense in the inputs, diagonal
//! in the slacks); A's rows are the box (2·n_u), the clearance (m·Np), σ ≥ 0 (m) and, when
//! the scenario bounds the speed, the speed rows (Np) and their slack's σ_v ≥ 0 (1). The
//! patterns are fixed at `reset`; each iteration writes only the values. The solver is built
//! on the first QP and afterwards only its data are updated. Clarabel keeps the first data's
//! equilibration for every later update, so those data are kept ([`FirstQp`]) and a restored
//! agent rebuilds its solver from them, solving bit-identically to the agent it copies.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use serde::{Deserialize, Serialize};

use super::active_set::{ActiveSet, Outcome, Problem};
use super::config::QpSolver;
use super::workspace::Dims;
use super::NmpcConfig;
use crate::error::{Error, Result};

/// The QP data the clarabel solver was built from. Clarabel keeps the equilibration of its
/// first data for every later update, so a restored agent rebuilds its solver from these to
/// solve bit-identically to the agent it was copied from.
#[derive(Debug, Clone, Serialize, Deserialize)]
struct FirstQp {
    p_values: Vec<f64>,
    gradient: Vec<f64>,
    a_values: Vec<f64>,
    b: Vec<f64>,
}

/// The QP's data (written by the condensing) and the solver built on the first of them.
#[derive(Serialize, Deserialize)]
pub(super) struct Qp {
    /// Dense Hessian, nz × nz, row-major.
    pub(super) hessian: Vec<f64>,
    /// q (nz).
    pub(super) gradient: Vec<f64>,
    /// P's pattern (column pointers, row indices): upper triangle.
    p_pattern: (Vec<usize>, Vec<usize>),
    /// P's values in the pattern's order.
    pub(super) p_values: Vec<f64>,
    /// A's pattern (column pointers, row indices).
    a_pattern: (Vec<usize>, Vec<usize>),
    /// A's values in the pattern's order.
    pub(super) a_values: Vec<f64>,
    /// b (rows).
    pub(super) b: Vec<f64>,
    /// Scratch: one residual's row of the condensing (nu).
    pub(super) row_buf: Vec<f64>,
    /// Scratch: each constraint row's linearisation point, once per (obstacle slot, stage)
    /// then per stage of the speed bound: the unit normal (2) and the distance or speed.
    pub(super) geometry: Vec<[f64; 3]>,
    #[serde(skip)]
    solver: Option<DefaultSolver<f64>>,
    first_qp: Option<FirstQp>,
    /// The dense solver (`qp_solver = "active_set"`) and its row-major copy of A; both
    /// scratch, sized on their first solve.
    #[serde(skip)]
    active_set: ActiveSet,
    #[serde(skip)]
    dense_a: Vec<f64>,
    /// The active set's rows of the last solved QP, its guess for the next (cleared at each
    /// reset; kept in snapshots, so a copy takes the same path).
    active_rows: Vec<bool>,
    /// Which solver holds the last solution (none before the first solve of a copy).
    #[serde(skip)]
    solved_by: Option<QpSolver>,
}

impl Qp {
    /// No data yet (sized by the first `reset`).
    pub(super) fn new() -> Self {
        Qp {
            hessian: Vec::new(),
            gradient: Vec::new(),
            p_pattern: (Vec::new(), Vec::new()),
            p_values: Vec::new(),
            a_pattern: (Vec::new(), Vec::new()),
            a_values: Vec::new(),
            b: Vec::new(),
            row_buf: Vec::new(),
            geometry: Vec::new(),
            solver: None,
            first_qp: None,
            active_set: ActiveSet::default(),
            dense_a: Vec::new(),
            active_rows: Vec::new(),
            solved_by: None,
        }
    }

    /// Starts an episode: no guess of the active rows.
    pub(super) fn restart(&mut self, d: &Dims) {
        self.active_rows = vec![false; d.rows];
    }

    /// Sizes the data and patterns for `d`, dropping the solver (rebuilt on the next QP).
    pub(super) fn size(&mut self, d: &Dims) {
        self.solver = None;
        self.first_qp = None;
        self.solved_by = None;
        self.build_patterns(d);
        self.hessian = vec![0.0; d.nz * d.nz];
        self.gradient = vec![0.0; d.nz];
        self.b = vec![0.0; d.rows];
        self.row_buf = vec![0.0; d.nu];
        self.geometry = vec![[0.0; 3]; (d.m + d.speed) * d.np];
    }

    /// Checks the patterns and buffer lengths are those `size` gives for `d`, and the first
    /// QP's data (which a restored solver is built from) fit them and are finite, as every
    /// solved QP's are. Errors name `qp.<field>`.
    pub(super) fn validate(&self, d: &Dims) -> Result<()> {
        let mut sized = Qp::new();
        sized.size(d);
        sized.restart(d);
        let bad = |field: &str, message: String| Err(Error::config(format!("qp.{field}"), message));
        for (name, pattern, expected) in [
            ("p_pattern", &self.p_pattern, &sized.p_pattern),
            ("a_pattern", &self.a_pattern, &sized.a_pattern),
        ] {
            if pattern != expected {
                return bad(name, "must be the sparsity pattern of the horizons in use".into());
            }
        }
        let lengths = |qp: &Qp| {
            [
                ("hessian", qp.hessian.len()),
                ("gradient", qp.gradient.len()),
                ("p_values", qp.p_values.len()),
                ("a_values", qp.a_values.len()),
                ("b", qp.b.len()),
                ("row_buf", qp.row_buf.len()),
                ("geometry", qp.geometry.len()),
                ("active_rows", qp.active_rows.len()),
            ]
        };
        let wrong = lengths(self).into_iter().zip(lengths(&sized)).find(|(a, b)| a.1 != b.1);
        if let Some(((name, len), (_, expected))) = wrong {
            return bad(
                name,
                format!("must have {expected} entries for the horizons in use, got {len}"),
            );
        }
        if let Some(first) = &self.first_qp {
            let data = [&first.p_values, &first.gradient, &first.a_values, &first.b];
            let fits = data.map(Vec::len)
                == [&self.p_values, &self.gradient, &self.a_values, &self.b].map(Vec::len);
            if !fits || !data.iter().all(|v| v.iter().all(|x| x.is_finite())) {
                return bad("first_qp", "must be finite data of the sizes in use".into());
            }
        }
        Ok(())
    }

    fn build_patterns(&mut self, d: &Dims) {
        let (mut colptr, mut rowval) = (vec![0usize], Vec::new());
        for j in 0..d.nu {
            rowval.extend(0..=j);
            colptr.push(rowval.len());
        }
        for m in 0..d.m + d.speed {
            rowval.push(d.nu + m);
            colptr.push(rowval.len());
        }
        self.p_values = vec![0.0; rowval.len()];
        self.p_pattern = (colptr, rowval);
        let (mut colptr, mut rowval) = (vec![0usize], Vec::new());
        for j in 0..d.nu {
            rowval.push(j);
            rowval.push(d.nu + j);
            rowval.extend(2 * d.nu..2 * d.nu + d.m * d.np);
            let speed = d.speed_row();
            rowval.extend(speed..speed + d.speed * d.np);
            colptr.push(rowval.len());
        }
        for m in 0..d.m {
            let first = 2 * d.nu + m * d.np;
            rowval.extend(first..first + d.np);
            rowval.push(2 * d.nu + d.m * d.np + m);
            colptr.push(rowval.len());
        }
        if d.speed > 0 {
            let first = d.speed_row();
            rowval.extend(first..first + d.np + 1);
            colptr.push(rowval.len());
        }
        self.a_values = vec![0.0; rowval.len()];
        self.a_pattern = (colptr, rowval);
    }

    fn settings(config: &NmpcConfig) -> DefaultSettings<f64> {
        let tol = config.qp_tolerance;
        DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(config.qp_max_iterations)
            .tol_gap_abs(tol)
            .tol_gap_rel(tol)
            .tol_feas(tol)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .build()
            .expect("valid clarabel settings")
    }

    /// Solves the current QP with the configured solver; returns its status (the active
    /// set's outcome in clarabel's terms) and iterations. The solution stays in the solver
    /// ([`Qp::solution`]).
    pub(super) fn solve(&mut self, d: &Dims, config: &NmpcConfig) -> (SolverStatus, u32) {
        self.solved_by = None;
        let finite = self
            .p_values
            .iter()
            .chain(&self.gradient)
            .chain(&self.a_values)
            .chain(&self.b)
            .all(|x| x.is_finite());
        if !finite {
            return (SolverStatus::NumericalError, 0);
        }
        let solved = match config.qp_solver {
            QpSolver::Clarabel => self.solve_clarabel(d, config),
            QpSolver::ActiveSet => self.solve_active_set(d, config),
        };
        self.solved_by = Some(config.qp_solver);
        solved
    }

    /// The dense dual active set on H (the condensing's dense Hessian, of which it fills and
    /// the Cholesky factorisation reads only the lower triangle) and A scattered into rows.
    fn solve_active_set(&mut self, d: &Dims, config: &NmpcConfig) -> (SolverStatus, u32) {
        if !self.active_set.fits(d.nz, d.rows) || self.dense_a.len() != d.rows * d.nz {
            self.active_set.size(d.nz, d.rows);
            self.dense_a = vec![0.0; d.rows * d.nz];
        }
        let (colptr, rowval) = &self.a_pattern;
        for col in 0..d.nz {
            let entries = colptr[col]..colptr[col + 1];
            for (&row, &value) in rowval[entries.clone()].iter().zip(&self.a_values[entries]) {
                self.dense_a[row * d.nz + col] = value;
            }
        }
        let problem = Problem {
            hessian: &self.hessian,
            gradient: &self.gradient,
            c: &self.dense_a,
            d: &self.b,
        };
        let (outcome, iterations) = self.active_set.solve(
            &problem,
            config.qp_tolerance,
            config.qp_max_iterations,
            &mut self.active_rows,
        );
        let status = match outcome {
            Outcome::Solved => SolverStatus::Solved,
            Outcome::MaxIterations => SolverStatus::MaxIterations,
            Outcome::Infeasible => SolverStatus::PrimalInfeasible,
            Outcome::NotPositiveDefinite => SolverStatus::NumericalError,
        };
        (status, iterations)
    }

    /// clarabel, built on the first QP and afterwards updated.
    fn solve_clarabel(&mut self, d: &Dims, config: &NmpcConfig) -> (SolverStatus, u32) {
        if self.solver.is_none() {
            // A restored agent rebuilds from the first data and then takes the current ones.
            let restored = self.first_qp.is_some();
            let settings = Self::settings(config);
            let first = self.first_qp.get_or_insert_with(|| FirstQp {
                p_values: self.p_values.clone(),
                gradient: self.gradient.clone(),
                a_values: self.a_values.clone(),
                b: self.b.clone(),
            });
            let csc = |rows: usize, (colptr, rowval): &(Vec<usize>, Vec<usize>), values: &[f64]| {
                CscMatrix::new(rows, d.nz, colptr.clone(), rowval.clone(), values.to_vec())
            };
            let p = csc(d.nz, &self.p_pattern, &first.p_values);
            let a = csc(d.rows, &self.a_pattern, &first.a_values);
            let cones = [SupportedConeT::NonnegativeConeT(d.rows)];
            match DefaultSolver::new(&p, &first.gradient, &a, &first.b, &cones, settings) {
                Ok(s) => self.solver = Some(s),
                Err(_) => {
                    self.first_qp = None;
                    return (SolverStatus::NumericalError, 0);
                }
            }
            if !restored {
                let solver = self.solver.as_mut().expect("built above");
                solver.solve();
                return (solver.solution.status, solver.solution.iterations);
            }
        }
        let solver = self.solver.as_mut().expect("built above");
        let updated = solver.update_P(&self.p_values).is_ok()
            && solver.update_q(&self.gradient).is_ok()
            && solver.update_A(&self.a_values).is_ok()
            && solver.update_b(&self.b).is_ok();
        if !updated {
            return (SolverStatus::NumericalError, 0);
        }
        solver.solve();
        (solver.solution.status, solver.solution.iterations)
    }

    /// The whole solution z of the last solve (whatever its status), if one ran.
    fn solved(&self) -> Option<&[f64]> {
        match self.solved_by? {
            QpSolver::Clarabel => self.solver.as_ref().map(|s| &s.solution.x[..]),
            QpSolver::ActiveSet => Some(self.active_set.solution()),
        }
    }

    /// The input corrections z[..nu] of the last solve (whatever its status), if one ran.
    pub(super) fn solution(&self, nu: usize) -> Option<&[f64]> {
        self.solved().map(|x| &x[..nu])
    }

    /// The largest clearance slack of the last solve (m); 0 without constrained obstacles.
    pub(super) fn max_slack(&self, d: &Dims) -> f64 {
        match self.solved() {
            Some(x) if d.m > 0 => x[d.nu..d.nu + d.m].iter().fold(0.0f64, |a, &b| a.max(b)),
            _ => 0.0,
        }
    }

    /// The speed-bound slack of the last solve (m/s); 0 without a speed bound.
    pub(super) fn speed_slack(&self, d: &Dims) -> f64 {
        match self.solved() {
            Some(x) if d.speed > 0 => x[d.nu + d.m].max(0.0),
            _ => 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_and_first_data_must_fit_the_sizes() {
        let d = Dims::new(10, 3, 2, 0, 0.05);
        let mut good = Qp::new();
        good.size(&d);
        good.restart(&d);
        good.first_qp = Some(FirstQp {
            p_values: good.p_values.clone(),
            gradient: good.gradient.clone(),
            a_values: good.a_values.clone(),
            b: good.b.clone(),
        });
        good.validate(&d).unwrap();
        let broken = |change: &dyn Fn(&mut Qp)| {
            let mut qp = good.clone_data();
            change(&mut qp);
            match qp.validate(&d) {
                Err(Error::InvalidConfig { field, .. }) => field,
                other => panic!("expected a config error, got {other:?}"),
            }
        };
        assert_eq!(broken(&|q| q.p_pattern.1[2] = 9), "qp.p_pattern");
        assert_eq!(broken(&|q| q.a_pattern.0.push(0)), "qp.a_pattern");
        assert_eq!(broken(&|q| q.row_buf.clear()), "qp.row_buf");
        assert_eq!(broken(&|q| q.active_rows.push(true)), "qp.active_rows");
        assert_eq!(broken(&|q| q.first_qp.as_mut().unwrap().b.clear()), "qp.first_qp");
        let inf = |q: &mut Qp| q.first_qp.as_mut().unwrap().gradient[0] = f64::INFINITY;
        assert_eq!(broken(&inf), "qp.first_qp");
        // Sizes for other horizons.
        assert!(good.validate(&Dims::new(10, 2, 2, 0, 0.05)).is_err());
    }

    impl Qp {
        /// A copy of the data (the solver is not cloned).
        fn clone_data(&self) -> Qp {
            Qp {
                hessian: self.hessian.clone(),
                gradient: self.gradient.clone(),
                p_pattern: self.p_pattern.clone(),
                p_values: self.p_values.clone(),
                a_pattern: self.a_pattern.clone(),
                a_values: self.a_values.clone(),
                b: self.b.clone(),
                row_buf: self.row_buf.clone(),
                geometry: self.geometry.clone(),
                solver: None,
                first_qp: self.first_qp.clone(),
                active_set: ActiveSet::default(),
                dense_a: Vec::new(),
                active_rows: self.active_rows.clone(),
                solved_by: None,
            }
        }
    }
}
