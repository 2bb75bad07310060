//! DWA in closed loop: the safety distance kept on the circle with obstacles, the escape
//! around a wide obstacle straight ahead, the fallback when no sample is admissible, and its
//! report.

use fishenv_core::agents::dwa::{Dwa, DwaConfig, DwaStatus};
use fishenv_core::agents::{Agent, Status};
use fishenv_core::env::{EndReason, FishEnv, OBS_DIM};
use fishenv_core::obstacles::Obstacle;
use fishenv_core::rollout::run_episode;
use fishenv_core::scenario::{PathSpec, ScenarioConfig};

fn dwa() -> Dwa {
    Dwa::new(DwaConfig::default()).unwrap()
}

/// Steps `env` (already reset) under a fresh DWA to the end of the episode; returns the
/// statuses of every step and the smallest centre distance to each obstacle (m).
fn statuses(env: &mut FishEnv) -> (Vec<DwaStatus>, Vec<f64>, Option<EndReason>) {
    let mut agent = dwa();
    agent.reset(&env.situation().unwrap()).unwrap();
    assert_eq!(agent.last_report().status, Status::from(DwaStatus::NotRun));
    let mut obs = [0.0f32; OBS_DIM];
    let mut out = Vec::new();
    let mut closest = vec![f64::INFINITY; env.scenario().unwrap().obstacles.len()];
    loop {
        let action = agent.act(&env.situation().unwrap()).unwrap();
        let report = agent.last_report();
        let status = agent.last_solve().status();
        assert_eq!(report.status, Status::from(status));
        assert_eq!(report.iterations, 21 * 21);
        assert_eq!(report.fallback, status == DwaStatus::FallbackNoAdmissible);
        out.push(status);
        let info = env.step(action, &mut obs).unwrap();
        for (c, d) in closest.iter_mut().zip(env.obstacle_distances()) {
            *c = c.min(*d);
        }
        if info.end_reason.is_some() {
            return (out, closest, info.end_reason);
        }
    }
}

/// On the paper's circle with three obstacles the DWA completes the lap and never comes
/// within the safety distance (0.3 m) of an obstacle centre (0.408, 0.435, 0.408 m measured),
/// passing each close by, without an escape or a fallback.
#[test]
fn circle_with_obstacles_keeps_the_safety_distance() {
    let config = ScenarioConfig::circle_obstacles();
    let safety = config.safety_distance;
    let mut env = FishEnv::new(config).unwrap();
    env.reset(Some(0)).unwrap();
    let (statuses, closest, end) = statuses(&mut env);
    assert_eq!(end, Some(EndReason::Goal));
    assert!(closest.iter().all(|&d| d >= safety && d <= 0.5), "{closest:?}");
    assert!(statuses.iter().all(|s| *s == DwaStatus::Ok));
    let e = run_episode(&mut env, &mut dwa(), Some(0), None, true).unwrap();
    assert!(e.infos.iter().all(|i| !i.safety_violation));
}

/// A 0.8 m obstacle straight ahead on a straight track, with 1 m to keep: every rollout that
/// keeps the clearance scores worse than waiting, so the fish stalls until the escape moves
/// its goal beside the obstacle; it then passes and reaches the goal. Measured: the first
/// escape at step 129 (6.45 s), 60 escape steps (one escape of 3 s), closest 1.042 m.
#[test]
fn a_stalled_fish_escapes_around_a_wide_obstacle_straight_ahead() {
    let mut config = ScenarioConfig::track();
    config.path = PathSpec::Waypoints { points: vec![[0.0, 0.0], [10.0, 0.0]], closed: false };
    config.obstacles = vec![Obstacle { centre: [3.0, 0.0], radius: 0.8 }];
    config.safety_distance = 1.0;
    let mut env = FishEnv::new(config).unwrap();
    env.reset(Some(0)).unwrap();
    let (statuses, closest, end) = statuses(&mut env);
    let first = statuses.iter().position(|s| *s == DwaStatus::Escape);
    let escapes = statuses.iter().filter(|s| **s == DwaStatus::Escape).count();
    assert_eq!(end, Some(EndReason::Goal));
    let first = first.expect("an escape");
    assert!((100..=160).contains(&first), "first escape at step {first}");
    assert!(statuses[..first].iter().all(|s| *s == DwaStatus::Ok));
    assert!(escapes >= 60, "{escapes} escape steps");
    assert!(closest[0] >= 1.0, "closest {} m", closest[0]);
}

/// Starting inside an obstacle's required clearance, no sample is admissible: the status is
/// the fallback, and the applied sample is the one that increases the clearance most.
#[test]
fn no_admissible_sample_is_the_reported_fallback() {
    let mut config = ScenarioConfig::s_curve();
    let start = config.start.unwrap();
    config.obstacles = vec![Obstacle { centre: [start[3] + 0.1, start[4]], radius: 0.05 }];
    config.safety_distance = 0.5;
    let mut env = FishEnv::new(config).unwrap();
    env.reset(Some(0)).unwrap();
    let mut agent = dwa();
    agent.reset(&env.situation().unwrap()).unwrap();
    let action = agent.act(&env.situation().unwrap()).unwrap();
    let report = agent.last_report();
    assert_eq!(report.status, Status::from(DwaStatus::FallbackNoAdmissible));
    assert!(report.fallback);
    assert_eq!(agent.last_solve().admissible, 0);
    assert!(agent.last_solve().cost.is_nan());
    assert!(action.iter().all(|a| (-1.0..=1.0).contains(a)), "{action:?}");
}
