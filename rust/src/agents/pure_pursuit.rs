//! Pure Pursuit (the paper's PP baseline): steer the direction of motion along the arc through
//! a lookahead point on the path; knows nothing of obstacles.
//!
//! Lookahead distance L = k·V + L₀ (V the fish's speed, k = 0.1 s, L₀ = 1 m: the paper's
//! settings). The target is the path point L ahead of the fish's projection; with α the angle
//! from the direction of motion to the target and L_d the distance to it, the pursuit arc has
//! curvature κ = 2 sin α / L_d. The desired world acceleration is V²κ along the normal (to
//! follow that arc) plus k_v (V_cmd − V) along the direction of motion, with
//! V_cmd = v_ref(t) + k_s (s_ref(t) − s_fish) (the reference speed, corrected for lag).
//! The two body accelerations that produce it come from the model: the world acceleration
//! of the position is G(ζ)·a with G = ∂(Ẋ, Ẏ)/∂(u, v, ψ) · ∂(u̇, v̇, ψ̇)/∂a, invertible for the
//! regularised fish model; a = G⁻¹ A_des, scaled into the bounds.

use serde::{Deserialize, Serialize};
use std::time::Instant;

use super::report::{Detail, Report};
use super::situation::Situation;
use super::{normalised, Agent};
use crate::error::{num, Error, Range, Result};
use crate::model::{Control, Dynamics, State, PSI, U, V, X, Y};
use crate::overlay::Overlay;
use crate::schema::{self, field, Keyword};
use crate::snapshot::Restore;

/// Settings of [`PurePursuit`], with the paper's values as defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PurePursuitConfig {
    /// k in L = k·V + L₀ (s). Default 0.1 s (the paper's "lookahead gain").
    pub lookahead_gain: f64,
    /// L₀ (m). Default 1 m (the paper's "lookahead distance").
    pub lookahead_distance: f64,
    /// k_v: gain from speed error to tangential acceleration (1/s). Default 2.
    pub speed_gain: f64,
    /// k_s: speed added per metre of lag behind the time-indexed reference (1/s). Default 0.5.
    pub lag_gain: f64,
}

impl Default for PurePursuitConfig {
    fn default() -> Self {
        PurePursuitConfig {
            lookahead_gain: 0.1,
            lookahead_distance: 1.0,
            speed_gain: 2.0,
            lag_gain: 0.5,
        }
    }
}

/// Every `PurePursuit(**config)` keyword, with its unit, range and doc.
pub static KEYWORDS: &[Keyword<PurePursuitConfig>] = &[
    field!(
        Real,
        "lookahead_gain",
        "s",
        Range::closed(0.0, 100.0),
        "k in L = k V + L0 (the paper's 0.1)",
        |c| c.lookahead_gain
    ),
    field!(
        Real,
        "lookahead_distance",
        "m",
        Range::open_closed(0.0, 1e3),
        "L0 (the paper's 1)",
        |c| c.lookahead_distance
    ),
    field!(
        Real,
        "speed_gain",
        "1/s",
        Range::closed(0.0, 1e3),
        "tangential acceleration per speed error",
        |c| c.speed_gain
    ),
    field!(
        Real,
        "lag_gain",
        "1/s",
        Range::closed(0.0, 1e3),
        "speed added per metre of lag behind the time-indexed reference",
        |c| c.lag_gain
    ),
];

impl PurePursuitConfig {
    /// Checks every field, naming it.
    pub fn validate(&self) -> Result<()> {
        schema::check_ranges(KEYWORDS, self)
    }
}

/// How the last action of [`PurePursuit`] was chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum PurePursuitStatus {
    /// `act` has not run since `reset`.
    NotRun,
    /// The pursuit arc gave the action (Pure Pursuit has no fallback).
    Ok,
}

impl PurePursuitStatus {
    /// The name reported to Python.
    pub fn name(self) -> &'static str {
        match self {
            PurePursuitStatus::NotRun => "not_run",
            PurePursuitStatus::Ok => "ok",
        }
    }
}

impl crate::agents::AgentStatus for PurePursuitStatus {
    fn name(self) -> &'static str {
        PurePursuitStatus::name(self)
    }
}

/// Below this speed (m/s) the direction of motion is taken from the heading.
const REST_SPEED: f64 = 1e-3;

/// The world acceleration of the position per unit body acceleration, G(ζ) (2 × 2), from the
/// model's Jacobians (the model is affine in the control, with no drift in u, v, ψ).
pub(crate) fn world_acceleration_map<D: Dynamics + ?Sized>(
    model: &D,
    state: &State,
) -> [[f64; 2]; 2] {
    let (_, fx, fu) = model.derivative_with_jacobians(state, &Control::zeros());
    let mut g = [[0.0; 2]; 2];
    for (row, axis) in [X, Y].into_iter().enumerate() {
        for (col, g_rc) in g[row].iter_mut().enumerate() {
            *g_rc = (0..3).map(|i| fx[(axis, i)] * fu[(i, col)]).sum();
        }
    }
    g
}

/// Solves G a = target and scales a into the box ±a_max (keeping its direction).
pub(crate) fn accelerations_for(g: [[f64; 2]; 2], target: [f64; 2], a_max: f64) -> Control {
    let det = g[0][0] * g[1][1] - g[0][1] * g[1][0];
    let a = if det.abs() > 1e-12 {
        Control::new(
            (g[1][1] * target[0] - g[0][1] * target[1]) / det,
            (-g[1][0] * target[0] + g[0][0] * target[1]) / det,
        )
    } else {
        Control::zeros()
    };
    let largest = a[0].abs().max(a[1].abs());
    if largest > a_max && largest.is_finite() {
        a * (a_max / largest)
    } else if largest.is_finite() {
        a
    } else {
        Control::zeros()
    }
}

/// Pure Pursuit. Memoryless: no work memory to allocate.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PurePursuit {
    config: PurePursuitConfig,
    /// `reset` has run (an `act` before it is an error, as for every agent).
    ready: bool,
    /// `act` has run since `reset`.
    acted: bool,
    last_time: f64,
    last_curvature: f64,
    last_lookahead: [f64; 2],
}

impl PurePursuit {
    /// An agent with validated settings.
    pub fn new(config: PurePursuitConfig) -> Result<Self> {
        config.validate()?;
        Ok(PurePursuit {
            config,
            ready: false,
            acted: false,
            last_time: 0.0,
            last_curvature: 0.0,
            last_lookahead: [0.0; 2],
        })
    }

    /// The settings.
    pub fn config(&self) -> &PurePursuitConfig {
        &self.config
    }

    /// Checks the invariants `new`, `reset` and `act` keep (a restored agent is held to
    /// them), each error naming its field: the config's validation, no `act` before `reset`,
    /// a finite non-negative time and a finite arc and lookahead point.
    pub fn validate(&self) -> Result<()> {
        self.config.validate()?;
        if self.acted && !self.ready {
            return Err(Error::config("acted", "an agent acts only after its reset"));
        }
        if !(self.last_time.is_finite() && self.last_time >= 0.0) {
            return Err(Error::config(
                "last_time",
                format!("must be finite and >= 0 s, got {}", num(self.last_time)),
            ));
        }
        let [x, y] = self.last_lookahead;
        if ![self.last_curvature, x, y].iter().all(|v| v.is_finite()) {
            return Err(Error::config(
                "last_curvature",
                format!(
                    "the last arc's curvature and lookahead point must be finite, got {} 1/m \
                     and ({}, {}) m",
                    num(self.last_curvature),
                    num(x),
                    num(y)
                ),
            ));
        }
        Ok(())
    }

    /// Curvature of the last pursuit arc (1/m) and its lookahead point (m).
    pub fn last_arc(&self) -> (f64, [f64; 2]) {
        (self.last_curvature, self.last_lookahead)
    }

    /// Whether `act` has run since `reset`.
    pub fn has_acted(&self) -> bool {
        self.acted
    }

    /// The status of the last `act`.
    pub fn status(&self) -> PurePursuitStatus {
        if self.acted {
            PurePursuitStatus::Ok
        } else {
            PurePursuitStatus::NotRun
        }
    }
}

impl Restore for PurePursuit {
    fn restore(&mut self) -> Result<()> {
        self.validate()
    }
}

impl crate::agents::RegisteredAgent for PurePursuit {
    type Config = PurePursuitConfig;
    const KIND: &'static str = "pure_pursuit";
    const CLASS: &'static str = "PurePursuit";
    const SUMMARY: &'static str =
        "Pure Pursuit, the paper's tracking baseline; it knows nothing of obstacles";
    const KEYWORDS: &'static [crate::schema::Keyword<PurePursuitConfig>] = KEYWORDS;
    fn build(
        config: PurePursuitConfig,
        weights: Option<crate::agents::mlp::MlpWeights>,
    ) -> Result<Self> {
        debug_assert!(weights.is_none(), "the registry refuses weights for pure_pursuit");
        PurePursuit::new(config)
    }
}

impl Agent for PurePursuit {
    fn reset(&mut self, situation: &Situation) -> Result<()> {
        situation.checked_state()?;
        self.ready = true;
        self.acted = false;
        self.last_time = 0.0;
        self.last_curvature = 0.0;
        Ok(())
    }

    fn act(&mut self, situation: &Situation) -> Result<[f64; 2]> {
        let start = Instant::now();
        let state = situation.checked_state()?;
        if !self.ready {
            return Err(Error::state("call agent.reset(env) before act(env)"));
        }
        let reference = &situation.reference;
        let a_max = situation.limits.max_acceleration;
        let c = &self.config;
        let (s, co) = state[PSI].sin_cos();
        let (vx, vy) = (state[U] * co - state[V] * s, state[U] * s + state[V] * co);
        let speed = vx.hypot(vy);
        let direction = if speed > REST_SPEED { vy.atan2(vx) } else { state[PSI] };
        let lookahead = c.lookahead_gain * speed + c.lookahead_distance;
        let target = reference.point_at(reference.path_arc_length + lookahead).position;
        let (dx, dy) = (target[0] - state[X], target[1] - state[Y]);
        let distance = dx.hypot(dy).max(1e-9);
        let alpha = dy.atan2(dx) - direction;
        let curvature = 2.0 * alpha.sin() / distance;
        let t = situation.time;
        let (_, v_ref) = reference.state_at(t);
        let lag = reference.arc_length_at(t) - reference.progress;
        let v_cmd = v_ref[0].hypot(v_ref[1]) + c.lag_gain * lag;
        let tangential = c.speed_gain * (v_cmd.max(0.0) - speed);
        let normal = speed * speed * curvature;
        let (ds, dc) = direction.sin_cos();
        let desired = [tangential * dc - normal * ds, tangential * ds + normal * dc];
        let g = world_acceleration_map(&situation.model, &state);
        let control = accelerations_for(g, desired, a_max);
        self.last_curvature = curvature;
        self.last_lookahead = target;
        self.acted = true;
        self.last_time = start.elapsed().as_secs_f64();
        Ok(normalised(&control, a_max))
    }

    fn details(&self) -> Vec<(&'static str, Detail)> {
        let (curvature, lookahead) = self.last_arc();
        vec![("curvature", Detail::Real(curvature)), ("lookahead_point", Detail::Pair(lookahead))]
    }

    fn last_report(&self) -> Report {
        Report {
            status: self.status().into(),
            iterations: usize::from(self.acted),
            solve_time: self.last_time,
            fallback: false,
        }
    }

    /// The lookahead point of the last `act` (a marker).
    fn overlay(&self) -> Overlay {
        let p = self.last_lookahead;
        let markers = if self.acted && p.iter().all(|v| v.is_finite()) { vec![p] } else { vec![] };
        Overlay { markers, ..Overlay::default() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_must_fit_the_config() {
        let good = PurePursuit::new(PurePursuitConfig::default()).unwrap();
        good.validate().unwrap();
        let broken = |change: &dyn Fn(&mut PurePursuit)| {
            let mut pp = good.clone();
            change(&mut pp);
            match pp.validate() {
                Err(Error::InvalidConfig { field, .. }) => field,
                other => panic!("expected a config error, got {other:?}"),
            }
        };
        assert_eq!(broken(&|a| a.config.lookahead_distance = 0.0), "lookahead_distance");
        assert_eq!(broken(&|a| a.acted = true), "acted");
        assert_eq!(broken(&|a| a.last_time = -1.0), "last_time");
        assert_eq!(broken(&|a| a.last_lookahead[1] = f64::NAN), "last_curvature");
    }
}
