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

/// A number of the water's settings: fixed, or drawn uniformly from [low, high] at each reset.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Param {
    /// This value.
    Fixed(f64),
    /// Uniform in [low, high], drawn at each reset.
    Uniform(f64, f64),
}

impl Param {
    /// The value (fixed) or a draw from `rng` (a range; nothing is drawn for a fixed value).
    pub fn draw<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        match *self {
            Param::Fixed(x) => x,
            Param::Uniform(low, high) => low + (high - low) * rng.random::<f64>(),
        }
    }

    /// (low, high): both the value itself when fixed.
    pub fn bounds(&self) -> (f64, f64) {
        match *self {
            Param::Fixed(x) => (x, x),
            Param::Uniform(low, high) => (low, high),
        }
    }

    /// Checks both ends are in `range` and low ≤ high, naming `field`.
    pub fn check(&self, field: &str, range: Range, unit: &str) -> Result<()> {
        let (low, high) = self.bounds();
        range.check(field, low, unit)?;
        range.check(field, high, unit)?;
        if low > high {
            return Err(Error::config(
                field,
                format!("a range [low, high] needs low <= high, got [{low}, {high}]"),
            ));
        }
        Ok(())
    }
}

/// One component of the current, as configured.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum CurrentSpec {
    /// The same velocity everywhere: `speed` (m/s) towards `direction` (rad, from the X axis).
    Uniform { speed: Param, direction: Param },
    /// A Lamb–Oseen vortex at `centre` (m): circulation Γ (m²/s, > 0 counter-clockwise) and
    /// core radius r_c (m); tangential speed Γ / (2π r) · (1 − e^(−r²/r_c²)).
    Vortex { centre: [Param; 2], circulation: Param, core_radius: Param },
    /// A linear shear: flow towards `direction` (rad) of speed `speed` + `gradient` · n, n the
    /// signed distance (m, > 0 to the left of the flow) from the line through `point` along
    /// `direction`; `gradient` in 1/s.
    Shear { point: [Param; 2], direction: Param, speed: Param, gradient: Param },
    /// First-order Gauss–Markov turbulence on each world axis: stationary std `intensity`
    /// (m/s), correlation time `time_constant` (s).
    GaussMarkov { intensity: Param, time_constant: Param },
}

impl CurrentSpec {
    /// The component's kind, as the `current` keyword spells it.
    pub fn kind(&self) -> &'static str {
        match self {
            CurrentSpec::Uniform { .. } => "uniform",
            CurrentSpec::Vortex { .. } => "vortex",
            CurrentSpec::Shear { .. } => "shear",
            CurrentSpec::GaussMarkov { .. } => "gauss_markov",
        }
    }

    /// Its parameters as (name, values) in the keyword's spelling (positions as 2 values).
    pub fn params(&self) -> Vec<(&'static str, Vec<Param>)> {
        match *self {
            CurrentSpec::Uniform { speed, direction } => {
                vec![("speed", vec![speed]), ("direction", vec![direction])]
            }
            CurrentSpec::Vortex { centre, circulation, core_radius } => vec![
                ("center", centre.to_vec()),
                ("circulation", vec![circulation]),
                ("core_radius", vec![core_radius]),
            ],
            CurrentSpec::Shear { point, direction, speed, gradient } => vec![
                ("point", point.to_vec()),
                ("direction", vec![direction]),
                ("speed", vec![speed]),
                ("gradient", vec![gradient]),
            ],
            CurrentSpec::GaussMarkov { intensity, time_constant } => {
                vec![("intensity", vec![intensity]), ("time_constant", vec![time_constant])]
            }
        }
    }

    /// The allowed range and unit of parameter `name`.
    pub fn range_of(name: &str) -> (Range, &'static str) {
        match name {
            "speed" => (WaterConfig::CURRENT_SPEED, "m/s"),
            "direction" => (WaterConfig::DIRECTION, "rad"),
            "center" | "point" => (WaterConfig::POSITION, "m"),
            "circulation" => (WaterConfig::CIRCULATION, "m²/s"),
            "core_radius" => (WaterConfig::CORE_RADIUS, "m"),
            "gradient" => (WaterConfig::GRADIENT, "1/s"),
            "intensity" => (WaterConfig::INTENSITY, "m/s"),
            "time_constant" => (WaterConfig::TIME_CONSTANT, "s"),
            _ => (Range::closed(f64::NEG_INFINITY, f64::INFINITY), ""),
        }
    }

    /// Whether parameter `name` is a position ([x, y]).
    pub fn is_position(name: &str) -> bool {
        matches!(name, "center" | "point")
    }

    /// The parameter names a kind takes, in order, or `None` for an unknown kind.
    pub fn names_of(kind: &str) -> Option<&'static [&'static str]> {
        Some(match kind {
            "uniform" => &["speed", "direction"],
            "vortex" => &["center", "circulation", "core_radius"],
            "shear" => &["point", "direction", "speed", "gradient"],
            "gauss_markov" => &["intensity", "time_constant"],
            _ => return None,
        })
    }

    /// A component of `kind` from its parameters by name (each checked: every name given
    /// once, positions 2 values, the rest 1); errors name `field` (e.g. `current[1]`).
    pub fn from_params(field: &str, kind: &str, params: &[(String, Vec<Param>)]) -> Result<Self> {
        let Some(names) = Self::names_of(kind) else {
            return Err(Error::config(
                format!("{field}.kind"),
                format!(
                    "must be one of \"uniform\", \"vortex\", \"shear\", \"gauss_markov\", got {kind:?}"
                ),
            ));
        };
        if let Some((extra, _)) = params.iter().find(|(n, _)| !names.contains(&n.as_str())) {
            return Err(Error::config(
                format!("{field}.{extra}"),
                format!("a {kind:?} component takes {}", names.join(", ")),
            ));
        }
        let get = |name: &str, len: usize| -> Result<Vec<Param>> {
            let Some((_, values)) = params.iter().find(|(n, _)| n == name) else {
                return Err(Error::config(
                    format!("{field}.{name}"),
                    format!("a {kind:?} component needs {}", names.join(", ")),
                ));
            };
            if values.len() != len {
                let what = if len == 2 { "[x, y]" } else { "a number or [low, high]" };
                return Err(Error::config(format!("{field}.{name}"), format!("must be {what}")));
            }
            Ok(values.clone())
        };
        let one = |name: &str| -> Result<Param> { Ok(get(name, 1)?[0]) };
        let two = |name: &str| -> Result<[Param; 2]> {
            let v = get(name, 2)?;
            Ok([v[0], v[1]])
        };
        Ok(match kind {
            "uniform" => {
                CurrentSpec::Uniform { speed: one("speed")?, direction: one("direction")? }
            }
            "vortex" => CurrentSpec::Vortex {
                centre: two("center")?,
                circulation: one("circulation")?,
                core_radius: one("core_radius")?,
            },
            "shear" => CurrentSpec::Shear {
                point: two("point")?,
                direction: one("direction")?,
                speed: one("speed")?,
                gradient: one("gradient")?,
            },
            _ => CurrentSpec::GaussMarkov {
                intensity: one("intensity")?,
                time_constant: one("time_constant")?,
            },
        })
    }

    /// Checks every parameter against its range, naming `current[i].name`.
    fn validate(&self, i: usize) -> Result<()> {
        for (name, values) in self.params() {
            let (range, unit) = Self::range_of(name);
            for p in values {
                p.check(&format!("current[{i}].{name}"), range, unit)?;
            }
        }
        Ok(())
    }

    /// The component of one episode, its numbers drawn from `rng` in parameter order.
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R, dt: f64) -> Current {
        match self {
            CurrentSpec::Uniform { speed, direction } => {
                let (speed, direction) = (speed.draw(rng), direction.draw(rng));
                let (s, c) = direction.sin_cos();
                Current::Uniform { velocity: [speed * c, speed * s] }
            }
            CurrentSpec::Vortex { centre, circulation, core_radius } => Current::Vortex {
                centre: [centre[0].draw(rng), centre[1].draw(rng)],
                circulation: circulation.draw(rng),
                core_radius: core_radius.draw(rng),
            },
            CurrentSpec::Shear { point, direction, speed, gradient } => {
                let point = [point[0].draw(rng), point[1].draw(rng)];
                let direction = direction.draw(rng);
                let (speed, gradient) = (speed.draw(rng), gradient.draw(rng));
                let (s, c) = direction.sin_cos();
                Current::Shear { point, along: [c, s], speed, gradient }
            }
            CurrentSpec::GaussMarkov { intensity, time_constant } => {
                let sigma = intensity.draw(rng);
                let tau = time_constant.draw(rng);
                let phi = (-dt / tau).exp();
                // Started from the stationary distribution, so the episode has no transient.
                let value = [sigma * normal(rng), sigma * normal(rng)];
                Current::GaussMarkov {
                    intensity: sigma,
                    time_constant: tau,
                    phi,
                    kick: sigma * (1.0 - phi * phi).sqrt(),
                    value,
                }
            }
        }
    }
}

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
    /// The largest speed through the water ‖(u, v)‖ (m/s) the plant allows; `None`: unbounded.
    pub max_speed: Option<f64>,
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
    /// Allowed current speeds (m/s).
    pub const CURRENT_SPEED: Range = Range::closed(-10.0, 10.0);
    /// Allowed directions (rad).
    pub const DIRECTION: Range = Range::closed(-100.0, 100.0);
    /// Allowed vortex centres and shear points (m).
    pub const POSITION: Range = Range::closed(-1e4, 1e4);
    /// Allowed circulations (m²/s).
    pub const CIRCULATION: Range = Range::closed(-100.0, 100.0);
    /// Allowed vortex core radii (m).
    pub const CORE_RADIUS: Range = Range::closed(1e-3, 1e3);
    /// Allowed shear gradients (1/s).
    pub const GRADIENT: Range = Range::closed(-10.0, 10.0);
    /// Allowed turbulence intensities (m/s).
    pub const INTENSITY: Range = Range::closed(0.0, 10.0);
    /// Allowed turbulence correlation times (s).
    pub const TIME_CONSTANT: Range = Range::closed(1e-3, 1e4);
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
        if let Some(v) = self.max_speed {
            Self::MAX_SPEED.check("max_speed", v, "m/s")?;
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
        water.max_speed = self.max_speed;
        water.applied = [0.0, 0.0];
    }
}

/// One component of one episode's current (its numbers drawn; turbulence with its state).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Current {
    /// The same velocity (m/s) everywhere.
    Uniform { velocity: [f64; 2] },
    /// A Lamb–Oseen vortex.
    Vortex { centre: [f64; 2], circulation: f64, core_radius: f64 },
    /// A linear shear along the unit vector `along`.
    Shear { point: [f64; 2], along: [f64; 2], speed: f64, gradient: f64 },
    /// Gauss–Markov turbulence: its parameters, φ = e^(−T/τ), the kick σ √(1 − φ²), and the
    /// current value (m/s).
    GaussMarkov { intensity: f64, time_constant: f64, phi: f64, kick: f64, value: [f64; 2] },
}

impl Current {
    /// This component's velocity at `position` (m/s).
    #[inline]
    pub fn velocity_at(&self, position: [f64; 2]) -> [f64; 2] {
        match *self {
            Current::Uniform { velocity } => velocity,
            Current::Vortex { centre, circulation, core_radius } => {
                let (dx, dy) = (position[0] - centre[0], position[1] - centre[1]);
                let r2 = dx * dx + dy * dy;
                let rc2 = core_radius * core_radius;
                // Γ/(2π r²)·(1 − e^(−r²/r_c²)) times (−dy, dx); → Γ/(2π r_c²) at the centre.
                let factor = if r2 < 1e-12 * rc2 {
                    circulation / (2.0 * std::f64::consts::PI * rc2)
                } else {
                    -circulation * (-r2 / rc2).exp_m1() / (2.0 * std::f64::consts::PI * r2)
                };
                [-dy * factor, dx * factor]
            }
            Current::Shear { point, along, speed, gradient } => {
                let (dx, dy) = (position[0] - point[0], position[1] - point[1]);
                let n = along[0] * dy - along[1] * dx;
                let s = speed + gradient * n;
                [s * along[0], s * along[1]]
            }
            Current::GaussMarkov { value, .. } => value,
        }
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
    /// ‖(u, v)‖ bound (m/s).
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
            if let Current::GaussMarkov { phi, kick, value, .. } = c {
                value[0] = *phi * value[0] + *kick * normal(rng);
                value[1] = *phi * value[1] + *kick * normal(rng);
            }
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
        let c = Current::Vortex { centre: [0.0, 0.0], circulation: 1.0, core_radius: 0.1 };
        let v = c.velocity_at([2.0, 0.0]);
        // Far outside the core: Γ / (2π r), in +Y at +X.
        assert!(v[0].abs() < 1e-15);
        assert!((v[1] - 1.0 / (2.0 * std::f64::consts::PI * 2.0)).abs() < 1e-12);
        assert_eq!(c.velocity_at([0.0, 0.0]), [0.0, 0.0]);
    }

    #[test]
    fn a_shear_grows_across_its_line() {
        let c = Current::Shear { point: [0.0, 0.0], along: [1.0, 0.0], speed: 0.1, gradient: 0.05 };
        assert_eq!(c.velocity_at([3.0, 0.0]), [0.1, 0.0]);
        let left = c.velocity_at([0.0, 2.0]);
        assert!((left[0] - 0.2).abs() < 1e-15 && left[1] == 0.0);
    }

    #[test]
    fn gauss_markov_turbulence_has_its_stationary_std_and_correlation() {
        let spec = CurrentSpec::GaussMarkov {
            intensity: Param::Fixed(0.1),
            time_constant: Param::Fixed(1.0),
        };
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
