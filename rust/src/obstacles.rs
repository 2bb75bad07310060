//! Circular obstacles: distances from the fish and seeded random placement near a track.

use crate::error::{Error, Range, Result};
use crate::path::Path;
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
                format!("radius must be in [0, 100] m, got {}", self.radius),
            ));
        }
        Ok(())
    }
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
        }
    }
}

impl RandomObstacleConfig {
    /// Allowed obstacle counts per track.
    pub const COUNT: Range = Range::closed(0.0, 32.0);
    /// Allowed radii (m).
    pub const RADIUS: Range = Range::open_closed(0.0, 5.0);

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
        Ok(())
    }

    /// Draws obstacles near `path`, away from its start and from each other. A draw that cannot
    /// be placed after a bounded number of attempts is skipped, so fewer may come back.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R, path: &Path) -> Vec<Obstacle> {
        let count = rng.random_range(self.min_count..=self.max_count);
        let mut obstacles: Vec<Obstacle> = Vec::with_capacity(count);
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
                let centre = [p.position[0] - sin * offset, p.position[1] + cos * offset];
                let candidate = Obstacle { centre, radius };
                let start = path.start().position;
                let clear_of_start = candidate.centre_distance(start) > self.clear_start + radius;
                let clear_of_others = obstacles
                    .iter()
                    .all(|o| o.centre_distance(centre) > o.radius + radius + self.min_gap);
                if clear_of_start && clear_of_others {
                    obstacles.push(candidate);
                    break;
                }
            }
        }
        obstacles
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
