//! Dynamic Window Approach: sample the controls reachable within one step, simulate each with
//! the situation's model (the env's own in simulation) over a short horizon, score, apply the best.
//!
//! The fish's controls are accelerations with no rate limit, so the window reachable within
//! one step is the whole box |a_x|, |a_y| ≤ a_max; it is sampled on an n × n grid, and each
//! sample is held over the horizon T (the textbook DWA holds its (v, ω) sample) and simulated
//! with that model every `rollout_dt`. A sample whose trajectory comes within the
//! required clearance (safety distance, or obstacle radius + body radius, plus a margin) of an
//! obstacle centre is inadmissible. The others are scored (lower is better):
//!
//! ```text
//! cost = w_goal · ‖p(T) − p_goal‖ + w_heading · (1 − cos(θ(T) − ψ_ref(t+T))) / 2
//!      + w_clearance · (1 − min(c_min, c_cap) / c_cap) + w_speed · |V(T) − V_ref(t+T)|
//! ```
//!
//! with p_goal = p_ref(t + T) (the time-indexed reference), θ(T) the predicted direction of
//! motion, c_min the trajectory's smallest clearance beyond the requirement and V the speed.
//!
//! **Escape.** Textbook DWA stalls in front of an obstacle straight ahead: every admissible
//! sample scores worse than stopping. When the fish has advanced less than `stuck_progress`
//! along the path in `stuck_time` with an obstacle nearby, the goal is moved sideways, by
//! `escape_offset` beyond the obstacle's clearance, to the side of the path away from it, for
//! `escape_time`. If no sample is admissible, the one with the largest clearance is applied
//! and the step is reported as a fallback.
//!
//! **Currents.** With `current_model` "oracle" (the true current at the fish) or "estimated"
//! (the disturbance estimator of [`super::estimator`], current and acceleration bias, with its
//! default noise model), each rollout step is that of the disturbed model: positions drift by
//! c·dt per step, and the heading and speed terms score the velocity over ground. "none" (the
//! default) is the textbook DWA above, bit for bit.
//!
//! **Cost of a step.** The sweep computes what the straightforward loop (every sample's model
//! stepped in full, every obstacle checked at every step) computes, bit for bit, with less
//! work per sample: in calm water under Euler, u̇ = a_x and v̇ = a_y, so sample (i, j)'s u
//! and v, and their regularised inverses in the yaw law, come from per-axis tables built
//! once per `act` (no division in a rollout step); every rollout's first step shares the
//! measured heading's sine and cosine; an obstacle that a rollout's reach (Σ (|u| + |v|)·dt,
//! from the tables) cannot bring within the clearance cap is left out of that rollout (it
//! changes neither admissibility nor the score, min(c_min, c_cap); should no sample be
//! admissible, the sweep runs again with every obstacle for the fallback's exact clearance);
//! and a sample whose goal and clearance terms already reach the best cost skips the
//! heading and speed terms and their sine and cosine. What remains is one libm `sincos` per
//! rollout step beyond the first (9 × 441 per `act` at the defaults), about half the time.
//! Disturbed (or RK4) rollouts step their model in full.

use serde::{Deserialize, Serialize};
use std::time::Instant;

use super::estimator::{
    current_model_keyword, disturbed_step, ground_velocity, CurrentModel, Disturbance, Estimator,
    EstimatorConfig,
};
use super::report::{Report, Status};
use super::situation::{predict_obstacles_keyword, Situation};
use super::{normalised, Agent};
use crate::error::{Error, Range, Result};
use crate::keywords::{self, field, Keyword};
use crate::model::{Control, FishModel, Integrator, State, PSI, U, V, X, Y};
use crate::overlay::{finite_prefix, Overlay};
use crate::snapshot::Restore;

/// Settings of [`Dwa`], each with its unit and default.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct DwaConfig {
    /// Samples per acceleration axis (n × n in all), [2, 101]. Default 21.
    pub samples_per_axis: usize,
    /// Prediction horizon T (s), (0, 10]. Default 1 s.
    pub horizon: f64,
    /// Step of the rollouts (s), (0, 1]. Default 0.1 s: ten model steps per sample keep a
    /// 21 × 21 window within the 200 µs budget (each step costs a sin/cos).
    pub rollout_dt: f64,
    /// w_goal, per metre from the time-indexed reference at t + T. Default 1.
    pub goal_weight: f64,
    /// w_heading, on (1 − cos θ)/2 of the direction error θ. Default 0.3.
    pub heading_weight: f64,
    /// w_clearance, on the unused fraction of the clearance cap. Default 0.5.
    pub clearance_weight: f64,
    /// c_cap: clearance beyond which an obstacle no longer matters (m). Default 1 m.
    pub clearance_cap: f64,
    /// w_speed, per m/s of speed error at T. Default 0.3.
    pub speed_weight: f64,
    /// Added to the required clearance (m). Default 0.02 m.
    pub clearance_margin: f64,
    /// Progress below which the fish counts as stuck (m). Default 0.05 m.
    pub stuck_progress: f64,
    /// Window over which progress is measured for the stuck test (s). Default 2 s.
    pub stuck_time: f64,
    /// How long an escape lasts (s). Default 3 s.
    pub escape_time: f64,
    /// Lateral offset of the escape goal beyond the obstacle's clearance (m). Default 0.3 m.
    pub escape_offset: f64,
    /// The disturbance the rollouts drift with: none (default, the textbook DWA), the
    /// estimate of [`crate::agents::estimator`] (current and bias, with its default noise
    /// model) or the true current at the fish (oracle).
    pub current_model: CurrentModel,
    /// Rollouts meet each sensed obstacle where its current velocity takes it; false: where
    /// it is now (the static assumption). Default true (obstacles at rest alike either way).
    pub predict_obstacles: bool,
}

impl Default for DwaConfig {
    fn default() -> Self {
        DwaConfig {
            samples_per_axis: 21,
            horizon: 1.0,
            rollout_dt: 0.1,
            goal_weight: 1.0,
            heading_weight: 0.3,
            clearance_weight: 0.5,
            clearance_cap: 1.0,
            speed_weight: 0.3,
            clearance_margin: 0.02,
            stuck_progress: 0.05,
            stuck_time: 2.0,
            escape_time: 3.0,
            escape_offset: 0.3,
            current_model: CurrentModel::None,
            predict_obstacles: true,
        }
    }
}

/// Allowed score weights.
const WEIGHT: Range = Range::closed(0.0, 1e6);

/// Every `DWA(**config)` keyword, with its unit, range and doc.
pub static KEYWORDS: &[Keyword<DwaConfig>] = &[
    field!(
        Int,
        "samples_per_axis",
        "",
        Range::closed(2.0, 101.0),
        "n: n x n sampled accelerations",
        |c| c.samples_per_axis
    ),
    field!(Real, "horizon", "s", Range::open_closed(0.0, 10.0), "prediction horizon T", |c| c
        .horizon),
    field!(
        Real,
        "rollout_dt",
        "s",
        Range::open_closed(0.0, 1.0),
        "step of the rollouts; horizon / rollout_dt <= 1000",
        |c| c.rollout_dt
    ),
    field!(Real, "goal_weight", "1/m", WEIGHT, "per metre from the reference at t + T", |c| c
        .goal_weight),
    field!(
        Real,
        "heading_weight",
        "",
        WEIGHT,
        "on (1 - cos θ)/2 of the direction error θ",
        |c| c.heading_weight
    ),
    field!(
        Real,
        "clearance_weight",
        "",
        WEIGHT,
        "on the unused fraction of the clearance cap",
        |c| c.clearance_weight
    ),
    field!(
        Real,
        "clearance_cap",
        "m",
        Range::open_closed(0.0, 100.0),
        "clearance beyond which an obstacle no longer matters",
        |c| c.clearance_cap
    ),
    field!(Real, "speed_weight", "s/m", WEIGHT, "per m/s of speed error at T", |c| c.speed_weight),
    field!(
        Real,
        "clearance_margin",
        "m",
        Range::closed(0.0, 10.0),
        "added to the required clearance",
        |c| c.clearance_margin
    ),
    field!(
        Real,
        "stuck_progress",
        "m",
        Range::closed(0.0, 100.0),
        "progress below which the fish counts as stuck",
        |c| c.stuck_progress
    ),
    field!(
        Real,
        "stuck_time",
        "s",
        Range::open_closed(0.0, 1e3),
        "window of the stuck test",
        |c| c.stuck_time
    ),
    field!(Real, "escape_time", "s", Range::closed(0.0, 1e3), "duration of an escape", |c| c
        .escape_time),
    field!(
        Real,
        "escape_offset",
        "m",
        Range::closed(0.0, 100.0),
        "lateral offset of the escape goal beyond the obstacle's clearance",
        |c| c.escape_offset
    ),
    current_model_keyword!(DwaConfig),
    predict_obstacles_keyword!(DwaConfig),
];

impl DwaConfig {
    /// Checks every field, naming it.
    pub fn validate(&self) -> Result<()> {
        keywords::check_ranges(KEYWORDS, self)?;
        if self.horizon / self.rollout_dt > 1000.0 {
            return Err(Error::config_with(
                "rollout_dt",
                "horizon / rollout_dt must be at most 1000",
                &["horizon"],
            ));
        }
        Ok(())
    }
}

/// How the last action of [`Dwa`] was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum DwaStatus {
    /// `act` has not run since `reset`.
    NotRun,
    /// The best admissible sample, towards the reference.
    Ok,
    /// The best admissible sample, towards the escape goal beside the blocking obstacle.
    Escape,
    /// No sample was admissible: the one with the largest clearance (a fallback).
    FallbackNoAdmissible,
}

impl DwaStatus {
    /// The name reported to Python.
    pub fn name(self) -> &'static str {
        match self {
            DwaStatus::NotRun => "not_run",
            DwaStatus::Ok => "ok",
            DwaStatus::Escape => "escape",
            DwaStatus::FallbackNoAdmissible => "fallback_no_admissible",
        }
    }
}

/// What the last `act` did.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct DwaReport {
    /// Samples simulated.
    pub samples: usize,
    /// Samples that kept the required clearance.
    pub admissible: usize,
    /// Whether the escape goal was in use.
    pub escaping: bool,
    /// Whether no sample was admissible (the largest-clearance one was applied).
    pub fallback: bool,
    /// Cost of the applied sample.
    pub cost: f64,
    /// Wall-clock time of `act` (s).
    pub solve_time: f64,
}

impl DwaReport {
    /// Checks the report is one `act` under `config` writes (or the default before it):
    /// n² samples, at most that many admissible, a fallback exactly when none is (with a NaN
    /// cost), a finite non-negative time. Errors name `last_solve.<field>`.
    fn validate(&self, config: &DwaConfig) -> Result<()> {
        let bad = |field: &str, message: String| {
            Err(Error::config(format!("last_solve.{field}"), message))
        };
        if self.samples == 0 {
            if *self != DwaReport::default() {
                return bad("samples", "0 (not run) must come with an empty report".into());
            }
            return Ok(());
        }
        let n = config.samples_per_axis;
        if self.samples != n * n || self.admissible > self.samples {
            return bad(
                "samples",
                format!(
                    "must be {n}² with at most as many admissible, got {} and {}",
                    self.samples, self.admissible
                ),
            );
        }
        if self.fallback != (self.admissible == 0) || self.fallback != self.cost.is_nan() {
            return bad(
                "fallback",
                format!(
                    "must be set exactly when no sample is admissible (cost NaN), got {} with \
                     {} admissible and cost {}",
                    self.fallback, self.admissible, self.cost
                ),
            );
        }
        if !(self.solve_time.is_finite() && self.solve_time >= 0.0) {
            return bad(
                "solve_time",
                format!("must be finite and >= 0 s, got {}", self.solve_time),
            );
        }
        Ok(())
    }

    /// The status: not run (no sample yet), else a fallback before an escape before ok.
    pub fn status(&self) -> DwaStatus {
        if self.samples == 0 {
            DwaStatus::NotRun
        } else if self.fallback {
            DwaStatus::FallbackNoAdmissible
        } else if self.escaping {
            DwaStatus::Escape
        } else {
            DwaStatus::Ok
        }
    }
}

/// The rollout steps of `config`: T / rollout_dt rounded, at least one.
fn rollout_steps(config: &DwaConfig) -> usize {
    (config.horizon / config.rollout_dt).round().max(1.0) as usize
}

/// What every sample's rollout shares, computed once per `act`: the sampled accelerations
/// (one list for both axes), the obstacles the rollouts check with their predicted centre
/// at each rollout step and, for the calm Euler rollout, the speeds and their regularised
/// inverses per axis: u̇ = a_x and v̇ = a_y, so sample (i, j)'s u follows row i of the surge
/// table and its v row j of the sway table, bit for bit as its own Euler steps compute them.
#[derive(Debug, Clone, Default)]
struct Work {
    /// a_max (2k / (n − 1) − 1), k < n (m/s²).
    accelerations: Vec<f64>,
    /// Row i: u before step k at `[i · (steps + 1) + k]`, k ≤ steps (the last: after them).
    surge: Vec<f64>,
    /// Row j: v likewise.
    sway: Vec<f64>,
    /// Row i: the regularised 1/u before step k at `[i · steps + k]`.
    inv_surge: Vec<f64>,
    /// Row j: the regularised 1/v before step k.
    inv_sway: Vec<f64>,
    /// Row i: Σ_k |u_k|·dt, a bound on how far the surge moves the fish (m); row j likewise.
    surge_reach: Vec<f64>,
    sway_reach: Vec<f64>,
    /// The obstacles (indices into the situation's) by increasing `distance`.
    near: Vec<usize>,
    /// Each one's smallest distance from the fish's position to its predicted centres, less
    /// its required clearance and the clearance cap (m); −∞ without the tables.
    distance: Vec<f64>,
    /// Their required clearance and its square (m, m²).
    required: Vec<f64>,
    required_sq: Vec<f64>,
    /// Obstacle `near[m]`'s centre after step k + 1 at `centres[k · obstacles + m]` (m).
    centres: Vec<[f64; 2]>,
}

impl Work {
    /// Room for `n` samples per axis, `steps` steps and `obstacles` obstacles.
    fn reserve(&mut self, n: usize, steps: usize, obstacles: usize) {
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
    fn tabulate(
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
    fn select_obstacles(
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
struct Scoring {
    disturbance: Disturbance,
    goal: [f64; 2],
    ref_dir: [f64; 2],
    ref_speed: f64,
}

/// What a sweep over the samples found: the best admissible (cost, sample), the one with the
/// largest clearance, how many were admissible, and whether any rollout left out obstacles.
struct Sweep {
    best: (f64, Control),
    safest: (f64, Control),
    admissible: usize,
    culled: bool,
}

/// Folds the rollout position (x, y) into each checked obstacle's closest distance² (m²),
/// with the centres at this step; whether it came within a required clearance.
#[inline]
fn check_obstacles(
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
fn sweep(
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

/// Most entries of the progress history (steps of `stuck_time`).
const MAX_HISTORY: usize = 1_000_000;

/// The DWA agent. Its progress history is allocated at `reset`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Dwa {
    config: DwaConfig,
    /// Progress along the path at each of the last steps (ring buffer over `stuck_time`).
    history: Vec<f64>,
    history_len: usize,
    cursor: usize,
    escape_until: f64,
    escape_side: f64,
    /// Per-obstacle work memory of a rollout: required clearance² and closest distance² (m²).
    required_sq: Vec<f64>,
    closest_sq: Vec<f64>,
    /// The tables every sample's rollout reads (sized at `reset` and `restore`; not saved).
    #[serde(skip)]
    work: Work,
    /// The disturbance estimator (`current_model = estimated`; idle otherwise).
    estimator: Estimator,
    /// The disturbance the last `act`'s rollouts drifted with.
    disturbance: Disturbance,
    last: DwaReport,
    /// What the last `act` rolled out from, for [`Agent::overlay`] (not saved, like `work`:
    /// a restored agent shows its rollouts from its next `act`).
    #[serde(skip)]
    rolled: Option<Rolled>,
}

/// The start of the last `act`'s rollouts and the applied sample.
#[derive(Debug, Clone, Copy)]
struct Rolled {
    state: State,
    model: FishModel,
    integrator: Integrator,
    control: Control,
}

impl Dwa {
    /// An agent with validated settings.
    pub fn new(config: DwaConfig) -> Result<Self> {
        config.validate()?;
        Ok(Dwa {
            config,
            history: Vec::new(),
            history_len: 0,
            cursor: 0,
            escape_until: f64::NEG_INFINITY,
            escape_side: 0.0,
            required_sq: Vec::new(),
            closest_sq: Vec::new(),
            work: Work::default(),
            estimator: Estimator::default(),
            disturbance: Disturbance::default(),
            last: DwaReport::default(),
            rolled: None,
        })
    }

    /// The settings.
    pub fn config(&self) -> &DwaConfig {
        &self.config
    }

    /// Checks the invariants `new`, `reset` and `act` keep (a restored agent is held to
    /// them), each error naming its field: the config's validation; a progress history empty
    /// (before `reset`) or of 1 to 10⁶ entries, with its cursor and fill inside; an escape
    /// side of -1, 0 or 1 and an escape end that is a time (or -∞: none); a consistent report.
    pub fn validate(&self) -> Result<()> {
        self.config.validate()?;
        let n = self.history.len();
        let inside = if n == 0 {
            self.cursor == 0 && self.history_len == 0
        } else {
            n <= MAX_HISTORY && self.cursor < n && self.history_len <= n
        };
        if !inside {
            return Err(Error::config(
                "history",
                format!(
                    "must be empty or hold 1 to {MAX_HISTORY} entries with its cursor and fill \
                     inside, got {n} entries, cursor {}, {} filled",
                    self.cursor, self.history_len
                ),
            ));
        }
        if ![-1.0, 0.0, 1.0].contains(&self.escape_side) {
            return Err(Error::config(
                "escape_side",
                format!("must be -1, 0 or 1, got {}", self.escape_side),
            ));
        }
        if !(self.escape_until.is_finite() || self.escape_until == f64::NEG_INFINITY) {
            return Err(Error::config(
                "escape_until",
                format!("must be finite or -inf (no escape), got {} s", self.escape_until),
            ));
        }
        self.estimator.validate("estimator")?;
        self.config.current_model.check_disturbance(&self.disturbance)?;
        self.last.validate(&self.config)
    }

    /// The disturbance the last `act`'s rollouts drifted with (zero for "none").
    pub fn disturbance(&self) -> Disturbance {
        self.disturbance
    }

    /// What the last `act` did, in DWA's own terms.
    pub fn last_solve(&self) -> &DwaReport {
        &self.last
    }

    /// Updates the stuck test; returns whether an escape is in use at time `t`.
    fn update_escape(&mut self, situation: &Situation, required: impl Fn(usize) -> f64) -> bool {
        let t = situation.time;
        let progress = situation.reference.progress;
        let n = self.history.len();
        let oldest = self.history[self.cursor];
        let full = self.history_len == n;
        self.history[self.cursor] = progress;
        self.cursor = (self.cursor + 1) % n;
        self.history_len = (self.history_len + 1).min(n);
        if t < self.escape_until {
            return true;
        }
        if !full || progress - oldest >= self.config.stuck_progress {
            return false;
        }
        let position = [situation.state[X], situation.state[Y]];
        // The nearest obstacle within reach: the same one `act` steers the goal around.
        let blocking = situation
            .obstacles
            .iter()
            .enumerate()
            .filter(|(i, o)| o.centre_distance(position) < required(*i) + self.config.clearance_cap)
            .min_by(|(_, a), (_, b)| {
                a.centre_distance(position).total_cmp(&b.centre_distance(position))
            });
        let Some((_, obstacle)) = blocking else {
            return false;
        };
        // Pass on the side of the path away from the obstacle centre.
        let p = situation.reference.point_at(situation.reference.path_arc_length);
        let (s, c) = p.heading.sin_cos();
        let left =
            -s * (obstacle.centre[0] - p.position[0]) + c * (obstacle.centre[1] - p.position[1]);
        self.escape_side = if left > 0.0 { -1.0 } else { 1.0 };
        self.escape_until = t + self.config.escape_time;
        true
    }
}

impl Restore for Dwa {
    fn restore(&mut self) -> Result<()> {
        self.validate()?;
        // The capacity `reset` gives, so that `act` allocates no more than the original's.
        let len = self.required_sq.len();
        let obstacles = self.closest_sq.len();
        self.required_sq.reserve(obstacles.saturating_sub(len));
        let c = &self.config;
        self.work.reserve(c.samples_per_axis, rollout_steps(c), obstacles);
        Ok(())
    }
}

impl Agent for Dwa {
    fn reset(&mut self, situation: &Situation) -> Result<()> {
        situation.checked_state()?;
        let dt = situation.limits.dt;
        let n = ((self.config.stuck_time / dt).ceil() as usize).clamp(1, MAX_HISTORY);
        self.history = vec![0.0; n];
        self.history_len = 0;
        self.cursor = 0;
        self.escape_until = f64::NEG_INFINITY;
        // With limited sensing the count changes: room for as many as a random track draws.
        let sensing = situation.limits.sensing_range.is_some();
        let n_obstacles = situation.obstacles.len().max(if sensing { 32 } else { 0 });
        self.required_sq = Vec::with_capacity(n_obstacles);
        self.closest_sq = vec![f64::INFINITY; n_obstacles];
        let c = &self.config;
        self.work = Work::default();
        self.work.reserve(c.samples_per_axis, rollout_steps(c), n_obstacles);
        self.estimator.reset();
        self.disturbance = Disturbance::default();
        self.last = DwaReport::default();
        self.rolled = None;
        Ok(())
    }

    fn act(&mut self, situation: &Situation) -> Result<[f64; 2]> {
        let start = Instant::now();
        let state = situation.checked_state()?;
        if self.history.is_empty() {
            return Err(Error::state("call agent.reset(env) before act(env)"));
        }
        let c = self.config;
        let a_max = situation.limits.max_acceleration;
        self.disturbance = c.current_model.disturbance(
            &mut self.estimator,
            &EstimatorConfig::default(),
            situation,
            &state,
        )?;
        let dist = self.disturbance;
        let (obstacles, reference) = (situation.obstacles, &situation.reference);
        let required = |i: usize| situation.required_clearance(&obstacles[i], c.clearance_margin);
        let escaping = self.update_escape(situation, required);
        self.required_sq.clear();
        self.required_sq.extend((0..obstacles.len()).map(|i| required(i).powi(2)));
        self.closest_sq.resize(obstacles.len(), f64::INFINITY);
        let t_end = situation.time + c.horizon;
        let (mut goal, v_ref) = reference.state_at(t_end);
        let ref_heading = reference.point_at(reference.arc_length_at(t_end)).heading;
        let ref_dir = [ref_heading.cos(), ref_heading.sin()];
        let ref_speed = v_ref[0].hypot(v_ref[1]);
        if escaping {
            // Shift the goal sideways past the nearest obstacle.
            let position = [state[X], state[Y]];
            let nearest = (0..obstacles.len()).min_by(|&a, &b| {
                let da = obstacles[a].centre_distance(position);
                let db = obstacles[b].centre_distance(position);
                da.total_cmp(&db)
            });
            if let Some(i) = nearest {
                let p =
                    reference.point_at(reference.path_arc_length + c.horizon * ref_speed.max(0.1));
                let (s, co) = p.heading.sin_cos();
                // The required clearance already includes the radius.
                let offset = self.escape_side * (required(i) + c.escape_offset);
                goal = [goal[0] - s * offset, goal[1] + co * offset];
            }
        }
        let steps = rollout_steps(&c);
        let n = c.samples_per_axis;
        // The calm Euler rollout, the textbook one, runs on the per-axis tables; any other (a
        // disturbance, RK4) steps its model in full.
        let tabulated = dist.is_zero() && situation.integrator == Integrator::Euler;
        let cull = self.work.tabulate(&c, situation, &state, steps, tabulated);
        let scoring = Scoring { disturbance: dist, goal, ref_dir, ref_speed };
        // With the tables, each rollout leaves out the obstacles it cannot come within the
        // clearance cap of; should no sample be admissible, the sweep runs again with every
        // obstacle, for the safest sample's exact clearance.
        self.work.select_obstacles(&c, situation, &state, steps, cull, |o| {
            (required(o), self.required_sq[o])
        });
        let mut cull = cull;
        let Sweep { best, safest, admissible, .. } = loop {
            let found = sweep(
                &c,
                situation,
                &state,
                tabulated,
                cull,
                steps,
                &self.work,
                &mut self.closest_sq,
                &scoring,
            );
            if found.admissible > 0 || !found.culled {
                break found;
            }
            cull = false;
        };
        let fallback = admissible == 0;
        let control = if fallback { safest.1 } else { best.1 };
        self.last = DwaReport {
            samples: n * n,
            admissible,
            escaping,
            fallback,
            cost: if fallback { f64::NAN } else { best.0 },
            solve_time: start.elapsed().as_secs_f64(),
        };
        let action = normalised(&control, a_max);
        self.estimator.applied(super::estimator::applied_control(action, a_max));
        let (model, integrator) = (situation.model, situation.integrator);
        self.rolled = Some(Rolled { state, model, integrator, control });
        Ok(action)
    }

    fn last_report(&self) -> Report {
        Report {
            status: Status::Dwa(self.last.status()),
            iterations: self.last.samples,
            solve_time: self.last.solve_time,
            fallback: self.last.fallback,
        }
    }

    /// The applied sample's rollout (a plan) and every admissible sample's (candidates, at
    /// most [`crate::overlay::MAX_POINTS`] points in all: an even subset beyond), rolled out
    /// again from the last `act`'s state with its model, disturbance and obstacles: the
    /// candidates are the `admissible` samples `last_solve` counts.
    fn overlay(&self) -> Overlay {
        let Some(r) = self.rolled else {
            return Overlay::default();
        };
        let c = &self.config;
        let steps = rollout_steps(c);
        let w = &self.work;
        let n_near = w.near.len();
        // One rollout as `sweep` runs it without the tables (bit for bit the same): its
        // positions, stopped where it first breaks a required clearance, and whether the
        // sample is admissible.
        let roll = |a: &Control, keep: bool| {
            let mut x = r.state;
            let mut points = Vec::with_capacity(if keep { steps + 1 } else { 0 });
            if keep {
                points.push([x[X], x[Y]]);
            }
            let mut closest = vec![f64::INFINITY; n_near];
            for k in 0..steps {
                x = disturbed_step(&r.model, &self.disturbance, r.integrator, &x, a, c.rollout_dt);
                if keep {
                    points.push([x[X], x[Y]]);
                }
                let centres = &w.centres[k * n_near..][..n_near];
                if check_obstacles(x[X], x[Y], centres, &w.required_sq, &mut closest) {
                    break;
                }
            }
            let clearance = closest
                .iter()
                .zip(&w.required)
                .map(|(d_sq, req)| d_sq.sqrt() - req)
                .fold(f64::INFINITY, f64::min);
            // As `sweep`: admissible unless the clearance is below zero (NaN is not).
            let clear = clearance >= 0.0 || clearance.is_nan();
            (points, clear && x.iter().all(|v| v.is_finite()))
        };
        let samples = || {
            w.accelerations.iter().flat_map(|&ax| w.accelerations.iter().map(move |&ay| (ax, ay)))
        };
        let admissible: Vec<Control> =
            samples().map(|(ax, ay)| Control::new(ax, ay)).filter(|a| roll(a, false).1).collect();
        let budget = (crate::overlay::MAX_POINTS / (steps + 1)).saturating_sub(1).max(1);
        let stride = admissible.len().div_ceil(budget).max(1);
        let candidates =
            admissible.iter().step_by(stride).map(|a| finite_prefix(roll(a, true).0)).collect();
        Overlay {
            plans: vec![finite_prefix(roll(&r.control, true).0)],
            candidates,
            ..Overlay::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::{FishEnv, OBS_DIM};
    use crate::scenario::ScenarioConfig;

    impl Dwa {
        /// `act` as it was before the per-axis tables (db51c66), verbatim: the reference the
        /// tabulated rollouts must equal bit for bit.
        fn act_reference(&mut self, situation: &Situation) -> Result<[f64; 2]> {
            let start = Instant::now();
            let state = situation.checked_state()?;
            if self.history.is_empty() {
                return Err(Error::state("call agent.reset(env) before act(env)"));
            }
            let c = self.config;
            let a_max = situation.limits.max_acceleration;
            self.disturbance = c.current_model.disturbance(
                &mut self.estimator,
                &EstimatorConfig::default(),
                situation,
                &state,
            )?;
            let dist = self.disturbance;
            let (obstacles, reference) = (situation.obstacles, &situation.reference);
            let required =
                |i: usize| situation.required_clearance(&obstacles[i], c.clearance_margin);
            let escaping = self.update_escape(situation, required);
            self.required_sq.clear();
            self.required_sq.extend((0..obstacles.len()).map(|i| required(i).powi(2)));
            self.closest_sq.resize(obstacles.len(), f64::INFINITY);
            let t_end = situation.time + c.horizon;
            let (mut goal, v_ref) = reference.state_at(t_end);
            let ref_heading = reference.point_at(reference.arc_length_at(t_end)).heading;
            let ref_dir = [ref_heading.cos(), ref_heading.sin()];
            let ref_speed = v_ref[0].hypot(v_ref[1]);
            if escaping {
                // Shift the goal sideways past the nearest obstacle.
                let position = [state[X], state[Y]];
                let nearest = (0..obstacles.len()).min_by(|&a, &b| {
                    let da = obstacles[a].centre_distance(position);
                    let db = obstacles[b].centre_distance(position);
                    da.total_cmp(&db)
                });
                if let Some(i) = nearest {
                    let p = reference
                        .point_at(reference.path_arc_length + c.horizon * ref_speed.max(0.1));
                    let (s, co) = p.heading.sin_cos();
                    // The required clearance already includes the radius.
                    let offset = self.escape_side * (required(i) + c.escape_offset);
                    goal = [goal[0] - s * offset, goal[1] + co * offset];
                }
            }
            let steps = (c.horizon / c.rollout_dt).round().max(1.0) as usize;
            let n = c.samples_per_axis;
            let mut best = (f64::INFINITY, Control::zeros());
            let mut safest = (f64::NEG_INFINITY, Control::zeros());
            let mut admissible = 0;
            let n_obstacles = obstacles.len();
            for i in 0..n {
                for j in 0..n {
                    let span = (n - 1) as f64;
                    let a = Control::new(
                        a_max * (2.0 * i as f64 / span - 1.0),
                        a_max * (2.0 * j as f64 / span - 1.0),
                    );
                    let mut x = state;
                    // Squared distances in the loop; one square root per obstacle at the end.
                    let closest = &mut self.closest_sq[..n_obstacles];
                    closest.fill(f64::INFINITY);
                    let mut blocked = false;
                    for step in 1..=steps {
                        let lead =
                            if c.predict_obstacles { step as f64 * c.rollout_dt } else { 0.0 };
                        // Positions drift by c·dt per step in a current (the model's own step
                        // in calm water).
                        x = disturbed_step(
                            &situation.model,
                            &dist,
                            situation.integrator,
                            &x,
                            &a,
                            c.rollout_dt,
                        );
                        for (o, (req_sq, best)) in
                            self.required_sq.iter().zip(closest.iter_mut()).enumerate()
                        {
                            let centre = situation.predicted_centre(o, lead);
                            let d_sq = (x[X] - centre[0]).powi(2) + (x[Y] - centre[1]).powi(2);
                            *best = best.min(d_sq);
                            blocked |= d_sq < *req_sq;
                        }
                        if blocked {
                            break;
                        }
                    }
                    let min_clearance = closest
                        .iter()
                        .enumerate()
                        .map(|(k, d_sq)| d_sq.sqrt() - required(k))
                        .fold(f64::INFINITY, f64::min);
                    if min_clearance > safest.0 {
                        safest = (min_clearance, a);
                    }
                    if min_clearance < 0.0 || !x.iter().all(|v| v.is_finite()) {
                        continue;
                    }
                    admissible += 1;
                    let (s, co) = x[PSI].sin_cos();
                    let (vx, vy) = ground_velocity(x[U], x[V], s, co, dist.current);
                    let speed = (vx * vx + vy * vy).sqrt();
                    // (1 − cos θ)/2 of the angle θ between motion and reference direction.
                    let alignment = if speed > 1e-9 {
                        (vx * ref_dir[0] + vy * ref_dir[1]) / speed
                    } else {
                        1.0
                    };
                    let dx = x[X] - goal[0];
                    let dy = x[Y] - goal[1];
                    let cost = c.goal_weight * (dx * dx + dy * dy).sqrt()
                        + c.heading_weight * 0.5 * (1.0 - alignment)
                        + c.clearance_weight
                            * (1.0 - min_clearance.min(c.clearance_cap) / c.clearance_cap)
                        + c.speed_weight * (speed - ref_speed).abs();
                    if cost < best.0 {
                        best = (cost, a);
                    }
                }
            }
            let fallback = admissible == 0;
            let control = if fallback { safest.1 } else { best.1 };
            self.last = DwaReport {
                samples: n * n,
                admissible,
                escaping,
                fallback,
                cost: if fallback { f64::NAN } else { best.0 },
                solve_time: start.elapsed().as_secs_f64(),
            };
            let action = normalised(&control, a_max);
            self.estimator.applied(crate::agents::estimator::applied_control(action, a_max));
            Ok(action)
        }
    }

    /// The tabulated rollouts (calm water, Euler) and the stepped ones (a disturbance, RK4)
    /// choose what the straightforward loop chose, bit for bit, and report the same, on every
    /// preset, in currents, with RK4, without obstacle prediction and with other windows.
    #[test]
    fn act_equals_the_straightforward_rollouts_bit_for_bit() {
        let configs = [
            DwaConfig::default(),
            DwaConfig { predict_obstacles: false, ..DwaConfig::default() },
            DwaConfig { samples_per_axis: 2, horizon: 0.35, ..DwaConfig::default() },
            DwaConfig {
                samples_per_axis: 6,
                horizon: 2.0,
                rollout_dt: 0.3,
                ..DwaConfig::default()
            },
            DwaConfig { current_model: CurrentModel::Oracle, ..DwaConfig::default() },
            DwaConfig { current_model: CurrentModel::Estimated, ..DwaConfig::default() },
        ];
        let presets = [
            "SCurve",
            "Cloverleaf",
            "CircleObstacles",
            "Track",
            "RandomTrack",
            "RandomTrackCurrents",
            "MovingObstacles",
            "RandomTrackMoving",
        ];
        let mut compared = 0;
        for (k, config) in configs.iter().enumerate() {
            for (p, name) in presets.iter().enumerate() {
                let mut scenario = ScenarioConfig::preset(name).unwrap();
                if (k + p) % 3 == 0 {
                    scenario.integrator = Integrator::Rk4;
                }
                let mut env = FishEnv::new(scenario).unwrap();
                env.reset(Some(k as u64 + 11)).unwrap();
                let mut fast = Dwa::new(*config).unwrap();
                fast.reset(&env.situation().unwrap()).unwrap();
                let mut reference = fast.clone();
                let mut obs = [0.0f32; OBS_DIM];
                for step in 0..120 {
                    let situation = env.situation().unwrap();
                    let a = fast.act(&situation).unwrap();
                    let b = reference.act_reference(&situation).unwrap();
                    let what = format!("{name}, config {k}, step {step}");
                    assert_eq!(a.map(f64::to_bits), b.map(f64::to_bits), "{what}");
                    let (mut x, mut y) = (fast.last, reference.last);
                    (x.solve_time, y.solve_time) = (0.0, 0.0);
                    assert_eq!(x.cost.to_bits(), y.cost.to_bits(), "{what}");
                    if !x.cost.is_nan() {
                        assert_eq!(x, y, "{what}");
                    }
                    assert_eq!(fast.disturbance, reference.disturbance, "{what}");
                    compared += 1;
                    if env.step(a, &mut obs).unwrap().end_reason.is_some() {
                        break;
                    }
                }
            }
        }
        assert!(compared > 3000, "{compared} steps compared");
    }

    /// A DWA that has acted `steps` times on CircleObstacles.
    fn acted(steps: usize) -> Dwa {
        let mut env = FishEnv::new(ScenarioConfig::circle_obstacles()).unwrap();
        env.reset(Some(0)).unwrap();
        let mut dwa = Dwa::new(DwaConfig::default()).unwrap();
        dwa.validate().unwrap();
        dwa.reset(&env.situation().unwrap()).unwrap();
        let mut obs = [0.0f32; OBS_DIM];
        for _ in 0..steps {
            let action = dwa.act(&env.situation().unwrap()).unwrap();
            dwa.validate().unwrap();
            env.step(action, &mut obs).unwrap();
        }
        dwa
    }

    #[test]
    fn buffers_and_report_must_fit_the_config() {
        acted(0).validate().unwrap();
        let broken = |change: &dyn Fn(&mut Dwa)| {
            let mut dwa = acted(3);
            change(&mut dwa);
            match dwa.validate() {
                Err(Error::InvalidConfig { field, .. }) => field,
                other => panic!("expected a config error, got {other:?}"),
            }
        };
        assert_eq!(broken(&|a| a.config.samples_per_axis = 0), "samples_per_axis");
        assert_eq!(broken(&|a| a.config.rollout_dt = 2.4e-11), "rollout_dt");
        assert_eq!(broken(&|a| a.config.horizon = -1.0), "horizon");
        assert_eq!(broken(&|a| a.cursor = a.history.len()), "history");
        assert_eq!(broken(&|a| a.history_len = a.history.len() + 1), "history");
        assert_eq!(broken(&|a| a.history.clear()), "history");
        assert_eq!(broken(&|a| a.escape_side = 0.5), "escape_side");
        assert_eq!(broken(&|a| a.escape_until = f64::NAN), "escape_until");
        assert_eq!(broken(&|a| a.last.samples = 7), "last_solve.samples");
        assert_eq!(broken(&|a| a.last.admissible = 0), "last_solve.fallback");
        assert_eq!(broken(&|a| a.last.solve_time = f64::INFINITY), "last_solve.solve_time");
        assert_eq!(broken(&|a| a.disturbance.current = [0.1, 0.0]), "disturbance");
    }
}
