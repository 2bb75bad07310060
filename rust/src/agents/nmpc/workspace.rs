//! The NMPC's work memory (its cache, as OpEn calls it): the problem sizes, the plan and its
//! line-search scratch, the linearisation along the plan and the horizon's references. Sized
//! at `reset`, reused by every `act`, so a control step does not allocate.
//!
//! With Np the prediction horizon, Nc the control horizon, n_u = 2·Nc the inputs and m the
//! constrained obstacles, the memory holds ζ_0 … ζ_Np of the plan, the Jacobians A_k = ∂F/∂ζ
//! and B_k = ∂F/∂a of each of its Np steps, the sensitivities S_k = ∂ζ_k/∂z ((Np + 1) × 5 ×
//! n_u) and (p_ref, ṗ_ref) at each stage 1..=Np.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::model::{Control, ControlJacobian, State, StateJacobian, NX};

/// Problem sizes fixed at `reset`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(super) struct Dims {
    pub(super) np: usize,
    pub(super) nc: usize,
    /// Input variables, 2·Nc.
    pub(super) nu: usize,
    /// Constrained obstacles (= clearance slacks).
    pub(super) m: usize,
    /// Speed-bound slacks: 1 when the scenario bounds the speed, else 0.
    pub(super) speed: usize,
    /// QP variables, nu + m + speed.
    pub(super) nz: usize,
    /// Constraint rows: 2·nu (box) + m·Np (clearance) + m (slack ≥ 0), then with a speed
    /// bound Np (speed) + 1 (its slack ≥ 0).
    pub(super) rows: usize,
    pub(super) dt: f64,
}

impl Dims {
    /// The sizes of horizons `np`, `nc` with `m` constrained obstacles, `speed` (0 or 1)
    /// speed-bound slacks and step `dt` (s).
    pub(super) fn new(np: usize, nc: usize, m: usize, speed: usize, dt: f64) -> Self {
        let nu = 2 * nc;
        let rows = 2 * nu + m * np + m + speed * (np + 1);
        Dims { np, nc, nu, m, speed, nz: nu + m + speed, rows, dt }
    }

    /// The first speed-bound row (the speed rows k = 1..=Np follow, then the slack's row).
    pub(super) fn speed_row(&self) -> usize {
        2 * self.nu + self.m * self.np + self.m
    }
}

/// The plan and its linearisation (everything but the QP's data).
#[derive(Serialize, Deserialize)]
pub(super) struct Workspace {
    /// Current plan a_0 … a_{Nc−1} (m/s²).
    pub(super) plan: Vec<Control>,
    /// The plan at the start of `act` (the shifted previous solution), to fall back on.
    pub(super) backup: Vec<Control>,
    /// Line-search scratch: a trial plan, its states, and the QP's step (normalised).
    pub(super) trial_plan: Vec<Control>,
    pub(super) trial_xs: Vec<State>,
    pub(super) step_dir: Vec<f64>,
    pub(super) has_plan: bool,
    /// Predicted states of the accepted plan, ζ_0 … ζ_Np.
    pub(super) predicted: Vec<State>,
    // Linearisation along the plan.
    pub(super) xs: Vec<State>,
    pub(super) jac_a: Vec<StateJacobian>,
    pub(super) jac_b: Vec<ControlJacobian>,
    /// Sensitivities ∂ζ_k/∂z, (Np+1) × 5 × nu, row-major per stage.
    pub(super) sens: Vec<f64>,
    /// Reference position and velocity per stage 1..=Np.
    pub(super) refs: Vec<([f64; 2], [f64; 2])>,
    /// Constrained obstacle indices, nearest first.
    pub(super) nearest: Vec<usize>,
}

impl Workspace {
    /// No memory yet (sized by the first `reset`).
    pub(super) fn new() -> Self {
        Workspace {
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
        }
    }

    /// Sizes the linearisation for `d` (only when the sizes change).
    pub(super) fn size(&mut self, d: &Dims) {
        let (np, nu) = (d.np, d.nu);
        self.xs = vec![State::zeros(); np + 1];
        self.predicted = vec![State::zeros(); np + 1];
        self.jac_a = vec![StateJacobian::zeros(); np];
        self.jac_b = vec![ControlJacobian::zeros(); np];
        self.sens = vec![0.0; (np + 1) * NX * nu];
        self.refs = vec![([0.0; 2], [0.0; 2]); np];
    }

    /// Starts an episode: a zero plan, no previous plan to fall back on.
    pub(super) fn restart(&mut self, d: &Dims) {
        self.nearest = vec![0; d.m];
        self.plan = vec![Control::zeros(); d.nc];
        self.backup = vec![Control::zeros(); d.nc];
        self.trial_plan = vec![Control::zeros(); d.nc];
        self.trial_xs = vec![State::zeros(); d.np + 1];
        self.step_dir = vec![0.0; d.nu];
        self.has_plan = false;
    }

    /// The length of every buffer, by name.
    fn lengths(&self) -> [(&'static str, usize); 12] {
        [
            ("plan", self.plan.len()),
            ("backup", self.backup.len()),
            ("trial_plan", self.trial_plan.len()),
            ("trial_xs", self.trial_xs.len()),
            ("step_dir", self.step_dir.len()),
            ("predicted", self.predicted.len()),
            ("xs", self.xs.len()),
            ("jac_a", self.jac_a.len()),
            ("jac_b", self.jac_b.len()),
            ("sens", self.sens.len()),
            ("refs", self.refs.len()),
            ("nearest", self.nearest.len()),
        ]
    }

    /// Checks every buffer has the length `reset` gives it for `d` and the warm start is
    /// finite (the rest is overwritten before it is read). Errors name `work.<buffer>`.
    pub(super) fn validate(&self, d: &Dims) -> Result<()> {
        let mut sized = Workspace::new();
        sized.size(d);
        sized.restart(d);
        let wrong = self.lengths().into_iter().zip(sized.lengths()).find(|(a, b)| a.1 != b.1);
        if let Some(((name, len), (_, expected))) = wrong {
            return Err(Error::config(
                format!("work.{name}"),
                format!("must have {expected} entries for the horizons in use, got {len}"),
            ));
        }
        if !self.plan.iter().all(|a| a.iter().all(|x| x.is_finite())) {
            return Err(Error::config("work.plan", "the warm start must be finite"));
        }
        Ok(())
    }

    /// ∂ζ_k[i]/∂z, a row of nu entries.
    pub(super) fn sens_row(sens: &[f64], nu: usize, k: usize, i: usize) -> &[f64] {
        &sens[(k * NX + i) * nu..(k * NX + i + 1) * nu]
    }
}
