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

mod config;
mod report;
mod sweep;
#[cfg(test)]
mod tests;

pub use config::{DwaConfig, KEYWORDS};
pub use report::{DwaReport, DwaStatus};
use sweep::{check_obstacles, rollout_steps, sweep, Scoring, Sweep, Work};

use serde::{Deserialize, Serialize};
use std::time::Instant;

use super::estimator::{disturbed_step, Disturbance, Estimator, EstimatorConfig};
use super::report::{Detail, Report};
use super::situation::Situation;
use super::{normalised, Agent};
use crate::error::{num, Error, Result};
use crate::model::{Control, FishModel, Integrator, State, X, Y};
use crate::overlay::{finite_prefix, Overlay};
use crate::snapshot::Restore;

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
                format!("must be -1, 0 or 1, got {}", num(self.escape_side)),
            ));
        }
        if !(self.escape_until.is_finite() || self.escape_until == f64::NEG_INFINITY) {
            return Err(Error::config(
                "escape_until",
                format!("must be finite or -inf (no escape), got {} s", num(self.escape_until)),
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

/// What an `act` aims at, shared by `act` and the tests' reference: the measured state, the
/// disturbance to roll out with (the estimator updated), whether the fish is escaping, and
/// the goal p_goal (moved sideways while escaping), the reference direction and speed at
/// t + T; the obstacles' squared required clearances are refreshed in `required_sq`.
pub(super) struct Target {
    pub(super) start: Instant,
    pub(super) state: State,
    pub(super) a_max: f64,
    pub(super) dist: Disturbance,
    pub(super) escaping: bool,
    pub(super) goal: [f64; 2],
    pub(super) ref_dir: [f64; 2],
    pub(super) ref_speed: f64,
}

impl Dwa {
    /// The [`Target`] of an `act` on `situation`.
    fn target(&mut self, situation: &Situation) -> Result<Target> {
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
        Ok(Target { start, state, a_max, dist, escaping, goal, ref_dir, ref_speed })
    }

    /// The end of an `act`, shared with the tests' reference: the best admissible sample's
    /// control (the safest one's, as a fallback, when none is), the report, and the applied
    /// action recorded for the estimator; returns the normalised action and the control.
    #[allow(clippy::too_many_arguments)]
    fn conclude(
        &mut self,
        start: Instant,
        a_max: f64,
        escaping: bool,
        n: usize,
        best: (f64, Control),
        safest: (f64, Control),
        admissible: usize,
    ) -> ([f64; 2], Control) {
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
        (action, control)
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

impl crate::agents::RegisteredAgent for Dwa {
    type Config = DwaConfig;
    const KIND: &'static str = "dwa";
    const CLASS: &'static str = "DWA";
    const SUMMARY: &'static str =
        "Dynamic Window Approach: sampled accelerations, simulated with the situation's model";
    const KEYWORDS: &'static [crate::schema::Keyword<DwaConfig>] = KEYWORDS;
    fn build(config: DwaConfig, weights: Option<crate::agents::mlp::MlpWeights>) -> Result<Self> {
        debug_assert!(weights.is_none(), "the registry refuses weights for dwa");
        Dwa::new(config)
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
        let Target { start, state, a_max, dist, escaping, goal, ref_dir, ref_speed } =
            self.target(situation)?;
        let c = self.config;
        let obstacles = situation.obstacles;
        let required = |i: usize| situation.required_clearance(&obstacles[i], c.clearance_margin);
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
        let (action, control) = self.conclude(start, a_max, escaping, n, best, safest, admissible);
        let (model, integrator) = (situation.model, situation.integrator);
        self.rolled = Some(Rolled { state, model, integrator, control });
        Ok(action)
    }

    fn details(&self) -> Vec<(&'static str, Detail)> {
        let r = &self.last;
        vec![
            ("samples", Detail::Count(r.samples)),
            ("admissible", Detail::Count(r.admissible)),
            ("escaping", Detail::Flag(r.escaping)),
            ("cost", Detail::Real(r.cost)),
            ("current_estimate", Detail::Pair(self.disturbance().current)),
        ]
    }

    fn current_estimate(&self) -> [f64; 2] {
        self.disturbance().current
    }

    fn last_report(&self) -> Report {
        Report {
            status: self.last.status().into(),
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
