//! The plant: what the env steps. The controllers predict with the paper's model; the plant
//! is that model plus whatever the water adds ([`crate::water`]: currents, turbulence,
//! damping, the speed limit; the env applies the actuator dynamics before). In calm water
//! the env steps the model's own code, bit for bit.

use serde::{Deserialize, Serialize};

use super::{Control, ControlJacobian, Dynamics, FishModel, Integrator, State, StateJacobian};
use super::{PSI, U, V, X, Y};
use crate::water::Water;

/// The env's dynamics, behind [`Dynamics`] like every model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Plant {
    /// The fish's own dynamics (Eq. 10), the controllers' prediction model.
    pub model: FishModel,
}

impl Plant {
    /// The calm-water plant of `model`.
    pub fn new(model: FishModel) -> Self {
        Plant { model }
    }
}

impl Dynamics for Plant {
    #[inline]
    fn derivative(&self, state: &State, control: &Control) -> State {
        self.model.derivative(state, control)
    }

    fn derivative_with_jacobians(
        &self,
        state: &State,
        control: &Control,
    ) -> (State, StateJacobian, ControlJacobian) {
        self.model.derivative_with_jacobians(state, control)
    }
}

impl Plant {
    /// ζ̇ in `water` under the applied acceleration, with sin ψ and cos ψ given: the model's
    /// derivative less the damping, plus the current at the fish (see [`crate::water`]).
    #[inline]
    pub fn derivative_in(
        &self,
        water: &Water,
        state: &State,
        applied: &Control,
        sin: f64,
        cos: f64,
    ) -> State {
        let mut f = self.model.derivative_with_heading(state, applied, sin, cos);
        f[U] -= water.drag(state[U]);
        f[V] -= water.drag(state[V]);
        if water.has_current() {
            let c = water.current_at([state[X], state[Y]]);
            f[X] += c[0];
            f[Y] += c[1];
        }
        f
    }

    /// ζ⁺ over `dt` in `water` (turbulence held over the step), the speed limit applied.
    /// `heading` is (sin ψ, cos ψ) of `state`, which Euler uses as the calm step does.
    pub fn step_in(
        &self,
        water: &Water,
        integrator: Integrator,
        state: &State,
        applied: &Control,
        dt: f64,
        heading: (f64, f64),
    ) -> State {
        let f = |z: &State| {
            let (s, c) = z[PSI].sin_cos();
            self.derivative_in(water, z, applied, s, c)
        };
        let mut next = match integrator {
            Integrator::Euler => {
                state + self.derivative_in(water, state, applied, heading.0, heading.1) * dt
            }
            Integrator::Rk4 => {
                let k1 = f(state);
                let k2 = f(&(state + k1 * (0.5 * dt)));
                let k3 = f(&(state + k2 * (0.5 * dt)));
                let k4 = f(&(state + k3 * dt));
                state + (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0)
            }
        };
        let (mut u, mut v) = (next[U], next[V]);
        water.limit_speed(&mut u, &mut v);
        next[U] = u;
        next[V] = v;
        next
    }
}
