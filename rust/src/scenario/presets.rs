//! The registered presets, one entry each in [`PRESETS`]: the name the core knows it by, the
//! id's version, the docs' description (the id table of docs/environment.md is generated
//! from it) and its constructor. `fishenv.ENV_IDS`, the Gymnasium registration and the
//! golden-hash test all follow this table, so a new id is one entry here (plus its recorded
//! golden hash, which tests/test_golden.py reports missing).

use super::{PathSpec, ScenarioConfig};
use crate::error::{Error, Result};
use crate::obstacles::{Motion, Obstacle, RandomObstacleConfig};
use crate::path::RandomTrackConfig;
use crate::water::WaterConfig;

/// One registered preset: `fishenv/{name}-v{version}`.
#[derive(Debug, Clone, Copy)]
pub struct Preset {
    /// The preset's name (the core's `FishEnvCore(preset)`; the id's stem).
    pub name: &'static str,
    /// The id's version: bumped whenever the id's observation, dynamics or reward changes
    /// (the old one is kept).
    pub version: u32,
    /// The reference path (docs' id table).
    pub reference: &'static str,
    /// The start state (docs' id table).
    pub start: &'static str,
    /// The obstacles (docs' id table).
    pub obstacles: &'static str,
    /// Builds the preset's config.
    pub build: fn() -> ScenarioConfig,
}

impl Preset {
    /// The Gymnasium id, `fishenv/{name}-v{version}`.
    pub fn id(&self) -> String {
        format!("fishenv/{}-v{}", self.name, self.version)
    }
}

/// Every registered preset, in the docs' order.
pub static PRESETS: &[Preset] = &[
    Preset {
        name: "SCurve",
        version: 0,
        reference: "S-curve (0, 5) → (10, 1.5)",
        start: "[0 0 π/2 0 5]",
        obstacles: "none",
        build: ScenarioConfig::s_curve,
    },
    Preset {
        name: "Cloverleaf",
        version: 0,
        reference: "four-leaf rose about (5, 5) through (10, 5)",
        start: "[0 0 π/2 10 5]",
        obstacles: "none",
        build: ScenarioConfig::cloverleaf,
    },
    Preset {
        name: "CircleObstacles",
        version: 0,
        reference: "circle, centre (5, 5), r = 3 m, counter-clockwise",
        start: "[0 0 π/2 8 5]",
        obstacles: "(5, 8, 0.2), (2, 5, 0.2), (5, 2, 0.2)",
        build: ScenarioConfig::circle_obstacles,
    },
    Preset {
        name: "Track",
        version: 0,
        reference: "cubic spline through `waypoints` (open or `closed`)",
        start: "at rest at the first waypoint, along the path",
        obstacles: "`obstacles`",
        build: ScenarioConfig::track,
    },
    Preset {
        name: "RandomTrack",
        version: 0,
        reference: "a new seeded random track at every reset",
        start: "at rest at its start",
        obstacles: "0–3 random, r 0.1–0.3 m",
        build: ScenarioConfig::random_track,
    },
    Preset {
        name: "RandomTrackCurrents",
        version: 0,
        reference: "`RandomTrack` in disturbed water, drawn at every reset (see \
                    [Water](#water-currents-turbulence-model-mismatch))",
        start: "at rest at its start",
        obstacles: "0–3 random, r 0.1–0.3 m",
        build: ScenarioConfig::random_track_currents,
    },
    Preset {
        name: "MovingObstacles",
        version: 0,
        reference: "the circle course of `CircleObstacles-v0` (see \
                    [Moving obstacles](#moving-obstacles-and-limited-sensing))",
        start: "[0 0 π/2 8 5]",
        obstacles: "its three, moving across the path",
        build: ScenarioConfig::moving_obstacles,
    },
    Preset {
        name: "RandomTrackMoving",
        version: 0,
        reference: "`RandomTrack` with obstacles crossing the track at 0.05–0.25 m/s, sensed \
                    within 2 m",
        start: "at rest at its start",
        obstacles: "0–3 random, r 0.1–0.3 m, moving",
        build: ScenarioConfig::random_track_moving,
    },
    Preset {
        name: "RandomTrackPool",
        version: 0,
        reference: "`RandomTrack` on a seeded pool of 200 tracks (`num_tracks=200`, \
                    `track_seed=0`; see [Track pools](#track-pools-num_tracks-track_seed))",
        start: "at rest at its start",
        obstacles: "0–3 random, r 0.1–0.3 m, drawn per reset",
        build: ScenarioConfig::random_track_pool,
    },
];

/// The registered preset called `name`.
pub fn find(name: &str) -> Option<&'static Preset> {
    PRESETS.iter().find(|p| p.name == name)
}

impl ScenarioConfig {
    /// The registered preset of that name ([`PRESETS`]); an unknown name is an error
    /// listing them.
    pub fn preset(name: &str) -> Result<Self> {
        match find(name) {
            Some(preset) => Ok((preset.build)()),
            None => {
                let names: Vec<&str> = PRESETS.iter().map(|p| p.name).collect();
                Err(Error::config(
                    "preset",
                    format!("unknown preset {name:?}; expected one of {}", names.join(", ")),
                ))
            }
        }
    }

    /// Paper section 4.1.1: S-curve, ζ₀ = [0 0 π/2 0 5], T = 0.02 s, no obstacles.
    pub fn s_curve() -> Self {
        let mut c = Self::base("SCurve", PathSpec::SCurve, 0.02);
        c.start = Some([0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0, 5.0]);
        c
    }

    /// Paper section 4.1.2: cloverleaf, ζ₀ = [0 0 π/2 10 5], T = 0.02 s, no obstacles.
    pub fn cloverleaf() -> Self {
        let mut c = Self::base("Cloverleaf", PathSpec::Cloverleaf, 0.02);
        c.start = Some([0.0, 0.0, std::f64::consts::FRAC_PI_2, 10.0, 5.0]);
        c
    }

    /// Paper section 4.2: circle of radius 3 m about (5, 5), counter-clockwise,
    /// ζ₀ = [0 0 π/2 8 5], T = 0.05 s, obstacles of radius 0.2 m at (5, 8), (2, 5), (5, 2),
    /// safety distance 0.3 m (centre to centre).
    pub fn circle_obstacles() -> Self {
        let mut c = Self::base(
            "CircleObstacles",
            PathSpec::Circle { centre: [5.0, 5.0], radius: 3.0 },
            0.05,
        );
        c.start = Some([0.0, 0.0, std::f64::consts::FRAC_PI_2, 8.0, 5.0]);
        c.obstacles = [[5.0, 8.0], [2.0, 5.0], [5.0, 2.0]]
            .into_iter()
            .map(|centre| Obstacle { centre, radius: 0.2 })
            .collect();
        c
    }

    /// The circle course with its three obstacles moving across the path
    /// (`MovingObstacles-v0`): the one at (5, 8) swings ±1 m along the radius at 0.2 m/s
    /// (bouncing in a box), the one at (2, 5) patrols 1 m either side of the path at
    /// 0.25 m/s, the one at (5, 2) drifts diagonally at 0.21 m/s inside a 2 m box. Each
    /// is on or near the path when the reference passes it. The fish observes their
    /// velocities, and its speed through the water is at most twice the reference speed
    /// (so a plan cannot sprint past them).
    pub fn moving_obstacles() -> Self {
        let mut c = Self::circle_obstacles();
        c.name = "MovingObstacles".to_string();
        c.obstacle_motions = vec![
            Motion::Linear { velocity: [0.0, 0.2], bounds: Some([5.0, 7.0, 5.0, 9.0]) },
            Motion::Patrol {
                waypoints: vec![[2.0, 5.0], [1.0, 5.0], [3.0, 5.0]],
                speed: 0.25,
                looped: false,
            },
            Motion::Linear { velocity: [0.05, 0.2], bounds: Some([4.0, 1.0, 6.0, 3.0]) },
        ];
        c.observe_obstacle_velocities = true;
        c.water.max_speed = Some(crate::water::Param::Fixed(2.0 * c.speed));
        c
    }

    /// A user's track through waypoints (`Track-v0`); the default waypoints are a gentle
    /// open curve, so that `make("fishenv/Track-v0")` alone works.
    pub fn track() -> Self {
        Self::base(
            "Track",
            PathSpec::Waypoints {
                points: vec![[0.0, 0.0], [3.0, 1.0], [6.0, 0.0], [9.0, 1.0]],
                closed: false,
            },
            0.05,
        )
    }

    /// A new seeded random track and obstacle field at every reset (`RandomTrack-v0`).
    pub fn random_track() -> Self {
        let mut c = Self::base("RandomTrack", PathSpec::Random(RandomTrackConfig::default()), 0.05);
        c.random_obstacles = Some(RandomObstacleConfig::default());
        c
    }

    /// `RandomTrack` on a seeded pool of 200 tracks (`RandomTrackPool-v0`; procgen's usual
    /// 200 training levels): each reset picks one of them with the env's generator and draws
    /// its obstacles as `RandomTrack` does; `track_seed` 0. The tracks are shared by every env
    /// of the config and built once each, so a reset costs what a fixed track's does.
    pub fn random_track_pool() -> Self {
        let mut c = Self::random_track();
        c.name = "RandomTrackPool".to_string();
        if let PathSpec::Random(track) = &mut c.path {
            track.num_tracks = Some(Self::POOL_TRACKS);
        }
        c
    }

    /// Tracks of the `RandomTrackPool` preset.
    pub const POOL_TRACKS: usize = 200;

    /// `RandomTrack` with moving obstacles and limited sensing (`RandomTrackMoving-v0`):
    /// each drawn obstacle crosses the track at 0.05–0.25 m/s (up to half the reference
    /// speed) about when the reference passes; the fish senses obstacles within 2 m, observes
    /// their velocities, and swims at most twice the reference speed through the water.
    pub fn random_track_moving() -> Self {
        let mut c = Self::random_track();
        c.name = "RandomTrackMoving".to_string();
        if let Some(r) = &mut c.random_obstacles {
            r.speed_range = [0.05, 0.25];
        }
        c.sensing_range = Some(2.0);
        c.observe_obstacle_velocities = true;
        c.water.max_speed = Some(crate::water::Param::Fixed(2.0 * c.speed));
        c
    }

    /// `RandomTrack` in disturbed water (`RandomTrackCurrents-v0`): at each reset a uniform
    /// current of 0–0.3 m/s from any direction, turbulence of 0–0.05 m/s (τ 1–5 s), damping,
    /// a lag of up to 50 ms, an actuator gain of 0.8–1.2 and a little measurement noise are
    /// drawn; the speed through the water is at most twice the reference speed.
    pub fn random_track_currents() -> Self {
        use crate::water::{CurrentSpec, GaussMarkovSpec, Param, UniformSpec};
        let mut c = Self::random_track();
        c.name = "RandomTrackCurrents".to_string();
        let pi = std::f64::consts::PI;
        c.water = WaterConfig {
            current: vec![
                CurrentSpec::Uniform(UniformSpec {
                    speed: Param::Uniform(0.0, 0.3),
                    direction: Param::Uniform(-pi, pi),
                }),
                CurrentSpec::GaussMarkov(GaussMarkovSpec {
                    intensity: Param::Uniform(0.0, 0.05),
                    time_constant: Param::Uniform(1.0, 5.0),
                }),
            ],
            damping: [Param::Uniform(0.0, 0.2), Param::Uniform(0.0, 0.3)],
            actuator_lag: Param::Uniform(0.0, 0.05),
            actuator_gain: Param::Uniform(0.8, 1.2),
            observation_noise: [
                Param::Uniform(0.0, 0.005),
                Param::Uniform(0.0, 0.005),
                Param::Uniform(0.0, 0.01),
            ],
            max_speed: Some(Param::Fixed(2.0 * c.speed)),
            observe_current: false,
        };
        c
    }
}
