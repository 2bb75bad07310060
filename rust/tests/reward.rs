//! The reward: each term is its formula, the total their sum, the terminal term follows the
//! end reason, and the env's info reports exactly these terms.

use approx::assert_relative_eq;
use fishenv_core::env::{EndReason, FishEnv, RewardTerms, OBS_DIM};
use fishenv_core::obstacles::Obstacle;
use fishenv_core::scenario::{RewardConfig, ScenarioConfig};

#[test]
fn terms_follow_their_formulas_and_sum_to_the_total() {
    let w = RewardConfig {
        tracking: 2.0,
        effort: 0.5,
        obstacle: 0.25,
        progress: 3.0,
        ..Default::default()
    };
    let r = RewardTerms::new(&w, 0.3, 0.4, 1.2, 0.05, None);
    assert_relative_eq!(r.tracking, -2.0 * 0.09, epsilon = 1e-15);
    assert_relative_eq!(r.effort, -0.5 * 0.4, epsilon = 1e-15);
    assert_relative_eq!(r.obstacle, -0.25 * 1.2, epsilon = 1e-15);
    assert_relative_eq!(r.progress, 3.0 * 0.05, epsilon = 1e-15);
    assert_eq!(r.terminal, 0.0);
    assert_eq!(r.total, r.tracking + r.effort + r.obstacle + r.progress + r.terminal);
}

#[test]
fn terminal_term_follows_the_end_reason() {
    let w = RewardConfig {
        collision_penalty: 7.0,
        lost_track_penalty: 4.0,
        goal_bonus: 2.5,
        ..Default::default()
    };
    let terminal = |end| RewardTerms::new(&w, 0.0, 0.0, 0.0, 0.0, end).terminal;
    assert_eq!(terminal(Some(EndReason::Collision)), -7.0);
    assert_eq!(terminal(Some(EndReason::LostTrack)), -4.0);
    assert_eq!(terminal(Some(EndReason::Diverged)), -4.0);
    assert_eq!(terminal(Some(EndReason::Goal)), 2.5);
    assert_eq!(terminal(Some(EndReason::TimeLimit)), 0.0);
    assert_eq!(terminal(None), 0.0);
    // A non-finite term (a diverged state) never reaches the caller: the terms are zeroed,
    // so the reward stays finite and their sum.
    for end in [Some(EndReason::Diverged), None] {
        let r = RewardTerms::new(&w, f64::INFINITY, 0.0, f64::NAN, 0.0, end);
        assert_eq!((r.tracking, r.effort, r.obstacle, r.progress), (0.0, 0.0, 0.0, 0.0));
        assert_eq!(r.total, r.terminal);
        assert_eq!(r.total, if end.is_some() { -4.0 } else { 0.0 });
    }
}

#[test]
fn obstacle_penalty_is_equation_19() {
    let w = RewardConfig { obstacle_gain: 2.0, obstacle_zeta: 0.01, ..Default::default() };
    // S_obs (u² + v²) / (d² + ζ) with u² + v² = 0.25 m²/s² at d = 0.5 m.
    assert_relative_eq!(
        RewardTerms::obstacle_penalty(&w, 0.25, 0.5),
        2.0 * 0.25 / 0.26,
        epsilon = 1e-15
    );
    assert!(RewardTerms::obstacle_penalty(&w, 0.25, 0.0).is_finite());
}

#[test]
fn the_env_reports_the_terms_of_its_state() {
    // One obstacle 1 m ahead of a fish moving at 0.5 m/s: recompute every term by hand.
    let mut config = ScenarioConfig::track();
    config.start = Some([0.5, 0.0, 0.0, 0.0, 0.0]);
    config.obstacles = vec![Obstacle { centre: [1.5, 0.2], radius: 0.1 }];
    let reward = config.reward;
    let mut env = FishEnv::new(config).unwrap();
    env.reset(Some(0)).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    let info = env.step([0.6, -0.2], &mut obs).unwrap();
    let s = env.state();
    let d = env.obstacle_distances()[0];
    let speed_sq = s[0] * s[0] + s[1] * s[1];
    assert_relative_eq!(
        info.reward.obstacle,
        -reward.obstacle * RewardTerms::obstacle_penalty(&reward, speed_sq, d),
        epsilon = 1e-15
    );
    assert_relative_eq!(info.reward.effort, -reward.effort * (0.36 + 0.04), epsilon = 1e-15);
    assert_relative_eq!(
        info.reward.tracking,
        -reward.tracking * info.tracking_error * info.tracking_error,
        epsilon = 1e-15
    );
    assert!(info.reward.progress > 0.0, "moving along the path earns progress");
    assert_eq!(info.reward.terminal, 0.0);
    assert_eq!(
        info.reward.total,
        info.reward.tracking
            + info.reward.effort
            + info.reward.obstacle
            + info.reward.progress
            + info.reward.terminal
    );
}
