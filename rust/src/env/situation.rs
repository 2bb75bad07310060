//! The situation of a simulated step: what [`FishEnv`] lets an agent know
//! ([`crate::agents::Situation`]), built here so that the agents never import the env.

use super::FishEnv;
use crate::agents::situation::{Forecasts, Limits, Reference, Situation};
use crate::error::{Error, Result};

impl FishEnv {
    /// What an agent may know now: the env's measured state (the true one, plus the water's
    /// observation noise if it has any), the current at the fish, its time,
    /// reference, the obstacles it senses (where they are now, with their velocities),
    /// limits and model. Borrows the env; allocates nothing.
    /// An error before the first reset.
    pub fn situation(&self) -> Result<Situation<'_>> {
        let Some(scenario) = self.scenario() else {
            return Err(Error::state("call env.reset() before the agent's reset()/act()"));
        };
        let config = &scenario.config;
        let (obstacles, obstacle_velocities) = self.sensed_obstacles();
        Ok(Situation {
            state: *self.measured_state(),
            time: self.time(),
            reference: Reference {
                path: &scenario.path,
                timing: &scenario.timing,
                path_arc_length: self.path_arc_length(),
                progress: self.progress(),
                slot: scenario.slot.as_deref(),
            },
            obstacles,
            obstacle_velocities,
            forecasts: Forecasts::default(),
            limits: Limits {
                max_acceleration: config.max_acceleration,
                safety_distance: config.safety_distance,
                body_radius: config.body_radius,
                dt: config.dt,
                max_speed: self.water().max_speed,
                sensing_range: config.sensing_range,
            },
            model: scenario.model,
            integrator: config.integrator,
            current: self.current(),
        })
    }
}
