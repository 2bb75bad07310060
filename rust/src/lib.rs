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
//! * [`angle`]: wrapping angles into (-π, π];
//! * [`model`]: state, control, the [`model::Dynamics`] trait, the paper's model, integrators, Jacobians;
//! * [`path`]: arc-length parameterised reference paths, projection, timing, random tracks;
//! * [`obstacles`]: circles and their seeded random placement;
//! * [`scenario`]: the typed configuration with defaults, the paper's presets;
//! * [`keywords`]: the table of scenario keywords (unit, range, doc; parse, validate, describe);
//! * [`env`]: the environment core (observation, reward, termination, rendering);
//! * [`agents`]: the reference agents (NMPC by SQP with clarabel, Pure Pursuit, DWA, and the
//!   learned MLP);
//! * [`overlay`]: what an agent intends (its plan, candidates, markers), drawn over a frame;
//! * [`rollout`]: closed-loop episodes of an agent on an env, entirely in Rust;
//! * [`imitation`]: DAgger's rollouts, a learner driving while NMPC labels each state;
//! * [`vec_env`]: N envs stepped in one call (next-step autoreset, optional threads);
//! * [`snapshot`]: envs and agents as versioned bytes (pickle, deepcopy);
//! * `python` (feature `python`): the pyo3 bindings, the only place that knows Python.
pub mod agents;
pub mod angle;
pub mod env;
pub mod error;
pub mod imitation;
pub mod keywords;
pub mod model;
pub mod obstacles;
pub mod overlay;
pub mod path;
pub mod rollout;
pub mod scenario;
pub mod school;
pub mod snapshot;
pub mod vec_env;
pub mod water;

#[cfg(feature = "python")]
mod python;

pub use error::{Error, Result};
