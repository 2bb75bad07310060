//! Imitation rollouts for DAgger (Ross, Gordon & Bagnell 2011): a learner drives the fish
//! while an NMPC expert labels every state it visits with the action it would take.
//!
//! At each step the learner's [`Features`] are recorded with the expert's action for the
//! same situation; the action executed is the expert's with probability β and the learner's
//! otherwise (β = 1: plain demonstrations, β = 0: the learner alone, as DAgger's later
//! iterations run), with its own probability β_near in an encounter (an obstacle within
//! `near_gap` of its clearance; HG-DAgger's interventions, Kelly et al. 2019): NMPC may
//! pass an obstacle on either side, which one depends on its own last plan, and while the
//! learner drives that plan is not the state's, so its labels flip between the two detours
//! and a regression averages them into a collision; taking over the encounter, the expert
//! labels each detour from one committed plan. The expert follows in shadow: it re-plans from every state the mixture
//! reaches, and its disturbance estimator is told which action the plant actually got. Each
//! episode's coin flips come from ChaCha8 seeded with `mix_seed` on stream = the episode's
//! index, and each episode runs on its own clone of its env, so a batch gives the same
//! records whatever the number of threads.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::agents::mlp::{
    FeatureExtractor, Features, MlpConfig, MlpWeights, FEATURE_DIM, GAP_FEATURE,
};
use crate::agents::nmpc::{Nmpc, NmpcConfig};
use crate::agents::Agent;
use crate::env::{EndReason, FishEnv, OBS_DIM};
use crate::error::{num, Error, Result};
use crate::observation::N_OBSTACLES;

/// How a batch of imitation rollouts runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RolloutSettings {
    /// Probability in [0, 1] of executing the expert's action at a step.
    pub beta: f64,
    /// Probability in [0, 1] of executing the expert's action at a step where some obstacle
    /// is within `near_gap` of its required clearance (the learner's features' gaps): the
    /// expert takes over the encounters (HG-DAgger's interventions, Kelly et al. 2019), so
    /// that a detour's labels come from one committed plan.
    pub beta_near: f64,
    /// The gap (m) below which `beta_near` applies.
    pub near_gap: f64,
    /// Seed of the per-episode coin flips.
    pub mix_seed: u64,
    /// Whether the expert labels the states (false: the learner alone, for evaluation).
    pub label: bool,
    /// Step limit per episode (the env's own limit applies too).
    pub max_steps: Option<usize>,
}

/// What one episode was, for the learning curve.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RolloutSummary {
    /// Why it ended (`None`: the step limit stopped it).
    pub end_reason: Option<EndReason>,
    /// Steps taken.
    pub steps: usize,
    /// Steps that executed the expert's action.
    pub expert_steps: usize,
    /// Largest |cross-track error| (m).
    pub max_cross_track_error: f64,
    /// Root mean square of the distance to p_ref(t) over the steps (m).
    pub rms_tracking_error: f64,
    /// Smallest fish-centre-to-obstacle-centre distance (m; infinite without obstacles).
    pub min_obstacle_distance: f64,
    /// Steps closer than the safety distance to an obstacle.
    pub safety_violations: usize,
}

/// One episode's record: the learner's features at every step and the expert's label.
#[derive(Debug, Clone, Default)]
pub struct Rollout {
    /// The features the learner saw before each step.
    pub features: Vec<Features>,
    /// The expert's normalised action at each step (empty without labelling).
    pub expert_actions: Vec<[f32; 2]>,
    /// The outcome.
    pub summary: RolloutSummary,
}

/// Runs one episode on `env` (reset with `seed`); see the module docs. `learner` drives
/// (none: β must be 1), `expert` labels and drives with probability β.
pub fn rollout(
    env: &mut FishEnv,
    seed: Option<u64>,
    learner: Option<&MlpWeights>,
    features_config: MlpConfig,
    mut expert: Option<&mut Nmpc>,
    settings: &RolloutSettings,
    episode: u64,
) -> Result<Rollout> {
    env.reset(seed)?;
    let mut extractor = FeatureExtractor::new(features_config)?;
    let situation = env.situation()?;
    if let Some(expert) = expert.as_deref_mut() {
        expert.reset(&situation)?;
    }
    let a_max = situation.limits.max_acceleration;
    let width = learner.map_or(FEATURE_DIM, |w| w.max_width());
    let (mut a, mut b) = (vec![0.0f32; width], vec![0.0f32; width]);
    let mut rng = ChaCha8Rng::seed_from_u64(settings.mix_seed);
    rng.set_stream(episode);
    let limit = env.scenario().map_or(0, |s| s.max_episode_steps);
    let limit = settings.max_steps.map_or(limit, |m| m.min(limit));
    let mut record = Rollout::default();
    let summary = &mut record.summary;
    summary.min_obstacle_distance = f64::INFINITY;
    let mut squared_error = 0.0;
    let mut obs = [0.0f32; OBS_DIM];
    let mut features: Features = [0.0; FEATURE_DIM];
    for _ in 0..limit {
        let situation = env.situation()?;
        extractor.features(&situation, &mut features)?;
        let expert_action = match expert.as_deref_mut() {
            Some(e) => Some(e.act(&situation)?),
            None => None,
        };
        // Drawn every step, whoever drives, so β alone decides which steps the expert takes.
        let coin: f64 = rng.random();
        let gap = features[GAP_FEATURE..GAP_FEATURE + N_OBSTACLES]
            .iter()
            .fold(f32::MAX, |a, &b| a.min(b));
        let beta =
            if f64::from(gap) < settings.near_gap { settings.beta_near } else { settings.beta };
        let mut expert_drove = true;
        let action = match (expert_action, learner) {
            (Some(e), _) if coin < beta => e,
            (_, Some(w)) => {
                expert_drove = false;
                w.action(&features, &mut a, &mut b)
            }
            (Some(e), None) => e,
            (None, None) => unreachable!("checked by `rollouts`"),
        };
        summary.expert_steps += usize::from(expert_drove);
        // Through float32, as the Python API and `run_episode` pass actions.
        let action = action.map(|x| x as f32 as f64);
        extractor.applied(action, a_max);
        if let Some(e) = expert.as_deref_mut() {
            e.replace_applied(action, a_max);
        }
        record.features.push(features);
        if let Some(e) = expert_action {
            record.expert_actions.push([e[0] as f32, e[1] as f32]);
        }
        let info = env.step(action, &mut obs)?;
        summary.steps += 1;
        summary.max_cross_track_error =
            summary.max_cross_track_error.max(info.cross_track_error.abs());
        squared_error += info.tracking_error * info.tracking_error;
        summary.min_obstacle_distance =
            summary.min_obstacle_distance.min(info.min_obstacle_distance);
        summary.safety_violations += usize::from(info.safety_violation);
        if info.end_reason.is_some() {
            summary.end_reason = info.end_reason;
            break;
        }
    }
    summary.rms_tracking_error = (squared_error / summary.steps.max(1) as f64).sqrt();
    Ok(record)
}

/// Episode `i` on a clone of `envs[i]` reset with `seeds[i]`, in parallel over `threads`
/// threads (see the module docs); the records in episode order.
pub fn rollouts(
    envs: &[FishEnv],
    seeds: &[u64],
    learner: Option<&MlpWeights>,
    features_config: MlpConfig,
    expert: Option<&NmpcConfig>,
    settings: &RolloutSettings,
    threads: usize,
) -> Result<Vec<Rollout>> {
    use rayon::prelude::*;
    if envs.len() != seeds.len() {
        return Err(Error::argument(
            "seeds",
            format!("must hold one seed per env ({}), got {}", envs.len(), seeds.len()),
        ));
    }
    for (name, value) in [("beta", settings.beta), ("beta_near", settings.beta_near)] {
        if !(0.0..=1.0).contains(&value) {
            return Err(Error::argument(name, format!("must be in [0, 1], got {}", num(value))));
        }
    }
    if !(settings.near_gap >= 0.0 && settings.near_gap.is_finite()) {
        return Err(Error::argument(
            "near_gap",
            format!("must be finite and >= 0 m, got {}", num(settings.near_gap)),
        ));
    }
    if learner.is_none() && (expert.is_none() || settings.beta.min(settings.beta_near) < 1.0) {
        return Err(Error::argument(
            "learner",
            "is needed unless the expert labels and always drives (beta = 1)",
        ));
    }
    if settings.label != expert.is_some() {
        return Err(Error::argument("expert", "must be given exactly when labelling"));
    }
    if let Some(w) = learner {
        w.validate()?;
    }
    features_config.validate()?;
    if let Some(c) = expert {
        c.validate()?;
    }
    if threads == 0 {
        return Err(Error::argument("threads", "must be >= 1"));
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Error::state(format!("cannot start {threads} threads: {e}")))?;
    pool.install(|| {
        envs.par_iter()
            .zip(seeds.par_iter())
            .enumerate()
            .map(|(i, (env, &seed))| {
                let mut env = env.clone();
                let mut expert = expert.map(|c| Nmpc::new(c.clone())).transpose()?;
                rollout(
                    &mut env,
                    Some(seed),
                    learner,
                    features_config,
                    expert.as_mut(),
                    settings,
                    i as u64,
                )
                .map_err(|e| e.inside("envs", &format!("episode {i}")))
            })
            .collect()
    })
}
