//! The current kinds: uniform flow, Lamb–Oseen vortex, linear shear (steady fields of the
//! position) and first-order Gauss–Markov turbulence. Each is a configured type (its
//! numbers [`Param`]s) behind [`CurrentKind`] and a drawn type behind [`DrawnCurrent`],
//! registered in [`super::current`].

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::current::{CurrentKind, DrawnCurrent, ParamSpec};
use super::normal;
use crate::error::Range;
use crate::schema::Param;

/// Allowed current speeds (m/s).
const SPEED: ParamSpec =
    ParamSpec { name: "speed", unit: "m/s", range: Range::closed(-10.0, 10.0), len: 1 };
/// Allowed directions (rad, from the X axis).
const DIRECTION: ParamSpec =
    ParamSpec { name: "direction", unit: "rad", range: Range::closed(-100.0, 100.0), len: 1 };
/// Allowed positions (m) of a vortex centre or a shear's point.
const POSITION: Range = Range::closed(-1e4, 1e4);

/// The same velocity everywhere: `speed` (m/s) towards `direction` (rad, from the X axis).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UniformSpec {
    /// Speed (m/s).
    pub speed: Param,
    /// Direction (rad).
    pub direction: Param,
}

/// A drawn uniform current.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Uniform {
    /// Its velocity (m/s), everywhere.
    pub velocity: [f64; 2],
}

impl CurrentKind for UniformSpec {
    const NAME: &'static str = "uniform";
    const DOC: &'static str = "the same everywhere";
    const PARAMS: &'static [ParamSpec] = &[SPEED, DIRECTION];
    type Drawn = Uniform;
    fn from_values(v: &[&[Param]]) -> Self {
        UniformSpec { speed: v[0][0], direction: v[1][0] }
    }
    fn values(&self) -> Vec<Vec<Param>> {
        vec![vec![self.speed], vec![self.direction]]
    }
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R, _dt: f64) -> Uniform {
        let (speed, direction) = (self.speed.draw(rng), self.direction.draw(rng));
        let (s, c) = direction.sin_cos();
        Uniform { velocity: [speed * c, speed * s] }
    }
}

impl DrawnCurrent for Uniform {
    #[inline]
    fn velocity_at(&self, _position: [f64; 2]) -> [f64; 2] {
        self.velocity
    }
    fn drawn(&self) -> Vec<(&'static str, Vec<f64>)> {
        let [x, y] = self.velocity;
        vec![("speed", vec![x.hypot(y)]), ("direction", vec![y.atan2(x)]), ("velocity", vec![x, y])]
    }
}

/// A Lamb–Oseen vortex at `centre` (m): circulation Γ (m²/s, > 0 counter-clockwise) and core
/// radius r_c (m); tangential speed Γ / (2π r) · (1 − e^(−r²/r_c²)).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VortexSpec {
    /// Centre (m).
    pub centre: [Param; 2],
    /// Γ (m²/s).
    pub circulation: Param,
    /// r_c (m).
    pub core_radius: Param,
}

/// A drawn vortex.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Vortex {
    /// Centre (m).
    pub centre: [f64; 2],
    /// Γ (m²/s).
    pub circulation: f64,
    /// r_c (m).
    pub core_radius: f64,
}

impl CurrentKind for VortexSpec {
    const NAME: &'static str = "vortex";
    const DOC: &'static str =
        "Lamb–Oseen: tangential Γ/(2πr)·(1 − e^(−r²/r_c²)), Γ > 0 counter-clockwise";
    const PARAMS: &'static [ParamSpec] = &[
        ParamSpec { name: "center", unit: "m", range: POSITION, len: 2 },
        ParamSpec {
            name: "circulation",
            unit: "m²/s",
            range: Range::closed(-100.0, 100.0),
            len: 1,
        },
        ParamSpec { name: "core_radius", unit: "m", range: Range::closed(1e-3, 1e3), len: 1 },
    ];
    type Drawn = Vortex;
    fn from_values(v: &[&[Param]]) -> Self {
        VortexSpec { centre: [v[0][0], v[0][1]], circulation: v[1][0], core_radius: v[2][0] }
    }
    fn values(&self) -> Vec<Vec<Param>> {
        vec![self.centre.to_vec(), vec![self.circulation], vec![self.core_radius]]
    }
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R, _dt: f64) -> Vortex {
        Vortex {
            centre: [self.centre[0].draw(rng), self.centre[1].draw(rng)],
            circulation: self.circulation.draw(rng),
            core_radius: self.core_radius.draw(rng),
        }
    }
}

impl DrawnCurrent for Vortex {
    #[inline]
    fn velocity_at(&self, position: [f64; 2]) -> [f64; 2] {
        let (dx, dy) = (position[0] - self.centre[0], position[1] - self.centre[1]);
        let r2 = dx * dx + dy * dy;
        let rc2 = self.core_radius * self.core_radius;
        // Γ/(2π r²)·(1 − e^(−r²/r_c²)) times (−dy, dx); → Γ/(2π r_c²) at the centre.
        let factor = if r2 < 1e-12 * rc2 {
            self.circulation / (2.0 * std::f64::consts::PI * rc2)
        } else {
            -self.circulation * (-r2 / rc2).exp_m1() / (2.0 * std::f64::consts::PI * r2)
        };
        [-dy * factor, dx * factor]
    }
    fn drawn(&self) -> Vec<(&'static str, Vec<f64>)> {
        vec![
            ("center", self.centre.to_vec()),
            ("circulation", vec![self.circulation]),
            ("core_radius", vec![self.core_radius]),
        ]
    }
}

/// A linear shear: flow towards `direction` (rad) of speed `speed` + `gradient` · n, n the
/// signed distance (m, > 0 to the left of the flow) from the line through `point` along
/// `direction`; `gradient` in 1/s.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ShearSpec {
    /// A point of the line (m).
    pub point: [Param; 2],
    /// Direction of the flow (rad).
    pub direction: Param,
    /// Speed on the line (m/s).
    pub speed: Param,
    /// Change of speed across the line (1/s).
    pub gradient: Param,
}

/// A drawn shear along the unit vector `along`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Shear {
    /// A point of the line (m).
    pub point: [f64; 2],
    /// Unit vector of the flow.
    pub along: [f64; 2],
    /// Speed on the line (m/s).
    pub speed: f64,
    /// Change of speed across the line (1/s).
    pub gradient: f64,
}

impl CurrentKind for ShearSpec {
    const NAME: &'static str = "shear";
    const DOC: &'static str = "flow along `direction` of speed + gradient · n, n the signed distance (> 0 left) from the line through `point`";
    const PARAMS: &'static [ParamSpec] = &[
        ParamSpec { name: "point", unit: "m", range: POSITION, len: 2 },
        DIRECTION,
        SPEED,
        ParamSpec { name: "gradient", unit: "1/s", range: Range::closed(-10.0, 10.0), len: 1 },
    ];
    type Drawn = Shear;
    fn from_values(v: &[&[Param]]) -> Self {
        ShearSpec {
            point: [v[0][0], v[0][1]],
            direction: v[1][0],
            speed: v[2][0],
            gradient: v[3][0],
        }
    }
    fn values(&self) -> Vec<Vec<Param>> {
        vec![self.point.to_vec(), vec![self.direction], vec![self.speed], vec![self.gradient]]
    }
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R, _dt: f64) -> Shear {
        let point = [self.point[0].draw(rng), self.point[1].draw(rng)];
        let direction = self.direction.draw(rng);
        let (speed, gradient) = (self.speed.draw(rng), self.gradient.draw(rng));
        let (s, c) = direction.sin_cos();
        Shear { point, along: [c, s], speed, gradient }
    }
}

impl DrawnCurrent for Shear {
    #[inline]
    fn velocity_at(&self, position: [f64; 2]) -> [f64; 2] {
        let (dx, dy) = (position[0] - self.point[0], position[1] - self.point[1]);
        let n = self.along[0] * dy - self.along[1] * dx;
        let s = self.speed + self.gradient * n;
        [s * self.along[0], s * self.along[1]]
    }
    fn drawn(&self) -> Vec<(&'static str, Vec<f64>)> {
        vec![
            ("point", self.point.to_vec()),
            ("direction", vec![self.along[1].atan2(self.along[0])]),
            ("speed", vec![self.speed]),
            ("gradient", vec![self.gradient]),
        ]
    }
}

/// First-order Gauss–Markov turbulence on each world axis: stationary std `intensity`
/// (m/s), correlation time `time_constant` (s); held over a step, advanced exactly:
/// c⁺ = φ c + σ √(1 − φ²) w, φ = e^(−T/τ), w ~ N(0, 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GaussMarkovSpec {
    /// σ (m/s).
    pub intensity: Param,
    /// τ (s).
    pub time_constant: Param,
}

/// Drawn turbulence: its parameters, φ = e^(−T/τ), the kick σ √(1 − φ²), and the current
/// value (m/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct GaussMarkov {
    /// σ (m/s).
    pub intensity: f64,
    /// τ (s).
    pub time_constant: f64,
    /// e^(−T/τ).
    pub phi: f64,
    /// σ √(1 − φ²).
    pub kick: f64,
    /// The current value (m/s).
    pub value: [f64; 2],
}

impl CurrentKind for GaussMarkovSpec {
    const NAME: &'static str = "gauss_markov";
    const DOC: &'static str = "per world axis c⁺ = φc + σ√(1−φ²)·w, φ = e^(−T/τ), w ~ N(0, 1): exact, stationary std σ (`intensity`), correlation time τ (`time_constant`), started stationary; held over a step";
    const PARAMS: &'static [ParamSpec] = &[
        ParamSpec { name: "intensity", unit: "m/s", range: Range::closed(0.0, 10.0), len: 1 },
        ParamSpec { name: "time_constant", unit: "s", range: Range::closed(1e-3, 1e4), len: 1 },
    ];
    type Drawn = GaussMarkov;
    fn from_values(v: &[&[Param]]) -> Self {
        GaussMarkovSpec { intensity: v[0][0], time_constant: v[1][0] }
    }
    fn values(&self) -> Vec<Vec<Param>> {
        vec![vec![self.intensity], vec![self.time_constant]]
    }
    fn draw<R: Rng + ?Sized>(&self, rng: &mut R, dt: f64) -> GaussMarkov {
        let sigma = self.intensity.draw(rng);
        let tau = self.time_constant.draw(rng);
        let phi = (-dt / tau).exp();
        // Started from the stationary distribution, so the episode has no transient.
        let value = [sigma * normal(rng), sigma * normal(rng)];
        GaussMarkov {
            intensity: sigma,
            time_constant: tau,
            phi,
            kick: sigma * (1.0 - phi * phi).sqrt(),
            value,
        }
    }
}

impl DrawnCurrent for GaussMarkov {
    #[inline]
    fn velocity_at(&self, _position: [f64; 2]) -> [f64; 2] {
        self.value
    }
    #[inline]
    fn advance<R: Rng + ?Sized>(&mut self, rng: &mut R) {
        self.value[0] = self.phi * self.value[0] + self.kick * normal(rng);
        self.value[1] = self.phi * self.value[1] + self.kick * normal(rng);
    }
    fn drawn(&self) -> Vec<(&'static str, Vec<f64>)> {
        vec![("intensity", vec![self.intensity]), ("time_constant", vec![self.time_constant])]
    }
}
