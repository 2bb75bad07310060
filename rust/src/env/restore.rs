//! What a restored env must satisfy. [`FishEnv::validate`] holds a decoded snapshot to the
//! invariants `new`, `reset` and `step` keep: a valid config, a scenario that config builds
//! on a valid path, counters and arc lengths in range, the cached heading consistent with
//! the state. [`Restore`] then rebuilds what the snapshot does not hold: the fixed path, the
//! reference table, the one shared config and the trail's capacity.

use std::sync::Arc;

use super::pool::TrackPool;
use super::reference::ReferenceTable;
use super::{FishEnv, TRAIL_CAPACITY};
use crate::error::{num, Error, Result};
use crate::model::PSI;
use crate::obstacles::{Motion, Obstacle};
use crate::scenario::{PathSpec, Scenario};
use crate::snapshot::Restore;

/// `field` named inside `outer` ("path" inside "scenario": "scenario.path").
fn within(outer: &str) -> impl Fn(&str) -> String + '_ {
    move |field| format!("{outer}.{field}")
}

/// Checks that `scenario` is one its config builds: a valid path; the config's obstacles,
/// then at most as many drawn ones as its random obstacles allow, each valid, with the
/// motions the config gives (a drawn one's valid); and every number `Scenario::on_path`
/// derives (model, plant, timing, start, step limit) as it derives them on this path. The
/// centres and velocities of moving obstacles are not checked: restore recomputes them.
fn validate_scenario(scenario: &Scenario) -> Result<()> {
    let config = &scenario.config;
    scenario.path.validate().map_err(|e| e.rename_fields(within("path")))?;
    let (fixed, slots) = (config.obstacles.len(), config.obstacle_slots());
    let obstacles = &scenario.obstacles;
    let moves = |i: usize| scenario.moving.iter().any(|m| m.index == i);
    let as_configured = obstacles.len() >= fixed
        && config
            .obstacles
            .iter()
            .zip(obstacles)
            .enumerate()
            .all(|(i, (c, o))| c.radius == o.radius && (c.centre == o.centre || moves(i)));
    if obstacles.len() > slots || !as_configured {
        return Err(Error::config(
            "obstacles",
            format!(
                "must be the config's {fixed} obstacles, then at most {} drawn ones, got {} \
                 obstacles",
                slots - fixed,
                obstacles.len()
            ),
        ));
    }
    for (i, obstacle) in obstacles.iter().enumerate() {
        obstacle.validate(i)?;
    }
    let mut extra = Vec::with_capacity(obstacles.len() - fixed);
    for (i, o) in obstacles.iter().enumerate().skip(fixed) {
        match scenario.moving.iter().find(|m| m.index == i) {
            Some(m) => {
                m.motion.validate(m.start, i).map_err(|e| e.rename_fields(|_| "moving".into()))?;
                extra.push((Obstacle { centre: m.start, radius: o.radius }, m.motion.clone()));
            }
            None => extra.push((*o, Motion::Static)),
        }
    }
    if let Some(slot) = &scenario.slot {
        slot.validate().map_err(|e| e.rename_fields(within("slot")))?;
        if *slot.path != *scenario.path {
            return Err(Error::config("path", "must be the formation slot's path"));
        }
    }
    let built = Scenario::on_path(config, Arc::clone(&scenario.path), extra)?;
    if built.moving != scenario.moving {
        return Err(Error::config(
            "moving",
            "must be the config's moving obstacles, then the drawn ones that move, in order",
        ));
    }
    let derived = [
        ("model", format!("{:?}", built.model), built.model == scenario.model),
        ("plant", format!("{:?}", built.plant), built.plant == scenario.plant),
        ("timing", format!("{:?}", built.timing), built.timing == scenario.timing),
        // A slot's start and step limit are its school's, carried from the school's path.
        (
            "start",
            format!("{:?}", built.start.as_slice()),
            built.start == scenario.start || scenario.slot.is_some(),
        ),
        (
            "max_episode_steps",
            built.max_episode_steps.to_string(),
            built.max_episode_steps == scenario.max_episode_steps || scenario.slot.is_some(),
        ),
    ];
    match derived.into_iter().find(|(_, _, same)| !same) {
        Some((field, expected, _)) => Err(Error::config(
            field,
            format!("must be what the config gives on this path, {expected}"),
        )),
        None => Ok(()),
    }
}

impl FishEnv {
    /// Checks the invariants `new`, `reset` and `step` keep (a restored env is held to them),
    /// each error naming its field: the config's validation; a finite state with its heading's
    /// sine and cosine, a finite non-negative time, finite arc lengths, a trail of at most
    /// its capacity; after a reset, a scenario its config builds, the projection within the
    /// path, the step count below the step limit while the episode runs, the safety
    /// violations at most the steps, one obstacle distance per slot.
    pub fn validate(&self) -> Result<()> {
        self.config.validate()?;
        self.water.validate()?;
        let state = &self.state;
        if !state.iter().all(|x| x.is_finite()) {
            return Err(Error::config(
                "state",
                format!("must be finite, got {:?}", state.as_slice()),
            ));
        }
        // Every evaluate keeps (sin ψ, cos ψ) of the state for the next Euler step.
        if self.heading_trig != state[PSI].sin_cos() {
            return Err(Error::config(
                "heading_trig",
                format!(
                    "must be the sine and cosine of ψ = {}, got {:?}",
                    num(state[PSI]),
                    self.heading_trig
                ),
            ));
        }
        if !(self.time.is_finite() && self.time >= 0.0) {
            return Err(Error::config(
                "time",
                format!("must be finite and non-negative, got {} s", num(self.time)),
            ));
        }
        for (field, value) in [("s_projected", self.s_projected), ("s_travelled", self.s_travelled)]
        {
            if !value.is_finite() {
                return Err(Error::config(field, format!("must be finite, got {} m", num(value))));
            }
        }
        if let Some(trail) = self.trail.as_ref().filter(|t| t.len() > TRAIL_CAPACITY) {
            return Err(Error::config(
                "trail",
                format!("must hold at most {TRAIL_CAPACITY} positions, got {}", trail.len()),
            ));
        }
        let Some(scenario) = &self.scenario else {
            // Before the first reset, which sets everything else.
            if self.last_info.is_some() || self.start_projection.is_some() || self.track.is_some() {
                return Err(Error::config(
                    "last_info",
                    "an env before its first reset has no step info, no start projection and no \
                     pool track",
                ));
            }
            return Ok(());
        };
        if *scenario.config != *self.config {
            return Err(Error::config("scenario.config", "must be the env's config"));
        }
        let pool = match &self.config.path {
            PathSpec::Random(track) => track.num_tracks,
            _ => None,
        };
        match (pool, self.track()) {
            (None, None) => {}
            (Some(n), Some(i)) if i < n => {}
            (Some(n), track) => {
                return Err(Error::config(
                    "track",
                    format!("must be one of the pool's {n} tracks, 0 to {}, got {track:?}", n - 1),
                ))
            }
            (None, Some(i)) => {
                return Err(Error::config(
                    "track",
                    format!("must be unset without a track pool (num_tracks), got {i}"),
                ))
            }
        }
        validate_scenario(scenario).map_err(|e| e.rename_fields(within("scenario")))?;
        let (length, closed) = (scenario.path.length(), scenario.path.is_closed());
        // A projection lies in [0, length]; a closed path's end is its start, s = 0.
        let s = self.s_projected;
        if !(s >= 0.0 && (s < length || (!closed && s == length))) {
            let end = if closed { ')' } else { ']' };
            return Err(Error::config(
                "s_projected",
                format!("must be in [0, {}{end} m (the path), got {} m", num(length), num(s)),
            ));
        }
        let fixed = !matches!(self.config.path, PathSpec::Random(_));
        if let Some(start) = self.start_projection {
            if !(fixed && (0.0..=length).contains(&start)) {
                return Err(Error::config(
                    "start_projection",
                    format!(
                        "must be unset or, on a fixed path, in [0, {}] m, got {} m",
                        num(length),
                        num(start)
                    ),
                ));
            }
        }
        let Some(info) = &self.last_info else {
            return Err(Error::config("last_info", "must be set after a reset"));
        };
        // A running episode ends at its step limit. Past an end the env counts on (Gymnasium
        // lets a caller step on); the bound keeps the counters from overflowing.
        let (limit, steps) = (scenario.max_episode_steps, self.steps);
        let (below, when) = match info.end_reason {
            None => (limit, "the step limit, while the episode runs"),
            Some(_) => (u32::MAX as usize, "2^32 - 1, after the episode's end"),
        };
        if steps >= below {
            return Err(Error::config(
                "steps",
                format!("must be below {below} ({when}), got {steps}"),
            ));
        }
        if self.safety_violations as usize > self.steps {
            return Err(Error::config(
                "safety_violations",
                format!("must be at most the {} steps, got {}", self.steps, self.safety_violations),
            ));
        }
        let count = scenario.obstacles.len();
        if let Some(bad) = self.nearest.iter().find(|&&i| i >= count && i != usize::MAX) {
            return Err(Error::config(
                "nearest",
                format!("must index the {count} obstacles or mark an empty slot, got {bad}"),
            ));
        }
        let slots = self.config.obstacle_slots();
        if self.obstacle_distances.len() != slots {
            return Err(Error::config(
                "obstacle_distances",
                format!(
                    "must have one entry per obstacle slot ({slots}), got {}",
                    self.obstacle_distances.len()
                ),
            ));
        }
        Ok(())
    }
}

impl Restore for FishEnv {
    fn restore(&mut self) -> Result<()> {
        self.validate()?;
        // The pool is rebuilt from the config (or found alive for it); the episode's track is
        // its slot's, shared again, once the snapshot's copy is found to be that very track.
        self.pool = TrackPool::of(&self.config);
        if let (Some(pool), Some(scenario)) = (&self.pool, &mut self.scenario) {
            let index = self.track.map(usize::from).expect("validate: a pool env names its track");
            let built = pool.track(index)?;
            if *built.path != *scenario.path {
                return Err(Error::config(
                    "scenario.path",
                    format!("must be track {index} of the pool (num_tracks, track_seed)"),
                ));
            }
            scenario.path = Arc::clone(&built.path);
            self.reference_table = Some(Arc::clone(&built.table));
        }
        if let Some(scenario) = &mut self.scenario {
            // One config shared by the env and its scenario, as `new` shares it (a snapshot
            // holds two equal copies).
            scenario.config = Arc::clone(&self.config);
            // Moving obstacles are where their motions have them at the env's time.
            scenario.obstacle_velocities.clear();
            if !scenario.moving.is_empty() {
                scenario.obstacle_velocities.resize(scenario.obstacles.len(), [0.0, 0.0]);
            }
            scenario.move_obstacles(self.time);
        }
        self.sense_obstacles();
        // A fixed path is taken from the restored scenario, or rebuilt from the config before
        // a first reset; its reference table is rebuilt from either.
        self.fixed_path = match &self.scenario {
            Some(sc) if !matches!(self.config.path, PathSpec::Random(_)) && sc.slot.is_none() => {
                Some(sc.path.clone())
            }
            _ => self.config.fixed_path()?.map(Arc::new),
        };
        if let Some(path) = &self.fixed_path {
            let table = match &self.scenario {
                Some(scenario) => ReferenceTable::new(scenario),
                None => ReferenceTable::new(&Scenario::on_path(
                    &self.config,
                    Arc::clone(path),
                    Vec::new(),
                )?),
            };
            self.reference_table = Some(Arc::new(table));
        }
        if let Some(trail) = &mut self.trail {
            trail.reserve(TRAIL_CAPACITY.saturating_sub(trail.len()));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::env::OBS_DIM;
    use crate::obstacles::Obstacle;
    use crate::scenario::ScenarioConfig;

    use crate::error::field_of;

    /// A CircleObstacles env 40 steps into an episode.
    fn stepped() -> FishEnv {
        let mut env = FishEnv::new(ScenarioConfig::circle_obstacles()).unwrap();
        env.reset(Some(3)).unwrap();
        let mut obs = [0.0f32; OBS_DIM];
        for _ in 0..40 {
            env.step([0.4, -0.2], &mut obs).unwrap();
        }
        env
    }

    #[test]
    fn envs_keep_their_invariants_before_during_after_and_past_episodes() {
        let mut obs = [0.0f32; OBS_DIM];
        for name in ["SCurve", "Cloverleaf", "CircleObstacles", "Track", "RandomTrack"] {
            let mut config = ScenarioConfig::preset(name).unwrap();
            config.max_episode_steps = Some(150);
            let mut env = FishEnv::new(config).unwrap();
            env.validate().unwrap();
            env.record_trail(true);
            env.reset(Some(1)).unwrap();
            // Through the episode's end and 20 steps past it (Gymnasium lets a caller step on).
            for k in 0..170 {
                env.step([0.5, 0.1], &mut obs).unwrap();
                env.validate().unwrap_or_else(|e| panic!("{name} after {k} steps: {e}"));
            }
            assert!(env.last_info().unwrap().end_reason.is_some(), "{name}");
        }
    }

    #[test]
    fn broken_invariants_are_refused_naming_the_field() {
        let broken = |change: &dyn Fn(&mut FishEnv)| {
            let mut env = stepped();
            change(&mut env);
            field_of(env.validate())
        };
        assert_eq!(broken(&|e| e.state[0] = f64::NAN), "state");
        assert_eq!(broken(&|e| e.heading_trig.0 += 1e-12), "heading_trig");
        assert_eq!(broken(&|e| e.time = -1.0), "time");
        assert_eq!(broken(&|e| e.s_travelled = f64::INFINITY), "s_travelled");
        assert_eq!(broken(&|e| e.s_projected = -0.1), "s_projected");
        // A loop's end is its start, s = 0.
        assert_eq!(broken(&|e| e.s_projected = e.scenario().unwrap().path.length()), "s_projected");
        assert_eq!(broken(&|e| e.steps = e.scenario().unwrap().max_episode_steps), "steps");
        assert_eq!(broken(&|e| e.safety_violations = 41), "safety_violations");
        assert_eq!(broken(&|e| e.obstacle_distances.truncate(1)), "obstacle_distances");
        assert_eq!(broken(&|e| e.start_projection = Some(-1.0)), "start_projection");
        assert_eq!(broken(&|e| e.last_info = None), "last_info");
        assert_eq!(
            broken(&|e| e.trail = Some(Box::new(vec![[0.0; 2]; TRAIL_CAPACITY + 1].into()))),
            "trail"
        );
        let scenario =
            |change: &dyn Fn(&mut Scenario)| broken(&|e| change(e.scenario.as_mut().unwrap()));
        assert_eq!(scenario(&|s| s.start[0] = 1.0), "scenario.start");
        assert_eq!(scenario(&|s| s.max_episode_steps += 1), "scenario.max_episode_steps");
        assert_eq!(scenario(&|s| s.timing.speed = 0.7), "scenario.timing");
        assert_eq!(scenario(&|s| s.model.yaw_regularisation = 1.0), "scenario.model");
        assert_eq!(scenario(&|s| s.obstacles[1].radius = 0.3), "scenario.obstacles");
        // Only random tracks draw obstacles, so none may follow the config's.
        let extra = Obstacle { centre: [0.0, 0.0], radius: 0.1 };
        assert_eq!(scenario(&|s| s.obstacles.push(extra)), "scenario.obstacles");
        let mut other = ScenarioConfig::circle_obstacles();
        other.dt = 0.02;
        assert_eq!(scenario(&|s| s.config = Arc::new(other.clone())), "scenario.config");
    }

    #[test]
    fn drawn_obstacles_are_checked_one_by_one() {
        let mut env = FishEnv::new(ScenarioConfig::random_track()).unwrap();
        // A seed whose track has drawn obstacles.
        let seed = (0..50).find(|&s| {
            env.reset(Some(s)).unwrap();
            !env.scenario().unwrap().obstacles.is_empty()
        });
        assert!(seed.is_some());
        env.validate().unwrap();
        env.scenario.as_mut().unwrap().obstacles[0].radius = f64::NAN;
        assert_eq!(field_of(env.validate()), "scenario.obstacles[0]");
    }

    #[test]
    fn a_pool_env_restores_onto_its_own_track_of_the_pool_only() {
        let mut config = ScenarioConfig::random_track();
        if let PathSpec::Random(track) = &mut config.path {
            track.num_tracks = Some(6);
        }
        let mut env = FishEnv::new(config).unwrap();
        env.reset(Some(1)).unwrap();
        let track = env.track.unwrap();
        let restored = FishEnv::from_snapshot(&env.snapshot()).unwrap();
        assert!(restored.shares_track_with(&env));
        assert!(Arc::ptr_eq(
            restored.reference_table.as_ref().unwrap(),
            env.reference_table.as_ref().unwrap()
        ));
        let damaged = |change: &dyn Fn(&mut FishEnv)| {
            let mut copy = env.clone();
            change(&mut copy);
            FishEnv::from_snapshot(&copy.snapshot()).unwrap_err().to_string()
        };
        // Another slot's index with this track: not that slot's track.
        let other = damaged(&|e| e.track = Some((track + 1) % 6));
        assert!(other.contains("`scenario.path`") && other.contains("of the pool"), "{other}");
        for bad in [Some(6), None] {
            let text = damaged(&|e| e.track = bad);
            assert!(text.contains("`track`") && text.contains("6 tracks"), "{text}");
        }
        // A scenario of an env without a pool names no track.
        let mut plain = FishEnv::new(ScenarioConfig::random_track()).unwrap();
        plain.reset(Some(1)).unwrap();
        plain.track = Some(0);
        assert_eq!(field_of(plain.validate()), "track");
    }
}
