//! What the fish senses: the obstacles within the sensing range (with their velocities),
//! the current at the fish and the measured state (the water's observation noise), and the
//! per-obstacle info block written from them.

use super::*;

/// Whether an obstacle of `radius` whose centre is `distance` from the fish is within the
/// sensing `range` (m): its circle comes that close. NaN is never sensed.
#[inline]
pub(super) fn is_sensed(distance: f64, radius: f64, range: f64) -> bool {
    distance - radius <= range
}

/// The obstacles within the sensing range and their velocities (empty when none moves).
#[derive(Debug, Clone, Default)]
pub(super) struct Sensed {
    pub(super) obstacles: Vec<Obstacle>,
    pub(super) velocities: Vec<[f64; 2]>,
}

impl FishEnv {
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
    pub(super) fn write_moving_obstacle_info(&self, out: &mut [f64], width: usize) {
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

    /// The current at the fish and the measured state, from the true state (draws the
    /// measurement noise, if any, from the env's generator).
    pub(super) fn sense(&mut self) {
        let sensed = (&mut self.rng, &mut self.measured, &mut self.current);
        Self::sense_into(&self.state, &self.water, sensed);
    }

    /// [`FishEnv::sense`] on the fields it touches (a step holds the scenario borrowed).
    pub(super) fn sense_into(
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
}
