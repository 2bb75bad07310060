//! An episode's reset and steps: the plant advanced under the action, then the observation,
//! reward and termination rules evaluated on the new state ([`FishEnv::evaluate`] gathers
//! what they share).

use super::*;
use crate::error::Nums;

impl FishEnv {
    /// Starts an episode. `Some(seed)` reseeds the env's generator; `None` continues its stream.
    /// A reset of a constructed env does not fail (random tracks fall back rather than give
    /// up, [`Path::random_track_or_fallback`]); were it to, the env would be as it was.
    pub fn reset(&mut self, seed: Option<u64>) -> Result<Observation> {
        // A pool track's start projection, computed once per track.
        let mut pooled_start = None;
        let scenario = match (&self.fixed_path, &self.config.path) {
            // A fixed path's scenario never changes: reuse it (a reset then allocates nothing).
            (Some(_), _) if self.scenario.as_ref().is_some_and(|sc| sc.slot.is_none()) => {
                let mut scenario = self.scenario.take().expect("checked");
                scenario.move_obstacles(0.0);
                scenario
            }
            (Some(path), _) => Scenario::on_path(&self.config, path.clone(), Vec::new())?,
            (None, PathSpec::Random(track)) => {
                // Drawn from a copy of the generator, kept only once the reset succeeds.
                let mut rng = seed.map_or_else(|| self.rng.clone(), ChaCha8Rng::seed_from_u64);
                let (path, pick) = match &self.pool {
                    // A pool's track is the reset's first draw, its obstacles drawn after it
                    // as on a fresh track.
                    Some(pool) => {
                        let index = rng.random_range(0..pool.len() as u32) as usize;
                        let built = pool.track(index)?;
                        (Arc::clone(&built.path), Some((index, built)))
                    }
                    None => {
                        let path = Path::random_track_or_fallback(&mut rng, track);
                        (Arc::new(path.map_err(track_error)?), None)
                    }
                };
                let extra = match &self.config.random_obstacles {
                    Some(r) => {
                        let timing = Timing::new(self.config.speed, self.config.speed_ramp)?;
                        r.sample(&mut rng, &path, &timing)
                    }
                    None => Vec::new(),
                };
                let scenario = Scenario::on_path(&self.config, path, extra)?;
                self.rng = rng;
                if let Some((index, built)) = pick {
                    self.track = u16::try_from(index).ok();
                    self.reference_table = Some(Arc::clone(&built.table));
                    pooled_start = Some(built.start_projection);
                }
                scenario
            }
            (None, _) => return Err(Error::state("scenario has no path")),
        };
        if let (Some(seed), Some(_)) = (seed, &self.fixed_path) {
            self.rng = ChaCha8Rng::seed_from_u64(seed);
        }
        // Calm water draws nothing, so the calm ids' streams are as they were.
        self.config.water.draw_into(&mut self.rng, self.config.dt, &mut self.water);
        self.state = scenario.start;
        self.sense();
        let position = [self.state[X], self.state[Y]];
        // A fixed path and start give the same start projection every episode: the global
        // projection (a scan of the whole path) then runs once, not at every reset.
        self.s_projected = match (self.start_projection, pooled_start) {
            (Some(s), _) if self.fixed_path.is_some() => s,
            (_, Some(s)) => s,
            _ => scenario.path.project(position).s,
        };
        if self.fixed_path.is_some() {
            self.start_projection = Some(self.s_projected);
        }
        Ok(self.begin(scenario))
    }

    /// The end of a reset, once the scenario, the start state and its projection are set:
    /// the clock, counters, progress and distances from zero, the first evaluate.
    pub(super) fn begin(&mut self, scenario: Scenario) -> Observation {
        self.time = 0.0;
        self.steps = 0;
        self.safety_violations = 0;
        let position = [self.state[X], self.state[Y]];
        if scenario.path.is_closed() && self.s_projected > 0.5 * scenario.path.length() {
            // Just behind the start of a loop: count it as negative progress, not a lap.
            self.s_travelled = self.s_projected - scenario.path.length();
        } else {
            self.s_travelled = self.s_projected;
        }
        self.obstacle_distances.clear();
        self.obstacle_distances.resize(self.config.obstacle_slots(), f64::INFINITY);
        self.scenario = Some(scenario);
        if let Some(trail) = &mut self.trail {
            trail.clear();
            trail.push_back(position);
        }
        let projection = self.project();
        let mut obs = [0.0f32; OBS_DIM];
        self.evaluate(&projection, &Control::zeros(), 0.0, &mut obs);
        // The count is of steps; the start state is not one.
        self.safety_violations = 0;
        let info = self.last_info.as_mut().expect("evaluate sets info");
        info.reward = RewardTerms::default();
        info.end_reason = None;
        info.safety_violations = 0;
        obs
    }

    /// Moves the episode just reset onto a formation slot of its path (a fish of a school):
    /// the slot's path and clock become the reference, with `table` its reference at every
    /// step (on a fixed path), and the start is carried along with it (the start's offset
    /// and heading relative to the reference at t = 0, turned by the slot's tangent). The
    /// water, obstacles and generator stay the episode's. An error before a reset.
    pub(crate) fn enter_slot(
        &mut self,
        slot: Arc<Slot>,
        table: Option<Arc<ReferenceTable>>,
    ) -> Result<Observation> {
        let Some(mut scenario) = self.scenario.take() else {
            return Err(Error::state("call reset() before enter_slot()"));
        };
        let base = scenario.path.at(reference_arc_length(&scenario, 0.0));
        let own = slot.path.at(slot.arc_length(scenario.timing.arc_length_at(0.0)));
        let turn = own.heading - base.heading;
        let (sin, cos) = turn.sin_cos();
        let start = &mut scenario.start;
        let (dx, dy) = (start[X] - base.position[0], start[Y] - base.position[1]);
        start[X] = own.position[0] + cos * dx - sin * dy;
        start[Y] = own.position[1] + sin * dx + cos * dy;
        start[PSI] = wrap_angle(start[PSI] + turn);
        scenario.path = Arc::clone(&slot.path);
        scenario.slot = Some(slot);
        self.reference_table = table;
        self.state = scenario.start;
        self.sense();
        self.s_projected = scenario.path.project([self.state[X], self.state[Y]]).s;
        Ok(self.begin(scenario))
    }

    /// (sin ψ, cos ψ) of the true state, as of the last reset/step (no trigonometry).
    #[inline]
    pub(crate) fn heading_trig(&self) -> (f64, f64) {
        self.heading_trig
    }

    /// Continues `other`'s random stream from where it stands (a school's next episode
    /// draws from its first fish's generator, as that fish alone would).
    pub(crate) fn continue_stream_of(&mut self, other: &FishEnv) {
        self.rng = other.rng.clone();
    }

    /// Checks a normalised action and returns the acceleration it commands (m/s²): finite
    /// values are clipped to [-1, 1] and scaled by the acceleration limit; a non-finite one is
    /// an error and nothing changes.
    #[inline]
    pub fn acceleration_of(&self, action: [f64; 2]) -> Result<Control> {
        if !action.iter().all(|a| a.is_finite()) {
            return Err(Error::argument(
                "action",
                format!("must be finite, got {}", Nums(&action)),
            ));
        }
        let a_max = self.config.max_acceleration;
        Ok(Control::new(action[0].clamp(-1.0, 1.0) * a_max, action[1].clamp(-1.0, 1.0) * a_max))
    }

    /// Advances one sampling time under the normalised `action` and writes the observation
    /// into `obs`. A rejected call (non-finite action, no reset yet) changes nothing.
    pub fn step(&mut self, action: [f64; 2], obs: &mut Observation) -> Result<StepInfo> {
        self.advance(action, obs)?;
        Ok(*self.last_info.as_ref().expect("advance sets info"))
    }

    /// [`FishEnv::step`] without returning the info: read it with [`FishEnv::last_info`].
    /// The batch's hot path, which copies the info once, into its output columns.
    pub fn advance(&mut self, action: [f64; 2], obs: &mut Observation) -> Result<()> {
        let control = self.acceleration_of(action)?;
        let Some(scenario) = &self.scenario else {
            return Err(Error::state("call reset() before step()"));
        };
        let dt = scenario.config.dt;
        let mut next = match scenario.config.integrator {
            // The plant: the actuators respond, then the water moves the fish.
            integrator if !self.water.calm => {
                let applied = self.water.actuate([control[0], control[1]]);
                let applied = Control::new(applied[0], applied[1]);
                let state = &self.state;
                scenario.plant.step_in(
                    &self.water,
                    integrator,
                    state,
                    &applied,
                    dt,
                    self.heading_trig,
                )
            }
            // Euler (Eq. 21) with the heading's sine and cosine kept from the last evaluate;
            // in calm water the plant's derivative is its model's.
            Integrator::Euler => {
                let (sin, cos) = self.heading_trig;
                let model = &scenario.plant.model;
                self.state + model.derivative_with_heading(&self.state, &control, sin, cos) * dt
            }
            integrator => model::step(&scenario.plant, integrator, &self.state, &control, dt),
        };
        next[PSI] = wrap_angle(next[PSI]);
        self.state = next;
        self.time += dt;
        self.steps += 1;
        if !scenario.moving.is_empty() {
            let time = self.time;
            self.scenario.as_mut().expect("checked").move_obstacles(time);
        }
        let scenario = self.scenario.as_ref().expect("checked");
        if !self.water.calm {
            self.water.advance_turbulence(&mut self.rng);
            let sensed = (&mut self.rng, &mut self.measured, &mut self.current);
            Self::sense_into(&self.state, &self.water, sensed);
        }
        // Borrow the path; an Arc clone here would make every thread of a batch bump the
        // same shared reference count on every step.
        let path = &scenario.path;
        let previous = self.s_projected;
        let projection = path.project_near([next[X], next[Y]], previous);
        let mut delta = projection.s - previous;
        if path.is_closed() {
            // Unwrap a crossing of the loop's start; `round` (a libm call) only when one can be.
            let length = path.length();
            let laps = delta / length;
            if laps.abs() >= 0.5 {
                delta -= length * laps.round();
            }
        }
        self.s_projected = projection.s;
        self.s_travelled += delta;
        if let Some(trail) = &mut self.trail {
            if trail.len() == TRAIL_CAPACITY {
                trail.pop_front();
            }
            trail.push_back([self.state[X], self.state[Y]]);
        }
        self.evaluate(&projection, &control, delta, obs);
        Ok(())
    }

    pub(super) fn project(&self) -> Projection {
        let path = &self.scenario.as_ref().expect("reset before project").path;
        path.project_near([self.state[X], self.state[Y]], self.s_projected)
    }

    /// Observation, reward and termination of the current state into `obs` and `last_info`;
    /// updates obstacle distances and the safety-violation count. The rules themselves live
    /// in `observation`, `reward` and `termination`; this gathers what they share.
    pub(super) fn evaluate(
        &mut self,
        projection: &Projection,
        control: &Control,
        progress_delta: f64,
        obs: &mut Observation,
    ) {
        let scenario = self.scenario.as_ref().expect("reset before evaluate");
        let path = &scenario.path;
        let config = &scenario.config;
        let state = &self.state;
        let position = [state[X], state[Y]];
        let heading = state[PSI].sin_cos();
        self.heading_trig = heading;

        let computed;
        let points = match self.reference_table.as_ref().and_then(|t| t.get(self.steps, self.time))
        {
            Some(points) => points,
            None => {
                computed = ReferencePoints::at(scenario, self.time);
                &computed
            }
        };
        let reference = points.position;
        let (rx, ry) = (position[0] - reference[0], position[1] - reference[1]);
        let tracking_error = (rx * rx + ry * ry).sqrt();
        let along_track_error = self.s_travelled - points.arc_length;

        // The observation is of the measured state: with noise, its own projection (near the
        // true one) and heading; without, the true state's.
        let noisy = self.water.is_noisy();
        let measured_projection;
        let (seen, seen_heading, seen_projection, seen_along) = if noisy {
            let m = &self.measured;
            measured_projection = path.project_near([m[X], m[Y]], projection.s);
            let mut ds = measured_projection.s - projection.s;
            if path.is_closed() && (ds / path.length()).abs() >= 0.5 {
                ds -= path.length() * (ds / path.length()).round();
            }
            (m, m[PSI].sin_cos(), &measured_projection, along_track_error + ds)
        } else {
            (state, heading, projection, along_track_error)
        };
        // Raw entries, clipped to their bounds in one pass at the end.
        let mut raw = [0.0f64; OBS_DIM];
        observation::write_tracking(
            &mut raw,
            seen,
            seen_heading,
            seen_projection,
            seen_along,
            &points.lookahead,
        );
        observation::clip_range(&raw, obs, 0..observation::OBSTACLE_OFFSET);

        // Distances, collisions, safety, and the nearest obstacles (insertion into a fixed array).
        let mut nearest = [(f64::INFINITY, usize::MAX); observation::N_OBSTACLES];
        let mut min_distance = f64::INFINITY;
        let mut collision = false;
        let mut obstacle_penalty = 0.0;
        let speed_sq = state[U] * state[U] + state[V] * state[V];
        let range = config.sensing_range.unwrap_or(f64::INFINITY);
        let distances = self.obstacle_distances.iter_mut();
        for (i, (o, slot)) in scenario.obstacles.iter().zip(distances).enumerate() {
            let d = o.centre_distance(position);
            *slot = d;
            // A select, not `f64::min`: the same result (a NaN distance is skipped, and none
            // is -0), without the NaN handling's extra instructions.
            min_distance = if d < min_distance { d } else { min_distance };
            collision |= d < o.radius + config.body_radius;
            obstacle_penalty += RewardTerms::obstacle_penalty(&config.reward, speed_sq, d);
            // Only sensed obstacles are observed; every one counts for safety and reward.
            if is_sensed(d, o.radius, range) {
                insert_nearest(&mut nearest, d, i);
            }
        }
        self.nearest = nearest.map(|(_, i)| i);
        let seen_position = [seen[X], seen[Y]];
        observation::write_obstacles(
            &mut raw,
            &nearest,
            &scenario.obstacles,
            seen_position,
            seen_heading,
        );
        raw[observation::PROGRESS_INDEX] = match noisy {
            true => (self.s_travelled + (seen_along - along_track_error)) / path.length(),
            false => self.s_travelled / path.length(),
        };
        observation::clip_range(&raw, obs, observation::OBSTACLE_OFFSET..OBS_DIM);

        let safety_violation = min_distance < config.safety_distance;
        if safety_violation {
            self.safety_violations += 1;
        }
        let end_reason = EndCheck {
            // One sum instead of five tests: x·0 is NaN exactly when x is not finite.
            finite: !state.iter().fold(0.0, |sum, x| sum + x * 0.0).is_nan(),
            collision,
            path_distance: projection.distance,
            lose_track_distance: config.lose_track_distance,
            travelled: self.s_travelled,
            goal_at: path.length() - config.goal_tolerance,
            steps: self.steps,
            max_steps: scenario.max_episode_steps,
        }
        .reason();
        let a_max = config.max_acceleration;
        let sensing = config.sensing_range.is_some();
        let effort = (control[0] / a_max).powi(2) + (control[1] / a_max).powi(2);
        let reward = RewardTerms::new(
            &config.reward,
            tracking_error,
            effort,
            obstacle_penalty,
            progress_delta,
            end_reason,
        );
        self.last_info = Some(StepInfo {
            time: self.time,
            tracking_error,
            cross_track_error: projection.signed_distance,
            along_track_error,
            progress: self.s_travelled,
            min_obstacle_distance: min_distance,
            safety_violation,
            safety_violations: self.safety_violations,
            reward,
            end_reason,
            acceleration: [control[0], control[1]],
            current: self.current,
        });
        if sensing {
            self.sense_obstacles();
        }
    }
}
