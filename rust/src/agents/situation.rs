//! What an agent may know at one control step: the [`Situation`].
//!
//! A real fish knows its measured state ζ = [u, v, ψ, X, Y] and the clock t, the reference it
//! was given (the path and its timing s_ref(t)), where it stands on that path (the arc length
//! of its projection and the unwrapped progress along it), the obstacles its sensors report,
//! its own limits and a model of itself. It does not know the simulator's reward, its step
//! count or its random generator, so an agent gets exactly the former and nothing else:
//!
//! ```text
//! Situation = ( ζ, t,
//!               reference: (path, s_ref(·), s_proj, s_travelled),
//!               obstacles: { (c_o, r_o, ċ_o) } within the sensing range,
//!               limits: (a_max, d_safe, r_body, T, v_max, sensing range),
//!               model: (F, integrator),
//!               c: the current at the fish )
//! ```
//!
//! A situation borrows everything (a step builds one without allocating). [`FishEnv::situation`]
//! builds it from the env; a controller outside the simulator fills the public fields itself
//! (see [`Situation`]'s example).

use crate::error::{Error, Result};
use crate::model::{FishModel, Integrator, State};
use crate::obstacles::Obstacle;
use crate::path::{reference_arc_length, reference_speed, Path, PathPoint, Slot, Timing};

/// The reference the fish is given and where the fish stands on it.
///
/// The time-indexed reference is s_ref(t) = `timing.arc_length_at(t)`, clamped to the length
/// of an open path; p_ref(t) is the path point there and ṗ_ref(t) its tangent times the
/// reference speed (zero once an open path's reference has stopped at its end).
#[derive(Debug, Clone, Copy)]
pub struct Reference<'a> {
    /// The path, parameterised by arc length (m).
    pub path: &'a Path,
    /// The reference speed profile s(t) along it.
    pub timing: &'a Timing,
    /// Arc length of the fish's projection on the path (m, in [0, length]).
    pub path_arc_length: f64,
    /// Arc length travelled along the path since the episode began (m), unwrapped on closed
    /// paths.
    pub progress: f64,
    /// A fish of a school: its formation slot, whose clock runs the reference along `path`
    /// ([`Slot`]); `None` for a lone fish.
    pub slot: Option<&'a Slot>,
}

impl Reference<'_> {
    /// Length of the path (m).
    pub fn length(&self) -> f64 {
        self.path.length()
    }

    /// Whether the path is a closed loop.
    pub fn is_closed(&self) -> bool {
        self.path.is_closed()
    }

    /// The path point at arc length `s` (m; wrapped on closed paths, clamped on open ones).
    pub fn point_at(&self, s: f64) -> PathPoint {
        self.path.at(s)
    }

    /// s_ref(t): arc length of the time-indexed reference at time `t` (s), clamped to an open
    /// path's length (m).
    #[inline]
    pub fn arc_length_at(&self, t: f64) -> f64 {
        reference_arc_length(self.path, self.timing, self.slot, t)
    }

    /// (p_ref(t), ṗ_ref(t)): position (m) and velocity (m/s) of the reference at time `t`.
    pub fn state_at(&self, t: f64) -> ([f64; 2], [f64; 2]) {
        let p = self.path.at(self.arc_length_at(t));
        let speed = reference_speed(self.path, self.timing, self.slot, t);
        let (sin, cos) = p.heading.sin_cos();
        (p.position, [speed * cos, speed * sin])
    }
}

/// The fish's limits and sampling time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// a_max: bound on each body acceleration |a_x|, |a_y| (m/s²); the action 1 means a_max.
    pub max_acceleration: f64,
    /// d_safe: the centre-to-centre distance to keep from every obstacle (m).
    pub safety_distance: f64,
    /// Radius of the fish's body (m): it collides with an obstacle within radius + body radius.
    pub body_radius: f64,
    /// T: the time between two actions (s).
    pub dt: f64,
    /// The largest speed through the water ‖(u, v)‖ the plant allows (m/s; this episode's,
    /// where the scenario draws it); `None`: no bound.
    pub max_speed: Option<f64>,
    /// The fish senses only obstacles whose circle comes within this distance (m), so the
    /// situation's obstacles may change in number from step to step; `None`: every obstacle
    /// is always sensed (an agent may size itself by their number at reset).
    pub sensing_range: Option<f64>,
}

impl Limits {
    /// The fish-centre-to-obstacle-centre distance (m) a controller keeps from `obstacle`:
    /// max(d_safe, r_o + r_body) + `margin` (as [`crate::scenario::Scenario::required_clearance`]).
    pub fn required_clearance(&self, obstacle: &Obstacle, margin: f64) -> f64 {
        self.safety_distance.max(obstacle.radius + self.body_radius) + margin
    }
}

/// One sensed obstacle: a circle and the velocity of its centre.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensedObstacle {
    /// Centre c_o (m).
    pub centre: [f64; 2],
    /// Radius r_o (m).
    pub radius: f64,
    /// ċ_o (m/s); [0, 0] for an obstacle at rest.
    pub velocity: [f64; 2],
}

/// Trajectories communicated for the last obstacles of a situation (a school's other fish,
/// each predicting where it will swim): `count()` trajectories of `len` points each, point k
/// of trajectory j at `start + k·step` seconds from now, for the last `count()` obstacles in
/// order. [`Situation::predicted_centre`] follows them instead of extrapolating a velocity.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Forecasts<'a> {
    /// Time of each trajectory's first point relative to now (s; −dt for one made a step ago).
    pub start: f64,
    /// Time between two points (s).
    pub step: f64,
    /// Points per trajectory.
    pub len: usize,
    /// The trajectories' positions (m), one after the other; empty: no forecasts.
    pub positions: &'a [[f64; 2]],
}

impl Forecasts<'_> {
    /// How many obstacles have a trajectory.
    #[inline]
    pub fn count(&self) -> usize {
        self.positions.len().checked_div(self.len).unwrap_or(0)
    }

    /// Trajectory `j` at `ahead` seconds from now: linear between its points, held at its
    /// first before it, continued at its last segment's velocity after its end.
    #[inline]
    pub fn at(&self, j: usize, ahead: f64) -> [f64; 2] {
        let points = &self.positions[j * self.len..(j + 1) * self.len];
        if points.len() == 1 {
            return points[0];
        }
        let x = ((ahead - self.start) / self.step).max(0.0);
        let k = (x as usize).min(points.len() - 2);
        let f = x - k as f64;
        let (a, b) = (points[k], points[k + 1]);
        [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
    }
}

/// Everything an agent may know at one step (see the module docs). Every field is public, so
/// a situation can be built without an env:
///
/// ```
/// use fishenv_core::agents::situation::{Limits, Reference, Situation};
/// use fishenv_core::agents::pure_pursuit::{PurePursuit, PurePursuitConfig};
/// use fishenv_core::agents::Agent;
/// use fishenv_core::model::{FishModel, Integrator, State};
/// use fishenv_core::path::{Path, Timing};
///
/// // The S-curve of the paper, its start ζ₀ = [0 0 π/2 0 5], no env.
/// let path = Path::s_curve();
/// let timing = Timing::new(0.5, 0.5).unwrap();
/// let situation = Situation {
///     state: State::new(0.0, 0.0, std::f64::consts::FRAC_PI_2, 0.0, 5.0),
///     time: 0.0,
///     reference: Reference {
///         path: &path,
///         timing: &timing,
///         path_arc_length: 0.0,
///         progress: 0.0,
///         slot: None,
///     },
///     obstacles: &[],
///     obstacle_velocities: &[],
///     forecasts: Default::default(),
///     limits: Limits {
///         max_acceleration: 5.0,
///         safety_distance: 0.3,
///         body_radius: 0.0,
///         dt: 0.02,
///         max_speed: None,
///         sensing_range: None,
///     },
///     current: [0.0, 0.0],
///     model: FishModel::default(),
///     integrator: Integrator::Euler,
/// };
/// let mut agent = PurePursuit::new(PurePursuitConfig::default()).unwrap();
/// agent.reset(&situation).unwrap();
/// let action = agent.act(&situation).unwrap();
/// assert!(action.iter().all(|a| (-1.0..=1.0).contains(a)));
/// ```
#[derive(Debug, Clone, Copy)]
pub struct Situation<'a> {
    /// The measured state ζ = [u, v, ψ, X, Y] (m/s, m/s, rad, m, m).
    pub state: State,
    /// Time since the episode began (s).
    pub time: f64,
    /// The reference and where the fish stands on it.
    pub reference: Reference<'a>,
    /// The sensed obstacles (circles, where they are now).
    pub obstacles: &'a [Obstacle],
    /// Velocities of the obstacle centres (m/s), one per obstacle, or empty when every
    /// obstacle is at rest; read through [`Situation::obstacle_velocity`] or
    /// [`Situation::sensed_obstacles`].
    pub obstacle_velocities: &'a [[f64; 2]],
    /// Trajectories communicated for the last obstacles (a school's other fish); empty
    /// ([`Forecasts::default`]) for a lone fish.
    pub forecasts: Forecasts<'a>,
    /// The fish's limits and sampling time.
    pub limits: Limits,
    /// The prediction model's parameters.
    pub model: FishModel,
    /// The integrator of the prediction model over a step.
    pub integrator: Integrator,
    /// The water's velocity at the fish (world frame, m/s) as a flow sensor measures it;
    /// [0, 0] in calm water. Only an agent asked to (NMPC's `current_model="oracle"`) reads it.
    pub current: [f64; 2],
}

impl Situation<'_> {
    /// The measured state, checked finite (else an error naming `state`).
    pub fn checked_state(&self) -> Result<State> {
        let state = self.state;
        if !state.iter().all(|x| x.is_finite()) {
            return Err(Error::argument(
                "state",
                format!("must be finite, got {:?}", state.as_slice()),
            ));
        }
        let f = &self.forecasts;
        let whole = f.len == 0 || f.positions.len().is_multiple_of(f.len);
        if !(whole && f.count() <= self.obstacles.len() && (f.len < 2 || f.step > 0.0)) {
            return Err(Error::argument(
                "forecasts",
                format!(
                    "must hold whole trajectories (step > 0) for at most the {} obstacles, got \
                     {} points of {} each",
                    self.obstacles.len(),
                    f.positions.len(),
                    f.len
                ),
            ));
        }
        if !self.obstacle_velocities.is_empty()
            && self.obstacle_velocities.len() != self.obstacles.len()
        {
            return Err(Error::argument(
                "obstacle_velocities",
                format!(
                    "must be empty or one per obstacle ({}), got {}",
                    self.obstacles.len(),
                    self.obstacle_velocities.len()
                ),
            ));
        }
        Ok(state)
    }

    /// Velocity of obstacle `i`'s centre (m/s); [0, 0] when velocities are not sensed.
    pub fn obstacle_velocity(&self, i: usize) -> [f64; 2] {
        self.obstacle_velocities.get(i).copied().unwrap_or([0.0; 2])
    }

    /// Where obstacle `i`'s centre will be `ahead` seconds from now if it keeps its velocity
    /// (m): c_o + ċ_o · ahead; the centre itself when velocities are not sensed.
    #[inline]
    pub fn predicted_centre(&self, i: usize, ahead: f64) -> [f64; 2] {
        if !self.forecasts.positions.is_empty() {
            let first = self.obstacles.len() - self.forecasts.count();
            if i >= first {
                return self.forecasts.at(i - first, ahead);
            }
        }
        let c = self.obstacles[i].centre;
        match self.obstacle_velocities.get(i) {
            Some(v) => [c[0] + v[0] * ahead, c[1] + v[1] * ahead],
            None => c,
        }
    }

    /// The sensed obstacles with their velocities.
    pub fn sensed_obstacles(&self) -> impl Iterator<Item = SensedObstacle> + '_ {
        self.obstacles.iter().enumerate().map(|(i, o)| SensedObstacle {
            centre: o.centre,
            radius: o.radius,
            velocity: self.obstacle_velocity(i),
        })
    }

    /// The clearance (m) to keep from `obstacle` ([`Limits::required_clearance`]).
    pub fn required_clearance(&self, obstacle: &Obstacle, margin: f64) -> f64 {
        self.limits.required_clearance(obstacle, margin)
    }

    /// The fish's position (X, Y) (m).
    pub fn position(&self) -> [f64; 2] {
        [self.state[crate::model::X], self.state[crate::model::Y]]
    }
}

/// The `predict_obstacles` keyword of an agent config `$config` with a `predict_obstacles`
/// field (NMPC, DWA).
macro_rules! predict_obstacles_keyword {
    ($config:ty) => {
        $crate::schema::Keyword::<$config> {
            name: "predict_obstacles",
            unit: "",
            doc: "predict each sensed obstacle at its current velocity over the horizon; false: \
                  every obstacle stays where it is now (the static assumption)",
            kind: $crate::schema::Kind::Bool,
            track_field: None,
            get: |c| Some($crate::schema::Value::Bool(c.predict_obstacles)),
            set: |c, value| {
                c.predict_obstacles = value.bool("predict_obstacles")?;
                Ok(())
            },
        }
    };
}

pub(crate) use predict_obstacles_keyword;
