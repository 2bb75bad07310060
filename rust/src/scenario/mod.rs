//! A scenario: model, limits, sampling time, reference, obstacles, start state and episode
//! rules. [`ScenarioConfig`] is the one typed source of defaults (one documented field each,
//! with units); the paper's presets are constructors; `build` validates every field.

use serde::{Deserialize, Serialize};
use std::sync::Arc;

use crate::error::{num, num_to, Error, Range, Result};
use crate::model::{FishModel, Integrator, Plant, State};
use crate::obstacles::{Motion, Obstacle, RandomObstacleConfig};
use crate::path::{Path, RandomTrackConfig, Slot, Timing};
use crate::water::WaterConfig;

mod apply;
pub mod keywords;
pub mod presets;

pub use apply::{apply, build, describe, track_error, validate};
pub use presets::{Preset, PRESETS};

/// Where the reference path comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum PathSpec {
    /// The paper's S-curve from (0, 5) to (10, 1.5) ([`Path::s_curve`]).
    SCurve,
    /// The paper's four-leaf cloverleaf through (10, 5) ([`Path::cloverleaf`]).
    Cloverleaf,
    /// A counter-clockwise circle starting at centre + (radius, 0).
    Circle { centre: [f64; 2], radius: f64 },
    /// A smooth cubic spline through the user's waypoints (m).
    Waypoints { points: Vec<[f64; 2]>, closed: bool },
    /// A new seeded random track at every reset.
    Random(RandomTrackConfig),
}

/// Weights of the reward terms (see the env docs). All dimensionless multipliers except where noted.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RewardConfig {
    /// Weight on the squared distance to the time-indexed reference point (1/m²). Default 1.
    pub tracking: f64,
    /// Weight on the squared normalised action ‖a / a_max‖². Default 0.01.
    pub effort: f64,
    /// Weight on the paper's obstacle penalty Σ J_obs (Eq. 19). Default 0.1.
    pub obstacle: f64,
    /// S_obs of Eq. 19 (s²·m²/m² = dimensionless with ζ in m²). Default 1.
    pub obstacle_gain: f64,
    /// ζ of Eq. 19 (m²), keeps the penalty finite at zero distance. Default 0.01 m².
    pub obstacle_zeta: f64,
    /// Reward per metre of progress along the path (1/m). Default 1.
    pub progress: f64,
    /// Penalty added on a collision. Default 10.
    pub collision_penalty: f64,
    /// Penalty added when the track is lost. Default 10.
    pub lost_track_penalty: f64,
    /// Bonus added on reaching the end of the reference. Default 5.
    pub goal_bonus: f64,
}

impl RewardConfig {
    /// Allowed weights, penalties and the bonus.
    pub const WEIGHT: Range = Range::closed(0.0, 1e6);
    /// Allowed ζ (m²): at least (1 mm)², so the penalty stays finite at zero distance for any
    /// speed a fish can reach (w_obs S_obs (u² + v²)/ζ ≤ 1e6 · 1e6 · 1e20 / 1e-6 per obstacle).
    pub const ZETA: Range = Range::closed(1e-6, 1e3);
}

impl Default for RewardConfig {
    fn default() -> Self {
        RewardConfig {
            tracking: 1.0,
            effort: 0.01,
            obstacle: 0.1,
            obstacle_gain: 1.0,
            obstacle_zeta: 0.01,
            progress: 1.0,
            collision_penalty: 10.0,
            lost_track_penalty: 10.0,
            goal_bonus: 5.0,
        }
    }
}

/// Every setting of a scenario, with its default. Presets fill it with the paper's values;
/// keyword arguments from Python override single fields; [`ScenarioConfig::build`] validates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioConfig {
    /// Preset name this config started from (reported in metadata and JSON).
    pub name: String,
    /// The reference path.
    pub path: PathSpec,
    /// Cruise speed of the time-indexed reference (m/s). Default 0.5 m/s.
    pub speed: f64,
    /// Acceleration of the reference's speed ramp from rest (m/s²). Default 0.5 m/s².
    pub speed_ramp: f64,
    /// Sampling time T (s).
    pub dt: f64,
    /// Start state ζ₀ = [u, v, ψ, X, Y]; `None` starts at rest at the path's start, heading along it.
    pub start: Option<[f64; 5]>,
    /// Circular obstacles, each with its centre at t = 0.
    pub obstacles: Vec<Obstacle>,
    /// How each of `obstacles` moves: empty (the default) when every one is at rest, else
    /// one [`Motion`] per obstacle.
    pub obstacle_motions: Vec<Motion>,
    /// The fish senses the obstacles whose circle comes within this distance of its centre
    /// (m): only those are in the observation and an agent's situation. `None` (the
    /// default): every obstacle, at any distance.
    pub sensing_range: Option<f64>,
    /// Appends each observed obstacle's velocity (body frame) to the observation. Default off.
    pub observe_obstacle_velocities: bool,
    /// Random obstacles drawn near the track at every reset (random tracks only).
    pub random_obstacles: Option<RandomObstacleConfig>,
    /// Fish-centre-to-obstacle-centre distance below which a step is a safety violation (m). Default 0.3 m.
    pub safety_distance: f64,
    /// Acceleration limit F_p/m on |a_x| and |a_y| (m/s², Eq. 22). Default 5 m/s².
    pub max_acceleration: f64,
    /// ε of the regularised yaw law (m/s), see [`FishModel`]. Default 0.1 m/s.
    pub yaw_regularisation: f64,
    /// Discretisation of the model. Default Euler (the paper's Eq. 21).
    pub integrator: Integrator,
    /// Body radius of the fish (m); a collision is the centre within radius + body_radius. Default 0 (point mass).
    pub body_radius: f64,
    /// Steps after which the episode is truncated; `None` derives it from the reference's duration.
    pub max_episode_steps: Option<usize>,
    /// Cross-track distance beyond which the track is lost and the episode terminates (m). Default 3 m.
    pub lose_track_distance: f64,
    /// The end of the reference is reached within this arc length of it (m). Default 0.1 m.
    pub goal_tolerance: f64,
    /// Reward weights.
    pub reward: RewardConfig,
    /// What the water adds to the plant (calm by default: the plant is the model).
    pub water: WaterConfig,
}

impl ScenarioConfig {
    /// Allowed sampling times (s).
    pub const DT: Range = Range::closed(1e-4, 1.0);
    /// Allowed acceleration limits (m/s²).
    pub const MAX_ACCELERATION: Range = Range::open_closed(0.0, 1e3);
    /// Allowed safety distances and body radii (m).
    pub const DISTANCE: Range = Range::closed(0.0, 100.0);
    /// Allowed lose-track distances (m).
    pub const LOSE_TRACK_DISTANCE: Range = Range::open_closed(0.0, 1e4);
    /// Allowed goal tolerances (m).
    pub const GOAL_TOLERANCE: Range = Range::closed(0.0, 1e3);
    /// Allowed step limits: a run_episode record of the longest takes about 5 GB.
    pub const EPISODE_STEPS: Range = Range::closed(1.0, 1e7);
    /// Largest |u|, |v| of a start state (m/s).
    pub const START_SPEED: f64 = 100.0;
    /// Largest |x|, |y| of a waypoint (m).
    pub const WAYPOINT_BOUND: f64 = 1e4;

    fn base(name: &str, path: PathSpec, dt: f64) -> Self {
        ScenarioConfig {
            name: name.to_string(),
            path,
            speed: 0.5,
            speed_ramp: 0.5,
            dt,
            start: None,
            obstacles: Vec::new(),
            obstacle_motions: Vec::new(),
            sensing_range: None,
            observe_obstacle_velocities: false,
            random_obstacles: None,
            safety_distance: 0.3,
            max_acceleration: 5.0,
            yaw_regularisation: FishModel::default().yaw_regularisation,
            integrator: Integrator::Euler,
            body_radius: 0.0,
            max_episode_steps: None,
            lose_track_distance: 3.0,
            goal_tolerance: 0.1,
            reward: RewardConfig::default(),
            water: WaterConfig::default(),
        }
    }

    /// The model this config describes.
    pub fn model(&self) -> FishModel {
        FishModel { yaw_regularisation: self.yaw_regularisation }
    }

    /// Validates every field that does not need the path (each error names its field, by
    /// its keyword: [`keywords`] is the table of fields, ranges and units).
    pub fn validate(&self) -> Result<()> {
        apply::validate(self)
    }

    /// Entries of the per-obstacle distance vector: the fixed obstacles plus the most random
    /// ones a reset can draw (unused slots read +inf), so every episode reports the same length.
    pub fn obstacle_slots(&self) -> usize {
        self.obstacles.len() + self.random_obstacles.as_ref().map_or(0, |r| r.max_count)
    }

    /// Whether any obstacle can move (a moving fixed one, or random ones drawn moving).
    #[inline]
    pub fn has_moving_obstacles(&self) -> bool {
        self.obstacle_motions.iter().any(|m| !m.is_static())
            || self.random_obstacles.as_ref().is_some_and(|r| r.moving())
    }

    /// Allowed sensing ranges (m).
    pub const SENSING_RANGE: Range = Range::open_closed(0.0, 1e4);

    /// Builds the fixed path (every spec but `Random`, which is drawn at reset).
    pub fn fixed_path(&self) -> Result<Option<Path>> {
        Ok(Some(match &self.path {
            PathSpec::SCurve => Path::s_curve(),
            PathSpec::Cloverleaf => Path::cloverleaf(),
            PathSpec::Circle { centre, radius } => Path::circle(*centre, *radius)?,
            // The spline's own checks name internal fields; the user passed `waypoints`.
            PathSpec::Waypoints { points, closed } => Path::spline(points, *closed)
                .map_err(|e| e.rename_fields(|_| "waypoints".to_string()))?,
            PathSpec::Random(_) => return Ok(None),
        }))
    }
}

/// A built scenario: the config's values with the path constructed and derived numbers set.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Scenario {
    /// The config it was built from (shared by every episode and every clone of the env).
    pub config: Arc<ScenarioConfig>,
    /// The controllers' prediction model (the paper's Eq. 10).
    pub model: FishModel,
    /// What the env steps: the model plus what the water adds (nothing yet).
    pub plant: Plant,
    /// The reference path (shared, read-only).
    pub path: Arc<Path>,
    /// Reference timing s(t).
    pub timing: Timing,
    /// Obstacles (fixed ones and, for random tracks, the ones drawn at this reset), each
    /// where it is at the env's time.
    pub obstacles: Vec<Obstacle>,
    /// The obstacles that move: index into `obstacles`, centre at t = 0, motion. Empty when
    /// every obstacle is at rest (then nothing of this is touched by a step).
    pub moving: Vec<MovingObstacle>,
    /// Velocity of each obstacle's centre (m/s) at the env's time; empty when none moves.
    pub obstacle_velocities: Vec<[f64; 2]>,
    /// Start state.
    pub start: State,
    /// Steps after which an episode is truncated.
    pub max_episode_steps: usize,
    /// A fish of a school: its formation slot, whose path `path` is and whose clock turns
    /// the reference's arc length into the slot's ([`Slot`]); `None` for a lone fish.
    pub slot: Option<Arc<Slot>>,
}

impl Scenario {
    /// The fish-centre-to-obstacle-centre distance (m) a controller keeps from `obstacle`:
    /// the safety distance, or the collision distance (radius + body radius) if larger, plus
    /// `margin`.
    pub fn required_clearance(&self, obstacle: &Obstacle, margin: f64) -> f64 {
        self.config.safety_distance.max(obstacle.radius + self.config.body_radius) + margin
    }

    /// The step limit `episode_steps=None` derives for a path of `length` m: room for the
    /// reference's duration, plus half of it and 10 s to catch up (unbounded: a slow
    /// reference at a small `dt` makes it astronomical).
    pub fn derived_episode_steps(config: &ScenarioConfig, timing: &Timing, length: f64) -> f64 {
        ((1.5 * timing.time_to_cover(length) + 10.0) / config.dt).ceil()
    }

    /// The step limit of an episode on a path of `length` m: the given one, else the derived
    /// one, at most the largest one may set (`FishEnv::new` refuses a fixed path beyond it).
    pub fn episode_steps(config: &ScenarioConfig, timing: &Timing, length: f64) -> usize {
        config.max_episode_steps.unwrap_or_else(|| {
            Self::derived_episode_steps(config, timing, length)
                .min(ScenarioConfig::EPISODE_STEPS.high) as usize
        })
    }

    /// The error for a derived step limit beyond the largest allowed one, naming what sets it.
    pub fn check_derived_episode_steps(config: &ScenarioConfig, length: f64) -> Result<()> {
        if config.max_episode_steps.is_some() {
            return Ok(());
        }
        let timing = Timing::new(config.speed, config.speed_ramp)?;
        let steps = Self::derived_episode_steps(config, &timing, length);
        let high = ScenarioConfig::EPISODE_STEPS.high;
        if steps <= high {
            return Ok(());
        }
        Err(Error::config_with(
            "episode_steps",
            format!(
                "the step limit derived from the reference (1.5 x its duration + 10 s, at \
                 speed {} m/s on a {} m path, in steps of dt = {} s) is {} \
                 steps, above the largest allowed {}: raise `speed` or `dt`, shorten the \
                 path, or set `episode_steps`",
                num(config.speed),
                num_to(length, 6),
                num(config.dt),
                num_to(steps, 4),
                num(high)
            ),
            &["speed", "dt"],
        ))
    }

    /// Builds a scenario on `path` from a validated config (extra obstacles, with their
    /// motions, are appended), its obstacles where they are at t = 0.
    pub fn on_path(
        config: &Arc<ScenarioConfig>,
        path: Arc<Path>,
        extra: Vec<(Obstacle, Motion)>,
    ) -> Result<Self> {
        let timing = Timing::new(config.speed, config.speed_ramp)?;
        let start = match config.start {
            Some(s) => State::from_column_slice(&s),
            None => {
                let p = path.start();
                State::new(0.0, 0.0, p.heading, p.position[0], p.position[1])
            }
        };
        let mut obstacles = config.obstacles.clone();
        let mut moving = Vec::new();
        for (index, motion) in config.obstacle_motions.iter().enumerate() {
            if !motion.is_static() {
                let start = config.obstacles[index].centre;
                moving.push(MovingObstacle { index, start, motion: motion.clone() });
            }
        }
        for (obstacle, motion) in extra {
            if !motion.is_static() {
                moving.push(MovingObstacle {
                    index: obstacles.len(),
                    start: obstacle.centre,
                    motion,
                });
            }
            obstacles.push(obstacle);
        }
        let obstacle_velocities =
            if moving.is_empty() { Vec::new() } else { vec![[0.0, 0.0]; obstacles.len()] };
        let max_episode_steps = Self::episode_steps(config, &timing, path.length());
        Ok(Scenario {
            config: Arc::clone(config),
            model: config.model(),
            plant: Plant::new(config.model()),
            path,
            timing,
            obstacles,
            moving,
            obstacle_velocities,
            start,
            max_episode_steps,
            slot: None,
        })
        .map(|mut scenario| {
            scenario.move_obstacles(0.0);
            scenario
        })
    }

    /// Puts every moving obstacle where its motion has it at time `t` (s), with its velocity.
    #[inline]
    pub fn move_obstacles(&mut self, t: f64) {
        for m in &self.moving {
            let (centre, velocity) = m.motion.at(m.start, t);
            self.obstacles[m.index].centre = centre;
            self.obstacle_velocities[m.index] = velocity;
        }
    }
}

/// One moving obstacle of a [`Scenario`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MovingObstacle {
    /// Its index in the scenario's obstacles.
    pub index: usize,
    /// Its centre at t = 0 (m).
    pub start: [f64; 2],
    /// How it moves.
    pub motion: Motion,
}
