//! The `Situation` an agent acts on: built by the env without allocating, its reference
//! queries equal to the env's, and buildable by hand, without an env, to the same actions.

use fishenv_core::agents::dwa::{Dwa, DwaConfig};
use fishenv_core::agents::nmpc::{Nmpc, NmpcConfig};
use fishenv_core::agents::pure_pursuit::{PurePursuit, PurePursuitConfig};
use fishenv_core::agents::situation::{Limits, Reference, Situation};
use fishenv_core::agents::Agent;
use fishenv_core::env::{FishEnv, OBS_DIM};
use fishenv_core::path::{Path, Timing};
use fishenv_core::scenario::ScenarioConfig;

use crate::{allocations_during, presets};

/// The reference's queries are the env's, bit for bit, over the whole episode and past it.
#[test]
fn reference_queries_match_the_env() {
    for config in presets() {
        let mut env = FishEnv::new(config).unwrap();
        env.reset(Some(1)).unwrap();
        let situation = env.situation().unwrap();
        let scenario = env.scenario().unwrap();
        let end = scenario.max_episode_steps as f64 * scenario.config.dt;
        for k in 0..=400 {
            let t = end * 1.2 * k as f64 / 400.0;
            assert_eq!(situation.reference.state_at(t), env.reference_state(t).unwrap());
            assert_eq!(situation.reference.arc_length_at(t), env.reference_arc_length(t));
        }
        assert_eq!(situation.reference.length(), scenario.path.length());
        assert_eq!(situation.reference.is_closed(), scenario.path.is_closed());
        for o in &scenario.obstacles {
            for margin in [0.0, 0.02] {
                assert_eq!(
                    situation.required_clearance(o, margin),
                    scenario.required_clearance(o, margin)
                );
            }
        }
        assert_eq!(situation.obstacles.len(), scenario.obstacles.len());
        assert!(situation.sensed_obstacles().all(|o| o.velocity == [0.0, 0.0]));
    }
}

/// Building the situation of a step allocates nothing.
#[test]
fn the_situation_of_a_step_allocates_nothing() {
    for config in presets() {
        let mut env = FishEnv::new(config).unwrap();
        env.reset(Some(0)).unwrap();
        let mut sum = 0.0;
        let count = allocations_during(|| {
            for _ in 0..100 {
                let s = env.situation().unwrap();
                sum += s.time + s.reference.progress + s.obstacles.len() as f64;
            }
        });
        assert_eq!(count, 0, "{sum}");
    }
}

/// A situation built by hand from the scenario's parts (its own path, timing, obstacles,
/// limits and model, the env only measuring the state) gives every agent the actions the
/// env's situation gives it, bit for bit.
#[test]
fn a_hand_built_situation_gives_the_same_actions_as_the_env() {
    let config = ScenarioConfig::circle_obstacles();
    let PathSpecCircle { centre, radius } = circle(&config);
    let path = Path::circle(centre, radius).unwrap();
    let timing = Timing::new(config.speed, config.speed_ramp).unwrap();
    let obstacles = config.obstacles.clone();
    let limits = Limits {
        max_acceleration: config.max_acceleration,
        safety_distance: config.safety_distance,
        body_radius: config.body_radius,
        dt: config.dt,
        max_speed: None,
        sensing_range: None,
    };
    let model = config.model();
    let integrator = config.integrator;
    let agents = || -> Vec<Box<dyn Agent>> {
        vec![
            Box::new(PurePursuit::new(PurePursuitConfig::default()).unwrap()),
            Box::new(Dwa::new(DwaConfig::default()).unwrap()),
            Box::new(Nmpc::new(NmpcConfig::default()).unwrap()),
        ]
    };
    let (mut via_env, mut by_hand) = (agents(), agents());
    let mut env = FishEnv::new(config.clone()).unwrap();
    env.reset(Some(0)).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    for step in 0..150 {
        // The measurements: state, clock, and where the fish stands on the path.
        let hand = Situation {
            state: *env.state(),
            time: env.time(),
            reference: Reference {
                path: &path,
                timing: &timing,
                path_arc_length: env.path_arc_length(),
                progress: env.progress(),
                slot: None,
            },
            obstacles: &obstacles,
            obstacle_velocities: &[],
            forecasts: Default::default(),
            limits,
            model,
            integrator,
            current: [0.0, 0.0],
        };
        let from_env = env.situation().unwrap();
        let mut actions = Vec::new();
        for (a, b) in via_env.iter_mut().zip(by_hand.iter_mut()) {
            if step == 0 {
                a.reset(&from_env).unwrap();
                b.reset(&hand).unwrap();
            }
            let (x, y) = (a.act(&from_env).unwrap(), b.act(&hand).unwrap());
            assert_eq!(x, y, "step {step}");
            assert_eq!(a.last_report().status, b.last_report().status);
            actions.push(x);
        }
        // Drive with the DWA (it keeps clear of the obstacles).
        env.step(actions[1], &mut obs).unwrap();
    }
}

struct PathSpecCircle {
    centre: [f64; 2],
    radius: f64,
}

fn circle(config: &ScenarioConfig) -> PathSpecCircle {
    match config.path {
        fishenv_core::scenario::PathSpec::Circle { centre, radius } => {
            PathSpecCircle { centre, radius }
        }
        _ => panic!("a circle preset"),
    }
}

/// A situation whose obstacle velocities are neither absent nor one per obstacle is refused.
#[test]
fn obstacle_velocities_are_one_per_obstacle_or_none() {
    let mut env = FishEnv::new(ScenarioConfig::circle_obstacles()).unwrap();
    env.reset(Some(0)).unwrap();
    let mut situation = env.situation().unwrap();
    let mut agent = PurePursuit::new(PurePursuitConfig::default()).unwrap();
    agent.reset(&situation).unwrap();
    let velocities = [[0.1, 0.0]];
    situation.obstacle_velocities = &velocities;
    let err = agent.act(&situation).unwrap_err().to_string();
    assert!(err.contains("obstacle_velocities"), "{err}");
    let velocities = [[0.1, 0.0]; 3];
    situation.obstacle_velocities = &velocities;
    assert_eq!(situation.obstacle_velocity(2), [0.1, 0.0]);
    agent.act(&situation).unwrap();
}
