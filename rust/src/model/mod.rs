//! The fish model of the paper (section 2), its discretisation and Jacobians.
//!
//! State ζ = [u, v, ψ, X, Y]: surge and sway speed in the body frame (m/s), heading (rad, from
//! the world X axis, counter-clockwise), position in the world frame (m). Control a = [a_x, a_y]:
//! surge and sway acceleration (m/s²), each bounded by the acceleration limit F_p/m (Eq. 22).
//!
//! This module knows nothing of paths, obstacles or environments.

mod fish;
mod integrator;
mod plant;

pub use fish::FishModel;
pub use integrator::{step, step_with_jacobians, Integrator};
pub use plant::Plant;

use nalgebra::{SMatrix, SVector};

/// Number of state components.
pub const NX: usize = 5;
/// Number of control components.
pub const NU: usize = 2;

/// Index of the surge speed u (m/s) in [`State`].
pub const U: usize = 0;
/// Index of the sway speed v (m/s).
pub const V: usize = 1;
/// Index of the heading ψ (rad).
pub const PSI: usize = 2;
/// Index of the world X position (m).
pub const X: usize = 3;
/// Index of the world Y position (m).
pub const Y: usize = 4;

/// ζ = [u, v, ψ, X, Y] (m/s, m/s, rad, m, m).
pub type State = SVector<f64, NX>;
/// a = [a_x, a_y] (m/s²).
pub type Control = SVector<f64, NU>;
/// ∂f/∂ζ or ∂ζ⁺/∂ζ.
pub type StateJacobian = SMatrix<f64, NX, NX>;
/// ∂f/∂a or ∂ζ⁺/∂a.
pub type ControlJacobian = SMatrix<f64, NX, NU>;

/// A continuous-time model ζ̇ = f(ζ, a). The env steps a [`Plant`] and every controller
/// predicts with a [`FishModel`], both through this trait and the integrators over it, so a
/// plant with more physics (currents, damping) plugs in without touching the controllers.
pub trait Dynamics: Send + Sync {
    /// ζ̇ = f(ζ, a).
    fn derivative(&self, state: &State, control: &Control) -> State;

    /// (f, ∂f/∂ζ, ∂f/∂a) at (ζ, a), analytic.
    fn derivative_with_jacobians(
        &self,
        state: &State,
        control: &Control,
    ) -> (State, StateJacobian, ControlJacobian);
}

pub use crate::angle::wrap as wrap_angle;
