//! One closed-loop NMPC episode on a preset, entirely in Rust: the control-step times, SQP
//! iterations and tracking, for profilers and instruction counts.
//!
//! ```text
//! cargo run --release --example nmpc_episode -- [preset=CircleObstacles] [qp_solver=active_set] [sqp_iterations=15] [sqp_tolerance=1e-3]
//! ```
//!
//! Timings on a shared machine vary; instruction counts do not. Per control step, from
//! `valgrind --tool=cachegrind --cache-sim=no target/release/examples/nmpc_episode ...`
//! (its `I refs` over the steps printed; the env's own step is a few hundred of them).

use fishenv_core::agents::nmpc::{Nmpc, NmpcConfig, QpSolver};
use fishenv_core::agents::Agent;
use fishenv_core::env::{FishEnv, OBS_DIM};
use fishenv_core::scenario::ScenarioConfig;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, default: &str| args.get(i).cloned().unwrap_or_else(|| default.into());
    let preset = arg(0, "CircleObstacles");
    let config = NmpcConfig {
        qp_solver: QpSolver::parse(&arg(1, "active_set")).expect("qp_solver"),
        sqp_iterations: arg(2, "15").parse().expect("sqp_iterations"),
        sqp_tolerance: arg(3, "1e-3").parse().expect("sqp_tolerance"),
        ..NmpcConfig::default()
    };
    let mut env = FishEnv::new(ScenarioConfig::preset(&preset).expect("preset")).unwrap();
    env.reset(Some(0)).unwrap();
    let mut agent = Nmpc::new(config).unwrap();
    agent.reset(&env.situation().unwrap()).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    let (mut times, mut iterations, mut worst) = (Vec::new(), 0, 0.0f64);
    loop {
        let action = agent.act(&env.situation().unwrap()).unwrap();
        times.push(agent.last_solve().solve_time * 1e6);
        iterations += agent.last_solve().sqp_iterations;
        let info = env.step(action, &mut obs).unwrap();
        worst = worst.max(info.tracking_error);
        if info.end_reason.is_some() {
            break;
        }
    }
    let steps = times.len();
    times.sort_by(f64::total_cmp);
    let at = |q: f64| times[((steps - 1) as f64 * q).round() as usize];
    println!(
        "{preset}: {steps} steps, {:.2} SQP iterations per step, median {:.1} µs, p95 {:.1} µs, \
         p99 {:.1} µs, max tracking error {worst:.4} m",
        iterations as f64 / steps as f64,
        at(0.5),
        at(0.95),
        at(0.99)
    );
}
