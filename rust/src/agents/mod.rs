//! Reference agents. Each sees the whole situation through the env (state, time, reference,
//! obstacles, model, limits) and returns an action in the env's normalised action space, so
//! the harness treats it exactly like a learned policy.

pub mod dwa;
pub mod nmpc;
pub mod pure_pursuit;

use crate::env::FishEnv;
use crate::error::{Error, Result};
use crate::model::{Control, State};

/// A controller acting through the env's normalised action space.
pub trait Agent: Send {
    /// Prepares for an episode on `env` (sizes work memory, adopts defaults from the scenario).
    fn reset(&mut self, env: &FishEnv) -> Result<()>;

    /// The normalised action [a_x, a_y] / a_max for the env's current situation, each in [-1, 1].
    fn act(&mut self, env: &FishEnv) -> Result<[f64; 2]>;

    /// Seconds the last `act` took (wall clock).
    fn last_solve_time(&self) -> f64;

    /// Whether the last `act` fell back from the agent's normal way of choosing an action.
    fn last_fallback(&self) -> bool;
}

/// Checks the env is ready and its state finite, naming the problem.
pub(crate) fn checked_state(env: &FishEnv) -> Result<State> {
    if env.scenario().is_none() {
        return Err(Error::state("call env.reset() before the agent's reset()/act()"));
    }
    let state = *env.state();
    if !state.iter().all(|x| x.is_finite()) {
        return Err(Error::argument(
            "state",
            format!("must be finite, got {:?}", state.as_slice()),
        ));
    }
    Ok(state)
}

/// The normalised action of an acceleration: divided by `a_max`, clipped to [-1, 1], NaN → 0.
pub(crate) fn normalised(control: &Control, a_max: f64) -> [f64; 2] {
    let n = |a: f64| if a.is_finite() { (a / a_max).clamp(-1.0, 1.0) } else { 0.0 };
    [n(control[0]), n(control[1])]
}

/// The documented safe action: brake the body speeds towards rest within the limit,
/// a = −clip((u, v) / τ, ±a_max) with τ = 0.5 s.
pub(crate) fn braking(state: &State, a_max: f64) -> Control {
    let tau = 0.5;
    Control::new((-state[0] / tau).clamp(-a_max, a_max), (-state[1] / tau).clamp(-a_max, a_max))
}
