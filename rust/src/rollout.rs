//! Closed-loop episodes run entirely in Rust: an agent on an env, no Python per step. Each
//! step the agent acts on the env's [`crate::agents::Situation`].

use crate::agents::Agent;
use crate::env::{EndReason, FishEnv, StepInfo, OBS_DIM};
use crate::error::Result;

/// Everything recorded over one episode; index 0 is the state after reset.
#[derive(Debug, Clone, Default)]
pub struct Episode {
    /// States [u, v, ψ, X, Y] after reset and after each step.
    pub states: Vec<[f64; 5]>,
    /// Simulation time of each state (s).
    pub times: Vec<f64>,
    /// Normalised actions applied, one per step.
    pub actions: Vec<[f64; 2]>,
    /// Info of each step (reward, errors, end reason).
    pub infos: Vec<StepInfo>,
    /// Distances to every obstacle centre after reset and after each step (m), row-major.
    pub obstacle_distances: Vec<f64>,
    /// Wall-clock time of each `act` (s).
    pub act_times: Vec<f64>,
    /// Whether each action came from a fallback.
    pub fallbacks: Vec<bool>,
    /// Why the episode ended (`None` if `max_steps` stopped it first).
    pub end_reason: Option<EndReason>,
}

/// Resets `env` with `seed` (unless `reset_env` is false: the caller just reset it) and
/// `agent` on it, then steps until the episode ends (or `max_steps`). Buffers are reserved up
/// front for the episode's step limit.
pub fn run_episode(
    env: &mut FishEnv,
    agent: &mut dyn Agent,
    seed: Option<u64>,
    max_steps: Option<usize>,
    reset_env: bool,
) -> Result<Episode> {
    if reset_env {
        env.reset(seed)?;
    }
    agent.reset(&env.situation()?)?;
    let limit = env.scenario().map(|s| s.max_episode_steps).unwrap_or(0);
    let limit = max_steps.map_or(limit, |m| m.min(limit));
    let mut episode = Episode::default();
    episode.states.reserve(limit + 1);
    episode.times.reserve(limit + 1);
    episode.actions.reserve(limit);
    episode.infos.reserve(limit);
    episode.act_times.reserve(limit);
    episode.fallbacks.reserve(limit);
    let record = |env: &FishEnv, e: &mut Episode| {
        let s = env.state();
        e.states.push([s[0], s[1], s[2], s[3], s[4]]);
        e.times.push(env.time());
        e.obstacle_distances.extend_from_slice(env.obstacle_distances());
    };
    record(env, &mut episode);
    let mut obs = [0.0f32; OBS_DIM];
    for _ in 0..limit {
        // Through the float32 action space, as a Python caller's step gets it, so both paths
        // give bit-identical episodes.
        let action = agent.act(&env.situation()?)?.map(|a| a as f32 as f64);
        let report = agent.last_report();
        episode.act_times.push(report.solve_time);
        episode.fallbacks.push(report.fallback);
        let info = env.step(action, &mut obs)?;
        episode.actions.push(action);
        episode.infos.push(info);
        record(env, &mut episode);
        if info.end_reason.is_some() {
            episode.end_reason = info.end_reason;
            break;
        }
    }
    Ok(episode)
}
