//! What the water adds to the plant: currents, turbulence, damping, actuator dynamics, the
//! speed limit and measurement noise. The controllers predict with the paper's model
//! ([`crate::model::FishModel`]); the env steps that model plus this.
//!
//! The fish's u, v are its speeds through the water, so a current c(X, Y) adds to the world
//! velocity (Fossen's relative-velocity form for an irrotational current):
//!
//! ```text
//! a = gain · a_cmd, lagged: ȧ = (gain · a_cmd − a) / τ      (exact over a step)
//! u̇ = a_x − d₁ u − d₂ u|u|,   v̇ = a_y − d₁ v − d₂ v|v|,   ψ̇ = the model's yaw law of (u, v, a)
//! Ẋ = u cos ψ − v sin ψ + c_x,   Ẏ = u sin ψ + v cos ψ + c_y
//! ‖(u, v)‖ ≤ v_max after each step (the plant's speed limit)
//! ```
//!
//! c is the sum of the components: uniform, Lamb–Oseen vortex, linear shear (steady fields of
//! the position) and first-order Gauss–Markov turbulence per axis (held over a step,
//! advanced exactly: c⁺ = φ c + σ √(1 − φ²) w, φ = e^(−T/τ), w ~ N(0, 1), stationary std σ).
//!
//! Every number of [`WaterConfig`] is a [`Param`]: fixed, or `[low, high]` drawn uniformly at
//! each reset from the env's generator into the episode's [`Water`]. With nothing set
//! ([`WaterConfig::is_calm`]) the env steps the model's own code, bit for bit, and draws
//! nothing.

use rand::{Rng, RngExt};
use rand_distr::StandardNormal;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Range, Result};
pub use crate::schema::Param;

mod current;
mod kinds;

pub use current::{Current, CurrentKind, CurrentSpec, DrawnCurrent, ParamSpec};
pub use kinds::{
    GaussMarkov, GaussMarkovSpec, Shear, ShearSpec, Uniform, UniformSpec, Vortex, VortexSpec,
};

/// A standard normal draw.
#[inline]
pub(crate) fn normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    rng.sample(StandardNormal)
}

/// The water's settings of a scenario (keywords `current`, `damping`, `actuator_lag`,
/// `actuator_gain`, `observation_noise`, `max_speed`, `observe_current`). The default is
/// calm water: the plant is the model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WaterConfig {
    /// Components of the current, summed at the fish.
    pub current: Vec<CurrentSpec>,
    /// [d₁, d₂]: linear (1/s) and quadratic (1/m) damping of u and v. Default [0, 0].
    pub damping: [Param; 2],
    /// τ of the first-order actuator lag (s); 0: the acceleration applies at once. Default 0.
    pub actuator_lag: Param,
    /// Applied acceleration / commanded. Default 1.
    pub actuator_gain: Param,
    /// Std of the Gaussian noise on the measured state: [position (m), heading (rad), speeds
    /// (m/s)]. Default [0, 0, 0].
    pub observation_noise: [Param; 3],
    /// The largest speed through the water ‖(u, v)‖ (m/s) the plant allows; `None`:
    /// unbounded. Drawn after every other number, so a fixed limit leaves the others' draws
    /// as they were without one.
    pub max_speed: Option<Param>,
    /// The observation gains the current at the fish in the body frame (a flow sensor, as a
    /// lateral-line array): 2 entries after the 29. Default false. It changes what the fish
    /// senses, not the water, so calm water stays calm with it.
    pub observe_current: bool,
}

impl Default for WaterConfig {
    fn default() -> Self {
        WaterConfig {
            current: Vec::new(),
            damping: [Param::Fixed(0.0); 2],
            actuator_lag: Param::Fixed(0.0),
            actuator_gain: Param::Fixed(1.0),
            observation_noise: [Param::Fixed(0.0); 3],
            max_speed: None,
            observe_current: false,
        }
    }
}

impl WaterConfig {
    /// Allowed linear (1/s) and quadratic (1/m) damping coefficients.
    pub const DAMPING: Range = Range::closed(0.0, 100.0);
    /// Allowed actuator lags (s).
    pub const ACTUATOR_LAG: Range = Range::closed(0.0, 10.0);
    /// Allowed actuator gains.
    pub const ACTUATOR_GAIN: Range = Range::closed(0.0, 10.0);
    /// Allowed noise standard deviations (m, rad, m/s).
    pub const NOISE: Range = Range::closed(0.0, 10.0);
    /// Allowed speed limits (m/s).
    pub const MAX_SPEED: Range = Range::open_closed(0.0, 100.0);
    /// The most components a current may have.
    pub const MAX_COMPONENTS: usize = 16;

    /// Calm water: nothing set, so the env steps the model itself and draws nothing.
    pub fn is_calm(&self) -> bool {
        *self == WaterConfig { observe_current: self.observe_current, ..Default::default() }
    }

    /// Checks every number against its range, naming the keyword (and the component).
    pub fn validate(&self) -> Result<()> {
        if self.current.len() > Self::MAX_COMPONENTS {
            return Err(Error::config(
                "current",
                format!("at most {} components, got {}", Self::MAX_COMPONENTS, self.current.len()),
            ));
        }
        for (i, c) in self.current.iter().enumerate() {
            c.validate(i)?;
        }
        // Element errors name the keyword; the unit tells which element.
        for (p, unit) in self.damping.iter().zip(["1/s (d1)", "1/m (d2)"]) {
            p.check("damping", Self::DAMPING, unit)?;
        }
        self.actuator_lag.check("actuator_lag", Self::ACTUATOR_LAG, "s")?;
        self.actuator_gain.check("actuator_gain", Self::ACTUATOR_GAIN, "")?;
        for (p, unit) in
            self.observation_noise.iter().zip(["m (position)", "rad (heading)", "m/s (speeds)"])
        {
            p.check("observation_noise", Self::NOISE, unit)?;
        }
        if let Some(p) = self.max_speed {
            p.check("max_speed", Self::MAX_SPEED, "m/s")?;
        }
        Ok(())
    }

    /// Draws the water of one episode into `water` (its component list reused: a reset
    /// allocates nothing once it has room). Numbers are drawn in keyword order, components
    /// in list order; calm water draws nothing.
    pub fn draw_into<R: Rng + ?Sized>(&self, rng: &mut R, dt: f64, water: &mut Water) {
        water.components.clear();
        water.calm = self.is_calm();
        if water.calm {
            *water = Water { components: std::mem::take(&mut water.components), ..Water::calm() };
            return;
        }
        water.components.extend(self.current.iter().map(|c| c.draw(rng, dt)));
        water.damping = [self.damping[0].draw(rng), self.damping[1].draw(rng)];
        water.actuator_lag = self.actuator_lag.draw(rng);
        water.actuator_gain = self.actuator_gain.draw(rng);
        water.observation_noise = [
            self.observation_noise[0].draw(rng),
            self.observation_noise[1].draw(rng),
            self.observation_noise[2].draw(rng),
        ];
        water.lag_factor = match water.actuator_lag {
            0.0 => 1.0,
            lag => -(-dt / lag).exp_m1(),
        };
        water.max_speed = self.max_speed.map(|p| p.draw(rng));
        water.applied = [0.0, 0.0];
    }
}

/// One episode's water: the drawn numbers and the state of its turbulence and actuators.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Water {
    /// Nothing set: the plant is the model.
    pub calm: bool,
    /// The current's components.
    pub components: Vec<Current>,
    /// [d₁ (1/s), d₂ (1/m)].
    pub damping: [f64; 2],
    /// τ (s).
    pub actuator_lag: f64,
    /// Applied / commanded acceleration.
    pub actuator_gain: f64,
    /// Std of the noise on [position (m), heading (rad), speeds (m/s)].
    pub observation_noise: [f64; 3],
    /// ‖(u, v)‖ bound (m/s), drawn.
    pub max_speed: Option<f64>,
    /// 1 − e^(−T/τ): the lag's exact step (1 without lag).
    pub lag_factor: f64,
    /// The acceleration the actuators apply now (m/s²).
    pub applied: [f64; 2],
}

impl Default for Water {
    fn default() -> Self {
        Self::calm()
    }
}

impl Water {
    /// Calm water.
    pub fn calm() -> Self {
        Water {
            calm: true,
            components: Vec::new(),
            damping: [0.0; 2],
            actuator_lag: 0.0,
            actuator_gain: 1.0,
            observation_noise: [0.0; 3],
            max_speed: None,
            lag_factor: 1.0,
            applied: [0.0; 2],
        }
    }

    /// The current at `position` (world frame, m/s): the sum of the components.
    #[inline]
    pub fn current_at(&self, position: [f64; 2]) -> [f64; 2] {
        let mut c = [0.0, 0.0];
        for component in &self.components {
            let v = component.velocity_at(position);
            c[0] += v[0];
            c[1] += v[1];
        }
        c
    }

    /// Whether the water has a current (any component).
    pub fn has_current(&self) -> bool {
        !self.components.is_empty()
    }

    /// The actuators' response to the commanded acceleration over one step: the applied
    /// acceleration moves towards gain · a_cmd by the lag's exact factor.
    #[inline]
    pub fn actuate(&mut self, commanded: [f64; 2]) -> [f64; 2] {
        let (k, gain) = (self.lag_factor, self.actuator_gain);
        for (applied, cmd) in self.applied.iter_mut().zip(commanded) {
            // Without lag, exactly gain · a_cmd (a + (b − a) can round away from b).
            *applied = match k {
                1.0 => gain * cmd,
                _ => *applied + k * (gain * cmd - *applied),
            };
        }
        self.applied
    }

    /// Advances every turbulence component by one step (draws two normals each).
    #[inline]
    pub fn advance_turbulence<R: Rng + ?Sized>(&mut self, rng: &mut R) {
        for c in &mut self.components {
            c.advance(rng);
        }
    }

    /// The damping's deceleration of a body speed `w` (m/s²).
    #[inline]
    pub fn drag(&self, w: f64) -> f64 {
        self.damping[0] * w + self.damping[1] * w * w.abs()
    }

    /// Clips the speed through the water to the limit (scaling u and v together).
    #[inline]
    pub fn limit_speed(&self, u: &mut f64, v: &mut f64) {
        if let Some(limit) = self.max_speed {
            let speed2 = *u * *u + *v * *v;
            if speed2 > limit * limit {
                let k = limit / speed2.sqrt();
                *u *= k;
                *v *= k;
            }
        }
    }

    /// Whether measurements carry noise.
    pub fn is_noisy(&self) -> bool {
        self.observation_noise.iter().any(|s| *s > 0.0)
    }

    /// Checks the drawn numbers and state are what a draw can give (restored snapshots).
    pub fn validate(&self) -> Result<()> {
        let finite = |x: &f64| x.is_finite();
        let numbers = self.damping.iter().chain(&self.observation_noise).chain(&self.applied);
        let ok = numbers.clone().all(finite)
            && self.actuator_lag.is_finite()
            && self.actuator_gain.is_finite()
            && (0.0..=1.0).contains(&self.lag_factor)
            && self.max_speed.is_none_or(|v| WaterConfig::MAX_SPEED.contains(v))
            && self.components.len() <= WaterConfig::MAX_COMPONENTS;
        if !ok {
            return Err(Error::config("water", "holds a value no draw gives"));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn a_vortex_turns_counter_clockwise_and_decays_as_the_potential_vortex() {
        let c = Current::Vortex(Vortex { centre: [0.0, 0.0], circulation: 1.0, core_radius: 0.1 });
        let v = c.velocity_at([2.0, 0.0]);
        // Far outside the core: Γ / (2π r), in +Y at +X.
        assert!(v[0].abs() < 1e-15);
        assert!((v[1] - 1.0 / (2.0 * std::f64::consts::PI * 2.0)).abs() < 1e-12);
        assert_eq!(c.velocity_at([0.0, 0.0]), [0.0, 0.0]);
    }

    #[test]
    fn a_shear_grows_across_its_line() {
        let c = Current::Shear(Shear {
            point: [0.0, 0.0],
            along: [1.0, 0.0],
            speed: 0.1,
            gradient: 0.05,
        });
        assert_eq!(c.velocity_at([3.0, 0.0]), [0.1, 0.0]);
        let left = c.velocity_at([0.0, 2.0]);
        assert!((left[0] - 0.2).abs() < 1e-15 && left[1] == 0.0);
    }

    #[test]
    fn gauss_markov_turbulence_has_its_stationary_std_and_correlation() {
        let spec = CurrentSpec::GaussMarkov(GaussMarkovSpec {
            intensity: Param::Fixed(0.1),
            time_constant: Param::Fixed(1.0),
        });
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let dt = 0.05;
        let mut water =
            Water { calm: false, components: vec![spec.draw(&mut rng, dt)], ..Water::calm() };
        let n = 200_000;
        let (mut sum2, mut lag1) = (0.0, 0.0);
        let mut previous = water.current_at([0.0, 0.0])[0];
        for _ in 0..n {
            water.advance_turbulence(&mut rng);
            let x = water.current_at([0.0, 0.0])[0];
            sum2 += x * x;
            lag1 += x * previous;
            previous = x;
        }
        let std = (sum2 / n as f64).sqrt();
        assert!((std - 0.1).abs() < 0.005, "std {std}");
        let rho = lag1 / sum2;
        assert!((rho - (-dt / 1.0f64).exp()).abs() < 0.01, "lag-1 correlation {rho}");
    }

    #[test]
    fn a_range_is_drawn_inside_and_a_fixed_value_draws_nothing() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let before = rng.clone();
        assert_eq!(Param::Fixed(0.3).draw(&mut rng), 0.3);
        assert_eq!(rng, before);
        for _ in 0..100 {
            let x = Param::Uniform(0.1, 0.2).draw(&mut rng);
            assert!((0.1..0.2).contains(&x));
        }
        assert!(Param::Uniform(0.3, 0.1).check("damping", WaterConfig::DAMPING, "").is_err());
    }

    #[test]
    fn the_lag_steps_exactly_and_the_speed_limit_scales_both_speeds() {
        let config = WaterConfig { actuator_lag: Param::Fixed(0.05), ..Default::default() };
        let mut water = Water::calm();
        config.draw_into(&mut ChaCha8Rng::seed_from_u64(0), 0.05, &mut water);
        let a = water.actuate([1.0, 0.0]);
        assert!((a[0] - (1.0 - (-1.0f64).exp())).abs() < 1e-15);
        let water = Water { max_speed: Some(1.0), ..Water::calm() };
        let (mut u, mut v) = (3.0, 4.0);
        water.limit_speed(&mut u, &mut v);
        assert!((u - 0.6).abs() < 1e-15 && (v - 0.8).abs() < 1e-15);
    }
}
