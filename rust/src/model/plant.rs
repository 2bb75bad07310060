//! The plant: what the env steps. The controllers predict with the paper's model; the plant
//! is that model plus whatever the water adds (currents, damping, actuator dynamics: the
//! currents issue puts them here). With nothing added, as today, a plant step is the model
//! step bit for bit.

use serde::{Deserialize, Serialize};

use super::{Control, ControlJacobian, Dynamics, FishModel, State, StateJacobian};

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
