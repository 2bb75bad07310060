//! # fishenv_core
//!
//! The planar robotic-fish model of Wang et al., "Trajectory Tracking and Obstacle Avoidance
//! of Robotic Fish Based on NMPC" (Biomimetics 2023, 8, 529), with reference paths, circular
//! obstacles, the paper's scenarios and the environment core behind the Python package
//! `fishenv`.
//!
//! ## Model (paper Eq. 10, Euler form Eq. 21)
//!
//! State ζ = [u, v, ψ, X, Y]: surge and sway speed in the body frame (m/s), heading ψ (rad,
//! counter-clockwise from the world X axis), position (m). Control a = [a_x, a_y] (m/s²) with
//! |a_x|, |a_y| ≤ F_p/m (Eq. 22):
//!
//! ```text
//! u̇ = a_x,  v̇ = a_y,  ψ̇ = a_y/u − a_x/v,
//! Ẋ = u cos ψ − v sin ψ,  Ẏ = u sin ψ + v cos ψ
//! ```
//!
//! The divisions are regularised as a/b → a·b/(b² + ε²) (see [`model::FishModel`]).
//!
//! ## Modules
//!
//! From the bottom up (every import between them points down; `rust/tests/architecture.rs`
//! checks it):
//!
//! * [`error`]: [`Error`] (bad input, naming its field or argument) and [`error::Range`];
//!   [`angle`]: wrapping angles into (-π, π]; [`schema`]: the generic keyword machinery
//!   every keyword table is built on (kinds, values, `Keyword<C>`, `Param`);
//! * [`path`]: arc-length parameterised reference paths, projection, timing, random tracks,
//!   formation slots;
//! * [`model`]: state, control, the [`model::Dynamics`] trait, the paper's model, the plant,
//!   integrators, Jacobians; [`water`]: currents (a registry of kinds), damping, actuator
//!   lag, noise, the speed limit; [`obstacles`]: circles, their motions and random placement;
//! * [`observation`]: the observation's layout and writers; [`overlay`]: what an agent
//!   intends, drawn over a frame; [`snapshot`]: versioned bytes (pickle, deepcopy);
//! * [`scenario`]: the typed configuration, its keyword table and validation, the preset
//!   registry, the built episode;
//! * [`agents`]: the agent trait on a [`agents::Situation`], the agent registry, NMPC by SQP,
//!   Pure Pursuit, DWA, the learned MLP;
//! * [`env`]: the environment core (stepping, sensing, the situation it lets an agent know,
//!   info, reward, termination, rendering);
//! * [`rollout`]: closed-loop episodes in Rust; [`imitation`]: DAgger's rollouts;
//!   [`vec_env`]: N envs stepped in one call; [`school`]: several fish in formation and their
//!   distributed controller;
//! * `python` (feature `python`): the pyo3 bindings, the only place that knows Python.
pub mod agents;
pub mod angle;
pub mod env;
pub mod error;
pub mod imitation;
pub mod model;
pub mod observation;
pub mod obstacles;
pub mod overlay;
pub mod path;
pub mod rollout;
pub mod scenario;
pub mod schema;
pub mod school;
pub mod snapshot;
pub mod vec_env;
pub mod water;

#[cfg(feature = "python")]
mod python;

pub use error::{Error, Result};
