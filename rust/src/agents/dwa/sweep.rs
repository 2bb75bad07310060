//! The sweep over the samples: the work tables shared by every rollout of an `act`
//! ([`Work`]), the rollouts, their admissibility and their scores.

use super::DwaConfig;
use crate::agents::estimator::{disturbed_step, ground_velocity, Disturbance};
use crate::agents::situation::Situation;
use crate::model::{Control, FishModel, State, PSI, U, V, X, Y};

/// The rollout steps of `config`: T / rollout_dt rounded, at least one.
pub(super) fn rollout_steps(config: &DwaConfig) -> usize {
    (config.horizon / config.rollout_dt).round().max(1.0) as usize
}

/// What every sample's rollout shares, computed once per `act`: the sampled accelerations
/// (one list for both axes), the obstacles the rollouts check with their predicted centre
/// at each rollout step and, for the calm Euler rollout, the speeds and their regularised
/// inverses per axis: u̇ = a_x and v̇ = a_y, so sample (i, j)'s u follows row i of the surge
/// table and its v row j of the sway table, bit for bit as its own Euler steps compute them.
#[derive(Debug, Clone, Default)]
pub(super) struct Work {
    /// a_max (2k / (n − 1) − 1), k < n (m/s²).
    pub(super) accelerations: Vec<f64>,
    /// Row i: u before step k at `[i · (steps + 1) + k]`, k ≤ steps (the last: after them).
    pub(super) surge: Vec<f64>,
    /// Row j: v likewise.
    pub(super) sway: Vec<f64>,
    /// Row i: the regularised 1/u before step k at `[i · steps + k]`.
    pub(super) inv_surge: Vec<f64>,
    /// Row j: the regularised 1/v before step k.
    pub(super) inv_sway: Vec<f64>,
    /// Row i: Σ_k |u_k|·dt, a bound on how far the surge moves the fish (m); row j likewise.
    pub(super) surge_reach: Vec<f64>,
    pub(super) sway_reach: Vec<f64>,
    /// The obstacles (indices into the situation's) by increasing `distance`.
    pub(super) near: Vec<usize>,
    /// Each one's smallest distance from the fish's position to its predicted centres, less
    /// its required clearance and the clearance cap (m); −∞ without the tables.
    pub(super) distance: Vec<f64>,
    /// Their required clearance and its square (m, m²).
    pub(super) required: Vec<f64>,
    pub(super) required_sq: Vec<f64>,
    /// Obstacle `near[m]`'s centre after step k + 1 at `centres[k · obstacles + m]` (m).
    pub(super) centres: Vec<[f64; 2]>,
}

impl Work {
    /// Room for `n` samples per axis, `steps` steps and `obstacles` obstacles.
    pub(super) fn reserve(&mut self, n: usize, steps: usize, obstacles: usize) {
        fn room<T>(v: &mut Vec<T>, len: usize) {
            v.reserve(len.saturating_sub(v.len()));
        }
        room(&mut self.accelerations, n);
        for table in [&mut self.surge, &mut self.sway] {
            room(table, n * (steps + 1));
        }
        for table in [&mut self.inv_surge, &mut self.inv_sway] {
            room(table, n * steps);
        }
        room(&mut self.surge_reach, n);
        room(&mut self.sway_reach, n);
        room(&mut self.near, obstacles);
        room(&mut self.distance, obstacles);
        room(&mut self.required, obstacles);
        room(&mut self.required_sq, obstacles);
        room(&mut self.centres, steps * obstacles);
    }

    /// The sampled accelerations and, for the calm Euler rollout (`tabulated`), the per-axis
    /// tables and reach bounds; whether the rollouts may leave out far obstacles (with the
    /// tables, the bounds finite).
    pub(super) fn tabulate(
        &mut self,
        c: &DwaConfig,
        situation: &Situation,
        state: &State,
        steps: usize,
        tabulated: bool,
    ) -> bool {
        let n = c.samples_per_axis;
        let (dt, a_max) = (c.rollout_dt, situation.limits.max_acceleration);
        let span = (n - 1) as f64;
        self.accelerations.clear();
        self.accelerations.extend((0..n).map(|k| a_max * (2.0 * k as f64 / span - 1.0)));
        if !tabulated {
            return false;
        }
        let tables = [
            (state[U], &mut self.surge, &mut self.inv_surge, &mut self.surge_reach),
            (state[V], &mut self.sway, &mut self.inv_sway, &mut self.sway_reach),
        ];
        let mut finite = true;
        for (start, speeds, inverses, reach) in tables {
            speeds.clear();
            inverses.clear();
            reach.clear();
            for &a in &self.accelerations {
                let mut speed = start;
                // Each step moves the fish by (u cos ψ − v sin ψ, u sin ψ + v cos ψ)·dt, of
                // length at most (|u| + |v|)·dt.
                let mut moved = 0.0;
                for _ in 0..steps {
                    speeds.push(speed);
                    inverses.push(situation.model.inverse_value(speed));
                    moved += speed.abs() * dt;
                    speed += a * dt;
                }
                speeds.push(speed);
                reach.push(moved);
                finite &= moved.is_finite();
            }
        }
        finite
    }

    /// Orders the obstacles by how far outside the clearance cap they stay from the fish's
    /// position (`cull`; otherwise as they come), with their required clearance (`required(o)`:
    /// it and its square) and predicted centres.
    pub(super) fn select_obstacles(
        &mut self,
        c: &DwaConfig,
        situation: &Situation,
        state: &State,
        steps: usize,
        cull: bool,
        required: impl Fn(usize) -> (f64, f64),
    ) {
        let lead = |step: usize| if c.predict_obstacles { step as f64 * c.rollout_dt } else { 0.0 };
        let position = [state[X], state[Y]];
        let n_obstacles = situation.obstacles.len();
        self.near.clear();
        self.distance.clear();
        for o in 0..n_obstacles {
            let distance = if cull {
                let nearest = (1..=steps)
                    .map(|step| {
                        let centre = situation.predicted_centre(o, lead(step));
                        (position[0] - centre[0]).hypot(position[1] - centre[1])
                    })
                    .fold(f64::INFINITY, f64::min);
                let d = nearest - required(o).0 - c.clearance_cap;
                if d.is_nan() {
                    f64::NEG_INFINITY
                } else {
                    d
                }
            } else {
                f64::NEG_INFINITY
            };
            // Insertion by increasing distance (a handful of obstacles).
            let at = self.distance.iter().take_while(|&&e| e <= distance).count();
            self.near.insert(at, o);
            self.distance.insert(at, distance);
        }
        self.required.clear();
        self.required_sq.clear();
        for &o in &self.near {
            let (r, r_sq) = required(o);
            self.required.push(r);
            self.required_sq.push(r_sq);
        }
        self.centres.clear();
        for step in 1..=steps {
            let ahead = lead(step);
            self.centres.extend(self.near.iter().map(|&o| situation.predicted_centre(o, ahead)));
        }
    }
}

/// What every sample's rollout and score read: the disturbance the rollouts drift with, the
/// goal p_goal, the reference direction at t + T and the reference speed there.
#[derive(Clone, Copy)]
pub(super) struct Scoring {
    pub(super) disturbance: Disturbance,
    pub(super) goal: [f64; 2],
    pub(super) ref_dir: [f64; 2],
    pub(super) ref_speed: f64,
}

/// What a sweep over the samples found: the best admissible (cost, sample), the one with the
/// largest clearance, how many were admissible, and whether any rollout left out obstacles.
pub(super) struct Sweep {
    pub(super) best: (f64, Control),
    pub(super) safest: (f64, Control),
    pub(super) admissible: usize,
    pub(super) culled: bool,
}

/// Folds the rollout position (x, y) into each checked obstacle's closest distance² (m²),
/// with the centres at this step; whether it came within a required clearance.
#[inline]
pub(super) fn check_obstacles(
    x: f64,
    y: f64,
    centres: &[[f64; 2]],
    required_sq: &[f64],
    closest_sq: &mut [f64],
) -> bool {
    let mut blocked = false;
    for ((centre, req_sq), best) in centres.iter().zip(required_sq).zip(closest_sq) {
        let d_sq = (x - centre[0]).powi(2) + (y - centre[1]).powi(2);
        // f64::min exactly (`best` starts at +∞ and is never NaN, d_sq is never −0), without
        // its NaN test: one minsd.
        *best = if d_sq < *best { d_sq } else { *best };
        blocked |= d_sq < *req_sq;
    }
    blocked
}

/// Rolls out every sample (with the work's tables and obstacles) and scores it. With `cull`,
/// each tabulated rollout checks only the obstacles its reach bound may bring within the
/// clearance cap: beyond it an obstacle changes neither a sample's admissibility nor its
/// score (min(c_min, c_cap) and c_min ≥ 0 are the same with or without it), only the
/// clearance the fallback ranks by.
#[allow(clippy::too_many_arguments)]
pub(super) fn sweep(
    c: &DwaConfig,
    situation: &Situation,
    state: &State,
    tabulated: bool,
    cull: bool,
    steps: usize,
    work: &Work,
    closest_sq: &mut [f64],
    scoring: &Scoring,
) -> Sweep {
    let n = c.samples_per_axis;
    let dt = c.rollout_dt;
    let dist = scoring.disturbance;
    let n_near = work.near.len();
    let closest = &mut closest_sq[..n_near];
    let required_sq = &work.required_sq[..];
    let Scoring { goal, ref_dir, ref_speed, .. } = *scoring;
    // Every calm rollout's first step starts from the measured heading.
    let (sin0, cos0) = state[PSI].sin_cos();
    let mut best = (f64::INFINITY, Control::zeros());
    let mut safest = (f64::NEG_INFINITY, Control::zeros());
    let mut admissible = 0;
    let mut culled = false;
    for i in 0..n {
        for j in 0..n {
            let a = Control::new(work.accelerations[i], work.accelerations[j]);
            // The obstacles this rollout checks: those its reach (with a relative and an
            // absolute slack for the rounding) does not keep outside the cap, a prefix.
            let m = if cull {
                let reach = (work.surge_reach[i] + work.sway_reach[j]) * (1.0 + 1e-9) + 1e-6;
                work.distance.iter().position(|&d| d >= reach).unwrap_or(n_near)
            } else {
                n_near
            };
            culled |= m < n_near;
            let closest = &mut closest[..m];
            let required_sq = &required_sq[..m];
            // Squared distances in the loop; one square root per obstacle at the end.
            closest.fill(f64::INFINITY);
            let x = if tabulated {
                // FishModel::derivative_with_heading's steps under Euler, ζ⁺ = ζ + f(ζ, a)·dt,
                // with u, v and their regularised inverses from the tables.
                let surge = &work.surge[i * (steps + 1)..][..steps + 1];
                let sway = &work.sway[j * (steps + 1)..][..steps + 1];
                let inv_surge = &work.inv_surge[i * steps..][..steps];
                let inv_sway = &work.inv_sway[j * steps..][..steps];
                let (mut psi, mut px, mut py) = (state[PSI], state[X], state[Y]);
                let (mut s, mut co) = (sin0, cos0);
                let mut done = steps;
                for k in 0..steps {
                    if k > 0 {
                        (s, co) = psi.sin_cos();
                    }
                    let (u, v) = (surge[k], sway[k]);
                    let yaw =
                        FishModel::yaw_rate_with_inverses(inv_surge[k], inv_sway[k], a[0], a[1]);
                    psi += yaw * dt;
                    px += (u * co - v * s) * dt;
                    py += (u * s + v * co) * dt;
                    let centres = &work.centres[k * n_near..][..m];
                    if check_obstacles(px, py, centres, required_sq, closest) {
                        done = k + 1;
                        break;
                    }
                }
                State::new(surge[done], sway[done], psi, px, py)
            } else {
                let mut x = *state;
                for k in 0..steps {
                    // Positions drift by c·dt per step in a current.
                    x = disturbed_step(&situation.model, &dist, situation.integrator, &x, &a, dt);
                    let centres = &work.centres[k * n_near..][..n_near];
                    if check_obstacles(x[X], x[Y], centres, required_sq, closest) {
                        break;
                    }
                }
                x
            };
            let min_clearance = closest
                .iter()
                .zip(&work.required)
                .map(|(d_sq, r)| d_sq.sqrt() - r)
                .fold(f64::INFINITY, f64::min);
            if min_clearance > safest.0 {
                safest = (min_clearance, a);
            }
            if min_clearance < 0.0 || !x.iter().all(|v| v.is_finite()) {
                continue;
            }
            admissible += 1;
            let dx = x[X] - goal[0];
            let dy = x[Y] - goal[1];
            let goal_term = c.goal_weight * (dx * dx + dy * dy).sqrt();
            let clearance_term =
                c.clearance_weight * (1.0 - min_clearance.min(c.clearance_cap) / c.clearance_cap);
            // The cost below is ((goal + heading) + clearance) + speed, each sum rounded; the
            // speed term is ≥ 0 and the heading term ≥ −w_heading·1e-9 (the alignment is a
            // cosine, at most 1 plus a few roundings), and rounded sums grow with their terms:
            // a sample whose bound is not below the best cannot be chosen (`cost < best`), and
            // needs no sine and cosine.
            if (goal_term - c.heading_weight * 1e-9) + clearance_term >= best.0 {
                continue;
            }
            let (s, co) = x[PSI].sin_cos();
            let (vx, vy) = ground_velocity(x[U], x[V], s, co, dist.current);
            let speed = (vx * vx + vy * vy).sqrt();
            // (1 − cos θ)/2 of the angle θ between motion and reference direction.
            let alignment =
                if speed > 1e-9 { (vx * ref_dir[0] + vy * ref_dir[1]) / speed } else { 1.0 };
            let cost = goal_term
                + c.heading_weight * 0.5 * (1.0 - alignment)
                + clearance_term
                + c.speed_weight * (speed - ref_speed).abs();
            if cost < best.0 {
                best = (cost, a);
            }
        }
    }
    Sweep { best, safest, admissible, culled }
}
