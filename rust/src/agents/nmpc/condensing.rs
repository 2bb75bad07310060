//! Condensing: the QP of one SQP iteration in the input corrections alone.
//!
//! Along the plan ā (normalised corrections z, a = ā + a_max z), the model is linearised
//! step by step, ζ_{k+1} ≈ F(ζ̄_k, ā_k) + A_k δζ_k + a_max B_k E_k z with A_k = ∂F/∂ζ,
//! B_k = ∂F/∂a and E_k selecting input block min(k, Nc − 1). The states are eliminated through
//! their sensitivities
//!
//! ```text
//! S_0 = 0,   S_{k+1} = A_k S_k + a_max B_k E_k,   δζ_k = S_k z.
//! ```
//!
//! Each cost term is a weighted squared residual r(ζ_k), linearised as r + (∂r/∂ζ) S_k z, and
//! contributes 2w JᵀJ to the (Gauss–Newton) Hessian and 2w r J to the gradient, with
//! J = (∂r/∂ζ) S_k: the position error (Q), the world-velocity error (W), the obstacle penalty
//! √S_obs (u, v)/√(d² + ζ) (Eq. 19) and the control cost R‖a‖² (block Nc − 1 counted for the
//! Np − Nc + 1 steps it is held). A damping 2·λ on the inputs' diagonal and the slack penalty
//! w₂ σ² + w₁ σ complete the cost. The constraints are the box
//! −1 − ā/a_max ≤ z ≤ 1 − ā/a_max, the linearised clearance
//! −n̂ᵀ J_p z − σ_o ≤ ‖p̄_k − c_o‖ − d_req (n̂ the unit vector from the obstacle to p̄_k) and
//! σ ≥ 0. With a speed bound v_max, the speed through the water is linearised around the plan
//! like the clearance: ŵᵀ J_w z − σ_v ≤ v_max − ‖w̄_k‖ (w = (u, v), ŵ = w̄_k/‖w̄_k‖), one row
//! per stage and one slack σ_v ≥ 0 for all, priced like a clearance slack. That is the tangent
//! of the disc ‖w‖ ≤ v_max the plant enforces (re-linearised every SQP iteration); a box
//! |u|, |v| ≤ v_max would let the plan ask √2·v_max on a diagonal, which the plant clips.
//!
//! With a current c in the prediction (`current_model`), the world velocity of the velocity
//! cost is over ground, R(ψ)(u, v) + c, as the reference's is; its derivatives are unchanged.

use super::config::QpSolver;
use super::qp::Qp;
use super::workspace::{Dims, Workspace};
use super::NmpcConfig;
use crate::agents::situation::Situation;
use crate::model::{step_with_jacobians, Dynamics, State, NX, PSI, U, V, X, Y};

/// Simulates the plan from `state` with `model` (the situation's, or it disturbed) and fills
/// the Jacobians and sensitivities.
pub(super) fn linearise<D: Dynamics>(
    work: &mut Workspace,
    d: &Dims,
    model: &D,
    situation: &Situation,
    state: &State,
) {
    let a_max = situation.limits.max_acceleration;
    let integrator = situation.integrator;
    work.xs[0] = *state;
    for k in 0..d.np {
        let a = work.plan[k.min(d.nc - 1)];
        let (next, ja, jb) = step_with_jacobians(model, integrator, &work.xs[k], &a, d.dt);
        work.xs[k + 1] = next;
        work.jac_a[k] = ja;
        work.jac_b[k] = jb;
    }
    // S_0 = 0; S_{k+1} = A_k S_k + a_max B_k E_k, E_k selecting input block min(k, Nc−1).
    let nu = d.nu;
    work.sens[..nu * NX].fill(0.0);
    for k in 0..d.np {
        let block = 2 * k.min(d.nc - 1);
        let (prev, next) = work.sens.split_at_mut((k + 1) * NX * nu);
        let prev = &prev[k * NX * nu..];
        let next = &mut next[..NX * nu];
        let (ja, jb) = (&work.jac_a[k], &work.jac_b[k]);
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

/// The Hessian's accumulator: its row-major store and which part of it the QP solver reads
/// (clarabel both triangles, averaged; the active set's Cholesky the lower one alone).
struct Hessian<'a> {
    values: &'a mut [f64],
    nz: usize,
    lower_only: bool,
}

/// Adds 2·w·JᵀJ to the Hessian and 2·w·r·J to the gradient for one residual row J. Each
/// entry is the same product in the same order either way (`lower_only` skips the others).
fn add_residual(h: &mut Hessian, gradient: &mut [f64], row: &[f64], r: f64, w: f64) {
    let (w2, nz) = (2.0 * w, h.nz);
    for (i, &ji) in row.iter().enumerate() {
        if ji == 0.0 {
            continue;
        }
        gradient[i] += w2 * r * ji;
        let a = w2 * ji;
        let columns = if h.lower_only { i + 1 } else { row.len() };
        let out = &mut h.values[i * nz..i * nz + columns];
        for (hij, &jj) in out.iter_mut().zip(row) {
            *hij += a * jj;
        }
    }
}

/// Builds the QP's Hessian, gradient, constraint matrix and bounds along the plan; `current`
/// is the prediction's (m/s, world frame).
pub(super) fn assemble(
    qp: &mut Qp,
    work: &Workspace,
    d: &Dims,
    c: &NmpcConfig,
    situation: &Situation,
    current: [f64; 2],
) {
    let a_max = situation.limits.max_acceleration;
    let (nu, nz) = (d.nu, d.nz);
    qp.hessian.fill(0.0);
    qp.gradient.fill(0.0);
    let lower_only = c.qp_solver == QpSolver::ActiveSet;
    let mut hessian = Hessian { values: &mut qp.hessian, nz, lower_only };
    let mut row = std::mem::take(&mut qp.row_buf);
    for k in 1..=d.np {
        let x = work.xs[k];
        let (p_ref, v_ref) = work.refs[k - 1];
        // Position residuals (X, Y).
        for (axis, target) in [(X, p_ref[0]), (Y, p_ref[1])] {
            let j = Workspace::sens_row(&work.sens, nu, k, axis);
            add_residual(&mut hessian, &mut qp.gradient, j, x[axis] - target, c.position_weight);
        }
        // World-velocity residuals.
        if c.velocity_weight > 0.0 {
            let (s, co) = x[PSI].sin_cos();
            let (u, v) = (x[U], x[V]);
            let (wx, wy) = crate::agents::estimator::ground_velocity(u, v, s, co, current);
            let grads = [
                ([co, -s, -u * s - v * co], wx - v_ref[0]),
                ([s, co, u * co - v * s], wy - v_ref[1]),
            ];
            let su = Workspace::sens_row(&work.sens, nu, k, U);
            let sv = Workspace::sens_row(&work.sens, nu, k, V);
            let sp = Workspace::sens_row(&work.sens, nu, k, PSI);
            for (g, r) in grads {
                for (j, out) in row[..nu].iter_mut().enumerate() {
                    *out = g[0] * su[j] + g[1] * sv[j] + g[2] * sp[j];
                }
                add_residual(&mut hessian, &mut qp.gradient, &row[..nu], r, c.velocity_weight);
            }
        }
        // Speed-weighted obstacle penalty (Eq. 19) as residuals √S (u, v) / √(d² + ζ).
        if c.obstacle_weight > 0.0 {
            let sq = c.obstacle_weight.sqrt();
            let lead = c.lead(k, d.dt);
            for i in 0..situation.obstacles.len() {
                let centre = situation.predicted_centre(i, lead);
                let (dx, dy) = (x[X] - centre[0], x[Y] - centre[1]);
                let den = dx * dx + dy * dy + c.obstacle_zeta;
                let g = sq / den.sqrt();
                let dg = -sq / (den * den.sqrt());
                let sx = Workspace::sens_row(&work.sens, nu, k, X);
                let sy = Workspace::sens_row(&work.sens, nu, k, Y);
                for (comp, speed) in [(U, x[U]), (V, x[V])] {
                    let sc = Workspace::sens_row(&work.sens, nu, k, comp);
                    for (j, out) in row[..nu].iter_mut().enumerate() {
                        *out = g * sc[j] + speed * dg * (dx * sx[j] + dy * sy[j]);
                    }
                    add_residual(&mut hessian, &mut qp.gradient, &row[..nu], g * speed, 1.0);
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
            qp.hessian[i * nz + i] += 2.0 * w * a_max * a_max;
            qp.gradient[i] += 2.0 * w * a_max * work.plan[j][comp];
        }
    }
    for i in 0..nu {
        qp.hessian[i * nz + i] += 2.0 * c.step_damping.max(1e-9);
    }
    for m in 0..d.m + d.speed {
        let i = nu + m;
        qp.hessian[i * nz + i] += 2.0 * c.slack_weight_quadratic;
        qp.gradient[i] += c.slack_weight;
    }
    // P (clarabel's): upper triangle, column-major, in the pattern's order.
    if !lower_only {
        let mut n = 0;
        for j in 0..nu {
            for i in 0..=j {
                qp.p_values[n] = 0.5 * (qp.hessian[i * nz + j] + qp.hessian[j * nz + i]);
                n += 1;
            }
        }
        for m in 0..d.m + d.speed {
            let i = nu + m;
            qp.p_values[n] = qp.hessian[i * nz + i];
            n += 1;
        }
    }
    // Box rows: z ≤ 1 − ā/a_max, −z ≤ 1 + ā/a_max.
    for j in 0..d.nc {
        for comp in 0..2 {
            let i = 2 * j + comp;
            let a = work.plan[j][comp] / a_max;
            qp.b[i] = (1.0 - a).max(0.0);
            qp.b[nu + i] = (1.0 + a).max(0.0);
        }
    }
    // Clearance rows: −n̂ᵀ J_p z − σ_m ≤ d̄ − d_req; slack rows: −σ ≤ 0.
    let clearance_row = |m: usize, k: usize| 2 * nu + m * d.np + (k - 1);
    // Each row's linearisation point, once: the unit vector from the obstacle to p̄_k and
    // the distance (clearance), the unit vector along w̄_k and the speed (speed bound).
    for (m, &o) in work.nearest.iter().enumerate() {
        let Some(ob) = situation.obstacles.get(o) else {
            // An empty slot: rows 0·z − σ_m ≤ 0, which its slack's cost keeps at σ_m = 0.
            for k in 1..=d.np {
                qp.b[clearance_row(m, k)] = 0.0;
            }
            continue;
        };
        for k in 1..=d.np {
            let x = work.xs[k];
            let centre = situation.predicted_centre(o, c.lead(k, d.dt));
            let (dx, dy) = (x[X] - centre[0], x[Y] - centre[1]);
            let dist = dx.hypot(dy);
            let (nx, ny) = if dist > 1e-9 { (dx / dist, dy / dist) } else { (1.0, 0.0) };
            qp.geometry[m * d.np + k - 1] = [nx, ny, dist];
            let required = situation.required_clearance(ob, c.clearance_margin);
            qp.b[clearance_row(m, k)] = dist - required;
        }
    }
    if d.speed > 0 {
        let v_max = situation.limits.max_speed.unwrap_or(f64::INFINITY);
        for k in 1..=d.np {
            let x = work.xs[k];
            let speed = x[U].hypot(x[V]);
            let (nu_, nv) = if speed > 1e-9 { (x[U] / speed, x[V] / speed) } else { (1.0, 0.0) };
            qp.geometry[(d.m * d.np) + k - 1] = [nu_, nv, speed];
            qp.b[d.speed_row() + k - 1] = v_max - speed;
        }
    }
    // A values, column-major: for each input column the two box entries then the
    // clearance rows; for each slack column its Np clearance entries then its slack row.
    let mut n = 0;
    for j in 0..nu {
        qp.a_values[n] = 1.0;
        qp.a_values[n + 1] = -1.0;
        n += 2;
        for (m, &o) in work.nearest.iter().enumerate() {
            let empty = o >= situation.obstacles.len();
            for k in 1..=d.np {
                qp.a_values[n] = if empty {
                    0.0
                } else {
                    let [nx, ny, _] = qp.geometry[m * d.np + k - 1];
                    let sx = Workspace::sens_row(&work.sens, nu, k, X)[j];
                    let sy = Workspace::sens_row(&work.sens, nu, k, Y)[j];
                    -(nx * sx + ny * sy)
                };
                n += 1;
            }
        }
        // Speed rows: ŵᵀ J_w z − σ_v ≤ v_max − ‖w̄_k‖.
        if d.speed > 0 {
            for k in 1..=d.np {
                let [nu_, nv, _] = qp.geometry[(d.m * d.np) + k - 1];
                let su = Workspace::sens_row(&work.sens, nu, k, U)[j];
                let sv = Workspace::sens_row(&work.sens, nu, k, V)[j];
                qp.a_values[n] = nu_ * su + nv * sv;
                n += 1;
            }
        }
    }
    for m in 0..d.m {
        for _ in 0..d.np {
            qp.a_values[n] = -1.0;
            n += 1;
        }
        qp.a_values[n] = -1.0;
        n += 1;
        qp.b[2 * nu + d.m * d.np + m] = 0.0;
    }
    if d.speed > 0 {
        for _ in 0..=d.np {
            qp.a_values[n] = -1.0;
            n += 1;
        }
        qp.b[d.speed_row() + d.np] = 0.0;
    }
    qp.row_buf = row;
}
