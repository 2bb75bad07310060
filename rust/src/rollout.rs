//! Closed-loop episodes run entirely in Rust: an agent on an env, no Python per step. Each
//! step the agent acts on the env's [`crate::agents::Situation`].

use crate::agents::Agent;
use crate::env::{EndReason, FishEnv, StepInfo, OBS_DIM};
use crate::error::{try_reserve, Result};

/// Steps reserved up front: an episode's limit can be astronomically far beyond where it ends
/// (a slow reference at a small dt), so the buffers grow, fallibly, past this.
const INITIAL_STEPS: usize = 4096;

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
    /// With obstacles that can move, every slot's [`FishEnv::write_obstacle_info`] (distance,
    /// x, y, vx, vy) after reset and after each step, row-major; empty otherwise.
    pub obstacle_info: Vec<f64>,
    /// Wall-clock time of each `act` (s).
    pub act_times: Vec<f64>,
    /// Whether each action came from a fallback.
    pub fallbacks: Vec<bool>,
    /// Why the episode ended (`None` if `max_steps` stopped it first).
    pub end_reason: Option<EndReason>,
}

impl Episode {
    /// Room for `steps` more steps (`slots` obstacle distances each), or an out-of-memory
    /// error instead of an abort.
    fn reserve(&mut self, steps: usize, slots: usize) -> Result<()> {
        const WHAT: &str = "the episode record";
        try_reserve(&mut self.states, steps, WHAT)?;
        try_reserve(&mut self.times, steps, WHAT)?;
        try_reserve(&mut self.actions, steps, WHAT)?;
        try_reserve(&mut self.infos, steps, WHAT)?;
        try_reserve(&mut self.obstacle_distances, steps.saturating_mul(slots), WHAT)?;
        try_reserve(&mut self.act_times, steps, WHAT)?;
        try_reserve(&mut self.fallbacks, steps, WHAT)
    }
}

/// Resets `env` with `seed` (unless `reset_env` is false: the caller just reset it) and
/// `agent` on it, then steps until the episode ends (or `max_steps`). The record grows with
/// the episode; a failed allocation is an [`crate::Error::OutOfMemory`], never an abort.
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
    let slots = env.obstacle_distances().len();
    let mut episode = Episode::default();
    episode.reserve(limit.min(INITIAL_STEPS) + 1, slots)?;
    let moving = env.obstacle_info_width() > 1;
    let info_width = slots * env.obstacle_info_width();
    let record = |env: &FishEnv, e: &mut Episode| -> Result<()> {
        let s = env.state();
        e.states.push([s[0], s[1], s[2], s[3], s[4]]);
        e.times.push(env.time());
        e.obstacle_distances.extend_from_slice(env.obstacle_distances());
        if moving {
            try_reserve(&mut e.obstacle_info, info_width, "the episode record")?;
            let start = e.obstacle_info.len();
            e.obstacle_info.resize(start + info_width, 0.0);
            env.write_obstacle_info(&mut e.obstacle_info[start..]);
        }
        Ok(())
    };
    record(env, &mut episode)?;
    let mut obs = [0.0f32; OBS_DIM];
    for _ in 0..limit {
        // A no-op while the first reservation lasts; then the usual doubling, but fallible.
        episode.reserve(1, slots)?;
        // Through the float32 action space, as a Python caller's step gets it, so both paths
        // give bit-identical episodes.
        let action = agent.act(&env.situation()?)?.map(|a| a as f32 as f64);
        let report = agent.last_report();
        episode.act_times.push(report.solve_time);
        episode.fallbacks.push(report.fallback);
        let info = env.step(action, &mut obs)?;
        episode.actions.push(action);
        episode.infos.push(info);
        record(env, &mut episode)?;
        if info.end_reason.is_some() {
            episode.end_reason = info.end_reason;
            break;
        }
    }
    Ok(episode)
}
