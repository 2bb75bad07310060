//! NMPC in closed loop on the paper's presets (accuracy, clearance, recovery), and under
//! injected faults (only finite actions in the box, fallbacks reported), with each QP solver
//! (clarabel's interior point and the dense active set); the two solve the same QPs alike,
//! the active set allocates nothing, and with more SQP iterations it tracks the obstacle
//! course as a converged solver does.

use clarabel::solver::SolverStatus;
use fishenv_core::agents::nmpc::{Nmpc, NmpcConfig, QpSolver, SolveStatus};
use fishenv_core::agents::Agent;
use fishenv_core::env::{EndReason, FishEnv, OBS_DIM};
use fishenv_core::obstacles::Obstacle;
use fishenv_core::rollout::{run_episode, Episode};
use fishenv_core::scenario::ScenarioConfig;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn run(config: ScenarioConfig, nmpc: NmpcConfig) -> Episode {
    let mut env = FishEnv::new(config).unwrap();
    let mut agent = Nmpc::new(nmpc).unwrap();
    run_episode(&mut env, &mut agent, Some(0), None, true).unwrap()
}

/// Seconds after the fish passes each obstacle's arc length until |cross-track| ≤ `within`
/// and stays there for the following second (or the episode ends).
fn recovery_times(e: &Episode, config: &ScenarioConfig, within: f64) -> Vec<f64> {
    let mut env = FishEnv::new(config.clone()).unwrap();
    env.reset(Some(0)).unwrap();
    let path = env.scenario().unwrap().path.clone();
    let dt = config.dt;
    config
        .obstacles
        .iter()
        .map(|o| {
            let s_o = path.project(o.centre).s;
            let pass = e.infos.iter().position(|i| i.progress >= s_o).expect("passed");
            let hold = (1.0 / dt) as usize;
            let back = (pass..e.infos.len())
                .find(|&k| {
                    e.infos[k..(k + hold).min(e.infos.len())]
                        .iter()
                        .all(|i| i.cross_track_error.abs() <= within)
                })
                .unwrap_or(e.infos.len());
            (back - pass) as f64 * dt
        })
        .collect()
}

fn max_cross_track(e: &Episode) -> f64 {
    e.infos.iter().map(|i| i.cross_track_error.abs()).fold(0.0, f64::max)
}

fn min_distances(e: &Episode, n: usize) -> Vec<f64> {
    let mut mins = vec![f64::INFINITY; n];
    for row in e.obstacle_distances.chunks(n) {
        for (m, d) in mins.iter_mut().zip(row) {
            *m = m.min(*d);
        }
    }
    mins
}

/// The default settings with `solver` for the QPs.
fn with(solver: QpSolver) -> NmpcConfig {
    NmpcConfig { qp_solver: solver, ..NmpcConfig::default() }
}

const SOLVERS: [QpSolver; 2] = [QpSolver::Clarabel, QpSolver::ActiveSet];

#[test]
fn s_curve_max_tracking_error_within_5_cm() {
    for solver in SOLVERS {
        let e = run(ScenarioConfig::s_curve(), with(solver));
        assert_eq!(e.end_reason, Some(EndReason::Goal));
        let worst = max_cross_track(&e);
        assert!(worst <= 0.05, "{solver:?}: max cross-track {worst} m (the paper: < 0.1 m)");
        assert!(e.fallbacks.iter().all(|f| !f));
    }
}

#[test]
fn cloverleaf_max_tracking_error_within_8_cm() {
    for solver in SOLVERS {
        let e = run(ScenarioConfig::cloverleaf(), with(solver));
        assert_eq!(e.end_reason, Some(EndReason::Goal));
        let worst = max_cross_track(&e);
        assert!(worst <= 0.08, "{solver:?}: max cross-track {worst} m (the paper: 0.1088 m)");
    }
}

#[test]
fn circle_with_obstacles_keeps_clearance_and_returns_to_the_path() {
    for solver in SOLVERS {
        circle_keeps_clearance(with(solver));
    }
}

fn circle_keeps_clearance(nmpc: NmpcConfig) {
    let config = ScenarioConfig::circle_obstacles();
    let e = run(config.clone(), nmpc);
    assert_eq!(e.end_reason, Some(EndReason::Goal), "no collision, lap completed");
    for (i, d) in min_distances(&e, 3).into_iter().enumerate() {
        assert!((0.3..=0.4).contains(&d), "obstacle {i}: min centre distance {d} m");
    }
    let worst = max_cross_track(&e);
    assert!(worst <= 0.6, "max deviation {worst} m (the paper: 0.9035 m)");
    for (i, t) in recovery_times(&e, &config, 0.05).into_iter().enumerate() {
        assert!(t <= 3.0, "obstacle {i}: back within 5 cm after {t} s");
    }
    assert!(e.infos.iter().all(|i| !i.safety_violation));
}

/// Steps `env` under `agent` for `steps` steps (or to the episode's end), checking every action.
fn act_checked(env: &mut FishEnv, agent: &mut Nmpc, steps: usize) -> Vec<SolveStatus> {
    let mut obs = [0.0f32; OBS_DIM];
    let mut statuses = Vec::new();
    for _ in 0..steps {
        let action = agent.act(&env.situation().unwrap()).unwrap();
        assert!(action.iter().all(|a| a.is_finite() && (-1.0..=1.0).contains(a)), "{action:?}");
        let report = agent.last_solve();
        assert!(report.solve_time.is_finite());
        statuses.push(report.status);
        if env.step(action, &mut obs).unwrap().end_reason.is_some() {
            break;
        }
    }
    statuses
}

#[test]
fn a_thousand_injected_faults_give_only_finite_actions_in_the_box() {
    for solver in SOLVERS {
        injected_faults(solver);
    }
}

fn injected_faults(solver: QpSolver) {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let mut fallbacks = 0;
    for case in 0..1000 {
        let mut scenario = if case % 2 == 0 {
            ScenarioConfig::circle_obstacles()
        } else {
            ScenarioConfig::s_curve()
        };
        let mut nmpc = with(solver);
        let kind = case % 4;
        match kind {
            // QP iteration limit 1: no interior-point QP can finish (the active set's can,
            // where one change of the active set is all a QP needs).
            0 => nmpc.qp_max_iterations = 1,
            // Absurd weights.
            1 => {
                let mut absurd = || [0.0, 1e-9, 1e9][rng.random_range(0..3)];
                nmpc.position_weight = absurd();
                nmpc.velocity_weight = absurd();
                nmpc.control_weight = absurd().max(1e-9);
                nmpc.obstacle_weight = absurd();
                nmpc.slack_weight = absurd();
                nmpc.slack_weight_quadratic = absurd().max(1e-9);
                nmpc.step_damping = absurd().min(1e6);
            }
            // Unreachable references: far away, fast, with a tiny acceleration limit.
            2 => {
                scenario.max_acceleration = rng.random_range(1e-3..0.05);
                scenario.speed = rng.random_range(5.0..20.0);
                scenario.lose_track_distance = 1e4;
                scenario.start = Some([
                    rng.random_range(-100.0..100.0),
                    rng.random_range(-100.0..100.0),
                    rng.random_range(-10.0..10.0),
                    rng.random_range(-1e3..1e3),
                    rng.random_range(-1e3..1e3),
                ]);
            }
            // Infeasible clearance: start inside an obstacle's safety circle.
            _ => {
                let start = scenario.start.unwrap();
                scenario.obstacles.push(Obstacle {
                    centre: [
                        start[3] + rng.random_range(-0.2..0.2),
                        start[4] + rng.random_range(-0.2..0.2),
                    ],
                    radius: 0.05,
                });
                scenario.safety_distance = 0.5;
            }
        }
        let mut env = FishEnv::new(scenario).unwrap();
        env.reset(Some(case as u64)).unwrap();
        let mut agent = Nmpc::new(nmpc).unwrap();
        agent.reset(&env.situation().unwrap()).unwrap();
        let statuses = act_checked(&mut env, &mut agent, 5);
        if kind == 0 && solver == QpSolver::Clarabel {
            assert_eq!(statuses[0], SolveStatus::SafeAction, "no plan yet: braking");
            assert!(statuses[1..].iter().all(|s| *s == SolveStatus::ShiftedPlan), "{statuses:?}");
        }
        // A fallback is reported exactly when the QP failed.
        let report = agent.last_solve();
        let failed = !matches!(report.qp_status, SolverStatus::Solved | SolverStatus::AlmostSolved);
        if report.sqp_iterations == 1 {
            assert_eq!(report.fallback, failed, "{solver:?} case {case}: {report:?}");
        }
        fallbacks += statuses.iter().filter(|s| **s != SolveStatus::Solved).count();
    }
    eprintln!("{solver:?}: {fallbacks} fallbacks or partial solves");
    assert!(fallbacks >= 250 * 5, "{solver:?}: fallbacks reported: {fallbacks}");
}

#[test]
fn act_rejects_an_unreset_env_and_agent() {
    let mut agent = Nmpc::new(NmpcConfig::default()).unwrap();
    let env = FishEnv::new(ScenarioConfig::s_curve()).unwrap();
    let err = env.situation().unwrap_err().to_string();
    assert!(err.contains("env.reset()"), "{err}");
    let mut env = env;
    env.reset(Some(0)).unwrap();
    let err = agent.act(&env.situation().unwrap()).unwrap_err().to_string();
    assert!(err.contains("reset"), "{err}");
    let bad =
        NmpcConfig { prediction_horizon: Some(2), control_horizon: Some(3), ..Default::default() };
    assert!(Nmpc::new(bad).unwrap_err().to_string().contains("control_horizon"));
}

#[test]
fn identical_situations_give_identical_actions() {
    let mut env = FishEnv::new(ScenarioConfig::circle_obstacles()).unwrap();
    env.reset(Some(0)).unwrap();
    let mut a = Nmpc::new(NmpcConfig::default()).unwrap();
    let mut b = Nmpc::new(NmpcConfig::default()).unwrap();
    a.reset(&env.situation().unwrap()).unwrap();
    b.reset(&env.situation().unwrap()).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    for _ in 0..200 {
        let (x, y) =
            (a.act(&env.situation().unwrap()).unwrap(), b.act(&env.situation().unwrap()).unwrap());
        assert_eq!(x, y);
        env.step(x, &mut obs).unwrap();
    }
}

/// One SQP iteration from the same situations: the two QP solvers solve the same convex QP,
/// so at a tolerance of 1e-10 their actions agree to 1e-6 (measured: 3e-7 on the obstacle
/// course, 6e-12 on the S-curve; at clarabel's default 1e-7 gap they differ by 5e-4).
#[test]
fn the_two_qp_solvers_give_the_same_actions_on_the_same_qps() {
    for config in [ScenarioConfig::circle_obstacles(), ScenarioConfig::s_curve()] {
        let mut env = FishEnv::new(config).unwrap();
        env.reset(Some(0)).unwrap();
        let one = |solver| NmpcConfig { sqp_iterations: 1, qp_tolerance: 1e-10, ..with(solver) };
        let mut ip = Nmpc::new(one(QpSolver::Clarabel)).unwrap();
        let mut active = Nmpc::new(one(QpSolver::ActiveSet)).unwrap();
        let mut steer = Nmpc::new(NmpcConfig::default()).unwrap();
        let mut obs = [0.0f32; OBS_DIM];
        let mut worst = 0.0f64;
        for step in 0..400 {
            let situation = env.situation().unwrap();
            // Each acts from a fresh reset (a zero plan): the same QP for both.
            for agent in [&mut ip, &mut active] {
                agent.reset(&situation).unwrap();
            }
            if step == 0 {
                steer.reset(&situation).unwrap();
            }
            let (x, y) = (ip.act(&situation).unwrap(), active.act(&situation).unwrap());
            assert_eq!(active.last_solve().qp_status, SolverStatus::Solved, "step {step}");
            worst = worst.max((x[0] - y[0]).abs()).max((x[1] - y[1]).abs());
            let action = steer.act(&situation).unwrap();
            if env.step(action, &mut obs).unwrap().end_reason.is_some() {
                break;
            }
        }
        eprintln!("largest action difference {worst}");
        assert!(worst <= 1e-6, "largest action difference {worst}");
    }
}

/// The active set's memory is sized at reset: acting allocates nothing at all (clarabel
/// allocates once per QP, see currents.rs).
#[test]
fn active_set_acts_without_allocating() {
    let config = ScenarioConfig::circle_obstacles();
    let mut env = FishEnv::new(config).unwrap();
    env.reset(Some(0)).unwrap();
    let mut agent =
        Nmpc::new(NmpcConfig { sqp_iterations: 20, ..with(QpSolver::ActiveSet) }).unwrap();
    agent.reset(&env.situation().unwrap()).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    let action = agent.act(&env.situation().unwrap()).unwrap();
    env.step(action, &mut obs).unwrap();
    let mut qps = 0;
    let count = crate::allocations_during(|| {
        for _ in 0..300 {
            let action = agent.act(&env.situation().unwrap()).unwrap();
            qps += agent.last_solve().sqp_iterations;
            env.step(action, &mut obs).unwrap();
        }
    });
    assert!(qps > 300, "{qps} QPs");
    assert_eq!(count, 0, "{count} allocations in {qps} QPs");
}

/// With the cheap QPs the SQP can run to convergence: at most 15 iterations per step track
/// the obstacle course's time-indexed reference as closely as IPOPT's converged solution of the
/// same problem (0.371 m, `python -m baselines.bench.nmpc`), within the 10 %, where
/// the default 3 iterations lag 0.749 m; the clearance holds as before.
#[test]
fn converged_sqp_tracks_the_obstacle_course_like_a_converged_solver() {
    let converged =
        NmpcConfig { sqp_iterations: 15, sqp_tolerance: 1e-3, ..with(QpSolver::ActiveSet) };
    let worst = |e: &Episode| e.infos.iter().map(|i| i.tracking_error).fold(0.0, f64::max);
    let e = run(ScenarioConfig::circle_obstacles(), converged.clone());
    let few = run(ScenarioConfig::circle_obstacles(), with(QpSolver::ActiveSet));
    eprintln!("max tracking error: {} m converged, {} m in 3 iterations", worst(&e), worst(&few));
    assert!(worst(&e) <= 1.1 * 0.371, "{} m", worst(&e));
    assert!(worst(&few) > 0.6, "{} m", worst(&few));
    circle_keeps_clearance(converged);
}

/// Not tuned to the course: on random tracks with 3–6 obstacles the converged active-set SQP
/// reaches every goal without a safety violation, and tracks the time-indexed reference at
/// least as closely on average as the default (this test prints the means of its 8 seeds:
/// 0.229 m against 0.237 m; seeds 0–29 through `NMPC(...).run_episode` on
/// `RandomTrack-v0` with `obstacle_count=[3, 6]` gave 0.265 m against 0.280 m).
#[test]
fn converged_sqp_holds_on_random_tracks_with_obstacles() {
    let mut config = ScenarioConfig::random_track();
    if let Some(r) = &mut config.random_obstacles {
        (r.min_count, r.max_count) = (3, 6);
    }
    let converged =
        NmpcConfig { sqp_iterations: 15, sqp_tolerance: 1e-3, ..with(QpSolver::ActiveSet) };
    let mut sums = [0.0f64; 2];
    for seed in 0..8 {
        for (sum, nmpc) in sums.iter_mut().zip([NmpcConfig::default(), converged.clone()]) {
            let mut env = FishEnv::new(config.clone()).unwrap();
            let mut agent = Nmpc::new(nmpc).unwrap();
            let e = run_episode(&mut env, &mut agent, Some(seed), None, true).unwrap();
            assert_eq!(e.end_reason, Some(EndReason::Goal), "seed {seed}");
            assert!(e.infos.iter().all(|i| !i.safety_violation), "seed {seed}");
            *sum += e.infos.iter().map(|i| i.tracking_error).fold(0.0, f64::max);
        }
    }
    eprintln!("mean max tracking error: default {}, converged {}", sums[0] / 8.0, sums[1] / 8.0);
    assert!(sums[1] <= sums[0], "{sums:?}");
}
