//! Circular obstacles: distances from the fish, how they move, and seeded random placement
//! near a track.
//!
//! An obstacle's centre is a pure function of time ([`Motion::at`]): at rest, at a constant
//! velocity (reflected inside a box if given), or patrolling a polyline. An env therefore
//! keeps no motion state of its own, and a restored copy recomputes every centre from its
//! clock.

use crate::error::{num, Error, Nums, Range, Result};
use crate::path::{Path, Timing};
pub use crate::schema::ObstacleItem;
use crate::schema::Value;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};

/// A circle in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Obstacle {
    /// Centre (m).
    pub centre: [f64; 2],
    /// Radius (m), ≥ 0.
    pub radius: f64,
}

impl Obstacle {
    /// Distance from `position` to the centre (m).
    #[inline]
    pub fn centre_distance(&self, position: [f64; 2]) -> f64 {
        let (dx, dy) = (position[0] - self.centre[0], position[1] - self.centre[1]);
        (dx * dx + dy * dy).sqrt()
    }

    /// Checks the centre is finite and the radius in [0, 100] m, naming `obstacles[index]`.
    pub fn validate(&self, index: usize) -> Result<()> {
        let field = format!("obstacles[{index}]");
        if !self.centre[0].is_finite() || !self.centre[1].is_finite() {
            return Err(Error::config(
                field,
                format!("centre must be finite, got {:?}", self.centre),
            ));
        }
        if !self.radius.is_finite() || !(0.0..=100.0).contains(&self.radius) {
            return Err(Error::config(
                field,
                format!("radius must be in [0, 100] m, got {}", num(self.radius)),
            ));
        }
        Ok(())
    }
}

/// How an obstacle's centre moves (m, m/s); the centre at t = 0 is the obstacle's own
/// (for a patrol, its first waypoint).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Motion {
    /// At rest.
    Static,
    /// A constant `velocity` (m/s); with `bounds` = [x_min, y_min, x_max, y_max] (m) the
    /// centre bounces inside that box (an elastic reflection at each wall).
    Linear {
        /// ċ (m/s), |ċ_x|, |ċ_y| ≤ [`Motion::SPEED`].
        velocity: [f64; 2],
        /// The box the centre stays in; `None`: unbounded.
        bounds: Option<[f64; 4]>,
    },
    /// Along the polyline `waypoints` at `speed` (m/s), starting at the first: round the
    /// closed loop (the last point joined to the first) if `looped`, else back and forth.
    Patrol {
        /// At least two points (m), not all the same.
        waypoints: Vec<[f64; 2]>,
        /// Speed along the polyline (m/s), in [0, [`Motion::SPEED`]].
        speed: f64,
        /// Whether the polyline is a closed loop.
        looped: bool,
    },
}

impl Motion {
    /// The largest obstacle speed (m/s): one that outruns a fish ten times over.
    pub const SPEED: f64 = 100.0;
    /// The largest |x|, |y| of a waypoint or a bound (m), as the path's waypoints.
    pub const COORDINATE: f64 = 1e4;

    /// Checks a patrol's polyline: at least two points, each finite with |x|, |y| <=
    /// [`Motion::COORDINATE`], not all the same; errors name `field` (its `waypoints`).
    pub fn check_waypoints(waypoints: &[[f64; 2]], field: &str) -> Result<()> {
        if waypoints.len() < 2 {
            return Err(Error::config(
                field,
                format!("must hold at least 2 points [x, y], got {}", waypoints.len()),
            ));
        }
        let bad = |p: &[f64; 2]| !p.iter().all(|x| x.is_finite() && x.abs() <= Self::COORDINATE);
        if let Some(i) = waypoints.iter().position(bad) {
            return Err(Error::config(
                field,
                format!(
                    "point {i} must be finite with |x|, |y| <= {} m, got {}",
                    num(Self::COORDINATE),
                    Nums(&waypoints[i])
                ),
            ));
        }
        if polyline_length(waypoints, true) == 0.0 {
            return Err(Error::config(field, "must not all be the same point"));
        }
        Ok(())
    }

    /// Whether the centre never moves.
    pub fn is_static(&self) -> bool {
        match self {
            Motion::Static => true,
            Motion::Linear { velocity, .. } => *velocity == [0.0, 0.0],
            Motion::Patrol { speed, .. } => *speed == 0.0,
        }
    }

    /// (centre, velocity) at time `t` ≥ 0 (s) of an obstacle whose centre was `start` at 0.
    pub fn at(&self, start: [f64; 2], t: f64) -> ([f64; 2], [f64; 2]) {
        match self {
            Motion::Static => (start, [0.0, 0.0]),
            Motion::Linear { velocity, bounds: None } => {
                ([start[0] + velocity[0] * t, start[1] + velocity[1] * t], *velocity)
            }
            Motion::Linear { velocity, bounds: Some(b) } => {
                let (x, vx) = reflected(start[0], velocity[0], t, b[0], b[2]);
                let (y, vy) = reflected(start[1], velocity[1], t, b[1], b[3]);
                ([x, y], [vx, vy])
            }
            Motion::Patrol { waypoints, speed, looped } => patrol_at(waypoints, *speed, *looped, t),
        }
    }

    /// Checks the motion of `obstacles[index]`, whose centre at t = 0 is `start`: finite
    /// numbers in range, a start inside the bounds, a patrol starting at its first waypoint.
    pub fn validate(&self, start: [f64; 2], index: usize) -> Result<()> {
        let field = format!("obstacles[{index}]");
        let coordinate = |p: &[f64]| p.iter().all(|x| x.is_finite() && x.abs() <= Self::COORDINATE);
        match self {
            Motion::Static => Ok(()),
            Motion::Linear { velocity, bounds } => {
                if !velocity.iter().all(|v| v.is_finite() && v.abs() <= Self::SPEED) {
                    return Err(Error::config(
                        field,
                        format!(
                            "velocity must be finite with |vx|, |vy| <= {} m/s, got {velocity:?}",
                            Self::SPEED
                        ),
                    ));
                }
                let Some(b) = bounds else { return Ok(()) };
                let inside =
                    start[0] >= b[0] && start[0] <= b[2] && start[1] >= b[1] && start[1] <= b[3];
                if !coordinate(b) || b[0] > b[2] || b[1] > b[3] || !inside {
                    return Err(Error::config(
                        field,
                        format!(
                            "bounds must be [x_min, y_min, x_max, y_max] with min <= max, \
                             |x|, |y| <= {} m, containing the position {start:?}, got {b:?}",
                            Self::COORDINATE
                        ),
                    ));
                }
                Ok(())
            }
            Motion::Patrol { waypoints, speed, .. } => {
                Self::check_waypoints(waypoints, &format!("{field}.waypoints"))?;
                if waypoints[0] != start {
                    return Err(Error::config(
                        field,
                        format!(
                            "a patrol starts at its first waypoint {:?}, got {start:?}",
                            waypoints[0]
                        ),
                    ));
                }
                if !speed.is_finite() || !(0.0..=Self::SPEED).contains(speed) {
                    return Err(Error::config(
                        field,
                        format!(
                            "speed must be in [0, {}] m/s, got {}",
                            num(Self::SPEED),
                            num(*speed)
                        ),
                    ));
                }
                Ok(())
            }
        }
    }
}

/// One axis of a motion reflected inside [low, high]: (position, velocity) at `t` from `x0`
/// at speed `v`. The unfolded coordinate runs on a circle of length 2 (high − low).
fn reflected(x0: f64, v: f64, t: f64, low: f64, high: f64) -> (f64, f64) {
    let width = high - low;
    if width <= 0.0 || v == 0.0 {
        return (x0.clamp(low, high), if width <= 0.0 { 0.0 } else { v });
    }
    let unfolded = (x0 - low + v * t).rem_euclid(2.0 * width);
    if unfolded <= width {
        (low + unfolded, v)
    } else {
        (low + 2.0 * width - unfolded, -v)
    }
}

/// Length of the polyline (m), closed by its last-to-first segment if `looped`.
fn polyline_length(points: &[[f64; 2]], looped: bool) -> f64 {
    let open: f64 = points.windows(2).map(|w| distance(w[0], w[1])).sum();
    match (looped, points.first(), points.last()) {
        (true, Some(first), Some(last)) => open + distance(*last, *first),
        _ => open,
    }
}

/// ‖b − a‖ (m), written as [`Obstacle::centre_distance`] is, so the placement's tests
/// compare the same bits they always compared.
fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    (dx * dx + dy * dy).sqrt()
}

/// (position, velocity) of a patrol at time `t`: `speed · t` along the polyline, wrapped
/// round a loop, folded back and forth along an open one. No allocation: the segments are
/// walked in place (a patrol has a handful of waypoints).
fn patrol_at(points: &[[f64; 2]], speed: f64, looped: bool, t: f64) -> ([f64; 2], [f64; 2]) {
    let length = polyline_length(points, looped);
    if length <= 0.0 || speed == 0.0 || !t.is_finite() {
        return (points[0], [0.0, 0.0]);
    }
    let travelled = speed * t.max(0.0);
    let (mut along, forward) = if looped {
        (travelled.rem_euclid(length), true)
    } else {
        let folded = travelled.rem_euclid(2.0 * length);
        if folded <= length {
            (folded, true)
        } else {
            (2.0 * length - folded, false)
        }
    };
    let n = points.len();
    let segments = if looped { n } else { n - 1 };
    for i in 0..segments {
        let (a, b) = (points[i], points[(i + 1) % n]);
        let l = distance(a, b);
        if along <= l || i + 1 == segments {
            if l == 0.0 {
                continue;
            }
            let f = (along / l).min(1.0);
            let direction = [(b[0] - a[0]) / l, (b[1] - a[1]) / l];
            let sign = if forward { speed } else { -speed };
            return (
                [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])],
                [sign * direction[0], sign * direction[1]],
            );
        }
        along -= l;
    }
    // Only zero-length final segments remain: the polyline's end.
    let end = if looped { points[0] } else { points[n - 1] };
    (end, [0.0, 0.0])
}

/// Keeps `nearest` sorted by distance while offering it obstacle `index` at `distance`: the
/// k nearest of a stream in a fixed array (k = `nearest.len()`), without allocating. Start
/// from `[(f64::INFINITY, usize::MAX); k]`; unfilled slots keep `usize::MAX`.
#[inline]
pub fn insert_nearest(nearest: &mut [(f64, usize)], distance: f64, index: usize) {
    // A compare-and-swap pass instead of a search and shift: no data-dependent branch (the
    // batch sees random distances), the same result, ties kept in arrival order.
    let mut carried = (distance, index);
    let mut inserted = false;
    for slot in nearest.iter_mut() {
        // Once inserted, every later entry moves one slot down and the last one falls out.
        let take = inserted | (carried.0 < slot.0);
        inserted = take;
        let kept = *slot;
        *slot = if take { carried } else { kept };
        carried = if take { kept } else { carried };
    }
}

/// How random obstacles are placed near a track (`RandomTrack-v0`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RandomObstacleConfig {
    /// Number of obstacles drawn per track, uniformly in `[min_count, max_count]`. Default 0..=3.
    pub min_count: usize,
    /// See `min_count`. Default 3.
    pub max_count: usize,
    /// Radius range (m). Default 0.1–0.3 m.
    pub radius_range: [f64; 2],
    /// Largest distance of a centre from the path (m); centres straddle the path. Default 0.3 m.
    pub max_offset: f64,
    /// No obstacle centre within this arc length of the start (m). Default 1.5 m.
    pub clear_start: f64,
    /// Minimum gap between two obstacles' circles (m). Default 1.0 m.
    pub min_gap: f64,
    /// Speed range of the obstacles (m/s); [0, 0] (the default): at rest. A moving one
    /// crosses the track at its drawn point, within [`RandomObstacleConfig::CROSSING_JITTER`]
    /// of the time the reference passes there, at up to 45° off the path's normal.
    pub speed_range: [f64; 2],
}

impl Default for RandomObstacleConfig {
    fn default() -> Self {
        RandomObstacleConfig {
            min_count: 0,
            max_count: 3,
            radius_range: [0.1, 0.3],
            max_offset: 0.3,
            clear_start: 1.5,
            min_gap: 1.0,
            speed_range: [0.0, 0.0],
        }
    }
}

impl RandomObstacleConfig {
    /// Allowed obstacle counts per track.
    pub const COUNT: Range = Range::closed(0.0, 32.0);
    /// Allowed radii (m).
    pub const RADIUS: Range = Range::open_closed(0.0, 5.0);
    /// Allowed speeds of random obstacles (m/s).
    pub const SPEED: Range = Range::closed(0.0, 10.0);
    /// A moving obstacle meets the track within this time of the reference (s).
    pub const CROSSING_JITTER: f64 = 1.0;

    /// Whether the drawn obstacles move.
    pub fn moving(&self) -> bool {
        self.speed_range[1] > 0.0
    }

    /// Validates every field, naming it.
    pub fn validate(&self) -> Result<()> {
        if self.min_count > self.max_count || !Self::COUNT.contains(self.max_count as f64) {
            return Err(Error::config(
                "obstacle_count",
                format!(
                    "must satisfy 0 <= min <= max <= 32, got ({}, {})",
                    self.min_count, self.max_count
                ),
            ));
        }
        let [lo, hi] = self.radius_range;
        if !(Self::RADIUS.contains(lo) && Self::RADIUS.contains(hi) && lo <= hi) {
            return Err(Error::config(
                "obstacle_radius_range",
                format!("must satisfy 0 < min <= max <= 5 m, got ({lo}, {hi})"),
            ));
        }
        crate::error::check_range("obstacle_max_offset", self.max_offset, 0.0, 10.0, "m")?;
        crate::error::check_range("obstacle_clear_start", self.clear_start, 0.0, 1e3, "m")?;
        crate::error::check_range("obstacle_min_gap", self.min_gap, 0.0, 10.0, "m")?;
        let [lo, hi] = self.speed_range;
        if !(Self::SPEED.contains(lo) && Self::SPEED.contains(hi) && lo <= hi) {
            return Err(Error::config(
                "obstacle_speed_range",
                format!("must satisfy 0 <= min <= max <= 10 m/s, got ({lo}, {hi})"),
            ));
        }
        Ok(())
    }

    /// Draws obstacles near `path`, away from its start and from each other, each with its
    /// motion (at rest unless `speed_range` says otherwise; `timing` times the crossings). A
    /// draw that cannot be placed after a bounded number of attempts is skipped, so fewer may
    /// come back. Obstacles at rest draw exactly what they always drew.
    pub fn sample<R: Rng + ?Sized>(
        &self,
        rng: &mut R,
        path: &Path,
        timing: &Timing,
    ) -> Vec<(Obstacle, Motion)> {
        let count = rng.random_range(self.min_count..=self.max_count);
        let mut obstacles: Vec<(Obstacle, Motion)> = Vec::with_capacity(count);
        // Where each obstacle meets the track (its centre for one at rest).
        let mut crossings: Vec<[f64; 2]> = Vec::with_capacity(count);
        let usable = path.length() - self.clear_start;
        if usable <= 0.0 {
            return obstacles;
        }
        for _ in 0..count {
            for _attempt in 0..32 {
                let s = self.clear_start + rng.random::<f64>() * usable;
                let offset = (2.0 * rng.random::<f64>() - 1.0) * self.max_offset;
                let radius = self.radius_range[0]
                    + rng.random::<f64>() * (self.radius_range[1] - self.radius_range[0]);
                let p = path.at(s);
                let (sin, cos) = p.heading.sin_cos();
                let crossing = [p.position[0] - sin * offset, p.position[1] + cos * offset];
                let (centre, motion) = if self.moving() {
                    let [lo, hi] = self.speed_range;
                    let speed = lo + rng.random::<f64>() * (hi - lo);
                    // Across the path: its normal, turned up to 45° either way, from either side.
                    let side = if rng.random::<bool>() { 1.0 } else { -1.0 };
                    let angle = p.heading
                        + side * std::f64::consts::FRAC_PI_2
                        + (2.0 * rng.random::<f64>() - 1.0) * std::f64::consts::FRAC_PI_4;
                    let jitter = (2.0 * rng.random::<f64>() - 1.0) * Self::CROSSING_JITTER;
                    let meet = (timing.time_to_cover(s) + jitter).max(0.0);
                    let velocity = [speed * angle.cos(), speed * angle.sin()];
                    let start =
                        [crossing[0] - velocity[0] * meet, crossing[1] - velocity[1] * meet];
                    (start, Motion::Linear { velocity, bounds: None })
                } else {
                    (crossing, Motion::Static)
                };
                let candidate = Obstacle { centre, radius };
                let start = path.start().position;
                let clear_of_start = candidate.centre_distance(start) > self.clear_start + radius;
                let clear_of_others = obstacles
                    .iter()
                    .zip(&crossings)
                    .all(|((o, _), c)| distance(*c, crossing) > o.radius + radius + self.min_gap);
                if clear_of_start && clear_of_others {
                    obstacles.push((candidate, motion));
                    crossings.push(crossing);
                    break;
                }
            }
        }
        obstacles
    }
}

/// The `obstacles` keyword's items ([`ObstacleItem`], the schema's row-or-dict) read as
/// obstacles and written back.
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
                // Checked here, before the first point becomes the centre the obstacle checks.
                Motion::check_waypoints(&waypoints, &at("waypoints"))?;
                let speed = speed
                    .ok_or_else(|| Error::config(at("speed"), "is required with `waypoints`"))?
                    .real(&at("speed"))?;
                let looped = looped.map(|l| l.bool(&at("loop"))).transpose()?.unwrap_or(false);
                let centre = waypoints[0];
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
    pub(crate) fn of(obstacle: &Obstacle, motion: &Motion) -> Self {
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

#[cfg(test)]
mod tests {
    use super::insert_nearest;
    use rand::{RngExt, SeedableRng};

    /// The search-and-shift insertion `insert_nearest` replaced.
    fn shifted(nearest: &mut [(f64, usize)], distance: f64, index: usize) {
        let Some(last) = nearest.len().checked_sub(1) else { return };
        if distance < nearest[last].0 {
            let mut j = last;
            while j > 0 && nearest[j - 1].0 > distance {
                nearest[j] = nearest[j - 1];
                j -= 1;
            }
            nearest[j] = (distance, index);
        }
    }

    #[test]
    fn same_as_search_and_shift_with_ties_nan_and_infinities() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        // Few distinct values, so ties are common.
        let values = [0.0, -0.0, 0.5, 1.0, 1.0, 2.0, -1.0, f64::INFINITY, f64::NAN];
        for _ in 0..20_000 {
            let k = rng.random_range(0..5usize);
            let (mut a, mut b) =
                (vec![(f64::INFINITY, usize::MAX); k], vec![(f64::INFINITY, usize::MAX); k]);
            for index in 0..rng.random_range(0..8usize) {
                let d = values[rng.random_range(0..values.len())];
                insert_nearest(&mut a, d, index);
                shifted(&mut b, d, index);
                let same =
                    a.iter().zip(&b).all(|(x, y)| x.0.to_bits() == y.0.to_bits() && x.1 == y.1);
                assert!(same, "{a:?} vs {b:?}");
            }
        }
    }
}
