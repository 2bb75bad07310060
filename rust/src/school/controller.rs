//! Distributed control of a school: one agent per fish, each solving on its own, the others
//! in its situation as moving obstacles.
//!
//! Every step each fish communicates where it means to swim: an NMPC its predicted
//! trajectory ζ_0 … ζ_Np from its last solve, an agent without a plan its position and ground
//! velocity (continued in a straight line). Fish i's situation is then its own (its state,
//! its slot's reference, the obstacles it senses) with each other fish appended as a circle
//! of radius `fish_safety_distance − body_radius` (so the clearance an agent keeps from it is
//! at least the school's safety distance) whose predicted centre follows the communicated
//! trajectory ([`Forecasts`]), a step old: the trajectories were planned at the last step,
//! so point k of fish j's lies `k·dt_plan − dt` seconds from now. The fish then act in any
//! order (the decisions depend on the last step's plans only), and publish their new plans.
//! A fish whose episode has ended is a still circle where it stopped.
//!
//! The controller is serde ([`SchoolController::snapshot`]): its agents, every fish's last
//! plan and the last actions, so a restored copy continues bit for bit; the work memory is
//! not kept (it is rebuilt by the next act).

use serde::{Deserialize, Serialize};

use crate::agents::situation::{Forecasts, Situation};
use crate::agents::Agent;
use crate::env::FishEnv;
use crate::error::{Error, Result};
use crate::model::{X, Y};
use crate::obstacles::Obstacle;
use crate::snapshot::{self, Restore};

use super::{ground_velocity, SchoolEnv};

/// An agent of a school: any [`Agent`]; what it tells the others of its plan is
/// [`Agent::planned_positions`] and [`Agent::plan_step`]. (Kept as a name for the bound.)
pub trait SchoolAgent: Agent {}

impl<A: Agent> SchoolAgent for A {}

/// Points communicated per fish when no agent plans: now and one step ahead, a line.
const LINE_POINTS: usize = 2;

/// One agent per fish of a school (see the module docs).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SchoolController<A> {
    agents: Vec<A>,
    /// Each fish's last plan (positions), `len` points each.
    plans: Vec<[f64; 2]>,
    planned: Vec<bool>,
    len: usize,
    step: f64,
    // Work memory of one fish's situation, sized at reset: no allocation per step.
    #[serde(skip)]
    obstacles: Vec<Obstacle>,
    #[serde(skip)]
    velocities: Vec<[f64; 2]>,
    #[serde(skip)]
    forecast: Vec<[f64; 2]>,
    #[serde(skip)]
    scratch: Vec<[f64; 2]>,
    /// The last actions (n_fish once reset; empty before).
    actions: Vec<[f64; 2]>,
}

/// `fish`'s situation with the school's obstacles and velocities in place of its own, and
/// the others' trajectories (`len` points `step` apart, made a step ago) as forecasts.
fn situation_of<'a>(
    fish: &'a FishEnv,
    obstacles: &'a [Obstacle],
    velocities: &'a [[f64; 2]],
    (positions, step, len): (&'a [[f64; 2]], f64, usize),
) -> Result<Situation<'a>> {
    let mut situation = fish.situation()?;
    situation.obstacles = obstacles;
    situation.obstacle_velocities = velocities;
    situation.forecasts = Forecasts { start: -fish.config().dt, step, len, positions };
    Ok(situation)
}

impl<A: SchoolAgent> SchoolController<A> {
    /// A controller of `agents`, one per fish (reset it on a school of as many fish).
    pub fn new(agents: Vec<A>) -> Self {
        SchoolController {
            agents,
            plans: Vec::new(),
            planned: Vec::new(),
            len: LINE_POINTS,
            step: 0.0,
            obstacles: Vec::new(),
            velocities: Vec::new(),
            forecast: Vec::new(),
            scratch: Vec::new(),
            actions: Vec::new(),
        }
    }

    /// The agents, fish by fish.
    pub fn agents(&self) -> &[A] {
        &self.agents
    }

    /// The actions of the last [`SchoolController::act`].
    pub fn actions(&self) -> &[[f64; 2]] {
        &self.actions
    }

    /// Fish `i`'s last communicated plan (positions, m; empty before its first plan).
    pub fn plan(&self, i: usize) -> &[[f64; 2]] {
        match self.planned.get(i) {
            Some(true) => &self.plans[i * self.len..(i + 1) * self.len],
            _ => &[],
        }
    }

    /// Resets every agent on its fish's situation (with the others as obstacles). An error
    /// names the count when the school has another number of fish than agents.
    pub fn reset(&mut self, school: &SchoolEnv) -> Result<()> {
        let n = school.n_fish();
        if n != self.agents.len() {
            return Err(Error::argument(
                "school",
                format!("has {n} fish, the controller {} agents", self.agents.len()),
            ));
        }
        let dt = school.fish()[0].config().dt;
        self.plans.clear();
        self.step = dt;
        self.len = LINE_POINTS;
        let slots = school.fish()[0].config().obstacle_slots() + n;
        self.obstacles = Vec::with_capacity(slots);
        self.velocities = Vec::with_capacity(slots);
        self.planned = vec![false; n];
        self.actions = vec![[0.0, 0.0]; n];
        self.scratch = Vec::with_capacity(64);
        self.forecast = Vec::with_capacity(n.saturating_sub(1) * 64);
        for i in 0..n {
            self.fill_situation(school, i);
            let forecasts = (&self.forecast[..], self.step, self.len);
            let fish = &school.fish()[i];
            let situation = situation_of(fish, &self.obstacles, &self.velocities, forecasts)?;
            self.agents[i].reset(&situation)?;
        }
        Ok(())
    }

    /// Fish `i`'s obstacles and velocities into the work memory: what it senses, then every
    /// other fish; and their forecasts (the others' last plans, a step old).
    fn fill_situation(&mut self, school: &SchoolEnv, i: usize) {
        let fish = &school.fish()[i];
        let (sensed, velocities) = fish.sensed_obstacles();
        self.obstacles.clear();
        self.velocities.clear();
        self.obstacles.extend_from_slice(sensed);
        match velocities.is_empty() {
            true => self.velocities.resize(sensed.len(), [0.0, 0.0]),
            false => self.velocities.extend_from_slice(velocities),
        }
        let config = fish.config();
        let radius = (school.school().fish_safety_distance - config.body_radius).max(0.0);
        let dt = config.dt;
        self.forecast.clear();
        for (j, other) in school.fish().iter().enumerate().filter(|&(j, _)| j != i) {
            let centre = [other.state()[X], other.state()[Y]];
            let v = match school.swimming()[j] {
                true => ground_velocity(other),
                false => [0.0, 0.0],
            };
            self.obstacles.push(Obstacle { centre, radius });
            self.velocities.push(v);
            match (self.planned.get(j).copied().unwrap_or(false), school.swimming()[j]) {
                (true, true) => {
                    let plan = &self.plans[j * self.len..(j + 1) * self.len];
                    self.forecast.extend_from_slice(plan);
                }
                // No plan (or a fish that stopped): a line through where it is now.
                _ => self.forecast.extend((0..self.len).map(|k| {
                    let t = k as f64 * self.step - dt;
                    [centre[0] + v[0] * t, centre[1] + v[1] * t]
                })),
            }
        }
    }

    /// Every swimming fish's action (a finished fish's is [0, 0]), decided on the last
    /// step's plans; then each agent's new plan is published.
    pub fn act(&mut self, school: &SchoolEnv) -> Result<&[[f64; 2]]> {
        let n = school.n_fish();
        if n != self.agents.len() || self.actions.len() != n {
            return Err(Error::state("reset the controller on this school before act()"));
        }
        for i in 0..n {
            if !school.swimming()[i] {
                self.actions[i] = [0.0, 0.0];
                continue;
            }
            self.fill_situation(school, i);
            let forecasts = (&self.forecast[..], self.step, self.len);
            let fish = &school.fish()[i];
            let situation = situation_of(fish, &self.obstacles, &self.velocities, forecasts)?;
            self.actions[i] = self.agents[i].act(&situation)?;
        }
        self.publish(n);
        Ok(&self.actions)
    }

    /// Each agent's plan of this step into `plans` (the first plan sizes them).
    fn publish(&mut self, n: usize) {
        for i in 0..n {
            self.agents[i].planned_positions(&mut self.scratch);
            if self.scratch.len() < 2 {
                continue;
            }
            if self.plans.is_empty() {
                // The first plan sizes every fish's: agents of one config plan alike.
                self.len = self.scratch.len();
                self.step = self.agents[i].plan_step().unwrap_or(self.step);
                self.plans = vec![[0.0, 0.0]; n * self.len];
                self.forecast.reserve(n * self.len);
            }
            if self.scratch.len() == self.len {
                self.plans[i * self.len..(i + 1) * self.len].copy_from_slice(&self.scratch);
                self.planned[i] = true;
            }
        }
    }
}

impl<A: SchoolAgent + Serialize> SchoolController<A> {
    /// The controller as versioned bytes ([`crate::snapshot`]): the agents, the last plans
    /// and actions.
    pub fn snapshot(&self) -> Vec<u8> {
        snapshot::to_bytes("SchoolController", self)
    }
}

impl<A: SchoolAgent + Restore> SchoolController<A> {
    /// A controller restored from [`SchoolController::snapshot`]'s bytes, continuing where
    /// that one was.
    pub fn from_snapshot(bytes: &[u8]) -> Result<Self> {
        snapshot::from_bytes("SchoolController", bytes)
    }
}

impl<A: SchoolAgent + Restore> Restore for SchoolController<A> {
    fn restore(&mut self) -> Result<()> {
        let n = self.agents.len();
        if !(1..=super::config::MAX_FISH).contains(&n) {
            return Err(Error::config(
                "agents",
                format!("must hold 1 to {} agents, got {n}", super::config::MAX_FISH),
            ));
        }
        for (i, agent) in self.agents.iter_mut().enumerate() {
            agent.restore().map_err(|e| e.rename_fields(|f| format!("agents[{i}].{f}")))?;
        }
        // Before the first reset nothing is sized; after it, one entry per fish.
        if ![0, n].contains(&self.actions.len()) || self.planned.len() != self.actions.len() {
            return Err(Error::config(
                "actions",
                format!(
                    "must hold one action and plan flag per fish ({n}) or none, got {} and {}",
                    self.actions.len(),
                    self.planned.len()
                ),
            ));
        }
        if !self.actions.iter().flatten().all(|a| a.is_finite()) {
            return Err(Error::config("actions", "must be finite"));
        }
        if self.len < LINE_POINTS || self.len > 1 << 16 {
            return Err(Error::config("len", format!("must be in [2, 65536], got {}", self.len)));
        }
        let planned = self.planned.iter().any(|&p| p);
        if ![0, n * self.len].contains(&self.plans.len()) || (planned && self.plans.is_empty()) {
            return Err(Error::config(
                "plans",
                format!("must hold {} points per fish or none, got {}", self.len, self.plans.len()),
            ));
        }
        if !(self.step.is_finite() && self.step >= 0.0) {
            return Err(Error::config("step", format!("must be finite, got {}", self.step)));
        }
        // The work memory, as a reset sizes it (the obstacle slots grow it at the first act).
        self.obstacles = Vec::with_capacity(n);
        self.velocities = Vec::with_capacity(n);
        self.scratch = Vec::with_capacity(64);
        self.forecast = Vec::with_capacity(n.saturating_sub(1) * self.len.max(64));
        Ok(())
    }
}
