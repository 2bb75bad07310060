//! The batch: equal to N single envs (next-step autoreset), thread-count independent,
//! rejected steps change nothing, no allocation per step.

use fishenv_core::env::info::{F64_NAMES, N_F64};
use fishenv_core::env::{FishEnv, OBS_DIM};
use fishenv_core::scenario::ScenarioConfig;
use fishenv_core::vec_env::VecEnv;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::allocations_during;

/// Index of the `time` column in a float64 info row.
const TIME: usize = {
    let mut i = 0;
    while !matches!(F64_NAMES[i].as_bytes(), b"time") {
        i += 1;
    }
    i
};

fn actions(rng: &mut ChaCha8Rng, n: usize) -> Vec<f32> {
    (0..2 * n).map(|_| rng.random_range(-1.2f32..1.2)).collect()
}

/// Steps `n` single envs the way the batch does (next-step autoreset) and compares.
fn equal_to_single_envs(name: &str, n: usize, threads: usize, steps: usize) {
    let config = ScenarioConfig::preset(name).unwrap();
    let mut batch_env = VecEnv::new(config.clone(), n, threads).unwrap();
    let mut singles: Vec<FishEnv> = (0..n).map(|_| FishEnv::new(config.clone()).unwrap()).collect();
    let mut pending = vec![false; n];
    let mut b = batch_env.outputs();
    let seeds: Vec<Option<u64>> = (0..n as u64).map(|i| Some(100 + i)).collect();
    batch_env.reset(&seeds, b.buffers()).unwrap();
    for (i, env) in singles.iter_mut().enumerate() {
        let obs = env.reset(Some(100 + i as u64)).unwrap();
        assert_eq!(&b.obs[i * OBS_DIM..(i + 1) * OBS_DIM], &obs[..]);
    }
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut ends = 0;
    for _ in 0..steps {
        let a = actions(&mut rng, n);
        batch_env.step(&a, b.buffers()).unwrap();
        for (i, env) in singles.iter_mut().enumerate() {
            let mut obs = [0.0f32; OBS_DIM];
            let (reward, term, trunc) = if pending[i] {
                obs = env.reset(None).unwrap();
                pending[i] = false;
                (0.0, false, false)
            } else {
                let info = env.step([a[2 * i] as f64, a[2 * i + 1] as f64], &mut obs).unwrap();
                pending[i] = info.end_reason.is_some();
                ends += pending[i] as usize;
                let term = info.end_reason.is_some_and(|e| e.is_termination());
                (info.reward.total, term, info.end_reason.is_some() && !term)
            };
            assert_eq!(&b.obs[i * OBS_DIM..(i + 1) * OBS_DIM], &obs[..], "{name} env {i}");
            assert_eq!(b.rewards[i], reward);
            assert_eq!((b.terminated[i], b.truncated[i]), (term, trunc));
            // Every info column, through the schema's row (the reset's info after a reset).
            let row = env.last_info().unwrap().f64_row();
            assert_eq!(&b.info.f64_columns[i * N_F64..(i + 1) * N_F64], &row[..]);
            assert_eq!(b.info.f64_columns[i * N_F64 + TIME], env.time());
            assert_eq!(b.info.int_columns[i], env.last_info().unwrap().safety_violations as i64);
        }
    }
    assert!(ends > 0, "some episodes ended, so autoreset was exercised");
}

#[test]
fn one_env_and_64_envs_equal_single_envs_through_resets() {
    for name in ["CircleObstacles", "RandomTrack", "RandomTrackPool"] {
        equal_to_single_envs(name, 1, 1, 400);
        equal_to_single_envs(name, 64, 1, 300);
        equal_to_single_envs(name, 200, 2, 300);
    }
}

#[test]
fn rejected_step_changes_nothing() {
    let mut v = VecEnv::new(ScenarioConfig::s_curve(), 8, 1).unwrap();
    let mut b = v.outputs();
    assert!(v.step(&[0.0; 16], b.buffers()).is_err(), "step before reset");
    v.reset(&[Some(1); 8], b.buffers()).unwrap();
    let before: Vec<_> = v.envs().iter().map(|e| (*e.state(), e.time())).collect();
    let mut bad = vec![0.1f32; 16];
    bad[11] = f32::NAN;
    let err = v.step(&bad, b.buffers()).unwrap_err().to_string();
    assert!(err.contains("actions") && err.contains("env 5"), "{err}");
    assert!(v.step(&[0.0; 14], b.buffers()).unwrap_err().to_string().contains("(8, 2)"));
    let after: Vec<_> = v.envs().iter().map(|e| (*e.state(), e.time())).collect();
    assert_eq!(before, after);
    assert!(v.reset(&[None; 3], b.buffers()).unwrap_err().to_string().contains("8 seeds"));
    assert!(VecEnv::new(ScenarioConfig::s_curve(), 0, 1)
        .unwrap_err()
        .to_string()
        .contains("num_envs"));
}

#[test]
fn no_allocation_per_batch_step() {
    // One thread: the counting allocator sees this thread's allocations only.
    let mut v = VecEnv::new(ScenarioConfig::circle_obstacles(), 256, 1).unwrap();
    let mut b = v.outputs();
    v.reset(&vec![Some(3); 256], b.buffers()).unwrap();
    let a = vec![0.05f32; 512];
    v.step(&a, b.buffers()).unwrap();
    let count = allocations_during(|| {
        for _ in 0..100 {
            v.step(&a, b.buffers()).unwrap();
        }
    });
    assert_eq!(count, 0);
}

/// Same-step autoreset (SB3): an ended sub-env is reset within the step; its last observation
/// goes to `final_obs`, its reward, flags and info stay the last step's. Equal to single envs
/// that reset (unseeded) right after an episode ends, on 1 and 2 threads.
#[test]
fn same_step_autoreset_equals_single_envs_reset_at_once() {
    use fishenv_core::vec_env::Autoreset;
    for threads in [1, 2] {
        // 4 × MIN_CHUNK (64): two threads split the batch.
        let (n, config) = (256, ScenarioConfig::preset("RandomTrack").unwrap());
        let mut batch_env = VecEnv::new(config.clone(), n, threads).unwrap();
        batch_env.set_autoreset(Autoreset::SameStep).unwrap();
        let mut singles: Vec<FishEnv> =
            (0..n).map(|_| FishEnv::new(config.clone()).unwrap()).collect();
        let mut b = batch_env.outputs();
        let mut final_obs = vec![0.0f32; n * OBS_DIM];
        let seeds: Vec<Option<u64>> = (0..n as u64).map(|i| Some(500 + i)).collect();
        batch_env.reset(&seeds, b.buffers().with_final_obs(&mut final_obs)).unwrap();
        for (i, env) in singles.iter_mut().enumerate() {
            env.reset(Some(500 + i as u64)).unwrap();
        }
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut ends = 0;
        for _ in 0..400 {
            let a = actions(&mut rng, n);
            batch_env.step(&a, b.buffers().with_final_obs(&mut final_obs)).unwrap();
            for (i, env) in singles.iter_mut().enumerate() {
                let row = i * OBS_DIM..(i + 1) * OBS_DIM;
                let mut obs = [0.0f32; OBS_DIM];
                let info = env.step([a[2 * i] as f64, a[2 * i + 1] as f64], &mut obs).unwrap();
                assert_eq!(b.rewards[i], info.reward.total);
                assert_eq!(&b.info.f64_columns[i * N_F64..(i + 1) * N_F64], &info.f64_row()[..]);
                assert_eq!(b.info.reset[i], info.end_reason.is_some());
                let term = info.end_reason.is_some_and(|e| e.is_termination());
                assert_eq!(
                    (b.terminated[i], b.truncated[i]),
                    (term, info.end_reason.is_some() && !term)
                );
                if info.end_reason.is_some() {
                    ends += 1;
                    assert_eq!(&final_obs[row.clone()], &obs[..], "last observation of env {i}");
                    obs = env.reset(None).unwrap();
                }
                assert_eq!(&b.obs[row], &obs[..], "env {i}, {threads} threads");
            }
        }
        assert!(ends > 50, "only {ends} episodes ended");
    }
}

#[test]
fn same_step_autoreset_needs_its_final_obs_buffer() {
    use fishenv_core::vec_env::Autoreset;
    let mut batch_env = VecEnv::new(ScenarioConfig::s_curve(), 4, 1).unwrap();
    batch_env.set_autoreset(Autoreset::SameStep).unwrap();
    let mut b = batch_env.outputs();
    let error = batch_env.reset(&[Some(0); 4], b.buffers()).unwrap_err();
    assert_eq!(error.to_string(), "invalid `final_obs`: buffer holds 0 entries, needs 116");
}

#[test]
fn the_autoreset_mode_cannot_change_while_a_reset_is_pending() {
    use fishenv_core::vec_env::Autoreset;
    let mut config = ScenarioConfig::s_curve();
    config.max_episode_steps = Some(2);
    let mut batch_env = VecEnv::new(config, 2, 1).unwrap();
    let mut b = batch_env.outputs();
    batch_env.reset(&[Some(0), Some(1)], b.buffers()).unwrap();
    for _ in 0..2 {
        batch_env.step(&[0.1; 4], b.buffers()).unwrap();
    }
    assert!(b.truncated.iter().all(|&t| t), "both episodes ended at the step limit");
    assert!(batch_env.set_autoreset(Autoreset::SameStep).is_err());
    batch_env.reset(&[None, None], b.buffers()).unwrap();
    batch_env.set_autoreset(Autoreset::SameStep).unwrap();
    assert_eq!(batch_env.autoreset(), Autoreset::SameStep);
}
