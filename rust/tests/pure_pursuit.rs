//! Pure Pursuit in closed loop: tracking on the paper's curves (measured bounds), the
//! lookahead point's arc length, and its report.

use fishenv_core::agents::pure_pursuit::{PurePursuit, PurePursuitConfig, PurePursuitStatus};
use fishenv_core::agents::{Agent, Status};
use fishenv_core::env::{EndReason, FishEnv, OBS_DIM};
use fishenv_core::model::{PSI, U, V};
use fishenv_core::rollout::{run_episode, Episode};
use fishenv_core::scenario::ScenarioConfig;

fn episode(config: ScenarioConfig) -> Episode {
    let mut env = FishEnv::new(config).unwrap();
    let mut agent = PurePursuit::new(PurePursuitConfig::default()).unwrap();
    run_episode(&mut env, &mut agent, Some(0), None, true).unwrap()
}

fn worst(e: &Episode, f: impl Fn(&fishenv_core::env::StepInfo) -> f64) -> f64 {
    e.infos.iter().map(|i| f(i).abs()).fold(0.0, f64::max)
}

/// On the S-curve Pure Pursuit reaches the goal with its cross-track error (distance to the
/// path) and tracking error (distance to the time-indexed reference) within measured bounds
/// (0.193 m and 0.230 m measured over 1387 steps; NMPC keeps 5 cm).
#[test]
fn s_curve_tracking_errors_stay_within_measured_bounds() {
    let e = episode(ScenarioConfig::s_curve());
    let (cross, tracking) = (worst(&e, |i| i.cross_track_error), worst(&e, |i| i.tracking_error));
    assert_eq!(e.end_reason, Some(EndReason::Goal));
    assert!(e.fallbacks.iter().all(|f| !f));
    assert!(cross <= 0.21, "max cross-track {cross} m");
    assert!(tracking <= 0.25, "max tracking error {tracking} m");
}

/// The same on the cloverleaf (0.062 m and 0.184 m measured over 4856 steps).
#[test]
fn cloverleaf_tracking_errors_stay_within_measured_bounds() {
    let e = episode(ScenarioConfig::cloverleaf());
    let (cross, tracking) = (worst(&e, |i| i.cross_track_error), worst(&e, |i| i.tracking_error));
    assert_eq!(e.end_reason, Some(EndReason::Goal));
    assert!(cross <= 0.07, "max cross-track {cross} m");
    assert!(tracking <= 0.2, "max tracking error {tracking} m");
}

/// The target of every step is the path point at arc length s_proj + L, with
/// L = k·V + L₀ (V the fish's speed), and the report says the arc gave the action.
#[test]
fn the_lookahead_point_is_l_ahead_of_the_projection() {
    let config = PurePursuitConfig::default();
    let mut env = FishEnv::new(ScenarioConfig::s_curve()).unwrap();
    env.reset(Some(0)).unwrap();
    let mut agent = PurePursuit::new(config).unwrap();
    agent.reset(&env.situation().unwrap()).unwrap();
    let report = agent.last_report();
    assert_eq!(report.status, Status::from(PurePursuitStatus::NotRun));
    assert_eq!((report.iterations, report.fallback), (0, false));
    let mut obs = [0.0f32; OBS_DIM];
    let mut steps = 0;
    let mut moving = 0;
    loop {
        let situation = env.situation().unwrap();
        let action = agent.act(&situation).unwrap();
        let s = situation.state;
        let (sin, cos) = s[PSI].sin_cos();
        let speed = (s[U] * cos - s[V] * sin).hypot(s[U] * sin + s[V] * cos);
        let lookahead = config.lookahead_gain * speed + config.lookahead_distance;
        let reference = situation.reference;
        let want = reference.point_at(reference.path_arc_length + lookahead).position;
        assert_eq!(agent.last_arc().1, want, "step {steps}");
        moving += usize::from(lookahead > 1.02);
        let report = agent.last_report();
        assert_eq!(report.status, Status::from(PurePursuitStatus::Ok));
        assert_eq!((report.iterations, report.fallback), (1, false));
        assert!(report.solve_time.is_finite() && report.solve_time >= 0.0);
        steps += 1;
        if env.step(action, &mut obs).unwrap().end_reason.is_some() {
            break;
        }
    }
    // The speed term matters: L exceeds L₀ by 2 cm in 1349 of the 1387 steps.
    assert!(moving * 10 >= steps * 9, "{moving} of {steps} steps with L > 1.02 m");
}
