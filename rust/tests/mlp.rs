//! The learned-policy agent (`agents::mlp`) and DAgger's imitation rollouts (`imitation`):
//! features equal to the env's observation, a forward pass equal to a plain reference,
//! no allocation per act, weights checked by name, rollouts independent of the thread count
//! and β deciding who drives.

use fishenv_core::agents::mlp::{
    DenseLayer, FeatureExtractor, Mlp, MlpConfig, MlpWeights, OutputFrame, FEATURE_DIM,
    GAP_FEATURE, PATH_FEATURE,
};
use fishenv_core::agents::nmpc::NmpcConfig;
use fishenv_core::agents::Agent;
use fishenv_core::env::{FishEnv, OBS_DIM};
use fishenv_core::error::Error;
use fishenv_core::imitation::{rollouts, RolloutSettings};
use fishenv_core::scenario::ScenarioConfig;
use fishenv_core::schema::{self, Value};
use fishenv_core::water::{CurrentSpec, Param, UniformSpec};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A random network FEATURE_DIM → widths… → 2 with identity normalisation.
fn random_weights(widths: &[usize], seed: u64) -> MlpWeights {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut layers = Vec::new();
    let mut inputs = FEATURE_DIM;
    for &outputs in widths.iter().chain(&[2]) {
        let scale = 1.0 / (inputs as f32).sqrt();
        let weight =
            (0..inputs * outputs).map(|_| scale * (rng.random::<f32>() * 2.0 - 1.0)).collect();
        let bias = (0..outputs).map(|_| 0.1 * (rng.random::<f32>() * 2.0 - 1.0)).collect();
        layers.push(DenseLayer { inputs, outputs, weight, bias });
        inputs = outputs;
    }
    MlpWeights {
        output_frame: OutputFrame::Body,
        layers,
        feature_mean: vec![0.0; FEATURE_DIM],
        feature_scale: vec![1.0; FEATURE_DIM],
    }
}

/// The network written out plainly, in f64, for comparison.
fn reference_forward(w: &MlpWeights, features: &[f32]) -> [f64; 2] {
    let mut x: Vec<f64> = features
        .iter()
        .zip(&w.feature_mean)
        .zip(&w.feature_scale)
        .map(|((f, m), s)| f64::from((f - m) / s))
        .collect();
    for layer in &w.layers {
        x = (0..layer.outputs)
            .map(|o| {
                let row = &layer.weight[o * layer.inputs..(o + 1) * layer.inputs];
                let z: f64 = row.iter().zip(&x).map(|(w, v)| f64::from(*w) * v).sum();
                (z + f64::from(layer.bias[o])).tanh()
            })
            .collect();
    }
    [x[0], x[1]]
}

fn preset(name: &str) -> FishEnv {
    FishEnv::new(ScenarioConfig::preset(name).unwrap()).unwrap()
}

#[test]
fn features_are_the_observation_then_the_disturbance_and_dt() {
    for name in ["SCurve", "CircleObstacles", "RandomTrack", "Cloverleaf"] {
        let mut env = preset(name);
        let mut obs = env.reset(Some(7)).unwrap();
        let mut extractor = FeatureExtractor::new(MlpConfig::default()).unwrap();
        let mut features = [0.0f32; FEATURE_DIM];
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for step in 0..300 {
            extractor.features(&env.situation().unwrap(), &mut features).unwrap();
            for k in 0..OBS_DIM {
                let (f, o) = (features[k], obs[k]);
                assert!(
                    (f - o).abs() <= 1e-6 * o.abs().max(1.0),
                    "{name} step {step} [{k}]: {f} vs {o}"
                );
            }
            // Calm water, exact model: the estimate stays zero.
            assert!(features[OBS_DIM..OBS_DIM + 4].iter().all(|d| d.abs() < 1e-9), "{features:?}");
            assert_eq!(features[OBS_DIM + 4], env.config().dt as f32);
            // Gaps in [0, 2] m (2: an empty slot); the path-frame reference points are the
            // body-frame ones turned by the heading error (same lengths).
            assert!(features[GAP_FEATURE..GAP_FEATURE + 3].iter().all(|g| (0.0..=2.0).contains(g)));
            for k in 0..5 {
                let body = features[6 + 2 * k].hypot(features[7 + 2 * k]);
                let path =
                    features[PATH_FEATURE + 2 + 2 * k].hypot(features[PATH_FEATURE + 3 + 2 * k]);
                assert!(
                    (body - path).abs() < 1e-4 * body.max(1.0),
                    "{name} step {step}: {body} vs {path}"
                );
            }
            let action = [rng.random::<f64>() * 2.0 - 1.0, rng.random::<f64>() * 2.0 - 1.0];
            let action = action.map(|a| a as f32 as f64);
            extractor.applied(action, env.config().max_acceleration);
            if env.step(action, &mut obs).unwrap().end_reason.is_some() {
                break;
            }
        }
    }
}

#[test]
fn the_estimated_current_feature_finds_a_uniform_current() {
    let mut config = ScenarioConfig::preset("SCurve").unwrap();
    config.water.current = vec![CurrentSpec::Uniform(UniformSpec {
        speed: Param::Fixed(0.2),
        direction: Param::Fixed(0.0),
    })];
    let mut env = FishEnv::new(config).unwrap();
    env.reset(Some(0)).unwrap();
    let weights = random_weights(&[16], 3);
    let mut agent = Mlp::new(MlpConfig::default(), weights).unwrap();
    agent.reset(&env.situation().unwrap()).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    for _ in 0..200 {
        let action = agent.act(&env.situation().unwrap()).unwrap();
        env.step(action.map(|a| a as f32 as f64), &mut obs).unwrap();
    }
    let c = agent.disturbance().current;
    assert!((c[0] - 0.2).abs() < 0.01 && c[1].abs() < 0.01, "estimate {c:?}");
}

#[test]
fn the_forward_pass_matches_a_plain_reference_and_allocates_nothing() {
    let weights = random_weights(&[128, 64], 11);
    let mut agent = Mlp::new(MlpConfig::default(), weights.clone()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..200 {
        let features: [f32; FEATURE_DIM] = std::array::from_fn(|_| rng.random::<f32>() * 4.0 - 2.0);
        let got = agent.evaluate(&features);
        let want = reference_forward(&weights, &features);
        for k in 0..2 {
            assert!((got[k] - want[k]).abs() < 1e-5, "{got:?} vs {want:?}");
            assert!((-1.0..=1.0).contains(&got[k]));
        }
    }
    let mut env = preset("CircleObstacles");
    env.reset(Some(0)).unwrap();
    agent.reset(&env.situation().unwrap()).unwrap();
    let mut obs = [0.0f32; OBS_DIM];
    let count = crate::allocations_during(|| {
        for _ in 0..300 {
            let action = agent.act(&env.situation().unwrap()).unwrap();
            if env.step(action, &mut obs).unwrap().end_reason.is_some() {
                break;
            }
        }
    });
    assert_eq!(count, 0);
}

#[test]
fn a_path_frame_output_is_turned_into_the_body_frame_by_the_heading_error() {
    let mut weights = random_weights(&[16], 2);
    let mut body = Mlp::new(MlpConfig::default(), weights.clone()).unwrap();
    weights.output_frame = OutputFrame::Path;
    let mut path = Mlp::new(MlpConfig::default(), weights).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for _ in 0..100 {
        let mut features: [f32; FEATURE_DIM] = std::array::from_fn(|_| rng.random::<f32>() - 0.5);
        let theta = rng.random::<f64>() * std::f64::consts::TAU;
        (features[2], features[3]) = (theta.sin() as f32, theta.cos() as f32);
        let y = body.evaluate(&features);
        let (px, py) = (y[0] * std::f64::consts::SQRT_2, y[1] * std::f64::consts::SQRT_2);
        let (s, c) = (f64::from(features[2]), f64::from(features[3]));
        let want = [(c * px + s * py).clamp(-1.0, 1.0), (-s * px + c * py).clamp(-1.0, 1.0)];
        let got = path.evaluate(&features);
        assert!((got[0] - want[0]).abs() < 1e-6 && (got[1] - want[1]).abs() < 1e-6);
    }
}

fn argument_of<T: std::fmt::Debug>(result: Result<T, Error>) -> String {
    match result {
        Err(Error::InvalidArgument { argument, .. }) => argument,
        other => panic!("expected an argument error, got {other:?}"),
    }
}

#[test]
fn bad_weights_are_refused_by_name() {
    let good = random_weights(&[8], 0);
    let check = |f: &dyn Fn(&mut MlpWeights)| {
        let mut w = good.clone();
        f(&mut w);
        argument_of(Mlp::new(MlpConfig::default(), w))
    };
    assert_eq!(check(&|w| w.layers.clear()), "weights");
    assert_eq!(check(&|w| w.layers[0].inputs = 30), "weights.layers[0].weight");
    assert_eq!(check(&|w| w.layers[0].weight.pop().map(drop).unwrap()), "weights.layers[0].weight");
    assert_eq!(check(&|w| w.layers[1].bias.push(0.0)), "weights.layers[1].bias");
    assert_eq!(check(&|w| w.layers[1].weight[3] = f32::NAN), "weights.layers[1].weight");
    assert_eq!(check(&|w| w.feature_scale[4] = 0.0), "weights.feature_scale");
    assert_eq!(check(&|w| w.feature_mean.truncate(29)), "weights.feature_mean");
    let mut three = random_weights(&[8, 3], 0);
    three.layers.pop();
    assert_eq!(argument_of(Mlp::new(MlpConfig::default(), three)), "weights.layers[1].weight");
}

fn expert() -> NmpcConfig {
    let mut c = NmpcConfig::default();
    schema::apply_in(
        fishenv_core::agents::nmpc::KEYWORDS,
        &mut c,
        vec![
            ("qp_solver".into(), Value::Str("active_set".into())),
            ("sqp_iterations".into(), Value::Int(15)),
            ("sqp_tolerance".into(), Value::Real(1e-3)),
        ],
    )
    .unwrap();
    c
}

#[test]
fn rollouts_do_not_depend_on_the_thread_count_and_beta_decides_who_drives() {
    let envs: Vec<FishEnv> = (0..6).map(|_| preset("RandomTrack")).collect();
    let seeds: Vec<u64> = (100..106).collect();
    let learner = random_weights(&[32], 9);
    let run = |beta: f64, threads: usize| {
        let settings = RolloutSettings {
            beta,
            mix_seed: 4,
            label: true,
            max_steps: Some(150),
            beta_near: beta,
            near_gap: 0.0,
        };
        let config = MlpConfig::default();
        rollouts(&envs, &seeds, Some(&learner), config, Some(&expert()), &settings, threads)
            .unwrap()
    };
    let (one, two) = (run(0.5, 1), run(0.5, 2));
    for (a, b) in one.iter().zip(&two) {
        assert_eq!(a.features, b.features);
        assert_eq!(a.expert_actions, b.expert_actions);
        assert_eq!(a.summary, b.summary);
        assert_eq!(a.features.len(), a.expert_actions.len());
        let share = a.summary.expert_steps as f64 / a.summary.steps as f64;
        assert!(a.summary.steps < 20 || (0.25..=0.75).contains(&share), "share {share}");
    }
    // β = 1: the expert drives every step, so the episode is NMPC's own.
    for record in run(1.0, 2) {
        assert_eq!(record.summary.expert_steps, record.summary.steps);
    }
    // β = 0: the learner alone; the expert only labels, and its labels differ from the
    // learner's (random) actions.
    for record in run(0.0, 2) {
        assert_eq!(record.summary.expert_steps, 0);
        assert!(!record.expert_actions.is_empty());
    }
}

#[test]
fn expert_only_rollouts_are_nmpcs_episodes() {
    use fishenv_core::agents::nmpc::Nmpc;
    use fishenv_core::rollout::run_episode;
    let envs = vec![preset("CircleObstacles")];
    let settings = RolloutSettings {
        beta: 1.0,
        beta_near: 1.0,
        near_gap: 0.0,
        mix_seed: 0,
        label: true,
        max_steps: None,
    };
    let records =
        rollouts(&envs, &[0], None, MlpConfig::default(), Some(&expert()), &settings, 1).unwrap();
    let mut env = preset("CircleObstacles");
    let mut nmpc = Nmpc::new(expert()).unwrap();
    let episode = run_episode(&mut env, &mut nmpc, Some(0), None, true).unwrap();
    let labels: Vec<[f32; 2]> =
        episode.actions.iter().map(|a| [a[0] as f32, a[1] as f32]).collect();
    assert_eq!(records[0].expert_actions, labels);
    assert_eq!(records[0].summary.end_reason, episode.end_reason);
    assert_eq!(records[0].summary.steps, episode.actions.len());
}

#[test]
fn rollout_arguments_are_checked_by_name() {
    let envs = vec![preset("SCurve")];
    let settings = |beta| RolloutSettings {
        beta,
        beta_near: beta,
        near_gap: 0.5,
        mix_seed: 0,
        label: true,
        max_steps: Some(5),
    };
    let config = MlpConfig::default();
    let e = expert();
    assert_eq!(
        argument_of(rollouts(&envs, &[0, 1], None, config, Some(&e), &settings(1.0), 1)),
        "seeds"
    );
    assert_eq!(
        argument_of(rollouts(&envs, &[0], None, config, Some(&e), &settings(1.5), 1)),
        "beta"
    );
    assert_eq!(
        argument_of(rollouts(&envs, &[0], None, config, Some(&e), &settings(0.5), 1)),
        "learner"
    );
    assert_eq!(
        argument_of(rollouts(&envs, &[0], None, config, None, &settings(1.0), 1)),
        "learner"
    );
    assert_eq!(
        argument_of(rollouts(&envs, &[0], None, config, Some(&e), &settings(1.0), 0)),
        "threads"
    );
}
