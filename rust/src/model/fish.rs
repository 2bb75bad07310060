//! The paper's planar fish model (Eq. 10) with a regularised yaw law.

use super::{Control, ControlJacobian, Dynamics, State, StateJacobian, PSI, U, V, X, Y};
use crate::error::{Range, Result};
use serde::{Deserialize, Serialize};

/// The paper's model, Eq. 10:
///
/// ```text
/// u̇ = a_x,   v̇ = a_y,   ψ̇ = a_y / u − a_x / v,
/// Ẋ = u cos ψ − v sin ψ,   Ẏ = u sin ψ + v cos ψ.
/// ```
///
/// The yaw law divides by u and by v, and every paper scenario starts at u = v = 0. Each
/// division a / b is replaced by the smooth, odd, bounded a·b / (b² + ε²), which equals a / b
/// for |b| ≫ ε, is 0 at b = 0, and never exceeds |a| / (2ε). ε (`yaw_regularisation`, m/s) is
/// the one model parameter; the env, NMPC's prediction and the PP/DWA rollouts all use this code.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FishModel {
    /// ε in a·b/(b² + ε²), m/s. Default 0.1 m/s.
    pub yaw_regularisation: f64,
}

impl Default for FishModel {
    fn default() -> Self {
        FishModel { yaw_regularisation: 0.1 }
    }
}

impl FishModel {
    /// Allowed ε (m/s): below 1e-6, ε² underflows against the speeds and the law is 0/0.
    pub const YAW_REGULARISATION: Range = Range::closed(1e-6, 10.0);

    /// A model with regularisation ε (m/s), validated.
    pub fn new(yaw_regularisation: f64) -> Result<Self> {
        let model = FishModel { yaw_regularisation };
        model.validate()?;
        Ok(model)
    }

    /// Checks ε ∈ [1e-6, 10] m/s (below, ε² loses precision against b²).
    pub fn validate(&self) -> Result<()> {
        Self::YAW_REGULARISATION.check("yaw_regularisation", self.yaw_regularisation, "m/s")
    }

    /// The regularised 1/b as b / (b² + ε²), and its derivative with respect to b.
    #[inline]
    fn inverse(&self, b: f64) -> (f64, f64) {
        let e2 = self.yaw_regularisation * self.yaw_regularisation;
        let d = b * b + e2;
        (b / d, (e2 - b * b) / (d * d))
    }

    /// The regularised 1/b alone, b / (b² + ε²) (the hot path of every rollout; DWA tabulates
    /// it per sampled acceleration, since u and v depend on one axis of the sample each).
    #[inline]
    pub fn inverse_value(&self, b: f64) -> f64 {
        b / (b * b + self.yaw_regularisation * self.yaw_regularisation)
    }

    /// ζ̇ with sin ψ and cos ψ given (the env keeps them from its last observation, so its
    /// Euler step does no trigonometry of its own); equal bit for bit to `derivative`.
    #[inline]
    pub fn derivative_with_heading(
        &self,
        state: &State,
        control: &Control,
        sin: f64,
        cos: f64,
    ) -> State {
        let (u, v) = (state[U], state[V]);
        let (a_x, a_y) = (control[0], control[1]);
        State::new(a_x, a_y, self.yaw_rate(u, v, a_x, a_y), u * cos - v * sin, u * sin + v * cos)
    }

    /// The yaw rate ψ̇ (rad/s) at body speeds (u, v) under accelerations (a_x, a_y).
    #[inline]
    pub fn yaw_rate(&self, u: f64, v: f64, a_x: f64, a_y: f64) -> f64 {
        Self::yaw_rate_with_inverses(self.inverse_value(u), self.inverse_value(v), a_x, a_y)
    }

    /// [`Self::yaw_rate`] from the regularised inverses of u and v ([`Self::inverse_value`]),
    /// bit for bit.
    #[inline]
    pub fn yaw_rate_with_inverses(inv_u: f64, inv_v: f64, a_x: f64, a_y: f64) -> f64 {
        a_y * inv_u - a_x * inv_v
    }
}

impl Dynamics for FishModel {
    #[inline]
    fn derivative(&self, state: &State, control: &Control) -> State {
        let (s, c) = state[PSI].sin_cos();
        self.derivative_with_heading(state, control, s, c)
    }

    fn derivative_with_jacobians(
        &self,
        state: &State,
        control: &Control,
    ) -> (State, StateJacobian, ControlJacobian) {
        let (u, v, psi) = (state[U], state[V], state[PSI]);
        let (a_x, a_y) = (control[0], control[1]);
        let (s, c) = psi.sin_cos();
        let (inv_u, dinv_u) = self.inverse(u);
        let (inv_v, dinv_v) = self.inverse(v);
        let f = State::new(a_x, a_y, a_y * inv_u - a_x * inv_v, u * c - v * s, u * s + v * c);

        let mut fx = StateJacobian::zeros();
        fx[(PSI, U)] = a_y * dinv_u;
        fx[(PSI, V)] = -a_x * dinv_v;
        fx[(X, U)] = c;
        fx[(X, V)] = -s;
        fx[(X, PSI)] = -u * s - v * c;
        fx[(Y, U)] = s;
        fx[(Y, V)] = c;
        fx[(Y, PSI)] = u * c - v * s;

        let mut fu = ControlJacobian::zeros();
        fu[(U, 0)] = 1.0;
        fu[(V, 1)] = 1.0;
        fu[(PSI, 0)] = -inv_v;
        fu[(PSI, 1)] = inv_u;
        (f, fx, fu)
    }
}
