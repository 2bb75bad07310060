//! What the water adds to the plant (placeholder, being filled in).

use serde::{Deserialize, Serialize};

/// The water's settings of a scenario: currents, turbulence, damping, actuator dynamics,
/// measurement noise and the speed limit. The default is calm water.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct WaterConfig {
    /// The largest speed through the water ‖(u, v)‖ (m/s) the plant allows; `None`: unbounded.
    pub max_speed: Option<f64>,
}
