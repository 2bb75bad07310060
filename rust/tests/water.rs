//! The plant in disturbed water: currents move the fish as Fossen's relative-velocity form
//! says, damping, lag and the speed limit act as stated, noise reaches only the observation,
//! and with every disturbance off the plant is the model bit for bit.

use fishenv_core::env::{FishEnv, OBS_DIM};
use fishenv_core::model::{Integrator, State, U, V, X, Y};
use fishenv_core::scenario::ScenarioConfig;
use fishenv_core::water::{CurrentSpec, GaussMarkovSpec, Param, UniformSpec, WaterConfig};

use crate::allocations_during;

fn uniform(speed: f64, direction: f64) -> CurrentSpec {
    CurrentSpec::Uniform(UniformSpec {
        speed: Param::Fixed(speed),
        direction: Param::Fixed(direction),
    })
}

/// The states of `steps` steps of a fixed action sequence from reset(seed).
fn states(config: &ScenarioConfig, seed: u64, steps: usize) -> Vec<(State, Vec<f32>, f64)> {
    let mut env = FishEnv::new(config.clone()).unwrap();
    env.reset(Some(seed)).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    let mut out = Vec::new();
    for k in 0..steps {
        let a = [((k as f64) * 0.37).sin(), ((k as f64) * 0.23).cos()];
        let info = env.step(a, &mut obs).unwrap();
        out.push((*env.state(), obs.to_vec(), info.reward.total));
        if info.end_reason.is_some() {
            break;
        }
    }
    out
}

#[test]
fn every_disturbance_off_is_the_calm_step_bit_for_bit() {
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        for mut config in [ScenarioConfig::circle_obstacles(), ScenarioConfig::s_curve()] {
            config.integrator = integrator;
            let calm = states(&config, 1, 400);
            // Not calm (a speed limit no action reaches, a zero current, zero damping, no
            // lag, gain 1, zero noise): the disturbed code path with nothing in it.
            config.water = WaterConfig {
                current: vec![uniform(0.0, 0.0)],
                max_speed: Some(Param::Fixed(100.0)),
                ..Default::default()
            };
            assert!(!config.water.is_calm());
            let disturbed = states(&config, 1, 400);
            assert_eq!(calm.len(), disturbed.len());
            for (k, (a, b)) in calm.iter().zip(&disturbed).enumerate() {
                let same = a.0.iter().zip(b.0.iter()).all(|(x, y)| x.to_bits() == y.to_bits());
                assert!(same, "{integrator:?} step {k}: {:?} vs {:?}", a.0, b.0);
                assert_eq!(a.1, b.1);
                assert_eq!(a.2.to_bits(), b.2.to_bits());
            }
        }
    }
}

#[test]
fn a_fish_at_rest_drifts_with_a_uniform_current() {
    let mut config = ScenarioConfig::s_curve();
    let (speed, direction) = (0.2, 2.0f64);
    config.water.current = vec![uniform(speed, direction)];
    let mut env = FishEnv::new(config.clone()).unwrap();
    env.reset(Some(0)).unwrap();
    let start = *env.state();
    let mut obs = [0.0f32; OBS_DIM];
    let n = 100;
    for _ in 0..n {
        let info = env.step([0.0, 0.0], &mut obs).unwrap();
        assert_eq!(info.current, [speed * direction.cos(), speed * direction.sin()]);
    }
    let t = n as f64 * config.dt;
    let s = env.state();
    assert_eq!((s[U], s[V]), (0.0, 0.0), "the speeds through the water stay zero");
    assert!((s[X] - start[X] - speed * direction.cos() * t).abs() < 1e-12);
    assert!((s[Y] - start[Y] - speed * direction.sin() * t).abs() < 1e-12);
}

#[test]
fn damping_gives_the_terminal_speed_of_its_drag_law() {
    let mut config = ScenarioConfig::s_curve();
    config.start = Some([0.0, 0.0, 0.0, 0.0, 5.0]);
    config.lose_track_distance = 1e4;
    config.max_episode_steps = Some(100_000);
    let (d1, d2) = (0.5, 2.0);
    config.water.damping = [Param::Fixed(d1), Param::Fixed(d2)];
    let mut env = FishEnv::new(config.clone()).unwrap();
    env.reset(Some(0)).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    // a = 1 m/s²: d1 u + d2 u² = a at u = (−d1 + √(d1² + 4 d2 a)) / (2 d2).
    let a = 0.2 * config.max_acceleration;
    for _ in 0..2000 {
        env.step([0.2, 0.0], &mut obs).unwrap();
    }
    let terminal = (-d1 + (d1 * d1 + 4.0 * d2 * a).sqrt()) / (2.0 * d2);
    assert!((env.state()[U] - terminal).abs() < 1e-6, "{} vs {terminal}", env.state()[U]);
}

#[test]
fn the_speed_limit_holds_at_every_step() {
    let mut config = ScenarioConfig::circle_obstacles();
    config.water.max_speed = Some(Param::Fixed(0.8));
    let mut env = FishEnv::new(config).unwrap();
    env.reset(Some(0)).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    let mut fastest = 0.0f64;
    for k in 0..400 {
        let info = env.step([1.0, if k % 50 < 25 { 1.0 } else { -1.0 }], &mut obs).unwrap();
        let s = env.state();
        fastest = fastest.max(s[U].hypot(s[V]));
        if info.end_reason.is_some() {
            break;
        }
    }
    assert!(fastest <= 0.8 + 1e-12, "{fastest}");
    assert!(fastest > 0.79, "full throttle reaches the limit: {fastest}");
}

#[test]
fn an_actuator_lag_is_a_first_order_response_and_the_gain_scales_it() {
    let mut config = ScenarioConfig::s_curve();
    let (lag, gain) = (0.1, 0.8);
    config.water.actuator_lag = Param::Fixed(lag);
    config.water.actuator_gain = Param::Fixed(gain);
    let mut env = FishEnv::new(config.clone()).unwrap();
    env.reset(Some(0)).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    let a = 0.5 * config.max_acceleration;
    let phi = (-config.dt / lag).exp();
    let mut u = 0.0;
    for k in 1..=20 {
        env.step([0.5, 0.0], &mut obs).unwrap();
        // Euler: u_k = u_{k−1} + T a_k, a_k = gain a (1 − φ^k).
        u += config.dt * gain * a * (1.0 - phi.powi(k));
        assert!((env.state()[U] - u).abs() < 1e-12, "step {k}: {} vs {u}", env.state()[U]);
    }
}

#[test]
fn observation_noise_reaches_the_observation_only() {
    let config = ScenarioConfig::circle_obstacles();
    let mut noisy = config.clone();
    noisy.water.observation_noise = [Param::Fixed(0.01), Param::Fixed(0.01), Param::Fixed(0.01)];
    let (a, b) = (states(&config, 2, 300), states(&noisy, 2, 300));
    assert_eq!(a.len(), b.len());
    let mut differ = 0;
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x.0, y.0, "the true state is the same");
        differ += usize::from(x.1 != y.1);
    }
    assert!(differ > 290, "the observations carry the noise ({differ} of {})", a.len());
    // The noise is the env's: seeded, so repeatable.
    assert_eq!(b, states(&noisy, 2, 300));
}

#[test]
fn randomised_water_is_drawn_in_its_ranges_at_each_reset() {
    let config = ScenarioConfig::random_track_currents();
    let mut env = FishEnv::new(config.clone()).unwrap();
    let mut gains = Vec::new();
    for seed in 0..20 {
        env.reset(Some(seed)).unwrap();
        let w = env.water();
        assert!((0.8..1.2).contains(&w.actuator_gain));
        assert!((0.0..0.05).contains(&w.actuator_lag));
        assert!(w.damping[0] < 0.2 && w.damping[1] < 0.3);
        let c = env.current();
        assert!(c[0].hypot(c[1]) < 0.3 + 4.0 * 0.05 * 2.0_f64.sqrt());
        gains.push(w.actuator_gain);
    }
    gains.sort_by(f64::total_cmp);
    gains.dedup();
    assert_eq!(gains.len(), 20, "every reset draws its own water");
    // A repeated seed draws the same water.
    env.reset(Some(3)).unwrap();
    let first = env.water().clone();
    env.reset(Some(3)).unwrap();
    assert_eq!(&first, env.water());
}

#[test]
fn no_allocation_per_step_in_disturbed_water() {
    let mut config = ScenarioConfig::circle_obstacles();
    config.water = WaterConfig {
        current: vec![
            uniform(0.2, 1.0),
            CurrentSpec::GaussMarkov(GaussMarkovSpec {
                intensity: Param::Fixed(0.1),
                time_constant: Param::Fixed(2.0),
            }),
        ],
        damping: [Param::Fixed(0.1), Param::Fixed(0.2)],
        actuator_lag: Param::Fixed(0.05),
        observation_noise: [Param::Fixed(0.001); 3],
        max_speed: Some(Param::Fixed(1.0)),
        ..Default::default()
    };
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        config.integrator = integrator;
        let mut env = FishEnv::new(config.clone()).unwrap();
        env.reset(Some(0)).unwrap();
        let mut obs = [0.0f32; OBS_DIM];
        env.step([0.1, 0.1], &mut obs).unwrap();
        let count = allocations_during(|| {
            for _ in 0..500 {
                if env.step([0.3, -0.2], &mut obs).unwrap().end_reason.is_some() {
                    break;
                }
            }
        });
        assert_eq!(count, 0, "{integrator:?}");
    }
}

#[test]
fn a_snapshot_in_turbulence_continues_bit_identically() {
    let mut config = ScenarioConfig::random_track_currents();
    config.max_episode_steps = Some(10_000);
    let mut env = FishEnv::new(config).unwrap();
    env.reset(Some(9)).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    for _ in 0..50 {
        env.step([0.4, 0.1], &mut obs).unwrap();
    }
    let mut copy = FishEnv::from_snapshot(&env.snapshot()).unwrap();
    let mut obs2 = [0.0f32; OBS_DIM];
    for _ in 0..100 {
        let a = env.step([0.4, -0.3], &mut obs).unwrap();
        let b = copy.step([0.4, -0.3], &mut obs2).unwrap();
        assert_eq!(a, b);
        assert_eq!(obs, obs2);
    }
}

#[test]
fn a_batch_with_a_flow_sensor_has_rows_of_31_equal_to_the_single_env() {
    use fishenv_core::vec_env::VecEnv;
    let mut config = ScenarioConfig::s_curve();
    config.water.current = vec![uniform(0.2, 0.7)];
    config.water.observe_current = true;
    let mut batch = VecEnv::new(config.clone(), 3, 1).unwrap();
    assert_eq!(batch.obs_width(), OBS_DIM + 2);
    let mut out = batch.outputs();
    batch.reset(&[Some(0), Some(1), Some(2)], out.buffers()).unwrap();
    let mut single = FishEnv::new(config).unwrap();
    single.reset(Some(1)).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    let mut extra = [0.0f32; 2];
    for _ in 0..20 {
        batch.step(&[0.1, 0.0, 0.1, 0.0, 0.1, 0.0], out.buffers()).unwrap();
        // The batch reads its actions as float32.
        single.step([0.1f32 as f64, 0.0], &mut obs).unwrap();
        single.write_extra_observation(&mut extra);
        let row = &out.obs[31..62];
        assert_eq!(&row[..OBS_DIM], &obs[..]);
        assert_eq!(&row[OBS_DIM..], &extra[..]);
    }
    let psi = single.state()[fishenv_core::model::PSI];
    let (cx, cy) = (0.2 * 0.7f64.cos(), 0.2 * 0.7f64.sin());
    assert!((extra[0] as f64 - (cx * psi.cos() + cy * psi.sin())).abs() < 1e-7);
    assert!((extra[1] as f64 - (cy * psi.cos() - cx * psi.sin())).abs() < 1e-7);
}
