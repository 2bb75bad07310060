//! Runs the DWA closed loop on a preset and prints the median of its Rust-timed control steps:
//! the Rust side of `python -m baselines.bench.agents`, for profilers.
//!
//! ```text
//! cargo run --release --example dwa_act -- [preset=CircleObstacles] [steps=300]
//! ```
//!
//! Timings on a shared machine vary; instruction counts do not. Per control step, from the
//! difference of two runs (the first only builds and resets the env and the agent):
//!
//! ```text
//! valgrind --tool=cachegrind --cache-sim=no target/release/examples/dwa_act SCurve 0
//! valgrind --tool=cachegrind --cache-sim=no target/release/examples/dwa_act SCurve 100
//! ```
//! (difference of `I refs`, divided by 100).

use fishenv_core::agents::dwa::{Dwa, DwaConfig};
use fishenv_core::agents::Agent;
use fishenv_core::env::{FishEnv, OBS_DIM};
use fishenv_core::scenario::ScenarioConfig;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let preset = args.get(1).map_or("CircleObstacles", String::as_str);
    let steps: usize = args.get(2).map_or(300, |s| s.parse().expect("steps"));
    let mut env = FishEnv::new(ScenarioConfig::preset(preset).expect("preset")).unwrap();
    env.reset(Some(0)).unwrap();
    let mut dwa = Dwa::new(DwaConfig::default()).unwrap();
    dwa.reset(&env.situation().unwrap()).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    let mut times = Vec::with_capacity(steps);
    for _ in 0..steps {
        let action = dwa.act(&env.situation().unwrap()).unwrap();
        times.push(dwa.last_solve().solve_time);
        if env.step(action, &mut obs).unwrap().end_reason.is_some() {
            break;
        }
    }
    if !times.is_empty() {
        times.sort_by(f64::total_cmp);
        println!("{preset}: {} steps, median {:.1} µs", times.len(), times[times.len() / 2] * 1e6);
    }
}
