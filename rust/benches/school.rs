//! Criterion benches of the school (the several-fish issue's speed goals): one school step
//! beside one single-fish step on the circle course (per fish: ≤ 1.5× the single step), and
//! the distributed NMPC's act beside one NMPC's on the single fish (per fish: ≤ 2×).

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use fishenv_core::agents::nmpc::{Nmpc, NmpcConfig};
use fishenv_core::agents::Agent;
use fishenv_core::env::{FishEnv, OBS_DIM};
use fishenv_core::scenario::ScenarioConfig;
use fishenv_core::school::controller::SchoolController;
use fishenv_core::school::{SchoolConfig, SchoolEnv};
use std::hint::black_box;
use std::time::{Duration, Instant};

/// The gentle action sequence of the step benches, by step count.
fn action(i: u64) -> [f64; 2] {
    [0.2 * ((i % 7) as f64 / 7.0), 0.05 * ((i % 5) as f64 / 5.0 - 0.5)]
}

fn steps(c: &mut Criterion) {
    let config = ScenarioConfig::preset("CircleObstacles").unwrap();
    let mut group = c.benchmark_group("school_step");
    let mut env = FishEnv::new(config.clone()).unwrap();
    env.reset(Some(0)).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    let mut i = 0u64;
    group.throughput(Throughput::Elements(1));
    // Steps only: an episode's end resets outside the clock (a school's reset clones its
    // fish; a lone fish's reuses its scenario), on both sides alike.
    group.bench_function("single", |b| {
        b.iter_custom(|iters| {
            let mut clock = Duration::ZERO;
            for _ in 0..iters {
                i += 1;
                let start = Instant::now();
                let info = env.step(black_box(action(i)), &mut obs).unwrap();
                clock += start.elapsed();
                if info.end_reason.is_some() {
                    env.reset(None).unwrap();
                }
            }
            clock
        })
    });
    for n in [1, 5, 8] {
        let school_config = SchoolConfig { n_fish: n, spacing: 0.45, ..SchoolConfig::default() };
        let mut school = SchoolEnv::new(config.clone(), school_config).unwrap();
        let mut obs = vec![0.0f32; n * school.obs_dim()];
        school.reset(Some(0), &mut obs).unwrap();
        let mut actions = vec![[0.0; 2]; n];
        group.throughput(Throughput::Elements(n as u64));
        group.bench_function(format!("fish/{n}"), |b| {
            b.iter_custom(|iters| {
                let mut clock = Duration::ZERO;
                for _ in 0..iters {
                    i += 1;
                    actions.iter_mut().for_each(|a| *a = action(i));
                    let start = Instant::now();
                    school.step(black_box(&actions), &mut obs).unwrap();
                    clock += start.elapsed();
                    if !school.swimming().iter().any(|&s| s) {
                        school.reset(None, &mut obs).unwrap();
                    }
                }
                clock
            })
        });
    }
    group.finish();
}

fn nmpc(c: &mut Criterion) {
    let config = ScenarioConfig::preset("CircleObstacles").unwrap();
    let mut group = c.benchmark_group("school_nmpc");
    group.sample_size(20);
    let mut env = FishEnv::new(config.clone()).unwrap();
    env.reset(Some(0)).unwrap();
    let mut agent = Nmpc::new(NmpcConfig::default()).unwrap();
    agent.reset(&env.situation().unwrap()).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    group.throughput(Throughput::Elements(1));
    group.bench_function("single", |b| {
        b.iter(|| {
            let action = agent.act(&env.situation().unwrap()).unwrap();
            if env.step(action, &mut obs).unwrap().end_reason.is_some() {
                env.reset(Some(0)).unwrap();
                agent.reset(&env.situation().unwrap()).unwrap();
            }
        })
    });
    let n = 5;
    let mut school = SchoolEnv::new(config, SchoolConfig::default()).unwrap();
    let mut obs = vec![0.0f32; n * school.obs_dim()];
    school.reset(Some(0), &mut obs).unwrap();
    let agents = (0..n).map(|_| Nmpc::new(NmpcConfig::default()).unwrap()).collect();
    let mut controller = SchoolController::new(agents);
    controller.reset(&school).unwrap();
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function("distributed/5", |b| {
        b.iter(|| {
            let actions = controller.act(&school).unwrap().to_vec();
            school.step(&actions, &mut obs).unwrap();
            if !school.swimming().iter().any(|&s| s) {
                school.reset(Some(0), &mut obs).unwrap();
                controller.reset(&school).unwrap();
            }
        })
    });
    group.finish();
}

criterion_group!(benches, steps, nmpc);
criterion_main!(benches);
