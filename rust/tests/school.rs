//! The school: one fish equals the single-fish env; slots, collisions, the distributed NMPC.

use fishenv_core::agents::dwa::{Dwa, DwaConfig};
use fishenv_core::agents::nmpc::{Nmpc, NmpcConfig, QpSolver};
use fishenv_core::agents::pure_pursuit::{PurePursuit, PurePursuitConfig};
use fishenv_core::agents::Agent;
use fishenv_core::env::{EndReason, FishEnv, OBS_DIM};
use fishenv_core::scenario::ScenarioConfig;
use fishenv_core::school::controller::{SchoolAgent, SchoolController};
use fishenv_core::school::{SchoolConfig, SchoolEnv, Shape};

/// What one school episode under `controller` measured.
struct Run {
    ends: Vec<Option<EndReason>>,
    formation_rms: f64,
    min_fish_distance: f64,
    min_obstacle_distance: f64,
    fish_collisions: usize,
}

/// Runs a school episode; the formation error is counted only outside obstacle encounters
/// (every obstacle circle more than `encounter` m away).
fn run<A: SchoolAgent>(school: &mut SchoolEnv, agents: Vec<A>, seed: u64, encounter: f64) -> Run {
    let n = school.n_fish();
    let mut obs = vec![0.0f32; n * school.obs_dim()];
    school.reset(Some(seed), &mut obs).unwrap();
    let mut controller = SchoolController::new(agents);
    controller.reset(school).unwrap();
    let (mut sum, mut count, mut min_fish, mut min_obstacle, mut collisions) =
        (0.0, 0usize, f64::INFINITY, f64::INFINITY, 0);
    while school.swimming().iter().any(|&s| s) {
        let actions = controller.act(school).unwrap().to_vec();
        let swimming = school.swimming().to_vec();
        school.step(&actions, &mut obs).unwrap();
        for i in (0..n).filter(|&i| swimming[i]) {
            let info = school.infos()[i];
            let step = school.fish()[i].last_info().unwrap();
            min_fish = min_fish.min(info.nearest_fish_distance);
            min_obstacle = min_obstacle.min(step.min_obstacle_distance);
            collisions += usize::from(info.fish_collision);
            let sc = school.fish()[i].scenario().unwrap();
            let p = school.fish()[i].state();
            let clear =
                sc.obstacles.iter().all(|o| o.centre_distance([p[3], p[4]]) - o.radius > encounter);
            if clear {
                sum += info.formation_error.powi(2);
                count += 1;
            }
        }
    }
    Run {
        ends: school.infos().iter().map(|i| i.end_reason).collect(),
        formation_rms: (sum / count.max(1) as f64).sqrt(),
        min_fish_distance: min_fish,
        min_obstacle_distance: min_obstacle,
        fish_collisions: collisions,
    }
}

fn nmpcs(n: usize) -> Vec<Nmpc> {
    (0..n).map(|_| Nmpc::new(NmpcConfig::default()).unwrap()).collect()
}

#[test]
fn a_school_of_one_is_the_single_fish_env_bit_for_bit() {
    let mut noisy = ScenarioConfig::preset("RandomTrack").unwrap();
    noisy.water.observation_noise = [fishenv_core::water::Param::Fixed(0.01); 3];
    for config in [
        ScenarioConfig::preset("CircleObstacles").unwrap(),
        ScenarioConfig::preset("RandomTrack").unwrap(),
        noisy,
    ] {
        let school_config = SchoolConfig { n_fish: 1, ..SchoolConfig::default() };
        let mut school = SchoolEnv::new(config.clone(), school_config).unwrap();
        let mut single = FishEnv::new(config).unwrap();
        let mut agent = PurePursuit::new(PurePursuitConfig::default()).unwrap();
        let mut obs = vec![0.0f32; school.obs_dim()];
        let mut own = [0.0f32; OBS_DIM];
        assert_eq!(school.obs_dim(), single.obs_dim());
        for episode in 0..3 {
            // Seeded, then unseeded resets: the school's stream is the lone fish's.
            let seed = (episode == 0).then_some(7);
            let first = single.reset(seed).unwrap();
            school.reset(seed, &mut obs).unwrap();
            assert_eq!(obs[..OBS_DIM], first[..], "reset {episode}");
            agent.reset(&single.situation().unwrap()).unwrap();
            loop {
                let action = agent.act(&single.situation().unwrap()).unwrap();
                let info = single.step(action, &mut own).unwrap();
                school.step(&[action], &mut obs).unwrap();
                assert_eq!(obs[..OBS_DIM], own[..]);
                assert_eq!(school.fish()[0].last_info().unwrap(), &info);
                assert_eq!(school.infos()[0].reward.to_bits(), info.reward.total.to_bits());
                assert_eq!(school.infos()[0].end_reason, info.end_reason);
                if info.end_reason.is_some() {
                    break;
                }
            }
        }
    }
}

#[test]
fn five_fish_in_a_wedge_round_the_circle_course_with_distributed_nmpc() {
    let config = ScenarioConfig::preset("CircleObstacles").unwrap();
    let mut school = SchoolEnv::new(config, SchoolConfig::default()).unwrap();
    let r = run(&mut school, nmpcs(5), 0, 0.6);
    println!(
        "wedge: ends {:?} rms {:.4} min fish {:.3} min obstacle {:.3}",
        r.ends, r.formation_rms, r.min_fish_distance, r.min_obstacle_distance
    );
    assert!(r.ends.iter().all(|e| *e == Some(EndReason::Goal)), "{:?}", r.ends);
    assert_eq!(r.fish_collisions, 0);
    assert!(r.min_fish_distance > 0.1, "{}", r.min_fish_distance);
    assert!(r.formation_rms <= 0.1, "formation RMS {} m", r.formation_rms);
}

#[test]
fn eight_fish_on_random_tracks_without_a_collision() {
    let mut config = ScenarioConfig::preset("RandomTrack").unwrap();
    let school_config = SchoolConfig { n_fish: 8, ..SchoolConfig::default() };
    let err = SchoolEnv::new(config.clone(), school_config.clone()).unwrap_err().to_string();
    assert!(err.contains("formation") && err.contains("max_curvature"), "{err}");
    // A tighter wedge (1.4 m wings) on tracks that bend with radii of 2 m and more.
    if let fishenv_core::scenario::PathSpec::Random(track) = &mut config.path {
        track.max_curvature = 0.5;
        track.extent = 8.0;
        track.max_turn = 0.8;
    }
    let school_config = SchoolConfig { spacing: 0.35, ..school_config };
    let mut school = SchoolEnv::new(config, school_config).unwrap();
    // Three tracks in an optimised build (the README's `cargo test --release`); one in a debug build,
    // where 8 distributed NMPCs run some 30 times slower.
    let seeds = if cfg!(debug_assertions) { 1 } else { 3 };
    for seed in 0..seeds {
        let r = run(&mut school, nmpcs(8), seed, 0.6);
        println!(
            "random {seed}: ends {:?} rms {:.4} min fish {:.3}",
            r.ends, r.formation_rms, r.min_fish_distance
        );
        assert_eq!(r.fish_collisions, 0, "seed {seed}");
        assert!(!r.ends.contains(&Some(EndReason::Collision)), "seed {seed}: {:?}", r.ends);
    }
}

#[test]
fn dwa_per_fish_drives_a_line_abreast() {
    let config = ScenarioConfig::preset("CircleObstacles").unwrap();
    let school_config =
        SchoolConfig { n_fish: 3, formation: Shape::LineAbreast, ..SchoolConfig::default() };
    let mut school = SchoolEnv::new(config, school_config).unwrap();
    let agents = (0..3).map(|_| Dwa::new(DwaConfig::default()).unwrap()).collect();
    let r = run(&mut school, agents, 0, 0.6);
    println!(
        "dwa: ends {:?} rms {:.4} min fish {:.3}",
        r.ends, r.formation_rms, r.min_fish_distance
    );
    assert_eq!(r.fish_collisions, 0);
}

#[test]
fn neither_a_school_step_nor_a_distributed_act_allocates() {
    let config = ScenarioConfig::preset("CircleObstacles").unwrap();
    let mut school = SchoolEnv::new(config, SchoolConfig::default()).unwrap();
    let mut obs = vec![0.0f32; school.n_fish() * school.obs_dim()];
    school.reset(Some(0), &mut obs).unwrap();
    // The active set's memory is sized at reset (clarabel allocates once per QP, as for a
    // lone fish: nmpc.rs).
    let config = NmpcConfig { qp_solver: QpSolver::ActiveSet, ..NmpcConfig::default() };
    let agents = (0..5).map(|_| Nmpc::new(config.clone()).unwrap()).collect();
    let mut controller = SchoolController::new(agents);
    controller.reset(&school).unwrap();
    // The first act sizes the communicated plans.
    let mut actions = controller.act(&school).unwrap().to_vec();
    school.step(&actions, &mut obs).unwrap();
    for _ in 0..50 {
        let acting = crate::allocations_during(|| {
            actions.copy_from_slice(controller.act(&school).unwrap());
        });
        let stepping = crate::allocations_during(|| school.step(&actions, &mut obs).unwrap());
        assert_eq!((acting, stepping), (0, 0), "allocations in one distributed act and step");
    }
}

#[test]
fn a_school_snapshot_continues_bit_identically_and_bad_settings_are_named() {
    let config = ScenarioConfig::preset("RandomTrack").unwrap();
    let school_config = SchoolConfig { n_fish: 3, spacing: 0.3, ..SchoolConfig::default() };
    let mut school = SchoolEnv::new(config.clone(), school_config).unwrap();
    let mut obs = vec![0.0f32; 3 * school.obs_dim()];
    school.reset(Some(4), &mut obs).unwrap();
    for _ in 0..20 {
        school.step(&[[0.2, 0.0]; 3], &mut obs).unwrap();
    }
    let mut copy = SchoolEnv::from_snapshot(&school.snapshot()).unwrap();
    let mut other = obs.clone();
    for _ in 0..20 {
        school.step(&[[0.2, -0.02]; 3], &mut obs).unwrap();
        copy.step(&[[0.2, -0.02]; 3], &mut other).unwrap();
        assert_eq!(obs, other);
        assert_eq!(school.infos(), copy.infos());
    }
    let bytes = school.snapshot();
    assert!(SchoolEnv::from_snapshot(&bytes[..bytes.len() / 2]).is_err());
    let before = school.state().unwrap();
    let err = school.step(&[[0.0, 0.0], [f64::NAN, 0.0], [0.0, 0.0]], &mut obs).unwrap_err();
    assert!(err.to_string().contains("actions[1]"), "{err}");
    assert_eq!(school.state().unwrap(), before, "a rejected step changes nothing");
    for (bad, field) in [
        (SchoolConfig { n_fish: 0, ..SchoolConfig::default() }, "n_fish"),
        (SchoolConfig { neighbours: Some(5), ..SchoolConfig::default() }, "neighbours"),
        (
            SchoolConfig { fish_safety_distance: 0.05, ..SchoolConfig::default() },
            "fish_safety_distance",
        ),
        (
            SchoolConfig { offsets: Some(vec![[0.0, 0.0]; 5]), ..SchoolConfig::default() },
            "offsets[1]",
        ),
        (SchoolConfig { offsets: Some(vec![[0.0, 0.0]]), ..SchoolConfig::default() }, "offsets"),
    ] {
        let err = SchoolEnv::new(config.clone(), bad).unwrap_err().to_string();
        assert!(err.contains(field), "{field}: {err}");
    }
}

#[test]
fn slots_that_would_start_in_collision_are_refused_and_a_controller_snapshot_continues() {
    // 0.12 m apart in the path frame, 1.2 m inside the circle course's bend (radius 3 m):
    // 0.072 m apart in the water, within the collision distance.
    let circle = ScenarioConfig::preset("CircleObstacles").unwrap();
    let tight = SchoolConfig {
        n_fish: 2,
        offsets: Some(vec![[0.0, 1.2], [-0.12, 1.2]]),
        fish_collision_distance: 0.1,
        fish_safety_distance: 0.1,
        ..SchoolConfig::default()
    };
    let err = SchoolEnv::new(circle.clone(), tight).unwrap_err().to_string();
    assert!(err.contains("`offsets`") && err.contains("0.072 m apart"), "{err}");

    let mut school =
        SchoolEnv::new(circle, SchoolConfig { n_fish: 3, ..SchoolConfig::default() }).unwrap();
    let mut obs = vec![0.0f32; 3 * school.obs_dim()];
    school.reset(Some(0), &mut obs).unwrap();
    assert!(school.swimming().iter().all(|&s| s));
    let mut controller = SchoolController::new(nmpcs(3));
    controller.reset(&school).unwrap();
    for _ in 0..5 {
        let actions = controller.act(&school).unwrap().to_vec();
        school.step(&actions, &mut obs).unwrap();
    }
    let mut twin = SchoolEnv::from_snapshot(&school.snapshot()).unwrap();
    let bytes = controller.snapshot();
    let mut copy = SchoolController::<Nmpc>::from_snapshot(&bytes).unwrap();
    assert!(SchoolController::<Nmpc>::from_snapshot(&bytes[..bytes.len() / 2]).is_err());
    let mut other = obs.clone();
    for _ in 0..10 {
        let actions = controller.act(&school).unwrap().to_vec();
        assert_eq!(copy.act(&twin).unwrap(), &actions[..]);
        for i in 0..3 {
            assert_eq!(copy.plan(i), controller.plan(i));
        }
        school.step(&actions, &mut obs).unwrap();
        twin.step(&actions, &mut other).unwrap();
        assert_eq!(obs, other);
    }
}
