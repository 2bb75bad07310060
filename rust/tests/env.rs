//! The environment core: determinism, rejected calls change nothing, clipping, bounds,
//! no allocation per step.

use fishenv_core::env::{EndReason, FishEnv, OBS_DIM};
use fishenv_core::observation;
use fishenv_core::obstacles::Obstacle;
use fishenv_core::scenario::ScenarioConfig;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::{allocations_during, presets};

/// Steps `env` with seeded random actions, resetting on episode ends; returns every output.
fn rollout(env: &mut FishEnv, seed: u64, steps: usize) -> Vec<(Vec<f32>, f64, Option<EndReason>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(1000 + seed);
    let mut out = Vec::new();
    let obs0 = env.reset(Some(seed)).unwrap();
    out.push((obs0.to_vec(), 0.0, None));
    let mut obs = [0.0f32; OBS_DIM];
    for _ in 0..steps {
        let action = [rng.random_range(-1.2..1.2), rng.random_range(-1.2..1.2)];
        let info = env.step(action, &mut obs).unwrap();
        out.push((obs.to_vec(), info.reward.total, info.end_reason));
        if info.end_reason.is_some() {
            env.reset(None).unwrap();
        }
    }
    out
}

#[test]
fn same_seed_gives_identical_rollouts_and_seeds_differ_on_random_tracks() {
    for config in presets() {
        let mut a = FishEnv::new(config.clone()).unwrap();
        let mut b = FishEnv::new(config.clone()).unwrap();
        assert_eq!(rollout(&mut a, 7, 1000), rollout(&mut b, 7, 1000), "{}", config.name);
    }
    let config = ScenarioConfig::random_track();
    let mut a = FishEnv::new(config.clone()).unwrap();
    let mut b = FishEnv::new(config).unwrap();
    a.reset(Some(1)).unwrap();
    b.reset(Some(2)).unwrap();
    let pa: Vec<[f64; 2]> = a.scenario().unwrap().path.positions().collect();
    let pb: Vec<[f64; 2]> = b.scenario().unwrap().path.positions().collect();
    assert_ne!(pa, pb);
}

#[test]
fn observations_stay_in_bounds_and_outputs_finite() {
    let (low, high) = observation::bounds();
    for config in presets() {
        let mut env = FishEnv::new(config.clone()).unwrap();
        for (obs, reward, _) in rollout(&mut env, 3, 20_000) {
            assert!(reward.is_finite(), "{}", config.name);
            for i in 0..OBS_DIM {
                assert!(
                    obs[i] >= low[i] && obs[i] <= high[i],
                    "{} obs[{i}] = {}",
                    config.name,
                    obs[i]
                );
            }
        }
    }
}

#[test]
fn rejected_step_changes_nothing_and_clipping_equals_the_bound() {
    let mut env = FishEnv::new(ScenarioConfig::circle_obstacles()).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    assert!(env.step([0.0, 0.0], &mut obs).is_err(), "step before reset");
    env.reset(Some(0)).unwrap();
    env.step([0.5, 0.1], &mut obs).unwrap();
    let before = env.clone();
    for bad in [[f64::NAN, 0.0], [0.0, f64::INFINITY], [f64::NEG_INFINITY, f64::NAN]] {
        let err = env.step(bad, &mut obs).unwrap_err().to_string();
        assert!(err.contains("action"), "{err}");
    }
    assert_eq!(env.state(), before.state());
    assert_eq!(env.time(), before.time());
    assert_eq!(env.steps(), before.steps());

    let mut clipped = env.clone();
    let mut obs_a = [0.0f32; OBS_DIM];
    let mut obs_b = [0.0f32; OBS_DIM];
    let a = env.step([100.0, -3.0], &mut obs_a).unwrap();
    let b = clipped.step([1.0, -1.0], &mut obs_b).unwrap();
    assert_eq!(a, b);
    assert_eq!(obs_a, obs_b);
    assert_eq!(env.state(), clipped.state());
}

#[test]
fn driving_into_an_obstacle_terminates_with_collision() {
    let mut config = ScenarioConfig::track();
    // An obstacle on the default track's path, 1.6 m ahead of the start.
    let start = FishEnv::new(config.clone()).unwrap();
    let mut probe = start.clone();
    probe.reset(Some(0)).unwrap();
    let ahead = probe.scenario().unwrap().path.at(1.6).position;
    config.obstacles = vec![Obstacle { centre: ahead, radius: 0.25 }];
    let mut env = FishEnv::new(config).unwrap();
    env.reset(Some(0)).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    let mut end = None;
    let mut violations = 0;
    for _ in 0..400 {
        // Full surge, no sway: the fish goes straight along its start heading.
        let info = env.step([0.3, 0.0], &mut obs).unwrap();
        violations = info.safety_violations;
        if info.end_reason.is_some() {
            end = info.end_reason;
            break;
        }
    }
    assert_eq!(end, Some(EndReason::Collision));
    assert!(violations > 0, "the safety distance was entered before the collision");
}

#[test]
fn no_allocation_per_step() {
    for config in presets() {
        let mut env = FishEnv::new(config.clone()).unwrap();
        env.reset(Some(5)).unwrap();
        let mut obs = [0.0f32; OBS_DIM];
        // Warm up, then count.
        for _ in 0..10 {
            env.step([0.2, 0.05], &mut obs).unwrap();
        }
        let count = allocations_during(|| {
            for i in 0..1000 {
                let a = if i % 2 == 0 { [0.3, 0.4] } else { [-0.1, -0.4] };
                if env.step(a, &mut obs).unwrap().end_reason.is_some() {
                    break;
                }
            }
        });
        assert_eq!(count, 0, "{} allocated {count} times in 1000 steps", config.name);
    }
}

#[test]
fn an_env_stays_small() {
    // The batch keeps N of these (fixed paths and the config are shared): memory per env and
    // cache misses per batch step both scale with it.
    let size = std::mem::size_of::<FishEnv>();
    assert!(size <= 1024, "FishEnv is {size} bytes");
    let env = FishEnv::new(ScenarioConfig::circle_obstacles()).unwrap();
    let clone = env.clone();
    assert!(std::ptr::eq(env.config(), clone.config()), "clones share the config");
}

/// Steps every fixed-path preset with `agent` to the end of an episode, checking the heading
/// error's sine and cosine in each observation (computed from the path tangent) against
/// libm's `sin_cos` of the wrapped difference: in f64 the tangent formula is within 2e-15 of
/// it, and the float32 entries are at most one bit apart. Returns (steps, entries one bit
/// apart).
fn heading_error_sin_cos_against_libm(
    agent: &mut dyn fishenv_core::agents::Agent,
) -> (usize, usize) {
    use fishenv_core::model::{wrap_angle, PSI, X, Y};
    let (mut steps, mut last_bit, mut worst) = (0usize, 0usize, 0.0f64);
    for config in presets().into_iter().filter(|c| c.name != "RandomTrack") {
        let mut env = FishEnv::new(config).unwrap();
        let mut obs = [0.0f32; OBS_DIM];
        env.reset(Some(0)).unwrap();
        agent.reset(&env.situation().unwrap()).unwrap();
        loop {
            let info = env.step(agent.act(&env.situation().unwrap()).unwrap(), &mut obs).unwrap();
            let (path, state) = (&env.scenario().unwrap().path, env.state());
            let projection = path.project_near([state[X], state[Y]], env.path_arc_length());
            let (sin, cos) = wrap_angle(state[PSI] - projection.point.heading).sin_cos();
            // The observation's formula, in f64.
            let (s, c) = state[PSI].sin_cos();
            let [t_cos, t_sin] = projection.tangent;
            worst = worst
                .max((s * t_cos - c * t_sin - sin).abs())
                .max((c * t_cos + s * t_sin - cos).abs());
            for (got, want) in [(obs[2], sin), (obs[3], cos)] {
                let want = want as f32;
                let bits = (got.to_bits() as i64 - want.to_bits() as i64).abs();
                assert!(bits <= 1, "{got} vs {want}: {bits} float32 ulps apart");
                last_bit += usize::from(bits == 1);
            }
            steps += 1;
            if info.end_reason.is_some() {
                break;
            }
        }
    }
    assert!(worst <= 2e-15, "tangent formula {worst:e} from libm");
    println!("{steps} steps: {last_bit} float32 entries one bit apart, f64 worst {worst:e}");
    (steps, last_bit)
}

/// The heading error's sine and cosine come from the path tangent rather than libm: on Pure
/// Pursuit episodes (small heading errors, where an absolute rather than relative error would
/// show first) the float32 observations differ at most in their last bit, in at most one
/// step in 1,000.
#[test]
fn heading_error_sin_cos_match_libm_to_the_last_float32_bit() {
    use fishenv_core::agents::pure_pursuit::{PurePursuit, PurePursuitConfig};
    let (steps, last_bit) = heading_error_sin_cos_against_libm(
        &mut PurePursuit::new(PurePursuitConfig::default()).unwrap(),
    );
    assert!(steps > 1000, "{steps} steps");
    assert!(last_bit * 1000 <= steps, "{last_bit} of {steps} steps differ in the last bit");
}

/// The same on NMPC episodes (tighter tracking).
#[test]
fn heading_error_nmpc_sin_cos_match_libm_to_the_last_float32_bit() {
    use fishenv_core::agents::nmpc::{Nmpc, NmpcConfig};
    let (steps, last_bit) =
        heading_error_sin_cos_against_libm(&mut Nmpc::new(NmpcConfig::default()).unwrap());
    assert!(steps > 1000, "{steps} steps");
    assert!(last_bit * 1000 <= steps, "{last_bit} of {steps} steps differ in the last bit");
}

#[test]
fn observation_entries_cover_every_index_once() {
    let mut next = 0;
    for entry in observation::ENTRIES {
        assert_eq!(entry.first, next, "{entry:?}");
        next += entry.len;
    }
    assert_eq!(next, OBS_DIM);
}

#[test]
fn derived_step_limits_beyond_the_largest_are_refused_and_resets_do_not_fail() {
    use fishenv_core::Error;
    let slow = ScenarioConfig { speed: 0.001, dt: 1e-4, ..ScenarioConfig::circle_obstacles() };
    match FishEnv::new(slow.clone()) {
        Err(Error::InvalidConfig { field, related, .. }) => {
            assert_eq!(field, "episode_steps");
            assert_eq!(related, ["speed", "dt"]);
        }
        other => panic!("{other:?}"),
    }
    // Set explicitly, the limit is the caller's.
    let mut env =
        FishEnv::new(ScenarioConfig { max_episode_steps: Some(10_000_000), ..slow }).unwrap();
    env.reset(Some(0)).unwrap();
    assert_eq!(env.scenario().unwrap().max_episode_steps, 10_000_000);
    // A reset leaves the generator's stream as a fresh env's: drawing from a copy is exact.
    let mut a = FishEnv::new(ScenarioConfig::random_track()).unwrap();
    let mut b = a.clone();
    for seed in [Some(4), None, None, Some(9), None] {
        assert_eq!(a.reset(seed).unwrap(), b.reset(seed).unwrap());
    }
}
