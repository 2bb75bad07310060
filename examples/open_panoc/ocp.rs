//! The optimal-control problem OpEn solves: the NMPC's cost and clearance constraints by
//! single shooting, with the gradient by one forward simulation and one adjoint pass.

use fishenv_core::agents::estimator::ground_velocity;
use fishenv_core::agents::nmpc::NmpcConfig;
use fishenv_core::agents::Situation;
use fishenv_core::model::{step, step_with_jacobians, Control, State, PSI, U, V, X, Y};
use fishenv_core::model::{ControlJacobian, StateJacobian};

use super::{MAX_M, MAX_NP};

/// One control step's problem: the situation's data the cost and constraints need.
pub(crate) struct Ocp<'a> {
    pub(crate) situation: &'a Situation<'a>,
    pub(crate) state: State,
    pub(crate) np: usize,
    pub(crate) nc: usize,
    pub(crate) dt: f64,
    pub(crate) a_max: f64,
    pub(crate) refs: [([f64; 2], [f64; 2]); MAX_NP],
    /// The constrained obstacles (indices into the situation's), nearest first.
    pub(crate) nearest: [usize; MAX_M],
    pub(crate) m: usize,
    /// Their required clearances d_req (m).
    pub(crate) required: [f64; MAX_M],
    pub(crate) config: NmpcConfig,
    /// ρ of the penalty mode (0: the constraints are not in the cost).
    pub(crate) penalty: f64,
}

impl Ocp<'_> {
    pub(crate) fn control(&self, z: &[f64], k: usize) -> Control {
        let j = 2 * k.min(self.nc - 1);
        Control::new(self.a_max * z[j], self.a_max * z[j + 1])
    }

    pub(crate) fn centre(&self, o: usize, k: usize) -> [f64; 2] {
        let lead = if self.config.predict_obstacles { k as f64 * self.dt } else { 0.0 };
        self.situation.predicted_centre(o, lead)
    }

    /// ζ_0 … ζ_Np of inputs z.
    pub(crate) fn simulate(&self, z: &[f64], xs: &mut [State; MAX_NP + 1]) {
        let s = self.situation;
        xs[0] = self.state;
        for k in 0..self.np {
            xs[k + 1] = step(&s.model, s.integrator, &xs[k], &self.control(z, k), self.dt);
        }
    }

    /// ζ_0 … ζ_Np with each step's Jacobians A_k, B_k.
    pub(crate) fn linearise(
        &self,
        z: &[f64],
        xs: &mut [State; MAX_NP + 1],
        ja: &mut [StateJacobian; MAX_NP],
        jb: &mut [ControlJacobian; MAX_NP],
    ) {
        let s = self.situation;
        xs[0] = self.state;
        for k in 0..self.np {
            let (next, a, b) =
                step_with_jacobians(&s.model, s.integrator, &xs[k], &self.control(z, k), self.dt);
            xs[k + 1] = next;
            ja[k] = a;
            jb[k] = b;
        }
    }

    /// g_{o,k} = d_req − ‖p_k − c_o‖ and its gradient in ζ_k's (X, Y).
    pub(crate) fn clearance(&self, x: &State, slot: usize, k: usize) -> (f64, [f64; 2]) {
        let c = self.centre(self.nearest[slot], k);
        let (dx, dy) = (x[X] - c[0], x[Y] - c[1]);
        let d = dx.hypot(dy);
        let (nx, ny) = if d > 1e-9 { (dx / d, dy / d) } else { (1.0, 0.0) };
        (self.required[slot] - d, [-nx, -ny])
    }

    /// ℓ_k(ζ_k) (the stage cost without the control term) and, if asked, ∇ℓ_k.
    pub(crate) fn stage(&self, x: &State, k: usize, grad: Option<&mut State>) -> f64 {
        let c = &self.config;
        let (p_ref, v_ref) = self.refs[k - 1];
        let (s, co) = x[PSI].sin_cos();
        let (u, v) = (x[U], x[V]);
        let (wx, wy) = ground_velocity(u, v, s, co, [0.0; 2]);
        let (ex, ey) = (x[X] - p_ref[0], x[Y] - p_ref[1]);
        let (evx, evy) = (wx - v_ref[0], wy - v_ref[1]);
        let mut cost =
            c.position_weight * (ex * ex + ey * ey) + c.velocity_weight * (evx * evx + evy * evy);
        let mut g = State::zeros();
        g[X] = 2.0 * c.position_weight * ex;
        g[Y] = 2.0 * c.position_weight * ey;
        let w2 = 2.0 * c.velocity_weight;
        g[U] += w2 * (evx * co + evy * s);
        g[V] += w2 * (-evx * s + evy * co);
        g[PSI] += w2 * (evx * (-u * s - v * co) + evy * (u * co - v * s));
        let speed_sq = u * u + v * v;
        for o in 0..self.situation.obstacles.len() {
            let centre = self.centre(o, k);
            let (dx, dy) = (x[X] - centre[0], x[Y] - centre[1]);
            let den = dx * dx + dy * dy + c.obstacle_zeta;
            cost += c.obstacle_weight * speed_sq / den;
            g[U] += 2.0 * c.obstacle_weight * u / den;
            g[V] += 2.0 * c.obstacle_weight * v / den;
            let dd = -c.obstacle_weight * speed_sq / (den * den);
            g[X] += 2.0 * dx * dd;
            g[Y] += 2.0 * dy * dd;
        }
        if self.penalty > 0.0 {
            for slot in 0..self.m {
                let (viol, n) = self.clearance(x, slot, k);
                if viol > 0.0 {
                    cost += self.penalty * viol * viol;
                    g[X] += 2.0 * self.penalty * viol * n[0];
                    g[Y] += 2.0 * self.penalty * viol * n[1];
                }
            }
        }
        if let Some(out) = grad {
            *out = g;
        }
        cost
    }

    /// R ‖a‖² over the Np steps, in z.
    pub(crate) fn control_cost(&self, z: &[f64]) -> f64 {
        (0..self.np).map(|k| self.control(z, k).norm_squared()).sum::<f64>()
            * self.config.control_weight
    }

    pub(crate) fn cost(&self, z: &[f64]) -> f64 {
        let mut xs = [State::zeros(); MAX_NP + 1];
        self.simulate(z, &mut xs);
        let stages: f64 = (1..=self.np).map(|k| self.stage(&xs[k], k, None)).sum();
        stages + self.control_cost(z)
    }

    /// The adjoint pass: ∂/∂z of Σ_k φ_k(ζ_k), given ∇φ_k for k = 1..Np in `stage_grads`.
    pub(crate) fn adjoint(
        &self,
        stage_grads: &[State; MAX_NP + 1],
        ja: &[StateJacobian; MAX_NP],
        jb: &[ControlJacobian; MAX_NP],
        out: &mut [f64],
    ) {
        let mut lambda = State::zeros();
        for k in (1..=self.np).rev() {
            lambda += stage_grads[k];
            let da = jb[k - 1].transpose() * lambda;
            let j = 2 * (k - 1).min(self.nc - 1);
            out[j] += self.a_max * da[0];
            out[j + 1] += self.a_max * da[1];
            lambda = ja[k - 1].transpose() * lambda;
        }
    }

    pub(crate) fn gradient(&self, z: &[f64], out: &mut [f64]) {
        let mut xs = [State::zeros(); MAX_NP + 1];
        let mut ja = [StateJacobian::zeros(); MAX_NP];
        let mut jb = [ControlJacobian::zeros(); MAX_NP];
        self.linearise(z, &mut xs, &mut ja, &mut jb);
        let mut grads = [State::zeros(); MAX_NP + 1];
        for k in 1..=self.np {
            self.stage(&xs[k], k, Some(&mut grads[k]));
        }
        out.fill(0.0);
        // R ‖a_k‖² with a_k = a_max z_block: 2 R a_max² z per step the block is held.
        for k in 0..self.np {
            let j = 2 * k.min(self.nc - 1);
            for i in j..j + 2 {
                out[i] += 2.0 * self.config.control_weight * self.a_max * self.a_max * z[i];
            }
        }
        self.adjoint(&grads, &ja, &jb, out);
    }

    /// F1(z): g_{o,k}, row slot·Np + k − 1.
    pub(crate) fn constraints(&self, z: &[f64], out: &mut [f64]) {
        let mut xs = [State::zeros(); MAX_NP + 1];
        self.simulate(z, &mut xs);
        for slot in 0..self.m {
            for k in 1..=self.np {
                out[slot * self.np + k - 1] = self.clearance(&xs[k], slot, k).0;
            }
        }
    }

    /// max(0, F1(z)) (the penalty method's F2).
    pub(crate) fn violations(&self, z: &[f64], out: &mut [f64]) {
        self.constraints(z, out);
        out.iter_mut().for_each(|g| *g = g.max(0.0));
    }

    /// JF1(z)ᵀ d (`positive`: of max(0, F1), whose rows vanish where g ≤ 0).
    pub(crate) fn constraints_jt(&self, z: &[f64], d: &[f64], out: &mut [f64], positive: bool) {
        let mut xs = [State::zeros(); MAX_NP + 1];
        let mut ja = [StateJacobian::zeros(); MAX_NP];
        let mut jb = [ControlJacobian::zeros(); MAX_NP];
        self.linearise(z, &mut xs, &mut ja, &mut jb);
        let mut grads = [State::zeros(); MAX_NP + 1];
        for slot in 0..self.m {
            for k in 1..=self.np {
                let (g, n) = self.clearance(&xs[k], slot, k);
                if positive && g <= 0.0 {
                    continue;
                }
                let w = d[slot * self.np + k - 1];
                grads[k][X] += w * n[0];
                grads[k][Y] += w * n[1];
            }
        }
        out.fill(0.0);
        self.adjoint(&grads, &ja, &jb, out);
    }
}

/// The largest relative error of the adjoint gradient of f and of JF1ᵀ d (d = 1) against
/// central differences at `z`.
pub(crate) fn gradient_errors(ocp: &Ocp, z: &[f64]) -> (f64, f64) {
    let (nz, n1) = (z.len(), ocp.m * ocp.np);
    let (mut g, mut jt) = (vec![0.0; nz], vec![0.0; nz]);
    ocp.gradient(z, &mut g);
    let ones = vec![1.0; n1];
    ocp.constraints_jt(z, &ones, &mut jt, false);
    let (mut zp, h) = (z.to_vec(), 1e-6);
    let (mut err_f, mut err_c) = (0.0f64, 0.0f64);
    let (mut up, mut down) = (vec![0.0; n1], vec![0.0; n1]);
    for i in 0..nz {
        zp[i] = z[i] + h;
        let fp = ocp.cost(&zp);
        ocp.constraints(&zp, &mut up);
        zp[i] = z[i] - h;
        let fm = ocp.cost(&zp);
        ocp.constraints(&zp, &mut down);
        zp[i] = z[i];
        let fd = (fp - fm) / (2.0 * h);
        err_f = err_f.max((fd - g[i]).abs() / fd.abs().max(1.0));
        let cd = up.iter().zip(&down).map(|(a, b)| (a - b) / (2.0 * h)).sum::<f64>();
        err_c = err_c.max((cd - jt[i]).abs() / cd.abs().max(1.0));
    }
    (err_f, err_c)
}
