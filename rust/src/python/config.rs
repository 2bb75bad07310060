//! Keyword arguments from Python onto [`ScenarioConfig`]: every key is checked against the
//! typed config, and an unknown, mistyped or out-of-range keyword raises an error naming it.

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyString};

use super::errors::type_name;
use crate::model::Integrator;
use crate::obstacles::{Obstacle, RandomObstacleConfig};
use crate::scenario::{check_episode_steps, PathSpec, ScenarioConfig};

/// Every keyword a scenario accepts, with its unit or type (shown in the unknown-key error).
const KEYS: &[(&str, &str)] = &[
    ("waypoints", "list of (x, y) in m, at least 2 (3 if closed)"),
    ("closed", "bool: the waypoint (or random) track is a loop"),
    ("speed", "m/s, reference cruise speed, (0, 20]"),
    ("speed_ramp", "m/s², reference acceleration from rest, (0, 100]"),
    ("obstacles", "list of (x, y, radius) in m"),
    ("dt", "s, sampling time, (0, 1]"),
    ("start", "[u, v, psi, X, Y] in m/s, m/s, rad, m, m"),
    ("safety_distance", "m, fish centre to obstacle centre, [0, 100]"),
    ("max_acceleration", "m/s², the limit F_p/m on |a_x| and |a_y|, (0, 1000]"),
    ("yaw_regularisation", "m/s, epsilon of the regularised yaw law, (0, 10]"),
    ("integrator", "\"euler\" or \"rk4\""),
    ("body_radius", "m, [0, 100]"),
    ("max_episode_steps", "int, [1, 1e8]: the env's own step limit (FishEnv(), make_vec)"),
    ("episode_steps", "int, [1, 1e8]: the same limit, under a name gymnasium.make passes on"),
    ("lose_track_distance", "m, (0, 1e4]"),
    ("goal_tolerance", "m, [0, 1e3]"),
    ("reward_tracking", "weight, [0, 1e6]"),
    ("reward_effort", "weight, [0, 1e6]"),
    ("reward_obstacle", "weight, [0, 1e6]"),
    ("obstacle_gain", "S_obs of Eq. 19, [0, 1e6]"),
    ("obstacle_zeta", "m², zeta of Eq. 19, (0, 1e3]"),
    ("reward_progress", "per m, [0, 1e6]"),
    ("collision_penalty", "[0, 1e6]"),
    ("lost_track_penalty", "[0, 1e6]"),
    ("goal_bonus", "[0, 1e6]"),
    ("track_waypoints", "int, waypoints of a random track"),
    ("track_extent", "m, half-width of the square a random track stays in"),
    ("track_segment_length", "m, mean leg length of a random track"),
    ("track_max_turn", "rad, largest heading change between legs of a random track"),
    ("obstacle_count", "(min, max) ints, random obstacles per track"),
    ("obstacle_radius_range", "(min, max) in m, random obstacle radii"),
];

/// The accepted keywords and their descriptions.
#[pyfunction]
pub(crate) fn config_keys() -> Vec<(&'static str, &'static str)> {
    KEYS.to_vec()
}

fn type_error(key: &str, expected: &str, value: &Bound<'_, PyAny>) -> PyErr {
    PyTypeError::new_err(format!("`{key}` must be {expected}, got {}", type_name(value)))
}

pub(crate) fn real(key: &str, value: &Bound<'_, PyAny>) -> PyResult<f64> {
    let numeric = value.is_instance_of::<PyFloat>() || value.is_instance_of::<PyInt>();
    let numpy_scalar =
        value.hasattr("dtype").unwrap_or(false) && value.hasattr("__float__").unwrap_or(false);
    if value.is_instance_of::<PyBool>() || !(numeric || numpy_scalar) {
        return Err(type_error(key, "a real number", value));
    }
    value.extract::<f64>().map_err(|_| type_error(key, "a real number", value))
}

pub(crate) fn integer(key: &str, value: &Bound<'_, PyAny>) -> PyResult<i64> {
    if value.is_instance_of::<PyBool>() || !value.is_instance_of::<PyInt>() {
        return Err(type_error(key, "an int", value));
    }
    value
        .extract::<i64>()
        .map_err(|_| PyValueError::new_err(format!("invalid `{key}`: integer out of range")))
}

pub(crate) fn nonneg_usize(key: &str, value: &Bound<'_, PyAny>) -> PyResult<usize> {
    let v = integer(key, value)?;
    usize::try_from(v)
        .map_err(|_| PyValueError::new_err(format!("invalid `{key}`: must be >= 0, got {v}")))
}

/// A sequence of sequences of `width` reals (waypoints, obstacles, pairs).
fn rows(key: &str, value: &Bound<'_, PyAny>, width: usize) -> PyResult<Vec<Vec<f64>>> {
    let expected = format!("a sequence of {width}-element sequences of numbers");
    if value.is_instance_of::<PyString>() || value.is_instance_of::<PyDict>() {
        return Err(type_error(key, &expected, value));
    }
    let mut out = Vec::new();
    for (i, row) in value.try_iter().map_err(|_| type_error(key, &expected, value))?.enumerate() {
        let row = row?;
        out.push(vector(&format!("{key}[{i}]"), &row, Some(width))?);
    }
    Ok(out)
}

/// A sequence of reals, of length `width` if given.
fn vector(key: &str, value: &Bound<'_, PyAny>, width: Option<usize>) -> PyResult<Vec<f64>> {
    if value.is_instance_of::<PyString>() || value.is_instance_of::<PyDict>() {
        return Err(type_error(key, "a sequence of numbers", value));
    }
    let iter = value.try_iter().map_err(|_| type_error(key, "a sequence of numbers", value))?;
    let mut out = Vec::new();
    for (i, item) in iter.enumerate() {
        out.push(real(&format!("{key}[{i}]"), &item?)?);
    }
    if let Some(w) = width {
        if out.len() != w {
            return Err(PyValueError::new_err(format!(
                "invalid `{key}`: must have {w} elements, got {}",
                out.len()
            )));
        }
    }
    Ok(out)
}

fn boolean(key: &str, value: &Bound<'_, PyAny>) -> PyResult<bool> {
    if value.is_instance_of::<PyBool>() {
        return value.extract::<bool>();
    }
    // numpy.bool_ scalars.
    if value.hasattr("dtype").unwrap_or(false) && type_name(value).starts_with("bool") {
        return value.is_truthy();
    }
    Err(type_error(key, "a bool", value))
}

/// The preset `preset` with `overrides` applied (not yet validated: `FishEnv::new` does that).
pub(crate) fn scenario_config(
    preset: &str,
    overrides: Option<&Bound<'_, PyDict>>,
) -> PyResult<ScenarioConfig> {
    let mut c = ScenarioConfig::preset(preset).map_err(|e| PyValueError::new_err(e.to_string()))?;
    let Some(overrides) = overrides else {
        return Ok(c);
    };
    let mut closed: Option<bool> = None;
    let mut waypoints: Option<Vec<[f64; 2]>> = None;
    let start_given = overrides.contains("start")?;
    for (key, value) in overrides.iter() {
        let key: String =
            key.extract().map_err(|_| PyTypeError::new_err("keyword names must be strings"))?;
        let k = key.as_str();
        let v = &value;
        match k {
            "waypoints" => {
                waypoints = Some(rows(k, v, 2)?.into_iter().map(|r| [r[0], r[1]]).collect())
            }
            "closed" => closed = Some(boolean(k, v)?),
            "speed" => c.speed = real(k, v)?,
            "speed_ramp" => c.speed_ramp = real(k, v)?,
            "obstacles" => {
                c.obstacles = rows(k, v, 3)?
                    .into_iter()
                    .map(|r| Obstacle { centre: [r[0], r[1]], radius: r[2] })
                    .collect()
            }
            "dt" => c.dt = real(k, v)?,
            "start" => {
                let s = vector(k, v, Some(5))?;
                c.start = Some([s[0], s[1], s[2], s[3], s[4]]);
            }
            "safety_distance" => c.safety_distance = real(k, v)?,
            "max_acceleration" => c.max_acceleration = real(k, v)?,
            "yaw_regularisation" => c.yaw_regularisation = real(k, v)?,
            "integrator" => {
                let name: String = v.extract().map_err(|_| type_error(k, "a str", v))?;
                c.integrator =
                    Integrator::parse(&name).map_err(|e| PyValueError::new_err(e.to_string()))?;
            }
            "body_radius" => c.body_radius = real(k, v)?,
            "max_episode_steps" | "episode_steps" => {
                c.max_episode_steps = if v.is_none() {
                    None
                } else {
                    // Checked here so the error names the keyword the caller used.
                    let steps = nonneg_usize(k, v)?;
                    check_episode_steps(k, steps)
                        .map_err(|e| PyValueError::new_err(e.to_string()))?;
                    Some(steps)
                }
            }
            "lose_track_distance" => c.lose_track_distance = real(k, v)?,
            "goal_tolerance" => c.goal_tolerance = real(k, v)?,
            "reward_tracking" => c.reward.tracking = real(k, v)?,
            "reward_effort" => c.reward.effort = real(k, v)?,
            "reward_obstacle" => c.reward.obstacle = real(k, v)?,
            "obstacle_gain" => c.reward.obstacle_gain = real(k, v)?,
            "obstacle_zeta" => c.reward.obstacle_zeta = real(k, v)?,
            "reward_progress" => c.reward.progress = real(k, v)?,
            "collision_penalty" => c.reward.collision_penalty = real(k, v)?,
            "lost_track_penalty" => c.reward.lost_track_penalty = real(k, v)?,
            "goal_bonus" => c.reward.goal_bonus = real(k, v)?,
            "track_waypoints" | "track_extent" | "track_segment_length" | "track_max_turn" => {
                let PathSpec::Random(track) = &mut c.path else {
                    return Err(PyValueError::new_err(format!(
                        "invalid `{k}`: only random tracks (RandomTrack) take it"
                    )));
                };
                match k {
                    "track_waypoints" => track.n_waypoints = nonneg_usize(k, v)?,
                    "track_extent" => track.extent = real(k, v)?,
                    "track_segment_length" => track.segment_length = real(k, v)?,
                    _ => track.max_turn = real(k, v)?,
                }
            }
            "obstacle_count" | "obstacle_radius_range" => {
                let random = c.random_obstacles.get_or_insert_with(RandomObstacleConfig::default);
                if k == "obstacle_count" {
                    let pair = vector(k, v, Some(2))?;
                    let (lo, hi) = (pair[0], pair[1]);
                    if lo.fract() != 0.0 || hi.fract() != 0.0 || lo < 0.0 || hi < 0.0 {
                        return Err(PyValueError::new_err(format!(
                            "invalid `obstacle_count`: must be two non-negative ints, got ({lo}, {hi})"
                        )));
                    }
                    random.min_count = lo as usize;
                    random.max_count = hi as usize;
                } else {
                    let r = vector(k, v, Some(2))?;
                    random.radius_range = [r[0], r[1]];
                }
            }
            _ => {
                let known: Vec<&str> = KEYS.iter().map(|(name, _)| *name).collect();
                return Err(PyValueError::new_err(format!(
                    "unknown keyword `{k}`; accepted: {}",
                    known.join(", ")
                )));
            }
        }
    }
    let random_obstacles_given =
        overrides.contains("obstacle_count")? || overrides.contains("obstacle_radius_range")?;
    match (&mut c.path, waypoints, closed) {
        (path, Some(points), closed) => {
            if !random_obstacles_given {
                // A user's path replaces a random track together with its random obstacles.
                c.random_obstacles = None;
            }
            let was_closed = matches!(path, PathSpec::Waypoints { closed: true, .. });
            *path = PathSpec::Waypoints { points, closed: closed.unwrap_or(was_closed) };
            if !start_given {
                // The preset's start belongs to its own path: start at rest on the new one.
                c.start = None;
            }
        }
        (PathSpec::Waypoints { closed: flag, .. }, None, Some(closed)) => *flag = closed,
        (PathSpec::Random(track), None, Some(closed)) => track.closed = closed,
        (_, None, Some(_)) => {
            return Err(PyValueError::new_err(
                "invalid `closed`: this preset's path is fixed; pass `waypoints` with it",
            ))
        }
        (_, None, None) => {}
    }
    if c.random_obstacles.is_some() && !matches!(c.path, PathSpec::Random(_)) {
        return Err(PyValueError::new_err(
            "invalid `obstacle_count`/`obstacle_radius_range`: only random tracks (RandomTrack) take them",
        ));
    }
    Ok(c)
}
