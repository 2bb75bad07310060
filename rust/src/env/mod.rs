//! The environment core: `reset(seed)` / `step(action)` on a [`Scenario`], with the
//! observation, reward and termination rules. The Python `gymnasium.Env` is a thin shell over it.

use serde::{Deserialize, Serialize};
pub mod info;
use crate::observation;
mod pool;
mod reference;
pub(crate) mod render;
mod restore;
pub mod reward;
mod sensing;
mod situation;
mod step;
pub mod termination;

use std::collections::VecDeque;
use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{Error, Result};
use crate::model::{self, wrap_angle, Control, Integrator, State, PSI, U, V, X, Y};
use crate::obstacles::{insert_nearest, Obstacle};
use crate::path::{Path, Projection, Slot, Timing};
use crate::scenario::track_error;
use crate::scenario::{PathSpec, Scenario, ScenarioConfig};
use crate::snapshot;
use crate::water::{normal, Water};
use pool::TrackPool;
pub(crate) use reference::ReferenceTable;
use reference::{reference_arc_length, ReferencePoints};
use sensing::{is_sensed, Sensed};

pub use info::{StepInfo, MOVING_OBSTACLE_INFO};
pub use observation::{Observation, OBS_DIM};
pub use render::{Canvas, CANDIDATE_COLOUR, PLAN_COLOUR};
pub use reward::RewardTerms;
use termination::EndCheck;
pub use termination::EndReason;

/// Entries the flow sensor adds to the observation (`observe_current`).
pub const FLOW_DIM: usize = 2;
/// Bound of each flow-sensor entry (m/s), as the observation's speeds.
pub const FLOW_BOUND: f64 = 5.0;
/// The longest observation: the 29, the obstacle velocities and the flow sensor's entries.
pub const MAX_OBS_DIM: usize = OBS_DIM + OBSTACLE_VELOCITY_DIM + FLOW_DIM;
/// Entries the obstacle velocities add (`observe_obstacle_velocities`): (ċx, ċy) of each
/// observed obstacle slot, in the body frame.
pub const OBSTACLE_VELOCITY_DIM: usize = 2 * observation::N_OBSTACLES;

/// Positions kept for the rendered trail.
const TRAIL_CAPACITY: usize = 4096;

/// One robotic-fish environment. [`FishEnv::snapshot`] / [`FishEnv::from_snapshot`] copy it
/// as bytes (pickle); the copy continues bit-identically.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct FishEnv {
    config: Arc<ScenarioConfig>,
    /// The built scenario; `None` until the first reset.
    scenario: Option<Scenario>,
    /// Rebuilt from the config on restore rather than stored twice.
    #[serde(skip)]
    fixed_path: Option<Arc<Path>>,
    /// The reference at every step on a fixed path, or on the pool track of this episode
    /// (shared by clones; rebuilt on restore).
    #[serde(skip)]
    reference_table: Option<Arc<ReferenceTable>>,
    /// With `num_tracks`: the tracks a reset picks from (shared by every env of the config;
    /// rebuilt on restore).
    #[serde(skip)]
    pool: Option<Arc<TrackPool>>,
    rng: ChaCha8Rng,
    state: State,
    time: f64,
    steps: usize,
    /// Arc length of the last projection (in [0, length]).
    s_projected: f64,
    /// Arc length travelled, unwrapped on closed paths.
    s_travelled: f64,
    /// Projection of the start on a fixed path, computed at the first reset.
    start_projection: Option<f64>,
    safety_violations: u32,
    /// With `num_tracks`: which of the pool's tracks the episode runs on (16 bits hold every
    /// index `num_tracks` allows, in what would be padding).
    track: Option<u16>,
    /// (sin ψ, cos ψ) of `state`, set by every evaluate and used by the next Euler step.
    heading_trig: (f64, f64),
    obstacle_distances: Vec<f64>,
    /// The observed obstacles, nearest first (index into the scenario's; `usize::MAX`: an
    /// empty slot), as of the last reset/step.
    nearest: [usize; observation::N_OBSTACLES],
    /// With a `sensing_range`: the obstacles within it, as of the last reset/step (what an
    /// agent's situation holds); boxed, as few envs sense, to keep the env small; rebuilt on
    /// restore.
    #[serde(skip)]
    sensed: Option<Box<Sensed>>,
    /// The episode's water (drawn at reset; calm by default), with its turbulence and
    /// actuator state.
    water: Water,
    /// The measured state (the true one plus noise); read only when the water is noisy.
    measured: State,
    /// The current at the fish (world frame, m/s), as of the last reset/step.
    current: [f64; 2],
    last_info: Option<StepInfo>,
    /// Boxed: few envs record one, and a batch keeps N envs (it keeps the env small).
    #[allow(clippy::box_collection)]
    trail: Option<Box<VecDeque<[f64; 2]>>>,
}

impl FishEnv {
    /// Validates `config` and builds its fixed path; the env needs a `reset` before `step`.
    pub fn new(config: ScenarioConfig) -> Result<Self> {
        config.validate()?;
        let config = Arc::new(config);
        let fixed_path = config.fixed_path()?.map(Arc::new);
        let mut reference_table = None;
        match (&fixed_path, &config.path) {
            // Build once now so every configuration error surfaces at construction.
            (Some(path), _) => {
                Scenario::check_derived_episode_steps(&config, path.length())?;
                let scenario = Scenario::on_path(&config, path.clone(), Vec::new())?;
                reference_table = Some(Arc::new(ReferenceTable::new(&scenario)));
            }
            // Settings that draw tracks unreliably fail here, not at some reset.
            (None, PathSpec::Random(track)) => {
                let longest = track.check_drawable().map_err(track_error)?;
                Scenario::check_derived_episode_steps(&config, longest)?;
            }
            (None, _) => {}
        }
        let pool = TrackPool::of(&config);
        Ok(FishEnv {
            config,
            scenario: None,
            fixed_path,
            reference_table,
            pool,
            rng: ChaCha8Rng::seed_from_u64(0),
            state: State::zeros(),
            time: 0.0,
            steps: 0,
            s_projected: 0.0,
            s_travelled: 0.0,
            start_projection: None,
            safety_violations: 0,
            track: None,
            heading_trig: (0.0, 1.0),
            obstacle_distances: Vec::new(),
            nearest: [usize::MAX; observation::N_OBSTACLES],
            sensed: None,
            water: Water::calm(),
            measured: State::zeros(),
            current: [0.0, 0.0],
            last_info: None,
            trail: None,
        })
    }

    /// The env as versioned bytes ([`crate::snapshot`]).
    pub fn snapshot(&self) -> Vec<u8> {
        snapshot::to_bytes("FishEnv", self)
    }

    /// An env restored from [`FishEnv::snapshot`]'s bytes, continuing where that one was;
    /// bytes that decode to an env breaking [`FishEnv::validate`] are refused.
    pub fn from_snapshot(bytes: &[u8]) -> Result<Self> {
        snapshot::from_bytes("FishEnv", bytes)
    }

    /// The step limit of every episode, known before any reset: the given or derived one on
    /// a fixed path; on a random track without `episode_steps`, the largest one any track can
    /// derive (each derives its own at reset).
    pub fn step_limit(&self) -> usize {
        let timing = Timing::new(self.config.speed, self.config.speed_ramp);
        match (&self.fixed_path, timing) {
            (Some(path), Ok(timing)) => {
                Scenario::episode_steps(&self.config, &timing, path.length())
            }
            _ => {
                self.config.max_episode_steps.unwrap_or(ScenarioConfig::EPISODE_STEPS.high as usize)
            }
        }
    }

    /// Heap memory this env holds of its own (bytes; a fixed path and a pool's tracks are
    /// shared, not counted: [`FishEnv::pool_heap_bytes`]).
    pub fn heap_bytes(&self) -> usize {
        let own_path = match (&self.scenario, &self.fixed_path, &self.pool) {
            (Some(sc), None, None) => sc.path.heap_bytes(),
            _ => 0,
        };
        let obstacles = self.scenario.as_ref().map_or(0, |sc| {
            sc.obstacles.capacity() * std::mem::size_of::<Obstacle>()
                + sc.moving.capacity() * std::mem::size_of::<crate::scenario::MovingObstacle>()
                + sc.obstacle_velocities.capacity() * 16
        }) + self.sensed.as_ref().map_or(0, |s| {
            std::mem::size_of::<Sensed>()
                + s.obstacles.capacity() * std::mem::size_of::<Obstacle>()
                + s.velocities.capacity() * 16
        });
        let trail = self.trail.as_ref().map_or(0, |t| t.capacity() * 16);
        let water = self.water.components.capacity() * std::mem::size_of::<crate::water::Current>();
        own_path + obstacles + self.obstacle_distances.capacity() * 8 + trail + water
    }

    /// With `num_tracks`: (tracks in the pool, tracks built so far, heap bytes of those),
    /// shared by every env of this config.
    pub fn pool_heap_bytes(&self) -> Option<(usize, usize, usize)> {
        self.pool.as_ref().map(|p| (p.len(), p.built(), p.heap_bytes()))
    }

    /// With `num_tracks`: which of the pool's tracks this episode runs on (`None` before the
    /// first reset and without a pool).
    pub fn track(&self) -> Option<usize> {
        self.track.map(usize::from)
    }

    /// Whether this env's track is `other`'s very one (the same shared allocation), as a pool's
    /// or a fixed path's is for every env of one config.
    pub fn shares_track_with(&self, other: &FishEnv) -> bool {
        match (&self.scenario, &other.scenario) {
            (Some(a), Some(b)) => Arc::ptr_eq(&a.path, &b.path),
            _ => false,
        }
    }

    /// Keeps the last positions for rendering (off by default: it costs a copy per step).
    pub fn record_trail(&mut self, on: bool) {
        self.trail = on.then(|| Box::new(VecDeque::with_capacity(TRAIL_CAPACITY)));
    }

    /// The config this env was built from.
    pub fn config(&self) -> &ScenarioConfig {
        &self.config
    }

    /// The scenario of the current episode (`None` before the first reset).
    pub fn scenario(&self) -> Option<&Scenario> {
        self.scenario.as_ref()
    }

    /// The true state ζ = [u, v, ψ, X, Y].
    pub fn state(&self) -> &State {
        &self.state
    }

    /// The water's velocity at the fish (world frame, m/s), as of the last reset/step.
    pub fn current(&self) -> [f64; 2] {
        self.current
    }

    /// Observation entries: [`OBS_DIM`], plus 6 with `observe_obstacle_velocities` and 2
    /// with `observe_current` ([`FishEnv::write_extra_observation`]).
    pub fn obs_dim(&self) -> usize {
        let velocities = self.config.observe_obstacle_velocities;
        OBS_DIM
            + if velocities { OBSTACLE_VELOCITY_DIM } else { 0 }
            + if self.config.water.observe_current { FLOW_DIM } else { 0 }
    }

    /// (low, high) of this env's observation: the 29 entries' [`observation::bounds`], then
    /// ±5 m/s for each entry [`FishEnv::write_extra_observation`] adds.
    pub fn observation_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        let (low, high) = observation::bounds();
        let extra = self.obs_dim() - OBS_DIM;
        // Every extra entry is a velocity bounded alike (FLOW_BOUND = SPEED_BOUND).
        let bound = FLOW_BOUND as f32;
        let low = low.iter().copied().chain(std::iter::repeat_n(-bound, extra)).collect();
        let high = high.iter().copied().chain(std::iter::repeat_n(bound, extra)).collect();
        (low, high)
    }

    /// Writes the entries after the observation into `extra` (`obs_dim() − OBS_DIM` of them),
    /// in the body frame of the measured heading, as float32, each clipped to ±5 m/s: with
    /// `observe_obstacle_velocities`, the velocity (ċx, ċy) of each observed obstacle slot,
    /// nearest first (0 for an empty slot); then with `observe_current`, the current at the
    /// fish (surge, sway). Nothing otherwise.
    #[inline]
    pub fn write_extra_observation(&self, extra: &mut [f32]) {
        if extra.is_empty() {
            // The common case: no trigonometry for entries nobody observes.
            return;
        }
        let (s, c) = self.measured_state()[PSI].sin_cos();
        let body = |[x, y]: [f64; 2], bound: f64| {
            let (bx, by) = observation::to_body(x, y, s, c);
            [bx.clamp(-bound, bound) as f32, by.clamp(-bound, bound) as f32]
        };
        let mut rest = extra;
        if self.config.observe_obstacle_velocities && rest.len() >= OBSTACLE_VELOCITY_DIM {
            let (velocities, tail) = rest.split_at_mut(OBSTACLE_VELOCITY_DIM);
            let scenario = self.scenario.as_ref();
            for (slot, &i) in velocities.chunks_exact_mut(2).zip(&self.nearest) {
                let v = scenario.and_then(|sc| sc.obstacle_velocities.get(i)).copied();
                slot.copy_from_slice(&body(v.unwrap_or([0.0, 0.0]), observation::SPEED_BOUND));
            }
            rest = tail;
        }
        if let [surge, sway] = rest {
            [*surge, *sway] = body(self.current, FLOW_BOUND);
        }
    }

    /// The episode's water: the numbers drawn at reset, the turbulence and actuator state.
    pub fn water(&self) -> &Water {
        &self.water
    }

    /// The measured state: the true state plus the observation noise (the true state when
    /// the water has none). The observation and an agent's situation are computed from it.
    pub fn measured_state(&self) -> &State {
        if self.water.is_noisy() {
            &self.measured
        } else {
            &self.state
        }
    }

    /// Simulation time since reset (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// Steps since reset.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Arc length of the fish's projection on the path (m, in [0, length]), kept on the
    /// branch being followed where the path crosses itself.
    pub fn path_arc_length(&self) -> f64 {
        self.s_projected
    }

    /// Arc length travelled along the path since reset (m), unwrapped on closed paths.
    pub fn progress(&self) -> f64 {
        self.s_travelled
    }

    /// Distance from the fish to each obstacle centre (m), as of the last reset/step; one
    /// entry per obstacle slot ([`ScenarioConfig::obstacle_slots`]), +inf for unused slots.
    pub fn obstacle_distances(&self) -> &[f64] {
        &self.obstacle_distances
    }

    /// The info of the last reset or step.
    pub fn last_info(&self) -> Option<&StepInfo> {
        self.last_info.as_ref()
    }

    /// Arc length of the time-indexed reference at time `t` (clamped on open paths).
    pub fn reference_arc_length(&self, t: f64) -> f64 {
        self.scenario.as_ref().map_or(0.0, |sc| reference_arc_length(sc, t))
    }

    /// The time-indexed reference at time `t`: position (m) and velocity (m/s) — the path's
    /// tangent times the reference speed, zero once an open path's reference has stopped at
    /// its end. `None` before the first reset.
    pub fn reference_state(&self, t: f64) -> Option<([f64; 2], [f64; 2])> {
        let sc = self.scenario.as_ref()?;
        let p = sc.path.at(self.reference_arc_length(t));
        let speed = crate::path::reference_speed(&sc.path, &sc.timing, sc.slot.as_deref(), t);
        let (sin, cos) = p.heading.sin_cos();
        Some((p.position, [speed * cos, speed * sin]))
    }

    /// The rendered trail's positions (m), oldest first; empty unless recorded.
    pub(crate) fn trail(&self) -> impl Iterator<Item = [f64; 2]> + '_ {
        self.trail.iter().flat_map(|t| t.iter()).copied()
    }

    /// Draws the scene into an RGB canvas of `width` × `height` pixels.
    pub fn render(&self, width: usize, height: usize) -> Result<Canvas> {
        self.render_with(width, height, None)
    }

    /// [`FishEnv::render`] with `overlay` (an agent's plan, [`crate::agents::Agent::overlay`])
    /// drawn on top of the scene; without one, or with an empty one, the same frame byte for
    /// byte. An overlay with a non-finite point or a negative radius is refused, naming it.
    pub fn render_with(
        &self,
        width: usize,
        height: usize,
        overlay: Option<&crate::overlay::Overlay>,
    ) -> Result<Canvas> {
        if let Some(o) = overlay {
            o.validate()?;
        }
        let Some(scenario) = &self.scenario else {
            return Err(Error::state("call reset() before render()"));
        };
        let reference = scenario.path.at(self.reference_arc_length(self.time)).position;
        let trail: Vec<[f64; 2]> = self.trail().collect();
        let (water, state) = (&self.water, &self.state);
        let mut canvas =
            render::draw(scenario, water, state, self.time, reference, &trail, width, height);
        if let Some(o) = overlay.filter(|o| !o.is_empty()) {
            canvas.draw_overlay(o);
            canvas.fish(state, reference, false);
        }
        Ok(canvas)
    }
}
