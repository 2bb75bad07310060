//! Criterion bench of one NMPC control step (linearise, condense, clarabel solve, line
//! search) on the paper's presets, from the states of a closed-loop run.

use criterion::{criterion_group, criterion_main, Criterion};
use fishenv_core::agents::nmpc::{Nmpc, NmpcConfig};
use fishenv_core::agents::Agent;
use fishenv_core::env::{FishEnv, OBS_DIM};
use fishenv_core::scenario::ScenarioConfig;
use std::hint::black_box;

fn nmpc_act(c: &mut Criterion) {
    for name in ["SCurve", "Cloverleaf", "CircleObstacles"] {
        let mut env = FishEnv::new(ScenarioConfig::preset(name).unwrap()).unwrap();
        env.reset(Some(0)).unwrap();
        let mut agent = Nmpc::new(NmpcConfig::default()).unwrap();
        agent.reset(&env).unwrap();
        let mut obs = [0.0f32; OBS_DIM];
        c.bench_function(&format!("nmpc_act/{name}"), |b| {
            b.iter(|| {
                let action = agent.act(black_box(&env)).unwrap();
                let info = env.step(action, &mut obs).unwrap();
                if info.end_reason.is_some() {
                    env.reset(None).unwrap();
                    agent.reset(&env).unwrap();
                }
            })
        });
    }
}

criterion_group!(benches, nmpc_act);
criterion_main!(benches);
