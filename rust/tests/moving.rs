//! Moving obstacles and limited sensing: the motions' geometry, the env moving its obstacles
//! (info, observation, collisions, sensing), the keywords, the random crossings, no
//! allocation per step, and NMPC and DWA predicting the motion.

use fishenv_core::agents::dwa::{Dwa, DwaConfig};
use fishenv_core::agents::nmpc::{Nmpc, NmpcConfig};
use fishenv_core::agents::Agent;
use fishenv_core::env::{FishEnv, Observation, OBS_DIM};
use fishenv_core::error::Error;
use fishenv_core::observation::{OBSTACLE_OFFSET, POSITION_BOUND};
use fishenv_core::obstacles::{Motion, Obstacle};
use fishenv_core::path::Timing;
use fishenv_core::rollout::{run_episode, Episode};
use fishenv_core::scenario::{self, ScenarioConfig};
use fishenv_core::schema::{ObstacleItem, Value};
use rand::{RngExt, SeedableRng};

use crate::allocations_during;

fn field(e: Error) -> String {
    match e {
        Error::InvalidConfig { field, .. } => field,
        other => format!("not a config error: {other}"),
    }
}

/// A straight track along x from (0, 0) to (10, 0), the fish at rest at its start.
fn straight() -> ScenarioConfig {
    let mut c = ScenarioConfig::track();
    c.path = fishenv_core::scenario::PathSpec::Waypoints {
        points: vec![[0.0, 0.0], [5.0, 0.0], [10.0, 0.0]],
        closed: false,
    };
    c
}

fn with_obstacle(mut c: ScenarioConfig, obstacle: Obstacle, motion: Motion) -> ScenarioConfig {
    c.obstacles = vec![obstacle];
    c.obstacle_motions = vec![motion];
    c
}

#[test]
fn a_bouncing_obstacle_stays_in_its_box_and_moves_at_its_velocity() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for _ in 0..200 {
        let bounds = [-1.0, -2.0, rng.random_range(0.0..3.0), rng.random_range(-1.0..2.0)];
        let start =
            [rng.random_range(bounds[0]..=bounds[2]), rng.random_range(bounds[1]..=bounds[3])];
        let velocity = [rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0)];
        let motion = Motion::Linear { velocity, bounds: Some(bounds) };
        motion.validate(start, 0).unwrap();
        assert_eq!(motion.at(start, 0.0).0, start);
        let h = 1e-4;
        for k in 0..400 {
            let t = 0.05 * k as f64;
            let (p, v) = motion.at(start, t);
            assert!(p[0] >= bounds[0] - 1e-9 && p[0] <= bounds[2] + 1e-9, "{p:?} {bounds:?}");
            assert!(p[1] >= bounds[1] - 1e-9 && p[1] <= bounds[3] + 1e-9, "{p:?} {bounds:?}");
            // The speed is kept, each axis only reflected.
            assert_eq!(v[0].abs(), velocity[0].abs());
            assert_eq!(v[1].abs(), velocity[1].abs());
            // Away from a wall the velocity is the position's derivative.
            let (before, after) = (motion.at(start, t - h), motion.at(start, t + h));
            if t > h && before.1 == after.1 {
                for axis in 0..2 {
                    let rate = (after.0[axis] - before.0[axis]) / (2.0 * h);
                    assert!((rate - v[axis]).abs() < 1e-6, "{rate} vs {v:?}");
                }
            }
        }
    }
}

#[test]
fn a_patrol_walks_its_polyline_at_its_speed_back_and_forth_or_round_its_loop() {
    let waypoints = vec![[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]];
    let start = waypoints[0];
    for looped in [false, true] {
        let motion = Motion::Patrol { waypoints: waypoints.clone(), speed: 0.5, looped };
        motion.validate(start, 0).unwrap();
        // Open: 7 m out and 7 m back; a loop: 3 + 4 + 5 = 12 m round.
        let period = if looped { 12.0 / 0.5 } else { 14.0 / 0.5 };
        let h = 0.01;
        for k in 0..3000 {
            let t = 0.02 * k as f64;
            let (p, v) = motion.at(start, t);
            assert!((v[0].hypot(v[1]) - 0.5).abs() < 1e-12, "speed {v:?} at {t}");
            let step = motion.at(start, t + h).0;
            assert!((step[0] - p[0]).hypot(step[1] - p[1]) <= 0.5 * h + 1e-9);
            let same = motion.at(start, t + period).0;
            assert!((same[0] - p[0]).abs() < 1e-9 && (same[1] - p[1]).abs() < 1e-9);
        }
        // Half way round: the open patrol's far end, the loop's corner after 6 m.
        let half = motion.at(start, 0.5 * period).0;
        let expected = if looped { [3.0, 3.0] } else { [3.0, 4.0] };
        assert!((half[0] - expected[0]).abs() < 1e-9 && (half[1] - expected[1]).abs() < 1e-9);
    }
}

#[test]
fn a_moving_obstacle_is_where_its_motion_says_and_collides_with_a_fish_at_rest() {
    // Coming down the track at 0.5 m/s from 3 m ahead of a fish that does not move.
    let motion = Motion::Linear { velocity: [-0.5, 0.0], bounds: None };
    let config = with_obstacle(straight(), Obstacle { centre: [3.0, 0.0], radius: 0.2 }, motion);
    let mut env = FishEnv::new(config).unwrap();
    env.reset(Some(0)).unwrap();
    let mut obs: Observation = [0.0; OBS_DIM];
    let mut collided_at = None;
    for k in 1..=200 {
        let info = env.step([0.0, 0.0], &mut obs).unwrap();
        let sc = env.scenario().unwrap();
        let t = env.time();
        assert_eq!(sc.obstacles[0].centre, [3.0 - 0.5 * t, 0.0]);
        assert_eq!(sc.obstacle_velocities, vec![[-0.5, 0.0]]);
        let mut block = [0.0; 5];
        env.write_obstacle_info(&mut block);
        assert_eq!(block, [env.obstacle_distances()[0], 3.0 - 0.5 * t, 0.0, -0.5, 0.0]);
        if info.end_reason.is_some() {
            collided_at = Some((k, info));
            break;
        }
    }
    let (k, info) = collided_at.expect("the obstacle reaches the fish");
    assert_eq!(format!("{:?}", info.end_reason.unwrap()), "Collision");
    // The fish drifts no more than a few cm at rest; the circle (r 0.2) meets it after ~5.6 s.
    let t = k as f64 * env.config().dt;
    assert!((5.2..6.0).contains(&t), "collided at {t} s");
    assert!(info.safety_violations > 0);
}

#[test]
fn sensing_range_hides_far_obstacles_from_the_observation_and_the_situation() {
    let motion = Motion::Linear { velocity: [-0.5, 0.0], bounds: None };
    let mut config =
        with_obstacle(straight(), Obstacle { centre: [4.0, 0.5], radius: 0.2 }, motion);
    config.sensing_range = Some(2.0);
    config.observe_obstacle_velocities = true;
    let mut env = FishEnv::new(config).unwrap();
    let mut obs = env.reset(Some(0)).unwrap();
    let mut extra = vec![0.0f32; env.obs_dim() - OBS_DIM];
    let mut seen_at = None;
    for _ in 0..120 {
        let sc = env.scenario().unwrap();
        let o = &sc.obstacles[0];
        let position = [env.state()[3], env.state()[4]];
        let within = o.centre_distance(position) - o.radius <= 2.0;
        let situation = env.situation().unwrap();
        env.write_extra_observation(&mut extra);
        if within {
            seen_at.get_or_insert(env.time());
            assert_eq!(situation.obstacles, &sc.obstacles[..]);
            assert_eq!(situation.obstacle_velocities, &[[-0.5, 0.0]]);
            assert_eq!(obs[OBSTACLE_OFFSET + 3], 1.0, "present flag");
            // Heading 0: the body frame is the world frame.
            assert!((extra[0] + 0.5).abs() < 1e-6 && extra[1].abs() < 1e-6, "{extra:?}");
        } else {
            assert!(situation.obstacles.is_empty() && situation.obstacle_velocities.is_empty());
            assert_eq!(
                obs[OBSTACLE_OFFSET..OBSTACLE_OFFSET + 4],
                [POSITION_BOUND as f32, 0.0, 0.0, 0.0]
            );
            assert_eq!(extra[..2], [0.0, 0.0]);
        }
        // Unsensed obstacles still count: the info's distance is to it, sensed or not.
        assert!(env.obstacle_distances()[0].is_finite());
        obs = {
            let mut next = [0.0; OBS_DIM];
            env.step([0.0, 0.0], &mut next).unwrap();
            next
        };
    }
    // 4.0 − 0.2 − 2.0 = 1.8 m to close at 0.5 m/s.
    let t = seen_at.expect("the obstacle comes within range");
    assert!((3.4..3.8).contains(&t), "first sensed at {t} s");
}

#[test]
fn obstacles_keyword_dicts_round_trip_and_bad_ones_name_the_key() {
    let moving = ScenarioConfig::moving_obstacles();
    let described: Vec<(String, Value)> =
        scenario::describe(&moving).into_iter().map(|(k, v)| (k.to_string(), v)).collect();
    assert_eq!(scenario::build("MovingObstacles", described).unwrap(), moving);

    let dict = |entries: &[(&str, Value)]| {
        ObstacleItem::Dict(entries.iter().map(|(k, v)| (k.to_string(), v.clone())).collect())
    };
    let reals = |v: &[f64]| Value::Reals(v.to_vec());
    let bad = |item: ObstacleItem| {
        let mut c = ScenarioConfig::track();
        let applied =
            scenario::apply(&mut c, vec![("obstacles".to_string(), Value::Obstacles(vec![item]))]);
        field(applied.and_then(|_| c.validate()).unwrap_err())
    };
    let r = ("radius", Value::Real(0.2));
    let p = ("position", reals(&[1.0, 1.0]));
    assert_eq!(bad(dict(std::slice::from_ref(&p))), "obstacles[0].radius");
    assert_eq!(
        bad(dict(&[r.clone(), p.clone(), ("colour", Value::Real(1.0))])),
        "obstacles[0].colour"
    );
    assert_eq!(
        bad(dict(&[r.clone(), p.clone(), ("velocity", reals(&[1.0]))])),
        "obstacles[0].velocity"
    );
    assert_eq!(
        bad(dict(&[r.clone(), p.clone(), ("bounds", reals(&[0.0, 0.0, 2.0, 2.0]))])),
        "obstacles[0].bounds"
    );
    // The start outside its bounds, a speed beyond the limit.
    let v = ("velocity", reals(&[0.1, 0.0]));
    assert_eq!(
        bad(dict(&[r.clone(), p.clone(), v.clone(), ("bounds", reals(&[2.0, 0.0, 3.0, 2.0]))])),
        "obstacles[0]"
    );
    assert_eq!(
        bad(dict(&[r.clone(), p.clone(), ("velocity", reals(&[1e3, 0.0]))])),
        "obstacles[0]"
    );
    let w = ("waypoints", Value::Rows(vec![vec![0.0, 0.0], vec![1.0, 0.0]]));
    assert_eq!(bad(dict(&[r.clone(), w.clone()])), "obstacles[0].speed");
    assert_eq!(bad(dict(&[r.clone(), w.clone(), ("speed", Value::Real(-1.0))])), "obstacles[0]");
    assert_eq!(
        bad(dict(&[r.clone(), w.clone(), p.clone(), ("speed", Value::Real(1.0))])),
        "obstacles[0]"
    );
    let same = ("waypoints", Value::Rows(vec![vec![1.0, 1.0], vec![1.0, 1.0]]));
    assert_eq!(
        bad(dict(&[r.clone(), same, ("speed", Value::Real(1.0))])),
        "obstacles[0].waypoints"
    );
    assert_eq!(bad(ObstacleItem::Row(vec![1.0, 2.0])), "obstacles[0]");
    // All at rest: no motions, the config a static one always was.
    let mut c = ScenarioConfig::track();
    let at_rest = vec![ObstacleItem::Row(vec![1.0, 2.0, 0.3]), dict(&[r, p])];
    scenario::apply(&mut c, vec![("obstacles".to_string(), Value::Obstacles(at_rest))]).unwrap();
    assert!(c.obstacle_motions.is_empty() && c.obstacles.len() == 2);
}

#[test]
fn random_moving_obstacles_cross_the_track_about_when_the_reference_passes() {
    let config = ScenarioConfig::random_track_moving();
    let timing = Timing::new(config.speed, config.speed_ramp).unwrap();
    let mut env = FishEnv::new(config).unwrap();
    let mut crossings = 0;
    for seed in 0..30 {
        env.reset(Some(seed)).unwrap();
        let sc = env.scenario().unwrap().clone();
        assert_eq!(sc.moving.len(), sc.obstacles.len(), "every drawn obstacle moves");
        for m in &sc.moving {
            let Motion::Linear { velocity, bounds: None } = m.motion else { panic!("{m:?}") };
            let speed = velocity[0].hypot(velocity[1]);
            assert!((0.05..=0.25).contains(&speed), "speed {speed}");
            // Closest approach to the reference point over the episode.
            let closest = (0..sc.max_episode_steps)
                .map(|k| {
                    let t = k as f64 * sc.config.dt;
                    let p = m.motion.at(m.start, t).0;
                    let r = sc.path.at(timing.arc_length_at(t).min(sc.path.length())).position;
                    (p[0] - r[0]).hypot(p[1] - r[1])
                })
                .fold(f64::INFINITY, f64::min);
            // Within max_offset (0.3 m) of the path, within 1 s of the reference (0.5 m).
            assert!(closest < 0.85, "seed {seed}: the reference passes {closest} m away");
            crossings += 1;
        }
    }
    assert!(crossings >= 30, "{crossings} moving obstacles in 30 tracks");
}

#[test]
fn steps_with_moving_obstacles_and_limited_sensing_allocate_nothing() {
    for config in [ScenarioConfig::moving_obstacles(), ScenarioConfig::random_track_moving()] {
        let mut env = FishEnv::new(config).unwrap();
        env.reset(Some(3)).unwrap();
        let mut obs = [0.0f32; OBS_DIM];
        let mut extra = [0.0f32; 6];
        let count = allocations_during(|| {
            for i in 0..600 {
                let a = if i % 2 == 0 { [0.3, 0.2] } else { [0.2, -0.2] };
                if env.step(a, &mut obs).unwrap().end_reason.is_some() {
                    break;
                }
                env.write_extra_observation(&mut extra);
            }
        });
        assert_eq!(count, 0, "{} allocated {count} times", env.config().name);
    }
}

#[test]
fn a_restored_env_continues_bit_identically_with_moving_obstacles() {
    for config in [ScenarioConfig::moving_obstacles(), ScenarioConfig::random_track_moving()] {
        let mut env = FishEnv::new(config).unwrap();
        env.reset(Some(5)).unwrap();
        let mut obs = [0.0f32; OBS_DIM];
        for _ in 0..57 {
            env.step([0.4, 0.1], &mut obs).unwrap();
        }
        let mut copy = FishEnv::from_snapshot(&env.snapshot()).unwrap();
        assert_eq!(copy.situation().unwrap().obstacles, env.situation().unwrap().obstacles);
        let mut obs_copy = [0.0f32; OBS_DIM];
        for _ in 0..100 {
            let a = env.step([0.3, -0.2], &mut obs).unwrap();
            let b = copy.step([0.3, -0.2], &mut obs_copy).unwrap();
            assert_eq!(obs.map(f32::to_bits), obs_copy.map(f32::to_bits));
            assert_eq!(a.reward.total.to_bits(), b.reward.total.to_bits());
            assert_eq!(env.scenario().unwrap().obstacles, copy.scenario().unwrap().obstacles);
        }
    }
}

fn run(config: ScenarioConfig, agent: &mut dyn Agent, seed: u64) -> Episode {
    let mut env = FishEnv::new(config).unwrap();
    run_episode(&mut env, agent, Some(seed), None, true).unwrap()
}

fn violations(e: &Episode) -> u32 {
    e.infos.last().map_or(0, |i| i.safety_violations)
}

#[test]
fn nmpc_predicting_the_motion_keeps_the_safety_distance_where_the_static_assumption_cannot() {
    let config = ScenarioConfig::moving_obstacles();
    let predicted = run(config.clone(), &mut Nmpc::new(NmpcConfig::default()).unwrap(), 0);
    let static_config = NmpcConfig { predict_obstacles: false, ..NmpcConfig::default() };
    let assumed = run(config, &mut Nmpc::new(static_config).unwrap(), 0);
    assert_eq!(format!("{:?}", predicted.end_reason), "Some(Goal)");
    assert_eq!(violations(&predicted), 0);
    let closest = predicted.obstacle_distances.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(closest >= 0.3, "closest approach {closest} m");
    // The static assumption is caught by the obstacles crossing its plan.
    assert!(violations(&assumed) >= 10, "{} violations", violations(&assumed));
}

#[test]
fn dwa_predicting_the_motion_avoids_a_head_on_obstacle() {
    // An obstacle coming down the track at half the reference speed, meeting the fish ~5 m in.
    let motion = Motion::Linear { velocity: [-0.25, 0.0], bounds: None };
    let obstacle = Obstacle { centre: [8.0, 0.0], radius: 0.2 };
    let config = with_obstacle(straight(), obstacle, motion);
    let e = run(config, &mut Dwa::new(DwaConfig::default()).unwrap(), 0);
    assert_eq!(format!("{:?}", e.end_reason), "Some(Goal)");
    let closest = e.obstacle_distances.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(closest > 0.2, "closest approach {closest} m");
}
