//! Reference agents. Each acts on a [`Situation`] — what a real fish may know at one step:
//! its measured state, the time, the reference, the sensed obstacles, its limits and model —
//! and returns an action in the env's normalised action space, so the harness treats it
//! exactly like a learned policy. [`crate::env::FishEnv::situation`] builds the situation of
//! a simulated step; a controller outside the simulator builds its own.

pub mod dwa;
pub mod estimator;
pub mod mlp;
pub mod nmpc;
pub mod pure_pursuit;
pub mod registry;
pub mod report;
pub mod situation;

use crate::error::Result;
use crate::model::{Control, State};
use crate::overlay::Overlay;
pub use registry::{AnyAgent, RegisteredAgent, KINDS};
pub use report::{AgentStatus, Detail};

pub use report::{Report, Status};
pub use situation::Situation;

/// A controller acting on a [`Situation`] through the normalised action space.
pub trait Agent: Send {
    /// Prepares for an episode starting in `situation` (sizes work memory from its obstacles
    /// and sampling time).
    fn reset(&mut self, situation: &Situation) -> Result<()>;

    /// The normalised action [a_x, a_y] / a_max for `situation`, each in [-1, 1].
    fn act(&mut self, situation: &Situation) -> Result<[f64; 2]>;

    /// What the last `act` did: status, iterations, wall-clock time, fallback.
    fn last_report(&self) -> Report;

    /// What the last `act` intends, for the renderer ([`crate::env::FishEnv::render_with`]):
    /// empty by default, before the first `act` after a reset, and after a restore. Built
    /// on demand (it allocates; `act` does not).
    fn overlay(&self) -> Overlay {
        Overlay::default()
    }

    /// What is particular to this agent in its last `act` (`last_solve`'s other keys, e.g.
    /// NMPC's QP status and slacks): none by default.
    fn details(&self) -> Vec<(&'static str, Detail)> {
        Vec::new()
    }

    /// The states [u, v, ψ, X, Y] its last `act` predicted (a plan); empty by default.
    fn planned_states(&self) -> &[State] {
        &[]
    }

    /// (Np, Nc, T in s) in use after `reset`, for a receding-horizon agent; `None` by default.
    fn horizons_in_use(&self) -> Option<(usize, usize, f64)> {
        None
    }

    /// The world-frame current (m/s) its last `act` predicted with; (0, 0) by default.
    fn current_estimate(&self) -> [f64; 2] {
        [0.0; 2]
    }

    /// The positions (m) its last act planned, [`Agent::plan_step`] apart from the state it
    /// acted on, for a school's other fish; empty when it makes no such plan (then the others
    /// assume a straight line).
    fn planned_positions(&self, out: &mut Vec<[f64; 2]>) {
        out.clear();
        out.extend(self.planned_states().iter().map(|x| [x[crate::model::X], x[crate::model::Y]]));
    }

    /// Time between two planned positions (s); `None`: the env's step.
    fn plan_step(&self) -> Option<f64> {
        self.horizons_in_use().map(|(_, _, dt)| dt)
    }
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
