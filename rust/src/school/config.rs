//! The school's settings: how many fish, their formation, the distances they keep. One
//! keyword table ([`KEYWORDS`]) is their source of names, units, ranges and docs.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Range, Result};
use crate::schema::{self, field, Keyword, Kind, Value};

/// A named formation shape, laid out with [`SchoolConfig::spacing`] between neighbours.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Shape {
    /// Side by side across the path, centred on it.
    LineAbreast,
    /// One behind the other on the path, the first at the reference.
    Column,
    /// A V opening backwards: the first at the reference, then pairs behind it, one on each
    /// side, each pair a spacing further back and out.
    Wedge,
}

impl Shape {
    /// The names, in the order of the enum.
    pub const NAMES: &'static [&'static str] = &["line_abreast", "column", "wedge"];

    /// The shape's keyword name.
    pub fn name(self) -> &'static str {
        Self::NAMES[self as usize]
    }

    /// The shape called `name`; an error naming `formation` and the names otherwise.
    pub fn parse(name: &str) -> Result<Shape> {
        match name {
            "line_abreast" => Ok(Shape::LineAbreast),
            "column" => Ok(Shape::Column),
            "wedge" => Ok(Shape::Wedge),
            other => Err(Error::config(
                "formation",
                format!(
                    "must be one of {} or a list of offsets, got {other:?}",
                    Self::NAMES.join(", ")
                ),
            )),
        }
    }

    /// (along, across) offset (m) of fish `i` of `n`, `spacing` m apart.
    pub fn offset(self, i: usize, n: usize, spacing: f64) -> [f64; 2] {
        match self {
            Shape::LineAbreast => [0.0, ((n - 1) as f64 / 2.0 - i as f64) * spacing],
            Shape::Column => [-(i as f64) * spacing, 0.0],
            Shape::Wedge => {
                let rank = i.div_ceil(2) as f64;
                let side = if i % 2 == 1 { 1.0 } else { -1.0 };
                [-rank * spacing, side * rank * spacing]
            }
        }
    }
}

/// The school's settings (see [`KEYWORDS`] for each one's unit, range and meaning).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SchoolConfig {
    /// Number of fish.
    pub n_fish: usize,
    /// The named shape (used unless `offsets` is given).
    pub formation: Shape,
    /// Explicit (along, across) slot offsets (m), one per fish; overrides `formation`.
    pub offsets: Option<Vec<[f64; 2]>>,
    /// Distance between neighbouring slots of a named shape (m).
    pub spacing: f64,
    /// Two fish closer than this, centre to centre, collide (m).
    pub fish_collision_distance: f64,
    /// Two fish closer than this violate the school's safety distance (m).
    pub fish_safety_distance: f64,
    /// Neighbours in each fish's observation; `None`: min(3, n_fish − 1).
    pub neighbours: Option<usize>,
    /// Weight of the shared formation term of each fish's reward (1/m).
    pub formation_weight: f64,
}

impl Default for SchoolConfig {
    fn default() -> Self {
        SchoolConfig {
            n_fish: 5,
            formation: Shape::Wedge,
            offsets: None,
            spacing: 0.6,
            fish_collision_distance: 0.1,
            fish_safety_distance: 0.3,
            neighbours: None,
            formation_weight: 1.0,
        }
    }
}

/// Most fish in one school.
pub const MAX_FISH: usize = 64;
/// Most neighbours in one observation.
pub const MAX_NEIGHBOURS: usize = 16;
const DISTANCE: Range = Range::closed(0.0, 10.0);

/// The school's keywords (beside the scenario's, which apply to every fish).
pub static KEYWORDS: &[Keyword<SchoolConfig>] = &[
    field!(Int, "n_fish", "", Range::closed(1.0, MAX_FISH as f64), "number of fish", |c| c.n_fish),
    Keyword {
        name: "formation",
        unit: "",
        doc: "the formation's shape: \"line_abreast\", \"column\" or \"wedge\" (the first fish \
              at the reference, pairs behind it), `spacing` m apart; or a list of (along, \
              across) slot offsets in the path frame (m), one per fish",
        kind: Kind::Choice(Shape::NAMES),
        track_field: None,
        get: |c| Some(Value::Str(c.formation.name().to_string())),
        set: |c, value| {
            c.formation = match value {
                Value::Str(name) => Shape::parse(&name)?,
                other => {
                    return Err(Error::config("formation", format!("must be a str, got {other:?}")))
                }
            };
            Ok(())
        },
    },
    Keyword {
        name: "offsets",
        unit: "m",
        doc: "explicit (along, across) slot offsets in the path frame, one row per fish \
              (along > 0: ahead of the reference; across > 0: to its left); None: `formation`",
        kind: Kind::Rows { width: 2 },
        track_field: None,
        get: |c| {
            Some(match &c.offsets {
                Some(rows) => Value::Rows(rows.iter().map(|r| r.to_vec()).collect()),
                None => Value::None,
            })
        },
        set: |c, value| {
            c.offsets = match value {
                Value::None => None,
                other => {
                    Some(other.rows("offsets", 2)?.into_iter().map(|r| [r[0], r[1]]).collect())
                }
            };
            Ok(())
        },
    },
    field!(
        Real,
        "spacing",
        "m",
        Range::open_closed(0.0, 20.0),
        "distance between neighbouring slots of a named formation",
        |c| c.spacing
    ),
    field!(
        Real,
        "fish_collision_distance",
        "m",
        DISTANCE,
        "two fish closer than this (centre to centre) collide: both episodes end",
        |c| c.fish_collision_distance
    ),
    field!(
        Real,
        "fish_safety_distance",
        "m",
        DISTANCE,
        "two fish closer than this violate the school's safety distance (counted per fish)",
        |c| c.fish_safety_distance
    ),
    field!(
        OptionalInt,
        "neighbours",
        "",
        Range::closed(0.0, MAX_NEIGHBOURS as f64),
        "nearest other fish in each observation (relative position and velocity in the body \
         frame, present flag); None: min(3, n_fish - 1)",
        |c| c.neighbours
    ),
    field!(
        Real,
        "formation_weight",
        "1/m",
        Range::closed(0.0, 1e6),
        "weight of the shared formation term: each fish's reward adds -weight x the mean \
         formation error of the other fish",
        |c| c.formation_weight
    ),
];

impl SchoolConfig {
    /// Checks every field, naming it: the ranges, the offsets (one per fish, finite, slots
    /// at least the collision distance apart), the neighbours (fewer than the fish), and the
    /// safety distance no smaller than the collision distance.
    pub fn validate(&self) -> Result<()> {
        schema::check_ranges(KEYWORDS, self)?;
        if let Some(k) = self.neighbours.filter(|&k| k >= self.n_fish.max(1)) {
            return Err(Error::config_with(
                "neighbours",
                format!("must be below n_fish = {} (or None), got {k}", self.n_fish),
                &["n_fish"],
            ));
        }
        if self.fish_safety_distance < self.fish_collision_distance {
            return Err(Error::config_with(
                "fish_safety_distance",
                format!(
                    "must be at least fish_collision_distance = {} m, got {} m",
                    self.fish_collision_distance, self.fish_safety_distance
                ),
                &["fish_collision_distance"],
            ));
        }
        let offsets = self.offsets();
        if offsets.len() != self.n_fish {
            return Err(Error::config_with(
                "offsets",
                format!(
                    "must have one row per fish (n_fish = {}), got {}",
                    self.n_fish,
                    offsets.len()
                ),
                &["n_fish"],
            ));
        }
        for (i, o) in offsets.iter().enumerate() {
            if !o.iter().all(|x| x.is_finite() && x.abs() <= 100.0) {
                return Err(Error::config(
                    format!("offsets[{i}]"),
                    format!("must be finite, within ±100 m, got {o:?}"),
                ));
            }
            for (j, p) in offsets.iter().enumerate().take(i) {
                let gap = (o[0] - p[0]).hypot(o[1] - p[1]);
                if gap <= self.fish_collision_distance {
                    return Err(Error::config_with(
                        &format!("offsets[{i}]"),
                        format!(
                            "is {gap} m from offsets[{j}]: slots must be more than \
                             fish_collision_distance = {} m apart",
                            self.fish_collision_distance
                        ),
                        &["fish_collision_distance"],
                    ));
                }
            }
        }
        Ok(())
    }

    /// Each fish's (along, across) slot offset (m): the explicit ones, else the shape's.
    pub fn offsets(&self) -> Vec<[f64; 2]> {
        match &self.offsets {
            Some(rows) => rows.clone(),
            None => (0..self.n_fish)
                .map(|i| self.formation.offset(i, self.n_fish, self.spacing))
                .collect(),
        }
    }

    /// Neighbours in each observation.
    pub fn neighbour_count(&self) -> usize {
        self.neighbours.unwrap_or(3.min(self.n_fish.saturating_sub(1)))
    }
}
