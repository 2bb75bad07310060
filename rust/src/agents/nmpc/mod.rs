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
//! the slacks), and solves the QP with the `qp_solver`: clarabel's interior point (default)
//! or a dense dual active set (`active_set.rs`, ~10× faster on these QPs of a few variables
//! and tens of rows, cheap enough to run the SQP to convergence). The first plan of a control
//! step is the previous solution shifted by one step (warm start). The clarabel solver is
//! built once, on the first QP, and afterwards only its data are updated (clarabel keeps the
//! first data's equilibration, so a restored copy rebuilds from those); the active set takes
//! the last QP's active rows as its guess. The work memory is allocated at `reset`. A QP that is not solved, or a non-finite solution, never becomes the action: the
//! agent falls back to the shifted previous plan, then to braking (see [`super::braking`]),
//! and says so in [`SolveReport`].
//!
//! ## Rooms
//!
//! `workspace.rs`: the work memory sized at `reset` (plan, linearisation, references);
//! `condensing.rs`: the sensitivities S_k and the condensed QP's assembly; `qp.rs`: the QP's
//! data and its solvers (clarabel, built on the first QP and afterwards updated, or the active
//! set); `active_set.rs`: the dense Goldfarb–Idnani solver; `report.rs`: the status and
//! report of a step. This file: the SQP loop (merit, line search, fallbacks, warm start).

mod active_set;
mod condensing;
mod config;
mod qp;
mod report;
mod workspace;

pub use config::{NmpcConfig, QpSolver, KEYWORDS};
pub use report::{SolveReport, SolveStatus};

use serde::{Deserialize, Serialize};
use std::time::Instant;

use clarabel::solver::SolverStatus;

use super::estimator::{disturbed_step, Disturbance, Disturbed, Estimator};
use super::report::{Detail, Report};
use super::situation::Situation;
use super::{braking, normalised, Agent};
use crate::error::{Error, Result};
use crate::model::{Control, State, PSI, U, V, X, Y};
use crate::obstacles::{insert_nearest, Obstacle};
use crate::overlay::{finite_prefix, Overlay};
use crate::snapshot::Restore;
use qp::Qp;
use workspace::{Dims, Workspace};

/// The NMPC agent. Work memory is allocated by `reset` and reused by every `act`.
/// Serialisable (pickle): everything but the clarabel solver, rebuilt on the next solve.
#[derive(Serialize, Deserialize)]
pub struct Nmpc {
    config: NmpcConfig,
    dims: Option<Dims>,
    /// The plan, its linearisation and the references.
    work: Workspace,
    /// The QP's data and solver.
    qp: Qp,
    /// The disturbance estimator (`current_model = estimated`; idle otherwise).
    estimator: Estimator,
    /// The disturbance the last `act` predicted with (zero before it, and for "none").
    disturbance: Disturbance,
    last: SolveReport,
    /// The obstacles the last `act` constrained, for [`Agent::overlay`] (not saved: a
    /// restored agent shows them from its next `act`).
    #[serde(skip)]
    constrained: Constrained,
}

/// Circles (x, y, r) of the constrained obstacles of an `act`, at most 32 (no allocation).
#[derive(Debug, Clone, Copy, Default)]
struct Constrained {
    circles: [[f64; 3]; 32],
    len: usize,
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
            work: Workspace::new(),
            qp: Qp::new(),
            estimator: Estimator::default(),
            disturbance: Disturbance::default(),
            last: SolveReport::default(),
            constrained: Constrained::default(),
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

    /// The disturbance the last `act` predicted with: the estimate ("estimated"), the
    /// situation's current ("oracle") or zero ("none", and before the first act).
    pub fn disturbance(&self) -> Disturbance {
        self.disturbance
    }

    /// Predicted states ζ_0 … ζ_Np of the last accepted plan (empty before the first act).
    pub fn predicted(&self) -> &[State] {
        if self.work.has_plan {
            &self.work.predicted
        } else {
            &[]
        }
    }

    /// Checks the invariants `new`, `reset` and `act` keep (a restored agent is held to
    /// them), each error naming its field: the config's validation; after a reset, sizes
    /// (`dims`) that config gives (its horizons or the paper's, its `dt` or a positive one,
    /// at most its constrained obstacles), the work memory and QP data of those sizes, a
    /// finite warm start; before one, no plan; a consistent report.
    pub fn validate(&self) -> Result<()> {
        let c = &self.config;
        c.validate()?;
        match self.dims {
            Some(d) => {
                // Constrained obstacles mean the episode had obstacles, and their horizons.
                let horizons = [false, true]
                    .into_iter()
                    .any(|with| (with || d.m == 0) && c.horizons(with).ok() == Some((d.np, d.nc)));
                let dt = match c.dt {
                    Some(dt) => d.dt == dt,
                    None => d.dt.is_finite() && d.dt > 0.0,
                };
                let sizes = d.m <= c.constrained_obstacles
                    && d.speed <= 1
                    && Dims::new(d.np, d.nc, d.m, d.speed, d.dt) == d;
                if !(horizons && dt && sizes) {
                    return Err(Error::config(
                        "dims",
                        format!("must be sizes `reset` gives under the config, got {d:?}"),
                    ));
                }
                self.work.validate(&d)?;
                self.qp.validate(&d)?;
            }
            None if self.work.has_plan || self.last.status != SolveStatus::NotRun => {
                return Err(Error::config(
                    "dims",
                    "an agent has a plan and a solve report only after its reset",
                ));
            }
            None => {}
        }
        self.estimator.validate("estimator")?;
        c.current_model.check_disturbance(&self.disturbance)?;
        self.last.validate(c)
    }

    /// Records that the normalised `action`, not this agent's own, was applied after its last
    /// `act`, so the estimator predicts from what the plant got (an expert labelling the
    /// states another policy visits).
    pub fn replace_applied(&mut self, action: [f64; 2], a_max: f64) {
        let control = super::estimator::applied_control(action, a_max);
        self.estimator.replace_applied(control);
    }

    /// (Np, Nc, T) in use (after `reset`).
    pub fn horizons(&self) -> Option<(usize, usize, f64)> {
        self.dims.map(|d| (d.np, d.nc, d.dt))
    }

    /// The reference position and velocity at each stage of the horizon.
    fn fill_references(&mut self, situation: &Situation) {
        let d = self.dims.expect("reset");
        let t0 = situation.time;
        for k in 1..=d.np {
            let t = t0 + k as f64 * d.dt;
            self.work.refs[k - 1] = situation.reference.state_at(t);
        }
    }

    /// The nonlinear objective of `plan` (the QP's cost, with each constrained obstacle's
    /// clearance violation priced by the slack penalty) and the largest violation (m), from a
    /// simulation of the model into `xs`.
    fn merit(
        &self,
        situation: &Situation,
        state: &State,
        plan: &[Control],
        xs: &mut [State],
    ) -> (f64, f64) {
        let d = self.dims.expect("reset");
        let c = &self.config;
        let dist = &self.disturbance;
        let mut violations = [0.0f64; 32];
        let mut speed_violation = 0.0f64;
        let v_max = situation.limits.max_speed.unwrap_or(f64::INFINITY);
        let mut cost = 0.0;
        xs[0] = *state;
        for k in 1..=d.np {
            let a = plan[(k - 1).min(d.nc - 1)];
            let x =
                disturbed_step(&situation.model, dist, situation.integrator, &xs[k - 1], &a, d.dt);
            xs[k] = x;
            let (p_ref, v_ref) = self.work.refs[k - 1];
            let (s, co) = x[PSI].sin_cos();
            let (vx, vy) = super::estimator::ground_velocity(x[U], x[V], s, co, dist.current);
            cost += c.position_weight * ((x[X] - p_ref[0]).powi(2) + (x[Y] - p_ref[1]).powi(2));
            cost += c.velocity_weight * ((vx - v_ref[0]).powi(2) + (vy - v_ref[1]).powi(2));
            cost += c.control_weight * (a[0] * a[0] + a[1] * a[1]);
            let speed_sq = x[U] * x[U] + x[V] * x[V];
            let lead = c.lead(k, d.dt);
            for i in 0..situation.obstacles.len() {
                let centre = situation.predicted_centre(i, lead);
                let dist_sq = (x[X] - centre[0]).powi(2) + (x[Y] - centre[1]).powi(2);
                cost += c.obstacle_weight * speed_sq / (dist_sq + c.obstacle_zeta);
            }
            // An empty slot (fewer obstacles sensed than constrained) has no violation.
            for (m, &o) in self.work.nearest.iter().enumerate().filter(|(_, &o)| o != usize::MAX) {
                let ob = &situation.obstacles[o];
                let required = situation.required_clearance(ob, c.clearance_margin);
                let moved = Obstacle { centre: situation.predicted_centre(o, lead), ..*ob };
                let gap = required - moved.centre_distance([x[X], x[Y]]);
                violations[m] = violations[m].max(gap);
            }
            if d.speed > 0 {
                speed_violation = speed_violation.max(x[U].hypot(x[V]) - v_max);
            }
        }
        let mut worst = 0.0f64;
        for &v in violations[..d.m].iter().chain([speed_violation].iter().take(d.speed)) {
            cost += c.slack_weight * v + c.slack_weight_quadratic * v * v;
            worst = worst.max(v);
        }
        (if cost.is_finite() { cost } else { f64::INFINITY }, worst)
    }

    /// Picks the constrained obstacles: the `m` nearest to `position` (by their circles, as
    /// they are now); slots beyond the sensed obstacles are empty (`usize::MAX`).
    fn choose_obstacles(&mut self, situation: &Situation, position: [f64; 2]) {
        let m = self.work.nearest.len();
        let mut best: [(f64, usize); 32] = [(f64::INFINITY, usize::MAX); 32];
        for (i, o) in situation.obstacles.iter().enumerate() {
            insert_nearest(&mut best[..m], o.centre_distance(position) - o.radius, i);
        }
        for (slot, (_, i)) in self.work.nearest.iter_mut().zip(best.iter()) {
            *slot = *i;
        }
    }

    /// Simulates the accepted plan into `predicted`.
    fn predict(&mut self, situation: &Situation, state: &State) {
        let d = self.dims.expect("reset");
        let w = &mut self.work;
        w.predicted[0] = *state;
        for k in 0..d.np {
            let a = w.plan[k.min(d.nc - 1)];
            w.predicted[k + 1] = disturbed_step(
                &situation.model,
                &self.disturbance,
                situation.integrator,
                &w.predicted[k],
                &a,
                d.dt,
            );
        }
    }

    /// One linearisation along the plan, with the model alone in calm water (its exact code).
    fn linearise(&mut self, d: &Dims, situation: &Situation, state: &State) {
        if self.disturbance.is_zero() {
            condensing::linearise(&mut self.work, d, &situation.model, situation, state);
        } else {
            let model = Disturbed { model: &situation.model, disturbance: self.disturbance };
            condensing::linearise(&mut self.work, d, &model, situation, state);
        }
    }
}

impl Restore for Nmpc {
    fn restore(&mut self) -> Result<()> {
        // The clarabel solver is rebuilt on the next solve, from the first QP's data.
        self.validate()
    }
}

impl crate::agents::RegisteredAgent for Nmpc {
    type Config = NmpcConfig;
    const KIND: &'static str = "nmpc";
    const CLASS: &'static str = "NMPC";
    const SUMMARY: &'static str = "Nonlinear MPC of the paper (Eq. 19–22), solved by SQP";
    const KEYWORDS: &'static [crate::schema::Keyword<NmpcConfig>] = KEYWORDS;
    fn build(config: NmpcConfig, weights: Option<crate::agents::mlp::MlpWeights>) -> Result<Self> {
        debug_assert!(weights.is_none(), "the registry refuses weights for nmpc");
        Nmpc::new(config)
    }
}

impl Agent for Nmpc {
    fn reset(&mut self, situation: &Situation) -> Result<()> {
        situation.checked_state()?;
        let (np, nc) = self.config.horizons(
            !situation.obstacles.is_empty() || situation.limits.sensing_range.is_some(),
        )?;
        let dt = self.config.dt.unwrap_or(situation.limits.dt);
        // With limited sensing the obstacles come and go: size for the most that may be
        // constrained, and expect them (the paper's horizon with obstacles).
        let sensing = situation.limits.sensing_range.is_some();
        let m = match sensing {
            true => self.config.constrained_obstacles,
            false => self.config.constrained_obstacles.min(situation.obstacles.len()),
        };
        let speed = usize::from(situation.limits.max_speed.is_some());
        let dims = Dims::new(np, nc, m, speed, dt);
        if self.dims != Some(dims) {
            self.qp.size(&dims);
            self.work.size(&dims);
            self.dims = Some(dims);
        }
        self.work.restart(&dims);
        self.qp.restart(&dims);
        self.estimator.reset();
        self.disturbance = Disturbance::default();
        self.last = SolveReport::default();
        self.constrained.len = 0;
        Ok(())
    }

    fn act(&mut self, situation: &Situation) -> Result<[f64; 2]> {
        let start = Instant::now();
        let state = situation.checked_state()?;
        let Some(d) = self.dims else {
            return Err(Error::state("call agent.reset(env) before act(env)"));
        };
        let speed_bound = usize::from(situation.limits.max_speed.is_some());
        if situation.limits.dt <= 0.0 || speed_bound != d.speed {
            return Err(Error::state("the env changed since agent.reset(env); reset the agent"));
        }
        let a_max = situation.limits.max_acceleration;
        let (model, estimator) = (self.config.current_model, &mut self.estimator);
        self.disturbance =
            model.disturbance(estimator, &self.config.estimator, situation, &state)?;
        self.constrained.len = 0;
        if d.m > 0 {
            self.choose_obstacles(situation, [state[X], state[Y]]);
            for &o in self.work.nearest.iter().filter(|&&o| o != usize::MAX) {
                let ob = &situation.obstacles[o];
                let c = &mut self.constrained;
                c.circles[c.len] = [ob.centre[0], ob.centre[1], ob.radius];
                c.len += 1;
            }
        }
        let previous_plan_ok = self.work.has_plan;
        let mut report = SolveReport { status: SolveStatus::Solved, ..SolveReport::default() };
        let mut accepted = 0;
        // Keep the shifted plan to fall back on.
        self.work.backup.copy_from_slice(&self.work.plan);
        self.fill_references(situation);
        let mut xs = std::mem::take(&mut self.work.trial_xs);
        let (mut merit, _) = self.merit(situation, &state, &self.work.plan, &mut xs);
        for _ in 0..self.config.sqp_iterations {
            self.linearise(&d, situation, &state);
            let current = self.disturbance.current;
            condensing::assemble(&mut self.qp, &self.work, &d, &self.config, situation, current);
            let (status, iterations) = self.qp.solve(&d, &self.config);
            report.sqp_iterations += 1;
            report.qp_iterations += iterations;
            report.qp_status = status;
            let ok = matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved);
            let solution = self.qp.solution(d.nu);
            let Some(z) = solution.filter(|z| ok && z.iter().all(|v| v.is_finite())) else {
                break;
            };
            self.work.step_dir.copy_from_slice(z);
            accepted += 1;
            report.max_slack = self.qp.max_slack(&d);
            report.speed_slack = self.qp.speed_slack(&d);
            // Backtracking on the nonlinear merit: the linearisation of the yaw law is poor
            // where a body speed crosses zero, so a full step can break the clearance.
            let mut alpha = 1.0;
            let mut improved = None;
            for _ in 0..5 {
                let w = &mut self.work;
                for j in 0..d.nc {
                    for comp in 0..2 {
                        let a = w.plan[j][comp] + alpha * a_max * w.step_dir[2 * j + comp];
                        w.trial_plan[j][comp] = a.clamp(-a_max, a_max);
                    }
                }
                let (m, violation) = self.merit(situation, &state, &self.work.trial_plan, &mut xs);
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
            let w = &mut self.work;
            w.plan.copy_from_slice(&w.trial_plan);
            let step = alpha * w.step_dir.iter().fold(0.0f64, |a, b| a.max(b.abs()));
            if step <= self.config.sqp_tolerance && violation <= 1e-3 {
                break;
            }
        }
        self.work.trial_xs = xs;
        let w = &mut self.work;
        let action = if accepted == report.sqp_iterations {
            w.plan[0]
        } else if accepted > 0 {
            report.status = SolveStatus::Partial;
            w.plan[0]
        } else if previous_plan_ok {
            report.status = SolveStatus::ShiftedPlan;
            report.fallback = true;
            w.plan.copy_from_slice(&w.backup);
            w.plan[0]
        } else {
            report.status = SolveStatus::SafeAction;
            report.fallback = true;
            let brake = braking(&state, a_max);
            w.plan.fill(brake);
            brake
        };
        self.predict(situation, &state);
        let w = &mut self.work;
        w.has_plan = true;
        // Shift for the next step's warm start: a_1 … a_{Nc−1}, a_{Nc−1}.
        w.plan.rotate_left(1);
        let last = d.nc - 1;
        if d.nc > 1 {
            w.plan[last] = w.plan[last - 1];
        }
        let normalised = normalised(&action, a_max);
        self.estimator.applied(super::estimator::applied_control(normalised, a_max));
        report.current = self.disturbance.current;
        report.bias = self.disturbance.bias;
        report.solve_time = start.elapsed().as_secs_f64();
        self.last = report;
        Ok(normalised)
    }

    fn last_report(&self) -> Report {
        Report {
            status: self.last.status.into(),
            iterations: self.last.sqp_iterations,
            solve_time: self.last.solve_time,
            fallback: self.last.fallback,
        }
    }

    fn details(&self) -> Vec<(&'static str, Detail)> {
        let r = &self.last;
        vec![
            ("qp_status", Detail::Name(format!("{:?}", r.qp_status))),
            ("sqp_iterations", Detail::Count(r.sqp_iterations)),
            ("qp_iterations", Detail::Count(r.qp_iterations as usize)),
            ("max_slack", Detail::Real(r.max_slack)),
            ("speed_slack", Detail::Real(r.speed_slack)),
            ("current_estimate", Detail::Pair(r.current)),
            ("bias", Detail::Pair(r.bias)),
        ]
    }

    fn planned_states(&self) -> &[State] {
        self.predicted()
    }

    fn horizons_in_use(&self) -> Option<(usize, usize, f64)> {
        self.horizons()
    }

    fn current_estimate(&self) -> [f64; 2] {
        self.disturbance().current
    }

    /// The predicted positions p_0 … p_Np of the last accepted plan (cut at a non-finite
    /// one) and the obstacles that `act` constrained, as it saw them.
    fn overlay(&self) -> Overlay {
        let predicted = self.predicted();
        if predicted.is_empty() {
            return Overlay::default();
        }
        let c = &self.constrained;
        Overlay {
            plans: vec![finite_prefix(predicted.iter().map(|s| [s[X], s[Y]]))],
            highlighted: c.circles[..c.len]
                .iter()
                .filter(|o| o.iter().all(|v| v.is_finite()) && o[2] >= 0.0)
                .copied()
                .collect(),
            ..Overlay::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::agents::estimator::CurrentModel;
    use crate::env::{FishEnv, OBS_DIM};
    use crate::scenario::ScenarioConfig;

    use crate::error::field_of;

    /// An NMPC that has acted `steps` times on CircleObstacles (obstacles: Np = 10).
    fn acted(steps: usize) -> Nmpc {
        let mut env = FishEnv::new(ScenarioConfig::circle_obstacles()).unwrap();
        env.reset(Some(0)).unwrap();
        let mut nmpc = Nmpc::new(NmpcConfig::default()).unwrap();
        nmpc.validate().unwrap();
        nmpc.reset(&env.situation().unwrap()).unwrap();
        let mut obs = [0.0f32; OBS_DIM];
        for _ in 0..steps {
            let action = nmpc.act(&env.situation().unwrap()).unwrap();
            nmpc.validate().unwrap();
            env.step(action, &mut obs).unwrap();
        }
        nmpc
    }

    #[test]
    fn work_memory_and_report_must_fit_the_config() {
        acted(0).validate().unwrap();
        let broken = |change: &dyn Fn(&mut Nmpc)| {
            let mut nmpc = acted(3);
            change(&mut nmpc);
            field_of(nmpc.validate())
        };
        assert_eq!(broken(&|a| a.config.qp_tolerance = f64::NAN), "qp_tolerance");
        assert_eq!(broken(&|a| a.dims.as_mut().unwrap().np = 7), "dims");
        assert_eq!(broken(&|a| a.dims.as_mut().unwrap().rows += 1), "dims");
        assert_eq!(broken(&|a| a.dims.as_mut().unwrap().m = 33), "dims");
        assert_eq!(broken(&|a| a.dims.as_mut().unwrap().dt = -0.05), "dims");
        assert_eq!(broken(&|a| a.config.dt = Some(0.02)), "dims");
        assert_eq!(broken(&|a| a.work.plan.truncate(1)), "work.plan");
        assert_eq!(broken(&|a| a.work.plan[0][1] = f64::NAN), "work.plan");
        assert_eq!(broken(&|a| a.work.sens.push(0.0)), "work.sens");
        assert_eq!(broken(&|a| a.work.nearest.clear()), "work.nearest");
        assert_eq!(broken(&|a| a.qp.b.clear()), "qp.b");
        assert_eq!(broken(&|a| a.last.sqp_iterations = 4), "last_solve.sqp_iterations");
        assert_eq!(broken(&|a| a.last.fallback = !a.last.fallback), "last_solve.fallback");
        assert_eq!(broken(&|a| a.last.solve_time = -1.0), "last_solve.solve_time");
        assert_eq!(broken(&|a| a.last.max_slack = f64::NAN), "last_solve.max_slack");
        assert_eq!(broken(&|a| a.last.status = SolveStatus::NotRun), "last_solve.status");
        assert_eq!(broken(&|a| a.last.speed_slack = f64::NAN), "last_solve.speed_slack");
        assert_eq!(broken(&|a| a.last.current[1] = f64::INFINITY), "last_solve.current");
        // "none" predicts with no disturbance; an estimate must be finite.
        assert_eq!(broken(&|a| a.disturbance.current = [0.1, 0.0]), "disturbance");
        let nan_estimate = |a: &mut Nmpc| {
            a.config.current_model = CurrentModel::Estimated;
            a.disturbance.bias = [f64::NAN, 0.0];
        };
        assert_eq!(broken(&nan_estimate), "disturbance");
        let bad_estimator = |a: &mut Nmpc| {
            let nan = Disturbance { current: [f64::NAN, 0.0], bias: [0.0; 2] };
            a.estimator = Estimator::with_estimate(nan);
        };
        assert_eq!(broken(&bad_estimator), "estimator.estimate");
        // Before a reset there is no plan and no report.
        let mut fresh = Nmpc::new(NmpcConfig::default()).unwrap();
        fresh.work.has_plan = true;
        assert_eq!(field_of(fresh.validate()), "dims");
    }
}
