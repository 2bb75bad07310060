//! Nonlinear MPC of the paper (section 3), solved by sequential quadratic programming.
//!
//! ## Problem
//!
//! Over the control sequence a_0 … a_{Nc−1} (held constant after Nc), with the scenario's
//! discrete model ζ_{k+1} = F(ζ_k, a_k) (the env's own code; Euler is the paper's Eq. 21):
//!
//! ```text
//! min  Σ_{k=1..Np}  Q ‖p_k − p_ref(t + kT)‖² + W ‖ṗ_k − ṗ_ref(t + kT)‖² + R ‖a_{k−1}‖²
//!                   + Σ_o S_obs (u_k² + v_k²) / (‖p_k − c_o‖² + ζ)                (Eq. 19–20)
//!      + Σ_o (w₁ σ_o + w₂ σ_o²)
//! s.t. |a_x|, |a_y| ≤ a_max                                                        (Eq. 22)
//!      ‖p_k − c_o‖ ≥ d_safe + margin − σ_o,  σ_o ≥ 0   for the nearest obstacles o
//! ```
//!
//! p = (X, Y); ṗ_ref is the path tangent times the reference speed (W = 0 is the paper's
//! cost). The obstacle penalty is written as the squared residuals √S_obs (u, v)/√(d² + ζ),
//! so the Gauss–Newton Hessian stays positive semidefinite; the clearance constraint is
//! softened by one slack per obstacle so every QP is feasible, and the largest slack is
//! reported.
//!
//! ## Solver
//!
//! Each SQP iteration linearises the model along the current plan (analytic Jacobians),
//! condenses the states out (the QP's variables are the Nc·2 normalised input corrections plus
//! the slacks), and solves the QP with clarabel. The first plan of a control step is the
//! previous solution shifted by one step (warm start). The clarabel solver is built once, on
//! the first QP, and afterwards only its data are updated (clarabel keeps the first data's
//! equilibration, so a restored copy rebuilds from those); the work memory is allocated at
//! `reset`. A QP that is not solved, or a non-finite solution, never becomes the action: the
//! agent falls back to the shifted previous plan, then to braking (see [`super::braking`]),
//! and says so in [`SolveReport`].

use serde::{Deserialize, Serialize};
mod config;

pub use config::NmpcConfig;

use std::time::Instant;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use super::{braking, checked_state, normalised, Agent};
use crate::env::FishEnv;
use crate::error::{Error, Result};
use crate::model::{
    step_with_jacobians, Control, ControlJacobian, State, StateJacobian, NX, PSI, U, V, X, Y,
};
use crate::obstacles::insert_nearest;

/// How the last action was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SolveStatus {
    /// Every QP solved; the action is the optimised plan's first input.
    Solved,
    /// A QP failed (or gave a non-finite solution) after at least one successful SQP
    /// iteration in this step: the last good iterate is used.
    Partial,
    /// No QP succeeded: the previous plan, shifted by one step, is used.
    ShiftedPlan,
    /// No QP succeeded and no previous plan exists: the safe braking action is used.
    SafeAction,
    /// `act` has not run since `reset`.
    NotRun,
}

impl SolveStatus {
    /// The name reported to Python.
    pub fn name(self) -> &'static str {
        match self {
            SolveStatus::Solved => "solved",
            SolveStatus::Partial => "partial",
            SolveStatus::ShiftedPlan => "fallback_shifted_plan",
            SolveStatus::SafeAction => "fallback_safe_action",
            SolveStatus::NotRun => "not_run",
        }
    }
}

/// What the last `act` did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolveReport {
    /// Outcome.
    pub status: SolveStatus,
    /// clarabel's status of the last QP solved in this step.
    #[serde(with = "SolverStatusDef")]
    pub qp_status: SolverStatus,
    /// SQP iterations run (QPs attempted).
    pub sqp_iterations: usize,
    /// Interior-point iterations summed over the QPs.
    pub qp_iterations: u32,
    /// Wall-clock time of the whole `act` (s).
    pub solve_time: f64,
    /// Largest clearance slack of the accepted plan (m); 0 when the constraint holds.
    pub max_slack: f64,
    /// Whether the action came from a fallback.
    pub fallback: bool,
}

impl Default for SolveReport {
    fn default() -> Self {
        SolveReport {
            status: SolveStatus::NotRun,
            qp_status: SolverStatus::Unsolved,
            sqp_iterations: 0,
            qp_iterations: 0,
            solve_time: 0.0,
            max_slack: 0.0,
            fallback: false,
        }
    }
}

/// Mirror of clarabel's `SolverStatus` for serde (clarabel does not derive it).
#[derive(Serialize, Deserialize)]
#[serde(remote = "SolverStatus")]
enum SolverStatusDef {
    Unsolved,
    Solved,
    PrimalInfeasible,
    DualInfeasible,
    AlmostSolved,
    AlmostPrimalInfeasible,
    AlmostDualInfeasible,
    MaxIterations,
    MaxTime,
    NumericalError,
    InsufficientProgress,
    CallbackTerminated,
}

/// Problem sizes fixed at `reset`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Dims {
    np: usize,
    nc: usize,
    /// Input variables, 2·Nc.
    nu: usize,
    /// Constrained obstacles (= slacks).
    m: usize,
    /// QP variables, nu + m.
    nz: usize,
    /// Constraint rows: 2·nu (box) + m·Np (clearance) + m (slack ≥ 0).
    rows: usize,
    dt: f64,
}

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

/// The NMPC agent. Work memory is allocated by `reset` and reused by every `act`.
/// Serialisable (pickle): everything but the clarabel solver, rebuilt on the next solve.
#[derive(Serialize, Deserialize)]
pub struct Nmpc {
    config: NmpcConfig,
    dims: Option<Dims>,
    /// Current plan a_0 … a_{Nc−1} (m/s²).
    plan: Vec<Control>,
    /// The plan at the start of `act` (the shifted previous solution), to fall back on.
    backup: Vec<Control>,
    /// Line-search scratch: a trial plan, its states, and the QP's step (normalised).
    trial_plan: Vec<Control>,
    trial_xs: Vec<State>,
    step_dir: Vec<f64>,
    has_plan: bool,
    /// Predicted states of the accepted plan, ζ_0 … ζ_Np.
    predicted: Vec<State>,
    // Linearisation along the plan.
    xs: Vec<State>,
    jac_a: Vec<StateJacobian>,
    jac_b: Vec<ControlJacobian>,
    /// Sensitivities ∂ζ_k/∂z, (Np+1) × 5 × nu, row-major per stage.
    sens: Vec<f64>,
    /// Reference position and velocity per stage 1..=Np.
    refs: Vec<([f64; 2], [f64; 2])>,
    /// Constrained obstacle indices, nearest first.
    nearest: Vec<usize>,
    // QP data.
    hessian: Vec<f64>,
    gradient: Vec<f64>,
    p_pattern: (Vec<usize>, Vec<usize>),
    p_values: Vec<f64>,
    a_pattern: (Vec<usize>, Vec<usize>),
    a_values: Vec<f64>,
    b: Vec<f64>,
    row_buf: Vec<f64>,
    #[serde(skip)]
    solver: Option<DefaultSolver<f64>>,
    first_qp: Option<FirstQp>,
    last: SolveReport,
}

impl std::fmt::Debug for Nmpc {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Nmpc").field("config", &self.config).field("last", &self.last).finish()
    }
}

impl Nmpc {
    /// An agent with validated settings; sizes are fixed at `reset`.
    pub fn new(config: NmpcConfig) -> Result<Self> {
        config.validate()?;
        Ok(Nmpc {
            config,
            dims: None,
            plan: Vec::new(),
            backup: Vec::new(),
            trial_plan: Vec::new(),
            trial_xs: Vec::new(),
            step_dir: Vec::new(),
            has_plan: false,
            predicted: Vec::new(),
            xs: Vec::new(),
            jac_a: Vec::new(),
            jac_b: Vec::new(),
            sens: Vec::new(),
            refs: Vec::new(),
            nearest: Vec::new(),
            hessian: Vec::new(),
            gradient: Vec::new(),
            p_pattern: (Vec::new(), Vec::new()),
            p_values: Vec::new(),
            a_pattern: (Vec::new(), Vec::new()),
            a_values: Vec::new(),
            b: Vec::new(),
            row_buf: Vec::new(),
            solver: None,
            first_qp: None,
            last: SolveReport::default(),
        })
    }

    /// The settings.
    pub fn config(&self) -> &NmpcConfig {
        &self.config
    }

    /// What the last `act` did.
    pub fn last_solve(&self) -> &SolveReport {
        &self.last
    }

    /// Predicted states ζ_0 … ζ_Np of the last accepted plan (empty before the first act).
    pub fn predicted(&self) -> &[State] {
        if self.has_plan {
            &self.predicted
        } else {
            &[]
        }
    }

    /// (Np, Nc, T) in use (after `reset`).
    pub fn horizons(&self) -> Option<(usize, usize, f64)> {
        self.dims.map(|d| (d.np, d.nc, d.dt))
    }

    /// ∂ζ_k[i]/∂z, a row of nu entries.
    fn sens_row(sens: &[f64], nu: usize, k: usize, i: usize) -> &[f64] {
        &sens[(k * NX + i) * nu..(k * NX + i + 1) * nu]
    }

    /// Simulates the plan from `state` and fills the Jacobians and sensitivities.
    fn linearise(&mut self, env: &FishEnv, state: &State) {
        let d = self.dims.expect("reset");
        let scenario = env.scenario().expect("checked");
        let a_max = scenario.config.max_acceleration;
        let integrator = scenario.config.integrator;
        self.xs[0] = *state;
        for k in 0..d.np {
            let a = self.plan[k.min(d.nc - 1)];
            let (next, ja, jb) =
                step_with_jacobians(&scenario.model, integrator, &self.xs[k], &a, d.dt);
            self.xs[k + 1] = next;
            self.jac_a[k] = ja;
            self.jac_b[k] = jb;
        }
        // S_0 = 0; S_{k+1} = A_k S_k + a_max B_k E_k, E_k selecting input block min(k, Nc−1).
        let nu = d.nu;
        self.sens[..nu * NX].fill(0.0);
        for k in 0..d.np {
            let block = 2 * k.min(d.nc - 1);
            let (prev, next) = self.sens.split_at_mut((k + 1) * NX * nu);
            let prev = &prev[k * NX * nu..];
            let next = &mut next[..NX * nu];
            let (ja, jb) = (&self.jac_a[k], &self.jac_b[k]);
            for i in 0..NX {
                let row = &mut next[i * nu..(i + 1) * nu];
                row.fill(0.0);
                for l in 0..NX {
                    let a_il = ja[(i, l)];
                    if a_il != 0.0 {
                        let src = &prev[l * nu..(l + 1) * nu];
                        for (r, s) in row.iter_mut().zip(src) {
                            *r += a_il * s;
                        }
                    }
                }
                row[block] += a_max * jb[(i, 0)];
                row[block + 1] += a_max * jb[(i, 1)];
            }
        }
    }

    /// The reference position and velocity at each stage of the horizon.
    fn fill_references(&mut self, env: &FishEnv) {
        let d = self.dims.expect("reset");
        let t0 = env.time();
        for k in 1..=d.np {
            let t = t0 + k as f64 * d.dt;
            self.refs[k - 1] = env.reference_state(t).expect("checked");
        }
    }

    /// The nonlinear objective of `plan` (the QP's cost, with each constrained obstacle's
    /// clearance violation priced by the slack penalty) and the largest violation (m), from a
    /// simulation of the model into `xs`.
    fn merit(
        &self,
        env: &FishEnv,
        state: &State,
        plan: &[Control],
        xs: &mut [State],
    ) -> (f64, f64) {
        let d = self.dims.expect("reset");
        let scenario = env.scenario().expect("checked");
        let c = &self.config;
        let mut violations = [0.0f64; 32];
        let mut cost = 0.0;
        xs[0] = *state;
        for k in 1..=d.np {
            let a = plan[(k - 1).min(d.nc - 1)];
            let x = crate::model::step(
                &scenario.model,
                scenario.config.integrator,
                &xs[k - 1],
                &a,
                d.dt,
            );
            xs[k] = x;
            let (p_ref, v_ref) = self.refs[k - 1];
            let (s, co) = x[PSI].sin_cos();
            let (vx, vy) = (x[U] * co - x[V] * s, x[U] * s + x[V] * co);
            cost += c.position_weight * ((x[X] - p_ref[0]).powi(2) + (x[Y] - p_ref[1]).powi(2));
            cost += c.velocity_weight * ((vx - v_ref[0]).powi(2) + (vy - v_ref[1]).powi(2));
            cost += c.control_weight * (a[0] * a[0] + a[1] * a[1]);
            let speed_sq = x[U] * x[U] + x[V] * x[V];
            for o in &scenario.obstacles {
                let dist_sq = (x[X] - o.centre[0]).powi(2) + (x[Y] - o.centre[1]).powi(2);
                cost += c.obstacle_weight * speed_sq / (dist_sq + c.obstacle_zeta);
            }
            for (m, &o) in self.nearest.iter().enumerate() {
                let ob = &scenario.obstacles[o];
                let required = scenario.required_clearance(ob, c.clearance_margin);
                let gap = required - ob.centre_distance([x[X], x[Y]]);
                violations[m] = violations[m].max(gap);
            }
        }
        let mut worst = 0.0f64;
        for &v in &violations[..d.m] {
            cost += c.slack_weight * v + c.slack_weight_quadratic * v * v;
            worst = worst.max(v);
        }
        (if cost.is_finite() { cost } else { f64::INFINITY }, worst)
    }

    /// Adds 2·w·JᵀJ to the Hessian and 2·w·r·J to the gradient for one residual row J.
    fn add_residual(
        hessian: &mut [f64],
        gradient: &mut [f64],
        nz: usize,
        row: &[f64],
        r: f64,
        w: f64,
    ) {
        for (i, &ji) in row.iter().enumerate() {
            if ji == 0.0 {
                continue;
            }
            gradient[i] += 2.0 * w * r * ji;
            let h = &mut hessian[i * nz..i * nz + row.len()];
            for (hij, &jj) in h.iter_mut().zip(row) {
                *hij += 2.0 * w * ji * jj;
            }
        }
    }

    /// Builds the QP's Hessian, gradient, constraint matrix and bounds along the plan.
    fn assemble(&mut self, env: &FishEnv) {
        let d = self.dims.expect("reset");
        let scenario = env.scenario().expect("checked");
        let c = &self.config;
        let a_max = scenario.config.max_acceleration;
        let (nu, nz) = (d.nu, d.nz);
        self.hessian.fill(0.0);
        self.gradient.fill(0.0);
        let mut row = std::mem::take(&mut self.row_buf);
        for k in 1..=d.np {
            let x = self.xs[k];
            let (p_ref, v_ref) = self.refs[k - 1];
            // Position residuals (X, Y).
            for (axis, target) in [(X, p_ref[0]), (Y, p_ref[1])] {
                let j = Self::sens_row(&self.sens, nu, k, axis);
                Self::add_residual(
                    &mut self.hessian,
                    &mut self.gradient,
                    nz,
                    j,
                    x[axis] - target,
                    c.position_weight,
                );
            }
            // World-velocity residuals.
            if c.velocity_weight > 0.0 {
                let (s, co) = x[PSI].sin_cos();
                let (u, v) = (x[U], x[V]);
                let grads = [
                    ([co, -s, -u * s - v * co], u * co - v * s - v_ref[0]),
                    ([s, co, u * co - v * s], u * s + v * co - v_ref[1]),
                ];
                let su = Self::sens_row(&self.sens, nu, k, U);
                let sv = Self::sens_row(&self.sens, nu, k, V);
                let sp = Self::sens_row(&self.sens, nu, k, PSI);
                for (g, r) in grads {
                    for (j, out) in row[..nu].iter_mut().enumerate() {
                        *out = g[0] * su[j] + g[1] * sv[j] + g[2] * sp[j];
                    }
                    Self::add_residual(
                        &mut self.hessian,
                        &mut self.gradient,
                        nz,
                        &row[..nu],
                        r,
                        c.velocity_weight,
                    );
                }
            }
            // Speed-weighted obstacle penalty (Eq. 19) as residuals √S (u, v) / √(d² + ζ).
            if c.obstacle_weight > 0.0 {
                let sq = c.obstacle_weight.sqrt();
                for o in &scenario.obstacles {
                    let (dx, dy) = (x[X] - o.centre[0], x[Y] - o.centre[1]);
                    let den = dx * dx + dy * dy + c.obstacle_zeta;
                    let g = sq / den.sqrt();
                    let dg = -sq / (den * den.sqrt());
                    let sx = Self::sens_row(&self.sens, nu, k, X);
                    let sy = Self::sens_row(&self.sens, nu, k, Y);
                    for (comp, speed) in [(U, x[U]), (V, x[V])] {
                        let sc = Self::sens_row(&self.sens, nu, k, comp);
                        for (j, out) in row[..nu].iter_mut().enumerate() {
                            *out = g * sc[j] + speed * dg * (dx * sx[j] + dy * sy[j]);
                        }
                        Self::add_residual(
                            &mut self.hessian,
                            &mut self.gradient,
                            nz,
                            &row[..nu],
                            g * speed,
                            1.0,
                        );
                    }
                }
            }
        }
        // Control cost R‖a_k‖² over k = 0..Np−1; block Nc−1 is held for Np − Nc + 1 steps.
        for j in 0..d.nc {
            let times = if j + 1 < d.nc { 1.0 } else { (d.np - d.nc + 1) as f64 };
            let w = c.control_weight * times;
            for comp in 0..2 {
                let i = 2 * j + comp;
                self.hessian[i * nz + i] += 2.0 * w * a_max * a_max;
                self.gradient[i] += 2.0 * w * a_max * self.plan[j][comp];
            }
        }
        for i in 0..nu {
            self.hessian[i * nz + i] += 2.0 * c.step_damping.max(1e-9);
        }
        for m in 0..d.m {
            let i = nu + m;
            self.hessian[i * nz + i] += 2.0 * c.slack_weight_quadratic;
            self.gradient[i] += c.slack_weight;
        }
        // P: upper triangle, column-major, in the pattern's order.
        let mut n = 0;
        for j in 0..nu {
            for i in 0..=j {
                self.p_values[n] = 0.5 * (self.hessian[i * nz + j] + self.hessian[j * nz + i]);
                n += 1;
            }
        }
        for m in 0..d.m {
            let i = nu + m;
            self.p_values[n] = self.hessian[i * nz + i];
            n += 1;
        }
        // Box rows: z ≤ 1 − ā/a_max, −z ≤ 1 + ā/a_max.
        for j in 0..d.nc {
            for comp in 0..2 {
                let i = 2 * j + comp;
                let a = self.plan[j][comp] / a_max;
                self.b[i] = (1.0 - a).max(0.0);
                self.b[nu + i] = (1.0 + a).max(0.0);
            }
        }
        // Clearance rows: −n̂ᵀ J_p z − σ_m ≤ d̄ − d_req; slack rows: −σ ≤ 0.
        let clearance_row = |m: usize, k: usize| 2 * nu + m * d.np + (k - 1);
        // A values, column-major: for each input column the two box entries then the
        // clearance rows; for each slack column its Np clearance entries then its slack row.
        let mut n = 0;
        for j in 0..nu {
            self.a_values[n] = 1.0;
            self.a_values[n + 1] = -1.0;
            n += 2;
            for (m, &o) in self.nearest.iter().enumerate() {
                let ob = &scenario.obstacles[o];
                for k in 1..=d.np {
                    let x = self.xs[k];
                    let (dx, dy) = (x[X] - ob.centre[0], x[Y] - ob.centre[1]);
                    let dist = dx.hypot(dy);
                    let (nx, ny) = if dist > 1e-9 { (dx / dist, dy / dist) } else { (1.0, 0.0) };
                    let sx = Self::sens_row(&self.sens, nu, k, X)[j];
                    let sy = Self::sens_row(&self.sens, nu, k, Y)[j];
                    self.a_values[n] = -(nx * sx + ny * sy);
                    n += 1;
                    if j == 0 {
                        let required = scenario.required_clearance(ob, c.clearance_margin);
                        self.b[clearance_row(m, k)] = dist - required;
                    }
                }
            }
        }
        for m in 0..d.m {
            for _ in 0..d.np {
                self.a_values[n] = -1.0;
                n += 1;
            }
            self.a_values[n] = -1.0;
            n += 1;
            self.b[2 * nu + d.m * d.np + m] = 0.0;
        }
        self.row_buf = row;
    }

    fn settings(&self) -> DefaultSettings<f64> {
        let tol = self.config.qp_tolerance;
        DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(self.config.qp_max_iterations)
            .tol_gap_abs(tol)
            .tol_gap_rel(tol)
            .tol_feas(tol)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .build()
            .expect("valid clarabel settings")
    }

    /// Solves the current QP; returns clarabel's status and iterations. The solution stays in
    /// the solver.
    fn solve_qp(&mut self) -> (SolverStatus, u32) {
        let d = self.dims.expect("reset");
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
        if self.solver.is_none() {
            // A restored agent rebuilds from the first data and then takes the current ones.
            let restored = self.first_qp.is_some();
            let settings = self.settings();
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

    fn build_patterns(&mut self, d: &Dims) {
        let (mut colptr, mut rowval) = (vec![0usize], Vec::new());
        for j in 0..d.nu {
            rowval.extend(0..=j);
            colptr.push(rowval.len());
        }
        for m in 0..d.m {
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
            colptr.push(rowval.len());
        }
        for m in 0..d.m {
            let first = 2 * d.nu + m * d.np;
            rowval.extend(first..first + d.np);
            rowval.push(2 * d.nu + d.m * d.np + m);
            colptr.push(rowval.len());
        }
        self.a_values = vec![0.0; rowval.len()];
        self.a_pattern = (colptr, rowval);
    }

    /// Picks the constrained obstacles: the `m` nearest to `position`.
    fn choose_obstacles(&mut self, env: &FishEnv, position: [f64; 2]) {
        let obstacles = &env.scenario().expect("checked").obstacles;
        let m = self.nearest.len();
        let mut best: [(f64, usize); 32] = [(f64::INFINITY, usize::MAX); 32];
        for (i, o) in obstacles.iter().enumerate() {
            insert_nearest(&mut best[..m], o.centre_distance(position) - o.radius, i);
        }
        for (slot, (_, i)) in self.nearest.iter_mut().zip(best.iter()) {
            *slot = *i;
        }
    }

    /// Simulates the accepted plan into `predicted`.
    fn predict(&mut self, env: &FishEnv, state: &State) {
        let d = self.dims.expect("reset");
        let scenario = env.scenario().expect("checked");
        self.predicted[0] = *state;
        for k in 0..d.np {
            let a = self.plan[k.min(d.nc - 1)];
            self.predicted[k + 1] = crate::model::step(
                &scenario.model,
                scenario.config.integrator,
                &self.predicted[k],
                &a,
                d.dt,
            );
        }
    }

    fn max_slack(&self) -> f64 {
        let d = self.dims.expect("reset");
        match &self.solver {
            Some(s) if d.m > 0 => s.solution.x[d.nu..].iter().fold(0.0f64, |a, &b| a.max(b)),
            _ => 0.0,
        }
    }
}

impl Agent for Nmpc {
    fn reset(&mut self, env: &FishEnv) -> Result<()> {
        checked_state(env)?;
        let scenario = env.scenario().expect("checked");
        let has_obstacles = !scenario.obstacles.is_empty();
        let np = self.config.prediction_horizon.unwrap_or(if has_obstacles { 10 } else { 5 });
        let nc = self.config.control_horizon.unwrap_or(3).min(np);
        if let Some(nc_given) = self.config.control_horizon {
            if nc_given > np {
                return Err(Error::config(
                    "control_horizon",
                    format!("must be at most the prediction horizon {np}, got {nc_given}"),
                ));
            }
        }
        let dt = self.config.dt.unwrap_or(scenario.config.dt);
        let m = self.config.constrained_obstacles.min(scenario.obstacles.len());
        let nu = 2 * nc;
        let dims = Dims { np, nc, nu, m, nz: nu + m, rows: 2 * nu + m * np + m, dt };
        if self.dims != Some(dims) {
            self.solver = None;
            self.first_qp = None;
            self.build_patterns(&dims);
            self.xs = vec![State::zeros(); np + 1];
            self.predicted = vec![State::zeros(); np + 1];
            self.jac_a = vec![StateJacobian::zeros(); np];
            self.jac_b = vec![ControlJacobian::zeros(); np];
            self.sens = vec![0.0; (np + 1) * NX * nu];
            self.refs = vec![([0.0; 2], [0.0; 2]); np];
            self.hessian = vec![0.0; dims.nz * dims.nz];
            self.gradient = vec![0.0; dims.nz];
            self.b = vec![0.0; dims.rows];
            self.row_buf = vec![0.0; nu];
            self.dims = Some(dims);
        }
        self.nearest = vec![0; m];
        self.plan = vec![Control::zeros(); nc];
        self.backup = vec![Control::zeros(); nc];
        self.trial_plan = vec![Control::zeros(); nc];
        self.trial_xs = vec![State::zeros(); np + 1];
        self.step_dir = vec![0.0; nu];
        self.has_plan = false;
        self.last = SolveReport::default();
        Ok(())
    }

    fn act(&mut self, env: &FishEnv) -> Result<[f64; 2]> {
        let start = Instant::now();
        let state = checked_state(env)?;
        let Some(d) = self.dims else {
            return Err(Error::state("call agent.reset(env) before act(env)"));
        };
        let scenario = env.scenario().expect("checked");
        if scenario.obstacles.len() < d.m || scenario.config.dt <= 0.0 {
            return Err(Error::state("the env changed since agent.reset(env); reset the agent"));
        }
        let a_max = scenario.config.max_acceleration;
        if d.m > 0 {
            self.choose_obstacles(env, [state[X], state[Y]]);
        }
        let previous_plan_ok = self.has_plan;
        let mut report = SolveReport { status: SolveStatus::Solved, ..SolveReport::default() };
        let mut accepted = 0;
        // Keep the shifted plan to fall back on.
        self.backup.copy_from_slice(&self.plan);
        self.fill_references(env);
        let mut xs = std::mem::take(&mut self.trial_xs);
        let (mut merit, _) = self.merit(env, &state, &self.plan, &mut xs);
        for _ in 0..self.config.sqp_iterations {
            self.linearise(env, &state);
            self.assemble(env);
            let (status, iterations) = self.solve_qp();
            report.sqp_iterations += 1;
            report.qp_iterations += iterations;
            report.qp_status = status;
            let ok = matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved);
            let solution = self.solver.as_ref().map(|s| &s.solution.x[..d.nu]);
            let Some(z) = solution.filter(|z| ok && z.iter().all(|v| v.is_finite())) else {
                break;
            };
            self.step_dir.copy_from_slice(z);
            accepted += 1;
            report.max_slack = self.max_slack();
            // Backtracking on the nonlinear merit: the linearisation of the yaw law is poor
            // where a body speed crosses zero, so a full step can break the clearance.
            let mut alpha = 1.0;
            let mut improved = None;
            for _ in 0..5 {
                for j in 0..d.nc {
                    for comp in 0..2 {
                        let a = self.plan[j][comp] + alpha * a_max * self.step_dir[2 * j + comp];
                        self.trial_plan[j][comp] = a.clamp(-a_max, a_max);
                    }
                }
                let (m, violation) = self.merit(env, &state, &self.trial_plan, &mut xs);
                if m <= merit {
                    improved = Some((m, violation));
                    break;
                }
                alpha *= 0.5;
            }
            let Some((m, violation)) = improved else {
                break; // No decrease along the QP's direction: the plan is as good as it gets.
            };
            merit = m;
            self.plan.copy_from_slice(&self.trial_plan);
            let step = alpha * self.step_dir.iter().fold(0.0f64, |a, b| a.max(b.abs()));
            if step <= self.config.sqp_tolerance && violation <= 1e-3 {
                break;
            }
        }
        self.trial_xs = xs;
        let action = if accepted == report.sqp_iterations {
            self.plan[0]
        } else if accepted > 0 {
            report.status = SolveStatus::Partial;
            self.plan[0]
        } else if previous_plan_ok {
            report.status = SolveStatus::ShiftedPlan;
            report.fallback = true;
            self.plan.copy_from_slice(&self.backup);
            self.plan[0]
        } else {
            report.status = SolveStatus::SafeAction;
            report.fallback = true;
            let brake = braking(&state, a_max);
            self.plan.fill(brake);
            brake
        };
        self.predict(env, &state);
        self.has_plan = true;
        // Shift for the next step's warm start: a_1 … a_{Nc−1}, a_{Nc−1}.
        self.plan.rotate_left(1);
        let last = d.nc - 1;
        if d.nc > 1 {
            self.plan[last] = self.plan[last - 1];
        }
        report.solve_time = start.elapsed().as_secs_f64();
        self.last = report;
        Ok(normalised(&action, a_max))
    }

    fn last_solve_time(&self) -> f64 {
        self.last.solve_time
    }

    fn last_fallback(&self) -> bool {
        self.last.fallback
    }
}
