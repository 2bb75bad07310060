//! The scenario keywords: one entry per keyword in [`KEYWORDS`] (name, unit, kind with its
//! allowed range, doc, and how it reads and writes a [`ScenarioConfig`]). Everything else is
//! derived from this table: parsing from Python (the bindings convert a value by its
//! [`Kind`]), [`validate`], `fishenv.config_keys()`, the env's complete configuration
//! ([`describe`], which [`apply`] turns back into the same config) and the docs' keyword table.
//!
//! Keywords apply in table order, not in the caller's order, so the outcome never depends on
//! how a dict was written: `waypoints` (which replaces the preset's path, its random obstacles
//! and its start) comes before `closed`, `start` and the random-track keywords.

use crate::error::{Error, Range, Result};
use crate::model::{FishModel, Integrator};
use crate::obstacles::{Motion, Obstacle, RandomObstacleConfig};
use crate::path::{RandomTrackConfig, Timing};
use crate::scenario::{PathSpec, RewardConfig, ScenarioConfig};
use crate::water::{CurrentSpec, Param, WaterConfig};

/// What a keyword's value is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Kind {
    /// A real number in the range.
    Real(Range),
    /// A real number in the range, or `None` (derived).
    OptionalReal(Range),
    /// An integer in the range.
    Int(Range),
    /// An integer in the range, or `None` (derived).
    OptionalInt(Range),
    /// A bool.
    Bool,
    /// One of the names (case-insensitive).
    Choice(&'static [&'static str]),
    /// A list of rows of `width` numbers each.
    Rows { width: usize },
    /// `len` numbers, or `None` (derived).
    OptionalVector { len: usize },
    /// Two numbers (min, max), each in the range; integers if `integer`.
    Pair { range: Range, integer: bool },
    /// A number in the range, or `[low, high]` in it (drawn at each reset).
    Param(Range),
    /// `len` numbers in the range, each of them a number or `[low, high]`.
    Params { len: usize, range: Range },
    /// The current's components: a list of dicts with a `kind` (see [`crate::water`]).
    Components,
    /// Obstacles: each a row (x, y, radius) at rest or a dict of a moving one.
    Obstacles,
}

impl Kind {
    /// The kind's name in `config_keys()`.
    pub fn name(&self) -> &'static str {
        match self {
            Kind::Real(_) => "real",
            Kind::OptionalReal(_) => "real or None",
            Kind::Int(_) => "int",
            Kind::OptionalInt(_) => "int or None",
            Kind::Bool => "bool",
            Kind::Choice(_) => "str",
            Kind::Rows { .. } => "list of rows",
            Kind::OptionalVector { .. } => "list of reals or None",
            Kind::Pair { integer: true, .. } => "pair of ints",
            Kind::Pair { integer: false, .. } => "pair of reals",
            Kind::Param(_) => "real or [low, high]",
            Kind::Params { .. } => "list of reals or [low, high]",
            Kind::Components => "list of dicts",
            Kind::Obstacles => "list of rows or dicts",
        }
    }

    /// The allowed range of a number (of each number of a pair).
    pub fn range(&self) -> Option<Range> {
        match self {
            Kind::Real(r) | Kind::OptionalReal(r) | Kind::Int(r) | Kind::OptionalInt(r) => Some(*r),
            Kind::Pair { range, .. } | Kind::Param(range) | Kind::Params { range, .. } => {
                Some(*range)
            }
            _ => None,
        }
    }
}

/// A keyword's value, independent of Python.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    /// Absent or derived (`start=None`, `episode_steps=None`).
    None,
    /// A bool.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A real number.
    Real(f64),
    /// A name.
    Str(String),
    /// A vector of reals.
    Reals(Vec<f64>),
    /// Rows of reals.
    Rows(Vec<Vec<f64>>),
    /// A number or a range drawn at reset.
    Param(Param),
    /// Numbers or ranges.
    Params(Vec<Param>),
    /// Components (the current's): each a kind and its parameters by name.
    Components(Vec<Component>),
    /// Obstacles, each a row or a dict.
    Obstacles(Vec<ObstacleItem>),
}

/// One item of the `obstacles` keyword as written: a row (x, y, radius), or a dict's
/// entries by name, each a number, numbers, rows of numbers or a bool.
#[derive(Debug, Clone, PartialEq)]
pub enum ObstacleItem {
    /// (x, y, radius): at rest.
    Row(Vec<f64>),
    /// `{"position", "radius", "velocity", "bounds"}` or `{"waypoints", "speed", "radius",
    /// "loop"}`.
    Dict(Vec<(String, Value)>),
}

impl ObstacleItem {
    /// The keys a dict may have.
    pub const KEYS: &'static [&'static str] =
        &["position", "radius", "velocity", "bounds", "waypoints", "speed", "loop"];

    /// The obstacle (its circle at t = 0) and its motion, errors naming `obstacles[index]`
    /// (or the key inside it).
    pub fn parse(self, index: usize) -> Result<(Obstacle, Motion)> {
        let field = format!("obstacles[{index}]");
        let entries = match self {
            ObstacleItem::Row(r) if r.len() == 3 => {
                return Ok((Obstacle { centre: [r[0], r[1]], radius: r[2] }, Motion::Static));
            }
            ObstacleItem::Row(r) => {
                return Err(Error::config(field, format!("must have 3 elements, got {}", r.len())));
            }
            ObstacleItem::Dict(entries) => entries,
        };
        let mut entries = entries;
        let mut get = |key: &str| {
            entries.iter().position(|(k, _)| k == key).map(|i| entries.swap_remove(i).1)
        };
        let at = |key: &str| format!("{field}.{key}");
        let radius = get("radius")
            .ok_or_else(|| Error::config(at("radius"), "is required"))?
            .real(&at("radius"))?;
        let (position, velocity, bounds) = (get("position"), get("velocity"), get("bounds"));
        let (waypoints, speed, looped) = (get("waypoints"), get("speed"), get("loop"));
        if let Some((key, _)) = entries.first() {
            return Err(Error::config(
                at(key),
                format!("is not an obstacle key; expected one of {}", Self::KEYS.join(", ")),
            ));
        }
        let pair = |v: Value, key: &str| -> Result<[f64; 2]> {
            let r = v.reals(&at(key), 2)?;
            Ok([r[0], r[1]])
        };
        match (position, waypoints) {
            (Some(position), None) if speed.is_none() && looped.is_none() => {
                let centre = pair(position, "position")?;
                let velocity = velocity.map(|v| pair(v, "velocity")).transpose()?;
                let bounds = bounds
                    .map(|b| b.reals(&at("bounds"), 4).map(|b| [b[0], b[1], b[2], b[3]]))
                    .transpose()?;
                let motion = match velocity {
                    Some(velocity) => Motion::Linear { velocity, bounds },
                    None if bounds.is_some() => {
                        return Err(Error::config(at("bounds"), "needs a `velocity`"));
                    }
                    None => Motion::Static,
                };
                Ok((Obstacle { centre, radius }, motion))
            }
            (None, Some(waypoints)) if velocity.is_none() && bounds.is_none() => {
                let points = waypoints.rows(&at("waypoints"), 2)?;
                let waypoints: Vec<[f64; 2]> = points.iter().map(|p| [p[0], p[1]]).collect();
                let speed = speed
                    .ok_or_else(|| Error::config(at("speed"), "is required with `waypoints`"))?
                    .real(&at("speed"))?;
                let looped = looped.map(|l| l.bool(&at("loop"))).transpose()?.unwrap_or(false);
                let centre = waypoints.first().copied().unwrap_or([f64::NAN; 2]);
                Ok((Obstacle { centre, radius }, Motion::Patrol { waypoints, speed, looped }))
            }
            _ => Err(Error::config(
                field,
                "must be (x, y, radius), {\"position\", \"radius\"[, \"velocity\"[, \
                 \"bounds\"]]} or {\"waypoints\", \"speed\", \"radius\"[, \"loop\"]}",
            )),
        }
    }

    /// An obstacle as written: a row at rest, else the dict `parse` reads back.
    fn of(obstacle: &Obstacle, motion: &Motion) -> Self {
        let [x, y] = obstacle.centre;
        let radius = ("radius".to_string(), Value::Real(obstacle.radius));
        let reals = |v: &[f64]| Value::Reals(v.to_vec());
        match motion {
            Motion::Static => ObstacleItem::Row(vec![x, y, obstacle.radius]),
            Motion::Linear { velocity, bounds } => {
                let mut d = vec![
                    ("position".to_string(), reals(&obstacle.centre)),
                    radius,
                    ("velocity".to_string(), reals(velocity)),
                ];
                if let Some(b) = bounds {
                    d.push(("bounds".to_string(), reals(b)));
                }
                ObstacleItem::Dict(d)
            }
            Motion::Patrol { waypoints, speed, looped } => ObstacleItem::Dict(vec![
                (
                    "waypoints".to_string(),
                    Value::Rows(waypoints.iter().map(|p| p.to_vec()).collect()),
                ),
                ("speed".to_string(), Value::Real(*speed)),
                radius,
                ("loop".to_string(), Value::Bool(*looped)),
            ]),
        }
    }
}

/// One component of a list-of-dicts keyword (`current`): its `kind` and its parameters by
/// name, each one or two numbers or ranges.
pub type Component = (String, Vec<(String, Vec<Param>)>);

fn shape_error(name: &str, expected: &str, value: &Value) -> Error {
    Error::config(name, format!("must be {expected}, got {value:?}"))
}

impl Value {
    /// A real number (an integer converts).
    pub(crate) fn real(self, name: &str) -> Result<f64> {
        match self {
            Value::Real(x) => Ok(x),
            Value::Int(i) => Ok(i as f64),
            other => Err(shape_error(name, "a real number", &other)),
        }
    }

    pub(crate) fn bool(self, name: &str) -> Result<bool> {
        match self {
            Value::Bool(b) => Ok(b),
            other => Err(shape_error(name, "a bool", &other)),
        }
    }

    /// An integer inside `range`.
    pub(crate) fn count(self, name: &str, range: Range) -> Result<usize> {
        match self {
            Value::Int(i) if range.contains(i as f64) => Ok(i as usize),
            Value::Int(i) => {
                Err(Error::config(name, format!("must be an integer in {range}, got {i}")))
            }
            other => Err(shape_error(name, "an int", &other)),
        }
    }

    pub(crate) fn reals(self, name: &str, len: usize) -> Result<Vec<f64>> {
        match self {
            Value::Reals(v) if v.len() == len => Ok(v),
            Value::Reals(v) => {
                Err(Error::config(name, format!("must have {len} elements, got {}", v.len())))
            }
            other => Err(shape_error(name, &format!("{len} numbers"), &other)),
        }
    }

    fn param(self, name: &str) -> Result<Param> {
        match self {
            Value::Param(p) => Ok(p),
            Value::Real(x) => Ok(Param::Fixed(x)),
            Value::Int(i) => Ok(Param::Fixed(i as f64)),
            other => Err(shape_error(name, "a number or [low, high]", &other)),
        }
    }

    fn params<const N: usize>(self, name: &str) -> Result<[Param; N]> {
        match self {
            Value::Params(v) if v.len() == N => Ok(std::array::from_fn(|i| v[i])),
            Value::Params(v) => {
                Err(Error::config(name, format!("must have {N} elements, got {}", v.len())))
            }
            other => Err(shape_error(name, &format!("{N} numbers or ranges"), &other)),
        }
    }

    pub(crate) fn rows(self, name: &str, width: usize) -> Result<Vec<Vec<f64>>> {
        match self {
            Value::Rows(rows) => {
                if let Some(i) = rows.iter().position(|r| r.len() != width) {
                    return Err(Error::config(
                        format!("{name}[{i}]"),
                        format!("must have {width} elements, got {}", rows[i].len()),
                    ));
                }
                Ok(rows)
            }
            other => Err(shape_error(name, &format!("rows of {width} numbers"), &other)),
        }
    }
}

/// One keyword of a config `C`: a scenario's ([`KEYWORDS`]) or an agent's (each agent
/// config's `KEYWORDS`).
pub struct Keyword<C: 'static = ScenarioConfig> {
    /// The keyword.
    pub name: &'static str,
    /// Unit of the value (or of its numbers); "" when dimensionless.
    pub unit: &'static str,
    /// What it sets.
    pub doc: &'static str,
    /// Its kind and allowed range.
    pub kind: Kind,
    /// The [`RandomTrackConfig`] field it sets (that config's errors name fields, not keywords).
    pub track_field: Option<&'static str>,
    /// Its value in `config`; `None` where it does not apply (a random-track keyword on a fixed
    /// path) or for an alias.
    pub(crate) get: fn(&C) -> Option<Value>,
    /// Writes `value` into `config`; errors name the keyword.
    pub(crate) set: fn(&mut C, Value) -> Result<()>,
}

impl<C> Clone for Keyword<C> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<C> Copy for Keyword<C> {}

impl<C> std::fmt::Debug for Keyword<C> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Keyword").field("name", &self.name).field("kind", &self.kind).finish()
    }
}

impl<C> Keyword<C> {
    /// Its value in `config` (`None` where it does not apply).
    pub fn get(&self, config: &C) -> Option<Value> {
        (self.get)(config)
    }

    /// Its value in `C::default()`.
    pub fn default_value(&self) -> Value
    where
        C: Default,
    {
        self.get(&C::default()).unwrap_or(Value::None)
    }
}

impl Keyword<ScenarioConfig> {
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
}

/// A number field of a config, as a keyword [`Value`].
pub(crate) trait Field: Sized {
    /// The field's value.
    fn to_value(self) -> Value;
    /// The field from `value`; integers are checked against `range` here (reals by
    /// `check_ranges`, so a config built in Rust is checked the same way).
    fn from_value(value: Value, name: &str, range: Range) -> Result<Self>;
}

impl Field for f64 {
    fn to_value(self) -> Value {
        Value::Real(self)
    }
    fn from_value(value: Value, name: &str, _: Range) -> Result<Self> {
        value.real(name)
    }
}

impl Field for usize {
    fn to_value(self) -> Value {
        Value::Int(self as i64)
    }
    fn from_value(value: Value, name: &str, range: Range) -> Result<Self> {
        value.count(name, range)
    }
}

impl Field for u32 {
    fn to_value(self) -> Value {
        Value::Int(self as i64)
    }
    fn from_value(value: Value, name: &str, range: Range) -> Result<Self> {
        // The range keeps the count within u32.
        Ok(value.count(name, range)? as u32)
    }
}

impl<T: Field> Field for Option<T> {
    fn to_value(self) -> Value {
        self.map_or(Value::None, T::to_value)
    }
    fn from_value(value: Value, name: &str, range: Range) -> Result<Self> {
        match value {
            Value::None => Ok(None),
            other => T::from_value(other, name, range).map(Some),
        }
    }
}

/// A number field of a config (scenario or agent): `$kind` is `Real`, `Int`, or their
/// `Optional` forms for an `Option` field (`None`: derived).
macro_rules! field {
    ($kind:ident, $name:literal, $unit:literal, $range:expr, $doc:literal, |$c:ident| $field:expr) => {
        $crate::keywords::Keyword {
            name: $name,
            unit: $unit,
            doc: $doc,
            kind: $crate::keywords::Kind::$kind($range),
            track_field: None,
            get: |$c| Some($crate::keywords::Field::to_value($field)),
            set: |$c, value| {
                $field = $crate::keywords::Field::from_value(value, $name, $range)?;
                Ok(())
            },
        }
    };
}

pub(crate) use field;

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
fn random_obstacles(config: &mut ScenarioConfig) -> &mut RandomObstacleConfig {
    config.random_obstacles.get_or_insert_with(RandomObstacleConfig::default)
}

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
            let random = random_obstacles(c);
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
            random_obstacles(c).speed_range = [r[0], r[1]];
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
            random_obstacles(c).radius_range = [r[0], r[1]];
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
        doc: "water current, summed at the fish (world frame): a list of dicts {\"kind\": \
              \"uniform\", \"speed\", \"direction\"}, {\"kind\": \"vortex\", \"center\", \
              \"circulation\", \"core_radius\"} (Lamb-Oseen), {\"kind\": \"shear\", \"point\", \
              \"direction\", \"speed\", \"gradient\"} (linear across the line), {\"kind\": \
              \"gauss_markov\", \"intensity\", \"time_constant\"} (turbulence per axis); any \
              number may be [low, high], drawn at each reset",
        kind: Kind::Components,
        track_field: None,
        get: |c| {
            let components = c.water.current.iter().map(|spec| {
                let params = spec.params().into_iter().map(|(n, v)| (n.to_string(), v)).collect();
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
        OptionalReal,
        "max_speed",
        "m/s",
        WaterConfig::MAX_SPEED,
        "the plant's limit on the speed through the water |(u, v)|; None: unbounded",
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

/// Applies `overrides` to `config` in table order (not validated: [`validate`] does that).
/// An unknown name is an error before anything changes.
pub fn apply(config: &mut ScenarioConfig, mut overrides: Vec<(String, Value)>) -> Result<()> {
    if let Some((name, _)) = overrides.iter().find(|(name, _)| find(name).is_none()) {
        return Err(unknown(name));
    }
    // Two names of one setting may both be given only with one value: which one was meant
    // cannot be told from a dict's order.
    for (alias, name) in ALIASES {
        let last = |n: &str| overrides.iter().rposition(|(k, _)| k == n);
        if let (Some(a), Some(b)) = (last(alias), last(name)) {
            if overrides[a].1 != overrides[b].1 {
                return Err(Error::config_with(
                    name,
                    format!(
                        "`{alias}` is another name of `{name}`, and the two were given different \
                         values ({} and {}): give one",
                        shown(&overrides[a].1),
                        shown(&overrides[b].1)
                    ),
                    &[alias],
                ));
            }
            overrides.remove(a);
        }
    }
    apply_in(KEYWORDS, config, overrides)
}

/// A step-limit value as the caller wrote it.
fn shown(value: &Value) -> String {
    match value {
        Value::Int(n) => n.to_string(),
        Value::None => "None".to_string(),
        other => format!("{other:?}"),
    }
}

/// (alias, keyword) pairs that set the same field.
const ALIASES: &[(&str, &str)] = &[("max_episode_steps", "episode_steps")];

/// Applies the `overrides` whose names are in `table` to `config`, in table order (the
/// caller rejects unknown names first).
pub fn apply_in<C>(
    table: &[Keyword<C>],
    config: &mut C,
    mut overrides: Vec<(String, Value)>,
) -> Result<()> {
    for keyword in table {
        // The last of repeated names wins, as in a dict.
        if let Some(i) = overrides.iter().rposition(|(name, _)| name == keyword.name) {
            let (_, value) = overrides.swap_remove(i);
            overrides.retain(|(name, _)| name != keyword.name);
            (keyword.set)(config, value)?;
        }
    }
    Ok(())
}

/// The preset `preset` with `overrides` applied and validated.
pub fn build(preset: &str, overrides: Vec<(String, Value)>) -> Result<ScenarioConfig> {
    let mut config = ScenarioConfig::preset(preset)?;
    apply(&mut config, overrides)?;
    config.validate()?;
    Ok(config)
}

/// Every keyword's value in `config` (those that apply, no alias): the complete
/// configuration, which `apply` on the same preset turns back into `config`.
pub fn describe(config: &ScenarioConfig) -> Vec<(&'static str, Value)> {
    KEYWORDS.iter().filter_map(|k| Some((k.name, k.get(config)?))).collect()
}

/// The keyword a [`RandomTrackConfig`] field is set by; a field no keyword sets (the
/// margin, the curvature limit) keeps its name.
fn track_keyword(field: &str) -> String {
    match field {
        // The margin is no keyword: the extent is what the caller set too small.
        "margin" => "track_extent".to_string(),
        _ => KEYWORDS
            .iter()
            .find(|k| k.track_field == Some(field))
            .map_or(field.to_string(), |k| k.name.to_string()),
    }
}

/// A [`RandomTrackConfig`] error with its fields named by keyword: a field no keyword sets
/// gives way to the first related one that a keyword does.
pub fn track_error(error: Error) -> Error {
    let error = error.rename_fields(track_keyword);
    match error {
        Error::InvalidConfig { field, message, mut related } if find(&field).is_none() => {
            related.retain(|r| find(r).is_some());
            match related.is_empty() {
                true => Error::InvalidConfig { field, message, related },
                false => {
                    let field = related.remove(0);
                    Error::InvalidConfig { field, message, related }
                }
            }
        }
        Error::InvalidConfig { field, message, mut related } => {
            related.retain(|r| find(r).is_some());
            Error::InvalidConfig { field, message, related }
        }
        other => other,
    }
}

/// Checks every numeric keyword of `table` in `config` against its range, naming it.
pub fn check_ranges<C>(table: &[Keyword<C>], config: &C) -> Result<()> {
    for keyword in table {
        let (Some(range), Some(value)) = (keyword.kind.range(), keyword.get(config)) else {
            continue;
        };
        match (keyword.kind, value) {
            (Kind::Real(_) | Kind::OptionalReal(_), Value::Real(x)) => {
                range.check(keyword.name, x, keyword.unit)?
            }
            (Kind::Int(_) | Kind::OptionalInt(_), Value::Int(n)) => {
                range.check_integer(keyword.name, n.max(0) as usize)?
            }
            _ => {}
        }
    }
    Ok(())
}

/// Validates every field that does not need the path: each numeric keyword against its
/// range, then the lists and the nested settings; each error names a keyword.
pub fn validate(config: &ScenarioConfig) -> Result<()> {
    check_ranges(KEYWORDS, config)?;
    if let Some(start) = config.start {
        let bound = ScenarioConfig::START_SPEED;
        if start.iter().any(|x| !x.is_finite()) || start[..2].iter().any(|x| x.abs() > bound) {
            return Err(Error::config(
                "start",
                format!(
                    "must be 5 finite numbers [u, v, psi, X, Y] with |u|, |v| <= {bound} m/s, got {start:?}"
                ),
            ));
        }
    }
    for (i, o) in config.obstacles.iter().enumerate() {
        o.validate(i)?;
    }
    let motions = &config.obstacle_motions;
    if !motions.is_empty() && motions.len() != config.obstacles.len() {
        return Err(Error::config(
            "obstacles",
            format!(
                "needs no motions or one per obstacle ({}), got {}",
                config.obstacles.len(),
                motions.len()
            ),
        ));
    }
    for (i, (o, m)) in config.obstacles.iter().zip(motions).enumerate() {
        m.validate(o.centre, i)?;
    }
    config.water.validate()?;
    match &config.path {
        PathSpec::Random(track) => track.validate().map_err(track_error)?,
        PathSpec::Waypoints { points, .. } => {
            let bound = ScenarioConfig::WAYPOINT_BOUND;
            if let Some(bad) =
                points.iter().position(|p| !p.iter().all(|c| c.is_finite() && c.abs() <= bound))
            {
                return Err(Error::config(
                    "waypoints",
                    format!(
                        "point {bad} must be finite with |x|, |y| <= {bound} m, got {:?}",
                        points[bad]
                    ),
                ));
            }
        }
        PathSpec::Circle { centre, radius } => {
            if !centre.iter().all(|c| c.is_finite()) {
                return Err(Error::config("circle_centre", "must be finite"));
            }
            Range::open_closed(0.0, 1e4).check("circle_radius", *radius, "m")?;
        }
        PathSpec::SCurve | PathSpec::Cloverleaf => {}
    }
    if let Some(random) = &config.random_obstacles {
        if !matches!(config.path, PathSpec::Random(_)) {
            return Err(Error::config_with(
                "obstacle_count",
                "only random tracks (RandomTrack) take random obstacles",
                &["obstacle_radius_range"],
            ));
        }
        random.validate()?;
    }
    Ok(())
}
