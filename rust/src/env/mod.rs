//! The environment core: `reset(seed)` / `step(action)` on a [`Scenario`], with the
//! observation, reward and termination rules. The Python `gymnasium.Env` is a thin shell over it.

use serde::{Deserialize, Serialize};
pub mod info;
pub mod observation;
mod pool;
mod reference;
pub(crate) mod render;
mod restore;
pub mod reward;
pub mod termination;

use std::collections::VecDeque;
use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::error::{Error, Result};
use crate::keywords::track_error;
use crate::model::{self, wrap_angle, Control, Integrator, State, PSI, U, V, X, Y};
use crate::obstacles::{insert_nearest, Obstacle};
use crate::path::{Path, Projection, Slot, Timing};
use crate::scenario::{PathSpec, Scenario, ScenarioConfig};
use crate::snapshot;
use crate::water::{normal, Water};
use pool::TrackPool;
pub(crate) use reference::ReferenceTable;
use reference::{reference_arc_length, ReferencePoints};

pub use info::StepInfo;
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
/// Numbers per obstacle slot in the info when obstacles can move: distance, x, y, vx, vy.
pub const MOVING_OBSTACLE_INFO: usize = 5;
/// Entries the obstacle velocities add (`observe_obstacle_velocities`): (ċx, ċy) of each
/// observed obstacle slot, in the body frame.
pub const OBSTACLE_VELOCITY_DIM: usize = 2 * observation::N_OBSTACLES;

/// Positions kept for the rendered trail.
const TRAIL_CAPACITY: usize = 4096;

/// Whether an obstacle of `radius` whose centre is `distance` from the fish is within the
/// sensing `range` (m): its circle comes that close. NaN is never sensed.
#[inline]
fn is_sensed(distance: f64, radius: f64, range: f64) -> bool {
    distance - radius <= range
}

/// The obstacles within the sensing range and their velocities (empty when none moves).
#[derive(Debug, Clone, Default)]
struct Sensed {
    obstacles: Vec<Obstacle>,
    velocities: Vec<[f64; 2]>,
}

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

    /// Numbers per obstacle slot in the info: its distance (m) and, when obstacles can move,
    /// its centre (m) and velocity (m/s) after it: 1 or [`MOVING_OBSTACLE_INFO`].
    #[inline]
    pub fn obstacle_info_width(&self) -> usize {
        if self.config.has_moving_obstacles() {
            MOVING_OBSTACLE_INFO
        } else {
            1
        }
    }

    /// Writes each slot's [`FishEnv::obstacle_info_width`] numbers into `out`: distance, then
    /// (x, y, vx, vy) when obstacles can move; an unused slot is (+inf, +inf, +inf, 0, 0):
    /// infinitely far and at rest, so equal infos compare equal (no NaN).
    #[inline(always)]
    pub fn write_obstacle_info(&self, out: &mut [f64]) {
        let width = self.obstacle_info_width();
        if width == 1 {
            // Obstacles at rest: the distances alone, one copy (the batch's hot path, inlined
            // into it; the moving case is a call).
            out.copy_from_slice(&self.obstacle_distances);
        } else {
            self.write_moving_obstacle_info(out, width);
        }
    }

    /// [`FishEnv::write_obstacle_info`] when obstacles can move (`width` numbers per slot).
    #[inline(never)]
    fn write_moving_obstacle_info(&self, out: &mut [f64], width: usize) {
        let scenario = self.scenario.as_ref();
        for (i, (row, d)) in out.chunks_exact_mut(width).zip(&self.obstacle_distances).enumerate() {
            let obstacle = scenario.and_then(|sc| sc.obstacles.get(i));
            let velocity = scenario.and_then(|sc| sc.obstacle_velocities.get(i));
            let centre = obstacle.map_or([f64::INFINITY; 2], |o| o.centre);
            let velocity = velocity.copied().unwrap_or([0.0; 2]);
            row.copy_from_slice(&[*d, centre[0], centre[1], velocity[0], velocity[1]]);
        }
    }

    /// The obstacles an agent senses and their velocities: those within the sensing range
    /// (all of them without one; velocities empty when none moves).
    pub fn sensed_obstacles(&self) -> (&[Obstacle], &[[f64; 2]]) {
        match (&self.scenario, &self.sensed) {
            (Some(_), Some(sensed)) => (&sensed.obstacles, &sensed.velocities),
            (Some(sc), None) => (&sc.obstacles, &sc.obstacle_velocities),
            (None, _) => (&[], &[]),
        }
    }

    /// Refills the sensed obstacles from the true position (with a sensing range only;
    /// made at the first reset with room for every slot, so a step allocates nothing).
    pub(crate) fn sense_obstacles(&mut self) {
        let (Some(sc), Some(range)) = (&self.scenario, self.config.sensing_range) else {
            return;
        };
        let slots = self.config.obstacle_slots();
        let sensed = self.sensed.get_or_insert_with(|| {
            Box::new(Sensed {
                obstacles: Vec::with_capacity(slots),
                velocities: Vec::with_capacity(slots),
            })
        });
        let position = [self.state[X], self.state[Y]];
        sensed.obstacles.clear();
        sensed.velocities.clear();
        for (i, o) in sc.obstacles.iter().enumerate() {
            if is_sensed(o.centre_distance(position), o.radius, range) {
                sensed.obstacles.push(*o);
                if let Some(v) = sc.obstacle_velocities.get(i) {
                    sensed.velocities.push(*v);
                }
            }
        }
    }

    /// Starts an episode. `Some(seed)` reseeds the env's generator; `None` continues its stream.
    /// A reset of a constructed env does not fail (random tracks fall back rather than give
    /// up, [`Path::random_track_or_fallback`]); were it to, the env would be as it was.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<Observation> {
        // A pool track's start projection, computed once per track.
        let mut pooled_start = None;
        let scenario = match (&self.fixed_path, &self.config.path) {
            // A fixed path's scenario never changes: reuse it (a reset then allocates nothing).
            (Some(_), _) if self.scenario.as_ref().is_some_and(|sc| sc.slot.is_none()) => {
                let mut scenario = self.scenario.take().expect("checked");
                scenario.move_obstacles(0.0);
                scenario
            }
            (Some(path), _) => Scenario::on_path(&self.config, path.clone(), Vec::new())?,
            (None, PathSpec::Random(track)) => {
                // Drawn from a copy of the generator, kept only once the reset succeeds.
                let mut rng = seed.map_or_else(|| self.rng.clone(), ChaCha8Rng::seed_from_u64);
                let (path, pick) = match &self.pool {
                    // A pool's track is the reset's first draw, its obstacles drawn after it
                    // as on a fresh track.
                    Some(pool) => {
                        let index = rng.random_range(0..pool.len() as u32) as usize;
                        let built = pool.track(index)?;
                        (Arc::clone(&built.path), Some((index, built)))
                    }
                    None => {
                        let path = Path::random_track_or_fallback(&mut rng, track);
                        (Arc::new(path.map_err(track_error)?), None)
                    }
                };
                let extra = match &self.config.random_obstacles {
                    Some(r) => {
                        let timing = Timing::new(self.config.speed, self.config.speed_ramp)?;
                        r.sample(&mut rng, &path, &timing)
                    }
                    None => Vec::new(),
                };
                let scenario = Scenario::on_path(&self.config, path, extra)?;
                self.rng = rng;
                if let Some((index, built)) = pick {
                    self.track = u16::try_from(index).ok();
                    self.reference_table = Some(Arc::clone(&built.table));
                    pooled_start = Some(built.start_projection);
                }
                scenario
            }
            (None, _) => return Err(Error::state("scenario has no path")),
        };
        if let (Some(seed), Some(_)) = (seed, &self.fixed_path) {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        // Calm water draws nothing, so the calm ids' streams are as they were.
        self.config.water.draw_into(&mut self.rng, self.config.dt, &mut self.water);
        self.state = scenario.start;
        self.sense();
        let position = [self.state[X], self.state[Y]];
        // A fixed path and start give the same start projection every episode: the global
        // projection (a scan of the whole path) then runs once, not at every reset.
        self.s_projected = match (self.start_projection, pooled_start) {
            (Some(s), _) if self.fixed_path.is_some() => s,
            (_, Some(s)) => s,
            _ => scenario.path.project(position).s,
        };
        if self.fixed_path.is_some() {
            self.start_projection = Some(self.s_projected);
        }
        Ok(self.begin(scenario))
    }

    /// The end of a reset, once the scenario, the start state and its projection are set:
    /// the clock, counters, progress and distances from zero, the first evaluate.
    fn begin(&mut self, scenario: Scenario) -> Observation {
        self.time = 0.0;
        self.steps = 0;
        self.safety_violations = 0;
        let position = [self.state[X], self.state[Y]];
        if scenario.path.is_closed() && self.s_projected > 0.5 * scenario.path.length() {
            // Just behind the start of a loop: count it as negative progress, not a lap.
            self.s_travelled = self.s_projected - scenario.path.length();
        } else {
            self.s_travelled = self.s_projected;
        }
        self.obstacle_distances.clear();
        self.obstacle_distances.resize(self.config.obstacle_slots(), f64::INFINITY);
        self.scenario = Some(scenario);
        if let Some(trail) = &mut self.trail {
            trail.clear();
            trail.push_back(position);
        }
        let projection = self.project();
        let mut obs = [0.0f32; OBS_DIM];
        self.evaluate(&projection, &Control::zeros(), 0.0, &mut obs);
        // The count is of steps; the start state is not one.
        self.safety_violations = 0;
        let info = self.last_info.as_mut().expect("evaluate sets info");
        info.reward = RewardTerms::default();
        info.end_reason = None;
        info.safety_violations = 0;
        obs
    }

    /// Moves the episode just reset onto a formation slot of its path (a fish of a school):
    /// the slot's path and clock become the reference, with `table` its reference at every
    /// step (on a fixed path), and the start is carried along with it (the start's offset
    /// and heading relative to the reference at t = 0, turned by the slot's tangent). The
    /// water, obstacles and generator stay the episode's. An error before a reset.
    pub(crate) fn enter_slot(
        &mut self,
        slot: Arc<Slot>,
        table: Option<Arc<ReferenceTable>>,
    ) -> Result<Observation> {
        let Some(mut scenario) = self.scenario.take() else {
            return Err(Error::state("call reset() before enter_slot()"));
        };
        let base = scenario.path.at(reference_arc_length(&scenario, 0.0));
        let own = slot.path.at(slot.arc_length(scenario.timing.arc_length_at(0.0)));
        let turn = own.heading - base.heading;
        let (sin, cos) = turn.sin_cos();
        let start = &mut scenario.start;
        let (dx, dy) = (start[X] - base.position[0], start[Y] - base.position[1]);
        start[X] = own.position[0] + cos * dx - sin * dy;
        start[Y] = own.position[1] + sin * dx + cos * dy;
        start[PSI] = wrap_angle(start[PSI] + turn);
        scenario.path = Arc::clone(&slot.path);
        scenario.slot = Some(slot);
        self.reference_table = table;
        self.state = scenario.start;
        self.sense();
        self.s_projected = scenario.path.project([self.state[X], self.state[Y]]).s;
        Ok(self.begin(scenario))
    }

    /// (sin ψ, cos ψ) of the true state, as of the last reset/step (no trigonometry).
    #[inline]
    pub(crate) fn heading_trig(&self) -> (f64, f64) {
        self.heading_trig
    }

    /// Continues `other`'s random stream from where it stands (a school's next episode
    /// draws from its first fish's generator, as that fish alone would).
    pub(crate) fn continue_stream_of(&mut self, other: &FishEnv) {
        self.rng = other.rng.clone();
    }

    /// Checks a normalised action and returns the acceleration it commands (m/s²): finite
    /// values are clipped to [-1, 1] and scaled by the acceleration limit; a non-finite one is
    /// an error and nothing changes.
    #[inline]
    pub fn acceleration_of(&self, action: [f64; 2]) -> Result<Control> {
        if !action.iter().all(|a| a.is_finite()) {
            return Err(Error::argument(
                "action",
                format!("must be finite, got [{}, {}]", action[0], action[1]),
            ));
        }
        let a_max = self.config.max_acceleration;
        Ok(Control::new(action[0].clamp(-1.0, 1.0) * a_max, action[1].clamp(-1.0, 1.0) * a_max))
    }

    /// Advances one sampling time under the normalised `action` and writes the observation
    /// into `obs`. A rejected call (non-finite action, no reset yet) changes nothing.
    pub fn step(&mut self, action: [f64; 2], obs: &mut Observation) -> Result<StepInfo> {
        self.advance(action, obs)?;
        Ok(*self.last_info.as_ref().expect("advance sets info"))
    }

    /// [`FishEnv::step`] without returning the info: read it with [`FishEnv::last_info`].
    /// The batch's hot path, which copies the info once, into its output columns.
    pub fn advance(&mut self, action: [f64; 2], obs: &mut Observation) -> Result<()> {
        let control = self.acceleration_of(action)?;
        let Some(scenario) = &self.scenario else {
            return Err(Error::state("call reset() before step()"));
        };
        let dt = scenario.config.dt;
        let mut next = match scenario.config.integrator {
            // The plant: the actuators respond, then the water moves the fish.
            integrator if !self.water.calm => {
                let applied = self.water.actuate([control[0], control[1]]);
                let applied = Control::new(applied[0], applied[1]);
                let state = &self.state;
                scenario.plant.step_in(
                    &self.water,
                    integrator,
                    state,
                    &applied,
                    dt,
                    self.heading_trig,
                )
            }
            // Euler (Eq. 21) with the heading's sine and cosine kept from the last evaluate;
            // in calm water the plant's derivative is its model's.
            Integrator::Euler => {
                let (sin, cos) = self.heading_trig;
                let model = &scenario.plant.model;
                self.state + model.derivative_with_heading(&self.state, &control, sin, cos) * dt
            }
            integrator => model::step(&scenario.plant, integrator, &self.state, &control, dt),
        };
        next[PSI] = wrap_angle(next[PSI]);
        self.state = next;
        self.time += dt;
        self.steps += 1;
        if !scenario.moving.is_empty() {
            let time = self.time;
            self.scenario.as_mut().expect("checked").move_obstacles(time);
        }
        let scenario = self.scenario.as_ref().expect("checked");
        if !self.water.calm {
            self.water.advance_turbulence(&mut self.rng);
            let sensed = (&mut self.rng, &mut self.measured, &mut self.current);
            Self::sense_into(&self.state, &self.water, sensed);
        }
        // Borrow the path; an Arc clone here would make every thread of a batch bump the
        // same shared reference count on every step.
        let path = &scenario.path;
        let previous = self.s_projected;
        let projection = path.project_near([next[X], next[Y]], previous);
        let mut delta = projection.s - previous;
        if path.is_closed() {
            // Unwrap a crossing of the loop's start; `round` (a libm call) only when one can be.
            let length = path.length();
            let laps = delta / length;
            if laps.abs() >= 0.5 {
                delta -= length * laps.round();
            }
        }
        self.s_projected = projection.s;
        self.s_travelled += delta;
        if let Some(trail) = &mut self.trail {
            if trail.len() == TRAIL_CAPACITY {
                trail.pop_front();
            }
            trail.push_back([self.state[X], self.state[Y]]);
        }
        self.evaluate(&projection, &control, delta, obs);
        Ok(())
    }

    /// The current at the fish and the measured state, from the true state (draws the
    /// measurement noise, if any, from the env's generator).
    fn sense(&mut self) {
        let sensed = (&mut self.rng, &mut self.measured, &mut self.current);
        Self::sense_into(&self.state, &self.water, sensed);
    }

    /// [`FishEnv::sense`] on the fields it touches (a step holds the scenario borrowed).
    fn sense_into(
        state: &State,
        water: &Water,
        (rng, measured, current): (&mut ChaCha8Rng, &mut State, &mut [f64; 2]),
    ) {
        *current = water.current_at([state[X], state[Y]]);
        if water.is_noisy() {
            let [position_std, heading_std, speed_std] = water.observation_noise;
            let mut m = *state;
            m[U] += speed_std * normal(rng);
            m[V] += speed_std * normal(rng);
            m[PSI] = wrap_angle(m[PSI] + heading_std * normal(rng));
            m[X] += position_std * normal(rng);
            m[Y] += position_std * normal(rng);
            *measured = m;
        }
    }

    fn project(&self) -> Projection {
        let path = &self.scenario.as_ref().expect("reset before project").path;
        path.project_near([self.state[X], self.state[Y]], self.s_projected)
    }

    /// Observation, reward and termination of the current state into `obs` and `last_info`;
    /// updates obstacle distances and the safety-violation count. The rules themselves live
    /// in `observation`, `reward` and `termination`; this gathers what they share.
    fn evaluate(
        &mut self,
        projection: &Projection,
        control: &Control,
        progress_delta: f64,
        obs: &mut Observation,
    ) {
        let scenario = self.scenario.as_ref().expect("reset before evaluate");
        let path = &scenario.path;
        let config = &scenario.config;
        let state = &self.state;
        let position = [state[X], state[Y]];
        let heading = state[PSI].sin_cos();
        self.heading_trig = heading;

        let computed;
        let points = match self.reference_table.as_ref().and_then(|t| t.get(self.steps, self.time))
        {
            Some(points) => points,
            None => {
                computed = ReferencePoints::at(scenario, self.time);
                &computed
            }
        };
        let reference = points.position;
        let (rx, ry) = (position[0] - reference[0], position[1] - reference[1]);
        let tracking_error = (rx * rx + ry * ry).sqrt();
        let along_track_error = self.s_travelled - points.arc_length;

        // The observation is of the measured state: with noise, its own projection (near the
        // true one) and heading; without, the true state's.
        let noisy = self.water.is_noisy();
        let measured_projection;
        let (seen, seen_heading, seen_projection, seen_along) = if noisy {
            let m = &self.measured;
            measured_projection = path.project_near([m[X], m[Y]], projection.s);
            let mut ds = measured_projection.s - projection.s;
            if path.is_closed() && (ds / path.length()).abs() >= 0.5 {
                ds -= path.length() * (ds / path.length()).round();
            }
            (m, m[PSI].sin_cos(), &measured_projection, along_track_error + ds)
        } else {
            (state, heading, projection, along_track_error)
        };
        // Raw entries, clipped to their bounds in one pass at the end.
        let mut raw = [0.0f64; OBS_DIM];
        observation::write_tracking(
            &mut raw,
            seen,
            seen_heading,
            seen_projection,
            seen_along,
            &points.lookahead,
        );
        observation::clip_range(&raw, obs, 0..observation::OBSTACLE_OFFSET);

        // Distances, collisions, safety, and the nearest obstacles (insertion into a fixed array).
        let mut nearest = [(f64::INFINITY, usize::MAX); observation::N_OBSTACLES];
        let mut min_distance = f64::INFINITY;
        let mut collision = false;
        let mut obstacle_penalty = 0.0;
        let speed_sq = state[U] * state[U] + state[V] * state[V];
        let range = config.sensing_range.unwrap_or(f64::INFINITY);
        let distances = self.obstacle_distances.iter_mut();
        for (i, (o, slot)) in scenario.obstacles.iter().zip(distances).enumerate() {
            let d = o.centre_distance(position);
            *slot = d;
            // A select, not `f64::min`: the same result (a NaN distance is skipped, and none
            // is -0), without the NaN handling's extra instructions.
            min_distance = if d < min_distance { d } else { min_distance };
            collision |= d < o.radius + config.body_radius;
            obstacle_penalty += RewardTerms::obstacle_penalty(&config.reward, speed_sq, d);
            // Only sensed obstacles are observed; every one counts for safety and reward.
            if is_sensed(d, o.radius, range) {
                insert_nearest(&mut nearest, d, i);
            }
        }
        self.nearest = nearest.map(|(_, i)| i);
        let seen_position = [seen[X], seen[Y]];
        observation::write_obstacles(
            &mut raw,
            &nearest,
            &scenario.obstacles,
            seen_position,
            seen_heading,
        );
        raw[observation::PROGRESS_INDEX] = match noisy {
            true => (self.s_travelled + (seen_along - along_track_error)) / path.length(),
            false => self.s_travelled / path.length(),
        };
        observation::clip_range(&raw, obs, observation::OBSTACLE_OFFSET..OBS_DIM);

        let safety_violation = min_distance < config.safety_distance;
        if safety_violation {
            self.safety_violations += 1;
        }
        let end_reason = EndCheck {
            // One sum instead of five tests: x·0 is NaN exactly when x is not finite.
            finite: !state.iter().fold(0.0, |sum, x| sum + x * 0.0).is_nan(),
            collision,
            path_distance: projection.distance,
            lose_track_distance: config.lose_track_distance,
            travelled: self.s_travelled,
            goal_at: path.length() - config.goal_tolerance,
            steps: self.steps,
            max_steps: scenario.max_episode_steps,
        }
        .reason();
        let a_max = config.max_acceleration;
        let sensing = config.sensing_range.is_some();
        let effort = (control[0] / a_max).powi(2) + (control[1] / a_max).powi(2);
        let reward = RewardTerms::new(
            &config.reward,
            tracking_error,
            effort,
            obstacle_penalty,
            progress_delta,
            end_reason,
        );
        self.last_info = Some(StepInfo {
            time: self.time,
            tracking_error,
            cross_track_error: projection.signed_distance,
            along_track_error,
            progress: self.s_travelled,
            min_obstacle_distance: min_distance,
            safety_violation,
            safety_violations: self.safety_violations,
            reward,
            end_reason,
            acceleration: [control[0], control[1]],
            current: self.current,
        });
        if sensing {
            self.sense_obstacles();
        }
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
