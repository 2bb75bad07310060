//! Criterion benches of one control step of each reference agent on the paper's presets,
//! from the states of a closed-loop run (the agent's own actions drive the env); each step
//! builds the env's situation (a few borrowed fields) as the rollout does. NMPC and DWA also
//! run on MovingObstacles (the circle course with its obstacles moving), beside
//! CircleObstacles: the cost of predicting the motion. NMPC runs with each QP solver
//! (`nmpc_active_set_act`: the dense active set, SQP run to convergence).

use criterion::{criterion_group, criterion_main, Criterion};
use fishenv_core::agents::dwa::{Dwa, DwaConfig};
use fishenv_core::agents::nmpc::{Nmpc, NmpcConfig, QpSolver};
use fishenv_core::agents::pure_pursuit::{PurePursuit, PurePursuitConfig};
use fishenv_core::agents::Agent;
use fishenv_core::env::{FishEnv, OBS_DIM};
use fishenv_core::scenario::ScenarioConfig;
use std::hint::black_box;

fn bench_agent(c: &mut Criterion, label: &str, scenario: &str, mut agent: Box<dyn Agent>) {
    let mut env = FishEnv::new(ScenarioConfig::preset(scenario).unwrap()).unwrap();
    env.reset(Some(0)).unwrap();
    agent.reset(&env.situation().unwrap()).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    c.bench_function(&format!("{label}/{scenario}"), |b| {
        b.iter(|| {
            let action = agent.act(black_box(&env.situation().unwrap())).unwrap();
            let info = env.step(action, &mut obs).unwrap();
            if info.end_reason.is_some() {
                env.reset(None).unwrap();
                agent.reset(&env.situation().unwrap()).unwrap();
            }
        })
    });
}

fn agents(c: &mut Criterion) {
    for scenario in ["SCurve", "Cloverleaf", "CircleObstacles"] {
        bench_agent(c, "nmpc_act", scenario, Box::new(Nmpc::new(NmpcConfig::default()).unwrap()));
        // The dense active-set QP with the SQP run to convergence (at most 15 iterations).
        let converged = NmpcConfig {
            qp_solver: QpSolver::ActiveSet,
            sqp_iterations: 15,
            sqp_tolerance: 1e-3,
            ..NmpcConfig::default()
        };
        bench_agent(c, "nmpc_active_set_act", scenario, Box::new(Nmpc::new(converged).unwrap()));
        let pp = PurePursuit::new(PurePursuitConfig::default()).unwrap();
        bench_agent(c, "pure_pursuit_act", scenario, Box::new(pp));
        bench_agent(c, "dwa_act", scenario, Box::new(Dwa::new(DwaConfig::default()).unwrap()));
    }
    let nmpc = Nmpc::new(NmpcConfig::default()).unwrap();
    bench_agent(c, "nmpc_act", "MovingObstacles", Box::new(nmpc));
    let dwa = Dwa::new(DwaConfig::default()).unwrap();
    bench_agent(c, "dwa_act", "MovingObstacles", Box::new(dwa));
}

criterion_group!(benches, agents);
criterion_main!(benches);
