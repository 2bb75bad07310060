//! Discretisation ζ⁺ = F(ζ, a) of a [`Dynamics`] model over one sampling time T.

use super::{Control, ControlJacobian, Dynamics, State, StateJacobian};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// How a continuous model is advanced over one sampling time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Integrator {
    /// Forward Euler, ζ⁺ = ζ + T f(ζ, a): the paper's prediction model (Eq. 21). Default.
    #[default]
    Euler,
    /// Classical fourth-order Runge–Kutta with the control held over the step.
    Rk4,
}

impl Integrator {
    /// Parses "euler" or "rk4" (the `integrator` keyword).
    pub fn parse(name: &str) -> Result<Self> {
        match name.to_ascii_lowercase().as_str() {
            "euler" => Ok(Integrator::Euler),
            "rk4" => Ok(Integrator::Rk4),
            _ => Err(Error::config(
                "integrator",
                format!("must be \"euler\" or \"rk4\", got {name:?}"),
            )),
        }
    }

    /// The keyword spelling of this integrator.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Euler => "euler",
            Integrator::Rk4 => "rk4",
        }
    }
}

/// ζ⁺ = F(ζ, a) over `dt` seconds.
#[inline]
pub fn step<D: Dynamics + ?Sized>(
    model: &D,
    integrator: Integrator,
    state: &State,
    control: &Control,
    dt: f64,
) -> State {
    match integrator {
        Integrator::Euler => state + model.derivative(state, control) * dt,
        Integrator::Rk4 => {
            let k1 = model.derivative(state, control);
            let k2 = model.derivative(&(state + k1 * (0.5 * dt)), control);
            let k3 = model.derivative(&(state + k2 * (0.5 * dt)), control);
            let k4 = model.derivative(&(state + k3 * dt), control);
            state + (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0)
        }
    }
}

/// (ζ⁺, ∂ζ⁺/∂ζ, ∂ζ⁺/∂a) over `dt` seconds, analytic (chain rule through the RK4 stages).
pub fn step_with_jacobians<D: Dynamics + ?Sized>(
    model: &D,
    integrator: Integrator,
    state: &State,
    control: &Control,
    dt: f64,
) -> (State, StateJacobian, ControlJacobian) {
    let eye = StateJacobian::identity();
    match integrator {
        Integrator::Euler => {
            let (f, fx, fu) = model.derivative_with_jacobians(state, control);
            (state + f * dt, eye + fx * dt, fu * dt)
        }
        Integrator::Rk4 => {
            let h = dt;
            let (k1, a1, b1) = model.derivative_with_jacobians(state, control);
            let dk1x = a1;
            let dk1u = b1;
            let (k2, a2, b2) = model.derivative_with_jacobians(&(state + k1 * (0.5 * h)), control);
            let dk2x = a2 * (eye + dk1x * (0.5 * h));
            let dk2u = a2 * dk1u * (0.5 * h) + b2;
            let (k3, a3, b3) = model.derivative_with_jacobians(&(state + k2 * (0.5 * h)), control);
            let dk3x = a3 * (eye + dk2x * (0.5 * h));
            let dk3u = a3 * dk2u * (0.5 * h) + b3;
            let (k4, a4, b4) = model.derivative_with_jacobians(&(state + k3 * h), control);
            let dk4x = a4 * (eye + dk3x * h);
            let dk4u = a4 * dk3u * h + b4;
            let next = state + (k1 + (k2 + k3) * 2.0 + k4) * (h / 6.0);
            let ax = eye + (dk1x + (dk2x + dk3x) * 2.0 + dk4x) * (h / 6.0);
            let bu = (dk1u + (dk2u + dk3u) * 2.0 + dk4u) * (h / 6.0);
            (next, ax, bu)
        }
    }
}
