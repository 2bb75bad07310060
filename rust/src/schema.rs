//! The generic schema machinery every keyword table is built on: a keyword's [`Kind`] (with
//! its allowed [`Range`]), its [`Value`] independent of Python, [`Keyword`] (name, unit, doc,
//! get/set on a config `C`), the [`Field`] conversion and [`field!`] for number fields, and
//! [`apply_in`] / [`check_ranges`]. The tables themselves sit beside the configs they
//! describe (the scenario's in [`crate::scenario::keywords`], each agent's beside its config,
//! the school's in [`crate::school::config`]); this module depends on nothing but
//! [`crate::error`].

use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Nums, Range, Result};

/// A number of the water's settings: fixed, or drawn uniformly from [low, high] at each reset.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Param {
    /// This value.
    Fixed(f64),
    /// Uniform in [low, high], drawn at each reset.
    Uniform(f64, f64),
}

impl Param {
    /// The value (fixed) or a draw from `rng` (a range; nothing is drawn for a fixed value).
    pub fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match *self {
            Param::Fixed(x) => x,
            Param::Uniform(low, high) => low + (high - low) * rng.random::<f64>(),
        }
    }

    /// (low, high): both the value itself when fixed.
    pub fn bounds(&self) -> (f64, f64) {
        match *self {
            Param::Fixed(x) => (x, x),
            Param::Uniform(low, high) => (low, high),
        }
    }

    /// Checks both ends are in `range` and low ≤ high, naming `field`.
    pub fn check(&self, field: &str, range: Range, unit: &str) -> Result<()> {
        let (low, high) = self.bounds();
        range.check(field, low, unit)?;
        range.check(field, high, unit)?;
        if low > high {
            return Err(Error::config(
                field,
                format!("a range [low, high] needs low <= high, got {}", Nums(&[low, high])),
            ));
        }
        Ok(())
    }
}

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
    /// A number in the range, `[low, high]` in it (drawn at each reset), or `None`.
    OptionalParam(Range),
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
            Kind::OptionalParam(_) => "real, [low, high] or None",
            Kind::Params { .. } => "list of reals or [low, high]",
            Kind::Components => "list of dicts",
            Kind::Obstacles => "list of rows or dicts",
        }
    }

    /// The allowed range of a number (of each number of a pair).
    pub fn range(&self) -> Option<Range> {
        match self {
            Kind::Real(r) | Kind::OptionalReal(r) | Kind::Int(r) | Kind::OptionalInt(r) => Some(*r),
            Kind::Pair { range, .. }
            | Kind::Param(range)
            | Kind::OptionalParam(range)
            | Kind::Params { range, .. } => Some(*range),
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

/// One component of a list-of-dicts keyword (`current`): its `kind` and its parameters by
/// name, each one or two numbers or ranges.
pub type Component = (String, Vec<(String, Vec<Param>)>);

pub(crate) fn shape_error(name: &str, expected: &str, value: &Value) -> Error {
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

    pub(crate) fn param(self, name: &str) -> Result<Param> {
        match self {
            Value::Param(p) => Ok(p),
            Value::Real(x) => Ok(Param::Fixed(x)),
            Value::Int(i) => Ok(Param::Fixed(i as f64)),
            other => Err(shape_error(name, "a number or [low, high]", &other)),
        }
    }

    pub(crate) fn params<const N: usize>(self, name: &str) -> Result<[Param; N]> {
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
pub struct Keyword<C: 'static> {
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

impl Field for Param {
    fn to_value(self) -> Value {
        Value::Param(self)
    }
    fn from_value(value: Value, name: &str, _: Range) -> Result<Self> {
        value.param(name)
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
        $crate::schema::Keyword {
            name: $name,
            unit: $unit,
            doc: $doc,
            kind: $crate::schema::Kind::$kind($range),
            track_field: None,
            get: |$c| Some($crate::schema::Field::to_value($field)),
            set: |$c, value| {
                $field = $crate::schema::Field::from_value(value, $name, $range)?;
                Ok(())
            },
        }
    };
}

pub(crate) use field;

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
