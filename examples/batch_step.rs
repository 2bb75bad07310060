//! Steps a batch of CircleObstacles envs with random actions and prints the time per env-step:
//! the Rust side of `python -m baselines.bench.vector`, for profilers.
//!
//! ```text
//! cargo run --release --example batch_step -- [steps=1000] [threads=1] [num_envs=8192]
//! ```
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
use rand::{RngExt, SeedableRng};

fn main() {
    let arg = |k: usize, default: usize| -> usize {
        std::env::args().nth(k).map_or(default, |s| s.parse().expect("a non-negative integer"))
    };
    let (steps, threads, n) = (arg(1, 1000), arg(2, 1), arg(3, 8192));
    let mut batch = VecEnv::new(ScenarioConfig::circle_obstacles(), n, threads).unwrap();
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
