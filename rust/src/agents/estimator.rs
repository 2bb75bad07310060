//! The constant-disturbance model of the controllers and its estimator (offset-free MPC:
//! Pannocchia & Rawlings 2003; Maeder, Borrelli & Morari 2009).
//!
//! ## The disturbed model
//!
//! The prediction model is the fish model plus a disturbance d = (c_x, c_y, b_u, b_v) held
//! constant over a horizon: a world-frame current c (m/s) added to Ẋ, Ẏ (the fish's u, v are
//! relative to the water) and a body-frame acceleration bias b (m/s²) added to u̇, v̇ (it
//! absorbs damping, actuator-gain and lag mismatch):
//!
//! ```text
//! u̇ = a_x + b_u,  v̇ = a_y + b_v,  ψ̇ = (the model's),
//! Ẋ = u cos ψ − v sin ψ + c_x,  Ẏ = u sin ψ + v cos ψ + c_y.
//! ```
//!
//! d is constant, so ∂f/∂ζ and ∂f/∂a are the model's. [`Disturbed`] implements it; a zero
//! disturbance is never wrapped ([`Disturbance::is_zero`]: callers take the model's own code
//! path, so calm-water controllers stay bit for bit what they were).
//!
//! ## The estimator
//!
//! d is a random walk, d_{k+1} = d_k + w_k. At each control step the measured state ζ_k is
//! predicted from the previous measured state and the previous applied acceleration with the
//! current estimate, ζ̂_k = F_d̂(ζ_{k−1}, a_{k−1}); to first order the innovation
//! e = ζ_k − ζ̂_k is T·(d − d̂) on the rows (X, Y, u, v), one row per component of d (the ψ row
//! carries no component and is not used, so the heading's wrap at ±π never enters). The
//! Kalman filter therefore splits into four scalar filters, each with its own per-step Riccati
//! recursion (H = T, the env's sampling time):
//!
//! ```text
//! P⁻ = P + q T,   S = T² P⁻ + r,   K = P⁻ T / S,   d̂ ← d̂ + K e,   P ← (1 − K T) P⁻
//! ```
//!
//! with q the random-walk intensity (`current_noise`² for c, `bias_noise`² for b) and
//! r = 2 σ² the innovation's variance from a measurement noise σ (`position_noise`,
//! `speed_noise`) on both the previous and the current measurement. P starts at the prior
//! variances [`PRIOR_CURRENT`]², [`PRIOR_BIAS`]², so the first updates converge in a few steps
//! and the gain then settles (0.05 per step with the defaults at T = 0.02 s and σ = 0.01 m:
//! a memory of about 0.4 s).
//!
//! The first step after a reset has no previous measurement: d̂ stays 0 and only the
//! measurement is kept. A step whose clock did not advance by exactly one sampling time (the
//! env was reset or stepped without the agent) or whose innovation exceeds [`GATE_POSITION`] /
//! [`GATE_SPEED`] (a teleport, not a current) does not update d̂ either: it restarts the
//! prediction from the new measurement.

use serde::{Deserialize, Serialize};

use super::situation::Situation;
use crate::error::{Error, Range, Result};
use crate::model::{
    step, Control, ControlJacobian, Dynamics, Integrator, State, StateJacobian, U, V, X, Y,
};

/// A disturbance held constant over a horizon.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Disturbance {
    /// World-frame current (c_x, c_y) (m/s).
    pub current: [f64; 2],
    /// Body-frame acceleration bias (b_u, b_v) (m/s²).
    pub bias: [f64; 2],
}

impl Disturbance {
    /// Whether every component is exactly zero (then the model is used unwrapped).
    pub fn is_zero(&self) -> bool {
        self.current == [0.0; 2] && self.bias == [0.0; 2]
    }

    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.current.iter().chain(&self.bias).all(|x| x.is_finite())
    }
}

/// The model `D` plus a constant [`Disturbance`] (see the module docs).
#[derive(Debug, Clone, Copy)]
pub struct Disturbed<'a, D> {
    /// The undisturbed model.
    pub model: &'a D,
    /// The disturbance added to its derivative.
    pub disturbance: Disturbance,
}

impl<D: Dynamics> Disturbed<'_, D> {
    #[inline]
    fn add(&self, mut f: State) -> State {
        let d = &self.disturbance;
        f[U] += d.bias[0];
        f[V] += d.bias[1];
        f[X] += d.current[0];
        f[Y] += d.current[1];
        f
    }
}

impl<D: Dynamics> Dynamics for Disturbed<'_, D> {
    #[inline]
    fn derivative(&self, state: &State, control: &Control) -> State {
        self.add(self.model.derivative(state, control))
    }

    fn derivative_with_jacobians(
        &self,
        state: &State,
        control: &Control,
    ) -> (State, StateJacobian, ControlJacobian) {
        // d is constant: the Jacobians are the model's.
        let (f, fx, fu) = self.model.derivative_with_jacobians(state, control);
        (self.add(f), fx, fu)
    }
}

/// ζ⁺ of `model` disturbed by `d` over `dt`; the model's own step when `d` is zero.
#[inline]
pub fn disturbed_step<D: Dynamics>(
    model: &D,
    d: &Disturbance,
    integrator: Integrator,
    state: &State,
    control: &Control,
    dt: f64,
) -> State {
    if d.is_zero() {
        step(model, integrator, state, control, dt)
    } else {
        step(&Disturbed { model, disturbance: *d }, integrator, state, control, dt)
    }
}

/// The world velocity over ground of body speeds (u, v) at heading (sin, cos) in `current`
/// (m/s); exactly the through-water velocity in calm water (no +0.0: today's bits stay).
#[inline]
pub fn ground_velocity(u: f64, v: f64, s: f64, co: f64, current: [f64; 2]) -> (f64, f64) {
    if current == [0.0; 2] {
        (u * co - v * s, u * s + v * co)
    } else {
        (u * co - v * s + current[0], u * s + v * co + current[1])
    }
}

/// The acceleration (m/s²) the plant applies for the normalised `action`, as the env and
/// its harness pass it: through float32 (the Python API's dtype; `run_episode` does the
/// same), clipped to [-1, 1], times `a_max`. In calm water the innovation is then exactly 0.
pub fn applied_control(action: [f64; 2], a_max: f64) -> Control {
    let f = |a: f64| (a as f32 as f64).clamp(-1.0, 1.0) * a_max;
    Control::new(f(action[0]), f(action[1]))
}

/// Prior standard deviation of the current (m/s): the first updates' scale.
pub const PRIOR_CURRENT: f64 = 0.5;
/// Prior standard deviation of the bias (m/s²).
pub const PRIOR_BIAS: f64 = 0.5;
/// A position innovation above this (m) is a discontinuity, not a current: no update.
pub const GATE_POSITION: f64 = 0.5;
/// A speed innovation above this (m/s) is a discontinuity: no update.
pub const GATE_SPEED: f64 = 1.0;

/// The estimator's noise model (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EstimatorConfig {
    /// Random-walk intensity of the current, √q (m/s per √s). Default 0.25.
    pub current_noise: f64,
    /// Random-walk intensity of the bias (m/s² per √s). Default 0.25.
    pub bias_noise: f64,
    /// Standard deviation of a position measurement (m). Default 0.01.
    pub position_noise: f64,
    /// Standard deviation of a speed measurement (m/s). Default 0.01.
    pub speed_noise: f64,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        EstimatorConfig {
            current_noise: 0.25,
            bias_noise: 0.25,
            position_noise: 0.01,
            speed_noise: 0.01,
        }
    }
}

impl EstimatorConfig {
    /// Allowed random-walk intensities (per √s); 0 freezes the estimate at its prior.
    pub const PROCESS_NOISE: Range = Range::closed(0.0, 100.0);
    /// Allowed measurement noise (m or m/s); 0 trusts each innovation fully (deadbeat).
    pub const MEASUREMENT_NOISE: Range = Range::closed(0.0, 10.0);
}

/// The previous step the next measurement is predicted from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct Previous {
    state: State,
    control: Control,
    time: f64,
}

/// The disturbance estimator of the module docs: d̂, its four variances and the previous
/// measurement and action. Part of an agent's state (pickled with it, cleared by its reset).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Estimator {
    estimate: Disturbance,
    /// Variances of (c_x, c_y, b_u, b_v).
    variance: [f64; 4],
    previous: Option<Previous>,
    /// The previous measurement, awaiting the action applied from it.
    pending: Option<(State, f64)>,
}

impl Default for Estimator {
    fn default() -> Self {
        Estimator {
            estimate: Disturbance::default(),
            variance: Self::PRIOR,
            previous: None,
            pending: None,
        }
    }
}

impl Estimator {
    const PRIOR: [f64; 4] = [
        PRIOR_CURRENT * PRIOR_CURRENT,
        PRIOR_CURRENT * PRIOR_CURRENT,
        PRIOR_BIAS * PRIOR_BIAS,
        PRIOR_BIAS * PRIOR_BIAS,
    ];

    /// The current estimate d̂.
    pub fn estimate(&self) -> Disturbance {
        self.estimate
    }

    /// Forgets everything: d̂ = 0, the prior variances, no previous measurement.
    pub fn reset(&mut self) {
        *self = Estimator::default();
    }

    /// Takes the measurement `state` at `time` (s): updates d̂ from the innovation against the
    /// prediction from the previous step (see the module docs) and returns the new estimate.
    /// `model`, `integrator` and `dt` are the plant's step as the agent knows it.
    #[allow(clippy::too_many_arguments)]
    pub fn update<D: Dynamics>(
        &mut self,
        config: &EstimatorConfig,
        model: &D,
        integrator: Integrator,
        dt: f64,
        state: &State,
        time: f64,
    ) -> Disturbance {
        if let Some(p) = self.previous.take() {
            let elapsed = time - p.time;
            if (elapsed - dt).abs() <= 1e-9 * dt.max(1.0) {
                let predicted =
                    disturbed_step(model, &self.estimate, integrator, &p.state, &p.control, dt);
                let e = [
                    state[X] - predicted[X],
                    state[Y] - predicted[Y],
                    state[U] - predicted[U],
                    state[V] - predicted[V],
                ];
                let finite = e.iter().all(|x| x.is_finite());
                let gated = e[0].hypot(e[1]) > GATE_POSITION || e[2].hypot(e[3]) > GATE_SPEED;
                if finite && !gated {
                    self.correct(config, dt, e);
                }
            }
        }
        self.pending = Some((*state, time));
        self.estimate
    }

    /// The four scalar Kalman updates with innovations `e` = (X, Y, u, v).
    fn correct(&mut self, config: &EstimatorConfig, dt: f64, e: [f64; 4]) {
        let q = [config.current_noise, config.current_noise, config.bias_noise, config.bias_noise];
        let sigma =
            [config.position_noise, config.position_noise, config.speed_noise, config.speed_noise];
        let mut d = [
            self.estimate.current[0],
            self.estimate.current[1],
            self.estimate.bias[0],
            self.estimate.bias[1],
        ];
        for i in 0..4 {
            let p = self.variance[i] + q[i] * q[i] * dt;
            let s = dt * dt * p + 2.0 * sigma[i] * sigma[i];
            // S = 0 only with no noise and no uncertainty left: nothing to learn.
            if s > 0.0 {
                let k = p * dt / s;
                d[i] += k * e[i];
                self.variance[i] = ((1.0 - k * dt) * p).max(0.0);
            } else {
                self.variance[i] = p;
            }
        }
        self.estimate = Disturbance { current: [d[0], d[1]], bias: [d[2], d[3]] };
    }

    /// Records the acceleration (m/s², as the plant applies it: clipped) applied after the
    /// last measurement; the next `update` predicts from them.
    pub fn applied(&mut self, control: Control) {
        if let Some((state, time)) = self.pending.take() {
            self.previous = Some(Previous { state, control, time });
        }
    }

    /// Replaces the acceleration recorded by the last [`Estimator::applied`] with `control`:
    /// the plant got another action than the controller's own (imitation rollouts execute
    /// the learner's while the expert only labels).
    pub fn replace_applied(&mut self, control: Control) {
        if let Some(previous) = self.previous.as_mut() {
            previous.control = control;
        }
    }

    /// Checks the estimate and the previous step are finite and the variances finite and
    /// non-negative; errors name `<field>.<part>`.
    pub fn validate(&self, field: &str) -> Result<()> {
        if !self.estimate.is_finite() {
            return Err(Error::config(format!("{field}.estimate"), "must be finite"));
        }
        if !self.variance.iter().all(|v| v.is_finite() && *v >= 0.0) {
            return Err(Error::config(
                format!("{field}.variance"),
                format!("must be finite and >= 0, got {:?}", self.variance),
            ));
        }
        let previous_ok = self.previous.is_none_or(|p| {
            p.state.iter().chain(p.control.iter()).all(|x| x.is_finite()) && p.time.is_finite()
        });
        let pending_ok =
            self.pending.is_none_or(|(s, t)| s.iter().all(|x| x.is_finite()) && t.is_finite());
        if !(previous_ok && pending_ok) {
            return Err(Error::config(
                format!("{field}.previous"),
                "the previous measurement and action must be finite",
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
impl Estimator {
    /// An estimator holding `estimate` (as damaged bytes could decode to).
    pub(crate) fn with_estimate(estimate: Disturbance) -> Self {
        Estimator { estimate, ..Estimator::default() }
    }
}

/// Where a controller takes its disturbance from (the `current_model` keyword).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum CurrentModel {
    /// Calm water: the model alone (the paper's controller). Default.
    #[default]
    None,
    /// Offset-free: the estimator's d̂ (current and bias).
    Estimated,
    /// The true current at the fish (`Situation::current`), no bias.
    Oracle,
}

impl CurrentModel {
    /// The keyword's names.
    pub const NAMES: &'static [&'static str] = &["none", "estimated", "oracle"];

    /// Parses "none", "estimated" or "oracle" (case-insensitive).
    pub fn parse(name: &str) -> Result<Self> {
        match name.to_ascii_lowercase().as_str() {
            "none" => Ok(CurrentModel::None),
            "estimated" => Ok(CurrentModel::Estimated),
            "oracle" => Ok(CurrentModel::Oracle),
            _ => Err(Error::config(
                "current_model",
                format!("must be \"none\", \"estimated\" or \"oracle\", got {name:?}"),
            )),
        }
    }

    /// The keyword spelling.
    pub fn name(self) -> &'static str {
        match self {
            CurrentModel::None => "none",
            CurrentModel::Estimated => "estimated",
            CurrentModel::Oracle => "oracle",
        }
    }

    /// Checks a restored controller's `disturbance` is finite and of the kind this model
    /// predicts with (none: zero; oracle: a current, no bias).
    pub fn check_disturbance(self, disturbance: &Disturbance) -> Result<()> {
        let used = match self {
            CurrentModel::None => disturbance.is_zero(),
            CurrentModel::Oracle => disturbance.bias == [0.0; 2],
            CurrentModel::Estimated => true,
        };
        if !(used && disturbance.is_finite()) {
            return Err(Error::config(
                "disturbance",
                format!(
                    "must be finite, and the kind current_model={} predicts with, got {:?}",
                    self.name(),
                    disturbance
                ),
            ));
        }
        Ok(())
    }

    /// The disturbance a controller predicts with at this step: none, the true current at
    /// the fish (checked finite), or `estimator`'s updated estimate from the measured `state`.
    pub fn disturbance(
        self,
        estimator: &mut Estimator,
        config: &EstimatorConfig,
        situation: &Situation,
        state: &State,
    ) -> Result<Disturbance> {
        Ok(match self {
            CurrentModel::None => Disturbance::default(),
            CurrentModel::Oracle => {
                let current = situation.current;
                if !current.iter().all(|x| x.is_finite()) {
                    return Err(Error::argument(
                        "current",
                        format!("must be finite, got {current:?}"),
                    ));
                }
                Disturbance { current, bias: [0.0; 2] }
            }
            CurrentModel::Estimated => estimator.update(
                config,
                &situation.model,
                situation.integrator,
                situation.limits.dt,
                state,
                situation.time,
            ),
        })
    }
}

/// The `current_model` keyword of an agent config with a `current_model` field.
macro_rules! current_model_keyword {
    ($config:ty) => {
        $crate::schema::Keyword::<$config> {
            name: "current_model",
            unit: "",
            doc: "the disturbance in the prediction: \"none\" (calm water, the paper's), \
                  \"estimated\" (offset-free: estimated current and acceleration bias) or \
                  \"oracle\" (the true current at the fish)",
            kind: $crate::schema::Kind::Choice($crate::agents::estimator::CurrentModel::NAMES),
            track_field: None,
            get: |c| Some($crate::schema::Value::Str(c.current_model.name().to_string())),
            set: |c, value| {
                c.current_model = match value {
                    $crate::schema::Value::Str(name) => {
                        $crate::agents::estimator::CurrentModel::parse(&name)?
                    }
                    other => {
                        return Err($crate::error::Error::config(
                            "current_model",
                            format!("must be a str, got {other:?}"),
                        ))
                    }
                };
                Ok(())
            },
        }
    };
}

pub(crate) use current_model_keyword;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::FishModel;
    use std::f64::consts::PI;

    /// A plant with a constant current and linear damping, measured exactly.
    #[test]
    fn converges_to_a_constant_current_and_bias() {
        let model = FishModel::default();
        let truth = Disturbance { current: [0.2, -0.1], bias: [-0.05, 0.03] };
        let config = EstimatorConfig::default();
        let mut est = Estimator::default();
        let mut x = State::new(0.3, 0.0, 1.0, 0.0, 0.0);
        let dt = 0.02;
        for k in 0..500 {
            est.update(&config, &model, Integrator::Euler, dt, &x, k as f64 * dt);
            let a = Control::new(0.1 * (k as f64 * 0.05).sin(), 0.05);
            est.applied(a);
            x = disturbed_step(&model, &truth, Integrator::Euler, &x, &a, dt);
        }
        let d = est.estimate();
        for (got, want) in
            d.current.iter().chain(&d.bias).zip(truth.current.iter().chain(&truth.bias))
        {
            assert!((got - want).abs() < 1e-6, "{d:?} vs {truth:?}");
        }
        est.validate("estimator").unwrap();
        est.reset();
        assert_eq!(est, Estimator::default());
    }

    /// The heading wraps at ±π between two measurements: the estimate does not notice.
    #[test]
    fn the_heading_wrap_does_not_disturb_the_estimate() {
        let model = FishModel::default();
        let config = EstimatorConfig::default();
        let truth = Disturbance { current: [0.1, 0.2], bias: [0.0; 2] };
        let mut est = Estimator::default();
        // Turning left through ψ = π.
        let mut x = State::new(0.4, 0.0, PI - 0.05, 0.0, 0.0);
        let dt = 0.02;
        for k in 0..400 {
            est.update(&config, &model, Integrator::Euler, dt, &x, k as f64 * dt);
            let a = Control::new(0.0, 0.4);
            est.applied(a);
            x = disturbed_step(&model, &truth, Integrator::Euler, &x, &a, dt);
            x[crate::model::PSI] = crate::angle::wrap(x[crate::model::PSI]);
        }
        let d = est.estimate();
        assert!((d.current[0] - 0.1).abs() < 1e-6 && (d.current[1] - 0.2).abs() < 1e-6, "{d:?}");
        assert!(d.bias[0].abs() < 1e-6 && d.bias[1].abs() < 1e-6, "{d:?}");
    }

    #[test]
    fn a_clock_jump_or_a_teleport_does_not_update() {
        let model = FishModel::default();
        let config = EstimatorConfig::default();
        let mut est = Estimator::default();
        let x = State::new(0.0, 0.0, 0.0, 0.0, 0.0);
        est.update(&config, &model, Integrator::Euler, 0.02, &x, 0.0);
        est.applied(Control::zeros());
        let far = State::new(0.0, 0.0, 0.0, 3.0, 0.0);
        est.update(&config, &model, Integrator::Euler, 0.02, &far, 0.02);
        assert!(est.estimate().is_zero());
        est.applied(Control::zeros());
        let moved = State::new(0.0, 0.0, 0.0, 3.001, 0.0);
        est.update(&config, &model, Integrator::Euler, 0.02, &moved, 0.0);
        assert!(est.estimate().is_zero(), "the clock went back: no update");
    }
}
