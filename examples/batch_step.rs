//! Steps a batch of CircleObstacles envs with random actions and prints the time per env-step:
//! the Rust side of `python -m baselines.bench.vector`, for profilers.
//!
//! ```text
//! cargo run --release --example batch_step -- [steps=1000] [threads=1] [num_envs=8192] [water]
//! ```
//!
//! `water` is `calm` (default), `uniform` (0.2 m/s), `turbulence` (Gauss–Markov, 0.1 m/s, 2 s)
//! or `everything` (both, damping, a 50 ms lag, 1 mm noise, a 1 m/s speed limit); `moving`
//! is calm water with the course's obstacles moving as `MovingObstacles-v0` moves them (and
//! their velocities observed), without that id's speed cap.
//!
//! Timings on a shared machine vary; instruction and branch-mispredict counts do not. Per
//! env-step, from the difference of two runs (the first only builds and resets the batch):
//!
//! ```text
//! valgrind --tool=cachegrind --cache-sim=no --branch-sim=yes target/release/examples/batch_step 0 1
//! valgrind --tool=cachegrind --cache-sim=no --branch-sim=yes target/release/examples/batch_step 100 1
//! ```
//! (difference of `I refs` and of `Mispredicts`, divided by 100 × 8192).

use fishenv_core::scenario::ScenarioConfig;
use fishenv_core::vec_env::VecEnv;
use fishenv_core::water::{CurrentSpec, GaussMarkovSpec, Param, UniformSpec, WaterConfig};

/// The water of case `name`.
fn water(name: &str) -> WaterConfig {
    let uniform = CurrentSpec::Uniform(UniformSpec {
        speed: Param::Fixed(0.2),
        direction: Param::Fixed(1.0),
    });
    let turbulence = CurrentSpec::GaussMarkov(GaussMarkovSpec {
        intensity: Param::Fixed(0.1),
        time_constant: Param::Fixed(2.0),
    });
    match name {
        "calm" => WaterConfig::default(),
        "uniform" => WaterConfig { current: vec![uniform], ..Default::default() },
        "turbulence" => WaterConfig { current: vec![turbulence], ..Default::default() },
        "everything" => WaterConfig {
            current: vec![uniform, turbulence],
            damping: [Param::Fixed(0.1), Param::Fixed(0.2)],
            actuator_lag: Param::Fixed(0.05),
            observation_noise: [Param::Fixed(0.001); 3],
            max_speed: Some(Param::Fixed(1.0)),
            ..Default::default()
        },
        other => panic!("water must be calm, uniform, turbulence or everything, got {other:?}"),
    }
}
use rand::{RngExt, SeedableRng};

fn main() {
    let arg = |k: usize, default: usize| -> usize {
        std::env::args().nth(k).map_or(default, |s| s.parse().expect("a non-negative integer"))
    };
    let (steps, threads, n) = (arg(1, 1000), arg(2, 1), arg(3, 8192));
    let mut config = ScenarioConfig::circle_obstacles();
    match std::env::args().nth(4).as_deref() {
        Some("moving") => {
            let moving = ScenarioConfig::moving_obstacles();
            config.obstacle_motions = moving.obstacle_motions;
            config.observe_obstacle_velocities = true;
        }
        name => config.water = water(name.unwrap_or("calm")),
    }
    let mut batch = VecEnv::new(config, n, threads).unwrap();
    let mut outputs = batch.outputs();
    let seeds: Vec<Option<u64>> = (0..n as u64).map(Some).collect();
    batch.reset(&seeds, outputs.buffers()).unwrap();
    // As bench_vector draws them: 64 per-env random action arrays in U(-0.3, 0.3), cycled.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let pool: Vec<Vec<f32>> =
        (0..64).map(|_| (0..2 * n).map(|_| rng.random_range(-0.3f32..0.3)).collect()).collect();
    let start = std::time::Instant::now();
    for k in 0..steps {
        batch.step(&pool[k % pool.len()], outputs.buffers()).unwrap();
    }
    let seconds = start.elapsed().as_secs_f64();
    let env_steps = (steps * n) as f64;
    println!(
        "{n} envs x {steps} steps on {threads} thread(s): {:.1} ns per env-step, {:.2} M env-steps/s",
        seconds / env_steps * 1e9,
        env_steps / seconds / 1e6
    );
}
