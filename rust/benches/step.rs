//! Criterion benches of the hot paths: one env step per preset, the model step and its
//! Jacobians, a random track, and a batch step of 8192 envs (smooth and random actions).

use criterion::{criterion_group, criterion_main, Criterion};
use fishenv_core::env::{FishEnv, OBS_DIM};
use fishenv_core::model::{step, step_with_jacobians, Control, FishModel, Integrator, State};
use fishenv_core::scenario::ScenarioConfig;
use std::hint::black_box;

fn env_step(c: &mut Criterion) {
    for name in ["SCurve", "Cloverleaf", "CircleObstacles", "RandomTrack"] {
        bench_steps(c, &format!("env_step/{name}"), ScenarioConfig::preset(name).unwrap());
    }
}

/// One env step of `config` under a gentle action sequence, reset at an episode's end.
fn bench_steps(c: &mut Criterion, id: &str, config: ScenarioConfig) {
    let mut env = FishEnv::new(config).unwrap();
    env.reset(Some(0)).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    let mut i = 0u64;
    c.bench_function(id, |b| {
        b.iter(|| {
            i += 1;
            // A gentle seeded-looking sequence that keeps the fish near its path.
            let a = [0.2 * ((i % 7) as f64 / 7.0), 0.05 * ((i % 5) as f64 / 5.0 - 0.5)];
            let info = env.step(black_box(a), &mut obs).unwrap();
            if info.end_reason.is_some() {
                env.reset(None).unwrap();
            }
            black_box(&obs);
        })
    });
}

/// One step of the circle course in calm water, a uniform current, turbulence, and every
/// disturbance at once (the currents issue's speed goals: ≤ 1.2× and ≤ 1.5× calm).
fn env_step_water(c: &mut Criterion) {
    use fishenv_core::water::{CurrentSpec, GaussMarkovSpec, Param, UniformSpec, WaterConfig};
    let uniform = CurrentSpec::Uniform(UniformSpec {
        speed: Param::Fixed(0.2),
        direction: Param::Fixed(1.0),
    });
    let turbulence = CurrentSpec::GaussMarkov(GaussMarkovSpec {
        intensity: Param::Fixed(0.1),
        time_constant: Param::Fixed(2.0),
    });
    let cases = [
        ("calm", WaterConfig::default()),
        ("uniform", WaterConfig { current: vec![uniform], ..Default::default() }),
        ("turbulence", WaterConfig { current: vec![turbulence], ..Default::default() }),
        (
            "everything",
            WaterConfig {
                current: vec![uniform, turbulence],
                damping: [Param::Fixed(0.1), Param::Fixed(0.2)],
                actuator_lag: Param::Fixed(0.05),
                observation_noise: [Param::Fixed(0.001); 3],
                max_speed: Some(Param::Fixed(1.0)),
                ..Default::default()
            },
        ),
    ];
    for (name, water) in cases {
        let mut config = ScenarioConfig::circle_obstacles();
        config.water = water;
        bench_steps(c, &format!("env_step_water/{name}"), config);
    }
}

fn model_step(c: &mut Criterion) {
    let model = FishModel::default();
    let x = State::new(0.5, 0.05, 1.0, 3.0, 4.0);
    let a = Control::new(1.0, -0.5);
    for integrator in [Integrator::Euler, Integrator::Rk4] {
        c.bench_function(&format!("model_step/{}", integrator.name()), |b| {
            b.iter(|| step(&model, integrator, black_box(&x), black_box(&a), 0.02))
        });
        c.bench_function(&format!("model_step_jacobians/{}", integrator.name()), |b| {
            b.iter(|| step_with_jacobians(&model, integrator, black_box(&x), black_box(&a), 0.02))
        });
    }
}

fn random_track(c: &mut Criterion) {
    use fishenv_core::path::{Path, RandomTrackConfig};
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let config = RandomTrackConfig::default();
    c.bench_function("path/random_track", |b| {
        b.iter(|| Path::random_track(&mut rng, black_box(&config)).unwrap())
    });
}

criterion_group!(benches, env_step, env_step_water, model_step, random_track);
criterion_main!(benches, vec_benches);

fn vec_env_step(c: &mut Criterion) {
    use fishenv_core::vec_env::VecEnv;
    use rand::{RngExt, SeedableRng};
    let n = 8192;
    // Smooth actions (the same few values for every env, every step: predictable branches)
    // and, as `baselines/bench/vector.py` draws them, a pool of 64 per-env random action
    // arrays in U(-0.3, 0.3) cycled step by step.
    let smooth: Vec<Vec<f32>> =
        vec![(0..2 * n).map(|i| 0.05 * ((i % 7) as f32 / 7.0 - 0.3)).collect()];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let random: Vec<Vec<f32>> =
        (0..64).map(|_| (0..2 * n).map(|_| rng.random_range(-0.3f32..0.3)).collect()).collect();
    for (label, pool) in [("smooth", &smooth), ("random", &random)] {
        for threads in [1, 2] {
            let mut v = VecEnv::new(ScenarioConfig::circle_obstacles(), n, threads).unwrap();
            let mut outputs = v.outputs();
            let seeds: Vec<Option<u64>> = (0..n as u64).map(Some).collect();
            v.reset(&seeds, outputs.buffers()).unwrap();
            let name = format!("vec_env_step/CircleObstacles/{label}/{n}x{threads}");
            let mut call = 0usize;
            c.bench_function(&name, |b| {
                b.iter(|| {
                    call += 1;
                    v.step(black_box(&pool[call % pool.len()]), outputs.buffers()).unwrap()
                })
            });
        }
    }
}

criterion_group!(vec_benches, vec_env_step);
