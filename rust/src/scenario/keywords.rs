//! The scenario keywords: one entry per keyword in [`KEYWORDS`] (name, unit, kind with its
//! allowed range, doc, and how it reads and writes a [`ScenarioConfig`]). Everything else is
//! derived from this table: parsing from Python (the bindings convert a value by its
//! [`Kind`]), [`validate`](super::validate), `fishenv.config_keys()`, the env's complete
//! configuration ([`describe`](super::describe), which [`apply`](super::apply) turns back
//! into the same config) and the docs' keyword table.
//!
//! Keywords apply in table order, not in the caller's order, so the outcome never depends on
//! how a dict was written: `waypoints` (which replaces the preset's path, its random obstacles
//! and its start) comes before `closed`, `start` and the random-track keywords.

use super::{PathSpec, RewardConfig, ScenarioConfig};
use crate::error::{Error, Result};
use crate::model::{FishModel, Integrator};
use crate::obstacles::{Motion, Obstacle, ObstacleItem, RandomObstacleConfig};
use crate::path::{RandomTrackConfig, Timing};
use crate::schema::{field, shape_error, Field, Kind, Value};
use crate::water::{CurrentSpec, WaterConfig};

/// One scenario keyword.
pub type Keyword = crate::schema::Keyword<ScenarioConfig>;

impl Keyword {
    /// Its default: the value in `preset` or, where it does not apply there, in the first
    /// preset where it does (Track, then RandomTrack).
    pub fn default_in(&self, preset: Option<&ScenarioConfig>) -> Value {
        match preset {
            Some(config) => self.get(config).unwrap_or(Value::None),
            None => [ScenarioConfig::track(), ScenarioConfig::random_track()]
                .iter()
                .find_map(|c| self.get(c))
                .unwrap_or(Value::None),
        }
    }

    /// Whether `preset` takes this keyword: it has a value there, or the value of the first
    /// preset where it applies sets and validates there (a random-track keyword on a fixed
    /// path does not: "only random tracks take it").
    pub fn applies_to(&self, preset: &ScenarioConfig) -> bool {
        if self.get(preset).is_some() {
            return true;
        }
        let mut config = preset.clone();
        (self.set)(&mut config, self.default_in(None)).and_then(|()| config.validate()).is_ok()
    }
}

/// A field of the random-track generator (random tracks only).
macro_rules! track {
    ($name:literal, $field:ident, $unit:literal, $kind:expr, $doc:literal, $read:ident, $wrap:expr) => {
        Keyword {
            name: $name,
            unit: $unit,
            doc: $doc,
            kind: $kind,
            track_field: Some(stringify!($field)),
            get: |c| match &c.path {
                PathSpec::Random(t) => Some($wrap(t.$field)),
                _ => None,
            },
            set: |c, value| {
                let track = random_track(c, $name)?;
                track.$field = $read(value, $name)?;
                Ok(())
            },
        }
    };
}

fn read_real(value: Value, name: &str) -> Result<f64> {
    value.real(name)
}

fn read_waypoint_count(value: Value, name: &str) -> Result<usize> {
    value.count(name, RandomTrackConfig::N_WAYPOINTS)
}

fn read_num_tracks(value: Value, name: &str) -> Result<Option<usize>> {
    Field::from_value(value, name, RandomTrackConfig::NUM_TRACKS)
}

fn read_track_seed(value: Value, name: &str) -> Result<u64> {
    Ok(value.count(name, RandomTrackConfig::TRACK_SEED)? as u64)
}

/// The random-track settings of `config`, or an error naming `name` on a fixed path.
fn random_track<'c>(
    config: &'c mut ScenarioConfig,
    name: &str,
) -> Result<&'c mut RandomTrackConfig> {
    match &mut config.path {
        PathSpec::Random(track) => Ok(track),
        _ => Err(Error::config(name, "only random tracks (RandomTrack) take it")),
    }
}

fn rows_value<const N: usize>(rows: impl Iterator<Item = [f64; N]>) -> Value {
    Value::Rows(rows.map(|r| r.to_vec()).collect())
}

/// The random obstacles of `config`, created with their defaults if absent.
/// On a fixed path the error names `name`, the keyword given (with the others that set
/// random obstacles).
fn random_obstacles<'c>(
    config: &'c mut ScenarioConfig,
    name: &str,
) -> Result<&'c mut RandomObstacleConfig> {
    if !matches!(config.path, PathSpec::Random(_)) {
        let related: Vec<&str> =
            RANDOM_OBSTACLE_KEYWORDS.iter().copied().filter(|k| *k != name).collect();
        return Err(Error::config_with(
            name,
            "only random tracks (RandomTrack) take random obstacles",
            &related,
        ));
    }
    Ok(config.random_obstacles.get_or_insert_with(RandomObstacleConfig::default))
}

/// The keywords that set random obstacles.
const RANDOM_OBSTACLE_KEYWORDS: [&str; 3] =
    ["obstacle_count", "obstacle_radius_range", "obstacle_speed_range"];

/// Every scenario keyword, in the order they apply.
pub static KEYWORDS: &[Keyword] = &[
    Keyword {
        name: "waypoints",
        unit: "m",
        doc: "(x, y) points of a smooth cubic-spline track, at least 2 (3 if closed); replaces \
              the preset's path, its random obstacles and (unless `start` is given) its start",
        kind: Kind::Rows { width: 2 },
        track_field: None,
        get: |c| match &c.path {
            PathSpec::Waypoints { points, .. } => Some(rows_value(points.iter().copied())),
            _ => None,
        },
        set: |c, value| {
            let points = value.rows("waypoints", 2)?.into_iter().map(|r| [r[0], r[1]]).collect();
            let closed = matches!(c.path, PathSpec::Waypoints { closed: true, .. });
            c.path = PathSpec::Waypoints { points, closed };
            // A user's path replaces a random track with its random obstacles, and the
            // preset's start, which belongs to its own path (start at rest on the new one).
            c.random_obstacles = None;
            c.start = None;
            Ok(())
        },
    },
    Keyword {
        name: "closed",
        unit: "",
        doc: "the waypoint (or random) track is a loop",
        kind: Kind::Bool,
        track_field: Some("closed"),
        get: |c| match &c.path {
            PathSpec::Waypoints { closed, .. } => Some(Value::Bool(*closed)),
            PathSpec::Random(t) => Some(Value::Bool(t.closed)),
            _ => None,
        },
        set: |c, value| {
            let closed = value.bool("closed")?;
            match &mut c.path {
                PathSpec::Waypoints { closed: flag, .. } => *flag = closed,
                PathSpec::Random(track) => track.closed = closed,
                _ => {
                    return Err(Error::config(
                        "closed",
                        "this preset's path is fixed; pass `waypoints` with it",
                    ))
                }
            }
            Ok(())
        },
    },
    track!(
        "track_waypoints",
        n_waypoints,
        "",
        Kind::Int(RandomTrackConfig::N_WAYPOINTS),
        "waypoints of a random track (at least 3 if closed)",
        read_waypoint_count,
        |n: usize| Value::Int(n as i64)
    ),
    track!(
        "track_extent",
        extent,
        "m",
        Kind::Real(RandomTrackConfig::EXTENT),
        "half-width of the square a random track stays in (centred on (5, 5)); must exceed the \
         0.5 m margin and leave room for the legs: 2 (extent - 0.5) >= 1.3 track_segment_length",
        read_real,
        Value::Real
    ),
    track!(
        "track_segment_length",
        segment_length,
        "m",
        Kind::Real(RandomTrackConfig::SEGMENT_LENGTH),
        "mean leg length of an open random track (legs vary by ±30 %)",
        read_real,
        Value::Real
    ),
    track!(
        "track_max_turn",
        max_turn,
        "rad",
        Kind::Real(RandomTrackConfig::MAX_TURN),
        "largest heading change between legs of an open random track",
        read_real,
        Value::Real
    ),
    track!(
        "track_max_curvature",
        max_curvature,
        "1/m",
        Kind::Real(RandomTrackConfig::MAX_CURVATURE),
        "largest |curvature| of a random track (tracks bending more are redrawn); a school's \
         widest slot must sit within 0.8 / track_max_curvature of the path",
        read_real,
        Value::Real
    ),
    track!(
        "num_tracks",
        num_tracks,
        "",
        Kind::OptionalInt(RandomTrackConfig::NUM_TRACKS),
        "a seeded pool of this many random tracks (procgen's num_levels): each reset picks one \
         with the env's generator (its obstacles are still drawn per reset); track i is a pure \
         function of the settings, track_seed and i; None: a new track at every reset",
        read_num_tracks,
        |n: Option<usize>| n.map_or(Value::None, |n| Value::Int(n as i64))
    ),
    track!(
        "track_seed",
        track_seed,
        "",
        Kind::Int(RandomTrackConfig::TRACK_SEED),
        "seed of the num_tracks pool (procgen's start_level): track i is the track RandomTrack \
         draws from ChaCha8 seeded with it on stream i (track 0 = RandomTrack's at \
         reset(seed=track_seed)); only with num_tracks",
        read_track_seed,
        |s: u64| Value::Int(s as i64)
    ),
    Keyword {
        name: "obstacle_count",
        unit: "",
        doc: "(min, max) random obstacles per random track, min <= max",
        kind: Kind::Pair { range: RandomObstacleConfig::COUNT, integer: true },
        track_field: None,
        get: |c| {
            let r = c.random_obstacles.as_ref()?;
            Some(Value::Reals(vec![r.min_count as f64, r.max_count as f64]))
        },
        set: |c, value| {
            let pair = value.reals("obstacle_count", 2)?;
            let (lo, hi) = (pair[0], pair[1]);
            if lo.fract() != 0.0 || hi.fract() != 0.0 || lo < 0.0 || hi < 0.0 {
                return Err(Error::config(
                    "obstacle_count",
                    format!("must be two non-negative ints, got ({lo}, {hi})"),
                ));
            }
            let random = random_obstacles(c, "obstacle_count")?;
            // Saturating casts: an absurd count is then out of range in `validate`.
            random.min_count = lo as usize;
            random.max_count = hi as usize;
            Ok(())
        },
    },
    Keyword {
        name: "obstacle_speed_range",
        unit: "m/s",
        doc: "(min, max) speeds of random obstacles, each crossing the track about when the \
              reference passes; (0, 0): at rest",
        kind: Kind::Pair { range: RandomObstacleConfig::SPEED, integer: false },
        track_field: None,
        get: |c| c.random_obstacles.as_ref().map(|r| Value::Reals(r.speed_range.to_vec())),
        set: |c, value| {
            let r = value.reals("obstacle_speed_range", 2)?;
            random_obstacles(c, "obstacle_speed_range")?.speed_range = [r[0], r[1]];
            Ok(())
        },
    },
    Keyword {
        name: "obstacle_radius_range",
        unit: "m",
        doc: "(min, max) radii of random obstacles, 0 < min <= max",
        kind: Kind::Pair { range: RandomObstacleConfig::RADIUS, integer: false },
        track_field: None,
        get: |c| c.random_obstacles.as_ref().map(|r| Value::Reals(r.radius_range.to_vec())),
        set: |c, value| {
            let r = value.reals("obstacle_radius_range", 2)?;
            random_obstacles(c, "obstacle_radius_range")?.radius_range = [r[0], r[1]];
            Ok(())
        },
    },
    field!(
        Real,
        "speed",
        "m/s",
        Timing::SPEED,
        "cruise speed of the time-indexed reference",
        |c| c.speed
    ),
    field!(
        Real,
        "speed_ramp",
        "m/s²",
        Timing::ACCELERATION,
        "acceleration of the reference's speed ramp from rest",
        |c| c.speed_ramp
    ),
    Keyword {
        name: "obstacles",
        unit: "m, m/s",
        doc: "circular obstacles, radius in [0, 100]: (x, y, radius) at rest; {\"position\": \
              [x, y], \"radius\", \"velocity\": [vx, vy], \"bounds\": [x_min, y_min, x_max, \
              y_max]} at a constant velocity (bouncing inside bounds, if given); {\"waypoints\": \
              [[x, y], ...], \"speed\", \"radius\", \"loop\": bool} patrolling the polyline \
              from its first point (round a loop, else back and forth)",
        kind: Kind::Obstacles,
        track_field: None,
        get: |c| {
            let motion = |i: usize| c.obstacle_motions.get(i).unwrap_or(&Motion::Static);
            let items = c.obstacles.iter().enumerate().map(|(i, o)| ObstacleItem::of(o, motion(i)));
            Some(Value::Obstacles(items.collect()))
        },
        set: |c, value| {
            let items = match value {
                Value::Obstacles(items) => items,
                // Rows from Rust callers: every obstacle at rest.
                Value::Rows(rows) => rows.into_iter().map(ObstacleItem::Row).collect(),
                other => return Err(shape_error("obstacles", "a list of obstacles", &other)),
            };
            let parsed = items
                .into_iter()
                .enumerate()
                .map(|(i, item)| item.parse(i))
                .collect::<Result<Vec<_>>>()?;
            let (obstacles, motions): (Vec<Obstacle>, Vec<Motion>) = parsed.into_iter().unzip();
            c.obstacles = obstacles;
            // All at rest: no motions at all, the config as it always was.
            c.obstacle_motions =
                if motions.iter().all(|m| *m == Motion::Static) { Vec::new() } else { motions };
            Ok(())
        },
    },
    field!(
        OptionalReal,
        "sensing_range",
        "m",
        ScenarioConfig::SENSING_RANGE,
        "the fish senses (observes, and its agents know) only obstacles whose circle comes \
         within this distance; None: every obstacle",
        |c| c.sensing_range
    ),
    Keyword {
        name: "observe_obstacle_velocities",
        unit: "",
        doc: "the observation gains 6 entries after the 29: the velocity of each observed \
              obstacle slot in the fish's body frame (m/s, 0 for an empty slot, clipped to \
              [-5, 5])",
        kind: Kind::Bool,
        track_field: None,
        get: |c| Some(Value::Bool(c.observe_obstacle_velocities)),
        set: |c, value| {
            c.observe_obstacle_velocities = value.bool("observe_obstacle_velocities")?;
            Ok(())
        },
    },
    field!(Real, "dt", "s", ScenarioConfig::DT, "sampling time T", |c| c.dt),
    Keyword {
        name: "start",
        unit: "m/s, m/s, rad, m, m",
        doc: "start state [u, v, psi, X, Y] with |u|, |v| <= 100 m/s; None: at rest at the \
              path's start, heading along it",
        kind: Kind::OptionalVector { len: 5 },
        track_field: None,
        get: |c| Some(c.start.map_or(Value::None, |s| Value::Reals(s.to_vec()))),
        set: |c, value| {
            c.start = match value {
                Value::None => None,
                other => {
                    let s = other.reals("start", 5)?;
                    Some([s[0], s[1], s[2], s[3], s[4]])
                }
            };
            Ok(())
        },
    },
    field!(
        Real,
        "safety_distance",
        "m",
        ScenarioConfig::DISTANCE,
        "fish centre to obstacle centre below which a step is a safety violation",
        |c| c.safety_distance
    ),
    field!(
        Real,
        "max_acceleration",
        "m/s²",
        ScenarioConfig::MAX_ACCELERATION,
        "the limit F_p/m on |a_x| and |a_y| (Eq. 22); actions are scaled by it",
        |c| c.max_acceleration
    ),
    field!(
        Real,
        "yaw_regularisation",
        "m/s",
        FishModel::YAW_REGULARISATION,
        "epsilon of the regularised yaw law a/b -> a b / (b² + epsilon²)",
        |c| c.yaw_regularisation
    ),
    Keyword {
        name: "integrator",
        unit: "",
        doc: "discretisation of the model: \"euler\" (the paper's Eq. 21) or \"rk4\"",
        kind: Kind::Choice(&["euler", "rk4"]),
        track_field: None,
        get: |c| Some(Value::Str(c.integrator.name().to_string())),
        set: |c, value| {
            c.integrator = match value {
                Value::Str(name) => Integrator::parse(&name)?,
                other => return Err(shape_error("integrator", "a str", &other)),
            };
            Ok(())
        },
    },
    field!(
        Real,
        "body_radius",
        "m",
        ScenarioConfig::DISTANCE,
        "body radius of the fish: a collision is the centre within radius + body_radius",
        |c| c.body_radius
    ),
    field!(
        OptionalInt,
        "episode_steps",
        "",
        ScenarioConfig::EPISODE_STEPS,
        "the env's own step limit; None derives it from the reference's duration \
         (1.5 x duration + 10 s)",
        |c| c.max_episode_steps
    ),
    Keyword {
        name: "max_episode_steps",
        unit: "",
        doc: "alias of `episode_steps` for FishEnv() and make_vec (gymnasium.make takes this \
              name for its own TimeLimit wrapper)",
        kind: Kind::OptionalInt(ScenarioConfig::EPISODE_STEPS),
        track_field: None,
        get: |_| None,
        // Checked here so the error names the alias the caller used.
        set: |c, value| {
            c.max_episode_steps =
                Field::from_value(value, "max_episode_steps", ScenarioConfig::EPISODE_STEPS)?;
            Ok(())
        },
    },
    field!(
        Real,
        "lose_track_distance",
        "m",
        ScenarioConfig::LOSE_TRACK_DISTANCE,
        "cross-track distance beyond which the track is lost (terminated)",
        |c| c.lose_track_distance
    ),
    field!(
        Real,
        "goal_tolerance",
        "m",
        ScenarioConfig::GOAL_TOLERANCE,
        "the end of the reference is reached within this arc length of it (terminated)",
        |c| c.goal_tolerance
    ),
    field!(
        Real,
        "reward_tracking",
        "1/m²",
        RewardConfig::WEIGHT,
        "weight on the squared distance to p_ref(t)",
        |c| c.reward.tracking
    ),
    field!(
        Real,
        "reward_effort",
        "",
        RewardConfig::WEIGHT,
        "weight on the squared normalised action",
        |c| c.reward.effort
    ),
    field!(
        Real,
        "reward_obstacle",
        "",
        RewardConfig::WEIGHT,
        "weight on the paper's obstacle penalty (Eq. 19)",
        |c| c.reward.obstacle
    ),
    field!(Real, "obstacle_gain", "", RewardConfig::WEIGHT, "S_obs of Eq. 19", |c| c
        .reward
        .obstacle_gain),
    field!(
        Real,
        "obstacle_zeta",
        "m²",
        RewardConfig::ZETA,
        "zeta of Eq. 19: keeps the penalty finite at zero distance",
        |c| c.reward.obstacle_zeta
    ),
    field!(
        Real,
        "reward_progress",
        "1/m",
        RewardConfig::WEIGHT,
        "reward per metre of progress along the path",
        |c| c.reward.progress
    ),
    field!(Real, "collision_penalty", "", RewardConfig::WEIGHT, "penalty on a collision", |c| c
        .reward
        .collision_penalty),
    field!(
        Real,
        "lost_track_penalty",
        "",
        RewardConfig::WEIGHT,
        "penalty on losing the track (or diverging)",
        |c| c.reward.lost_track_penalty
    ),
    field!(
        Real,
        "goal_bonus",
        "",
        RewardConfig::WEIGHT,
        "bonus on reaching the end of the reference",
        |c| c.reward.goal_bonus
    ),
    Keyword {
        name: "current",
        unit: "m/s",
        doc: "water current, summed at the fish (world frame): a list of dicts, each a \"kind\" \
              and that kind's parameters (uniform, vortex, shear, gauss_markov: the table of \
              current kinds); any number may be [low, high], drawn at each reset",
        kind: Kind::Components,
        track_field: None,
        get: |c| {
            let components = c.water.current.iter().map(|spec| {
                let params =
                    spec.params().into_iter().map(|(p, v)| (p.name.to_string(), v)).collect();
                (spec.kind().to_string(), params)
            });
            Some(Value::Components(components.collect()))
        },
        set: |c, value| {
            let Value::Components(components) = value else {
                return Err(shape_error("current", "a list of dicts", &value));
            };
            c.water.current = components
                .iter()
                .enumerate()
                .map(|(i, (kind, params))| {
                    CurrentSpec::from_params(&format!("current[{i}]"), kind, params)
                })
                .collect::<Result<_>>()?;
            Ok(())
        },
    },
    Keyword {
        name: "damping",
        unit: "1/s, 1/m",
        doc: "[d1, d2]: the plant's drag u' = a_x - d1 u - d2 u|u| (and v); each a number or \
              [low, high]",
        kind: Kind::Params { len: 2, range: WaterConfig::DAMPING },
        track_field: None,
        get: |c| Some(Value::Params(c.water.damping.to_vec())),
        set: |c, value| {
            c.water.damping = value.params("damping")?;
            Ok(())
        },
    },
    Keyword {
        name: "actuator_lag",
        unit: "s",
        doc: "time constant of the first-order lag of the applied acceleration (0: none)",
        kind: Kind::Param(WaterConfig::ACTUATOR_LAG),
        track_field: None,
        get: |c| Some(Value::Param(c.water.actuator_lag)),
        set: |c, value| {
            c.water.actuator_lag = value.param("actuator_lag")?;
            Ok(())
        },
    },
    Keyword {
        name: "actuator_gain",
        unit: "",
        doc: "applied acceleration = actuator_gain x commanded",
        kind: Kind::Param(WaterConfig::ACTUATOR_GAIN),
        track_field: None,
        get: |c| Some(Value::Param(c.water.actuator_gain)),
        set: |c, value| {
            c.water.actuator_gain = value.param("actuator_gain")?;
            Ok(())
        },
    },
    Keyword {
        name: "observation_noise",
        unit: "m, rad, m/s",
        doc: "std of the Gaussian noise on the measured state the observation (and an agent) \
              sees: [position, heading, speeds]",
        kind: Kind::Params { len: 3, range: WaterConfig::NOISE },
        track_field: None,
        get: |c| Some(Value::Params(c.water.observation_noise.to_vec())),
        set: |c, value| {
            c.water.observation_noise = value.params("observation_noise")?;
            Ok(())
        },
    },
    field!(
        OptionalParam,
        "max_speed",
        "m/s",
        WaterConfig::MAX_SPEED,
        "the plant's limit on the speed through the water |(u, v)|, a number or [low, high] \
         (drawn at each reset); None: unbounded",
        |c| c.water.max_speed
    ),
    Keyword {
        name: "observe_current",
        unit: "",
        doc: "the observation gains 2 entries: the current at the fish in its body frame (m/s, \
              surge and sway components, each clipped to [-5, 5]), as a flow sensor reads it",
        kind: Kind::Bool,
        track_field: None,
        get: |c| Some(Value::Bool(c.water.observe_current)),
        set: |c, value| {
            c.water.observe_current = value.bool("observe_current")?;
            Ok(())
        },
    },
];

/// The keyword called `name`.
pub fn find(name: &str) -> Option<&'static Keyword> {
    KEYWORDS.iter().find(|k| k.name == name)
}

/// The error for a keyword that does not exist, listing those that do.
pub fn unknown(name: &str) -> Error {
    let known: Vec<&str> = KEYWORDS.iter().map(|k| k.name).collect();
    Error::config(name, format!("unknown keyword; accepted: {}", known.join(", ")))
}
