//! Applying, describing and validating a scenario's keywords, all through the one table
//! ([`super::keywords::KEYWORDS`]).

use super::keywords::{find, unknown, KEYWORDS};
use super::{PathSpec, ScenarioConfig};
use crate::error::{Error, Range, Result};
use crate::schema::{apply_in, check_ranges, Value};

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
