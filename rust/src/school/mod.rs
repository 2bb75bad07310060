//! Several fish: a school tracking one reference in formation, each fish a moving obstacle
//! to the others (the paper's future work, section 5).
//!
//! [`SchoolEnv`] holds one [`FishEnv`] per fish on one scenario: every scenario keyword
//! applies to each fish alike, and the episode's draws (the random track, its obstacles, the
//! water) are made once, by the first fish's generator, and shared. Each fish tracks its
//! formation slot ([`Slot`]): the reference shifted by its (along, across) offset in the
//! path frame, a virtual structure that bends with the path. What the school adds to each
//! fish's single-fish step:
//!
//! * **formation error**: the distance to its slot's point now (the fish's tracking error,
//!   its reference being the slot);
//! * **inter-fish safety**: two fish closer than `fish_collision_distance` collide, which
//!   ends both episodes (end reason "collision", flagged `fish_collision`, with the scenario's
//!   collision penalty); closer than `fish_safety_distance` is a violation, counted;
//! * **observation**: the single-fish entries, then the `neighbours` nearest other fish, nearest
//!   first, each (present, x, y, vx, vy): relative position and ground velocity in the body
//!   frame (m, m/s), (0, POSITION_BOUND, 0, 0, 0) for an empty slot;
//! * **reward**: the single-fish reward (Eq. 19 towards its slot), plus the shared formation
//!   term −`formation_weight` × the mean formation error of the other fish that swam this
//!   step (zero for a lone fish).
//!
//! A fish whose episode ends stops where it is; it stays in the water, a still obstacle the
//! others must keep clear of. With `n_fish = 1` (slot (0, 0)) the school is the single-fish
//! env bit for bit.

pub mod config;
pub mod controller;
mod render;

use std::sync::Arc;

use serde::{Deserialize, Serialize};

pub use config::{SchoolConfig, Shape};

use crate::env::{EndReason, FishEnv, Observation, ReferenceTable, StepInfo, OBS_DIM};
use crate::error::{Error, Result};
use crate::model::{PSI, U, V, X, Y};
use crate::observation::{to_body, POSITION_BOUND, SPEED_BOUND};
use crate::path::Slot;
use crate::scenario::{PathSpec, ScenarioConfig};
use crate::snapshot;

/// Entries per neighbour in an observation: present, x, y, vx, vy.
pub const NEIGHBOUR_DIM: usize = 5;
/// Entries per fish in [`SchoolEnv::state`]: u, v, ψ, X, Y, slot x, slot y, swimming.
pub const STATE_DIM: usize = 8;

/// What the school adds to one fish's step info.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FishInfo {
    /// Distance to the fish's slot point now (m).
    pub formation_error: f64,
    /// Distance to the nearest other fish, centre to centre (m); +inf alone.
    pub nearest_fish_distance: f64,
    /// Whether this step brought another fish within the collision distance.
    pub fish_collision: bool,
    /// Whether another fish is within the school's safety distance.
    pub fish_safety_violation: bool,
    /// Steps with such a violation since reset.
    pub fish_safety_violations: u32,
    /// The shared formation term of this step's reward.
    pub formation_reward: f64,
    /// This step's reward: the single-fish terms, the fish-collision penalty and the
    /// formation term.
    pub reward: f64,
    /// Why the fish's episode ended, if it did (a fish collision is `Collision`).
    pub end_reason: Option<EndReason>,
}

/// A school of fish on one scenario (see the module docs). [`SchoolEnv::snapshot`] copies it
/// as bytes.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SchoolEnv {
    school: SchoolConfig,
    offsets: Vec<[f64; 2]>,
    fish: Vec<FishEnv>,
    /// On a fixed path: each fish's slot and its reference at every step, built once
    /// (`None` for a fish whose slot is the reference itself); rebuilt on restore.
    #[serde(skip)]
    fixed_slots: Option<Vec<Option<FixedSlot>>>,
    swimming: Vec<bool>,
    infos: Vec<FishInfo>,
    /// Each fish's observation row, kept for the neighbours pass.
    rows: Vec<f32>,
    /// Work memory: each fish's ground velocity this step (capacity n_fish).
    #[serde(skip)]
    velocities: Vec<[f64; 2]>,
    started: bool,
}

/// A fixed path's slot and its reference at every step.
type FixedSlot = (Arc<Slot>, Arc<ReferenceTable>);

/// A fish's ground velocity (m/s, world frame): its body velocity turned by ψ (the sine and
/// cosine its env keeps), plus the current at it.
pub(crate) fn ground_velocity(fish: &FishEnv) -> [f64; 2] {
    let s = fish.state();
    let (sin, cos) = fish.heading_trig();
    let c = fish.current();
    [s[U] * cos - s[V] * sin + c[0], s[U] * sin + s[V] * cos + c[1]]
}

/// Distance between two fish, centre to centre (m). Not `hypot`: its overflow guard costs
/// several times the rest, and fish positions are bounded (a diverged fish's NaN compares
/// false).
#[inline]
fn centre_distance(a: &FishEnv, b: &FishEnv) -> f64 {
    let (dx, dy) = (b.state()[X] - a.state()[X], b.state()[Y] - a.state()[Y]);
    (dx * dx + dy * dy).sqrt()
}

/// Random-track episodes a reset draws at most until no two fish start in collision.
pub const START_DRAWS: usize = 64;
/// Probe tracks drawn at construction to refuse settings whose starts often collide.
const START_PROBES: u64 = 16;

/// Whether offset `o` is the reference itself (the fish needs no slot).
fn on_reference(o: [f64; 2]) -> bool {
    o == [0.0, 0.0]
}

impl SchoolEnv {
    /// A school of `school.n_fish` fish on `config`. Errors name the field: the school's
    /// settings, the scenario's, or a slot too wide for the path's bends ("formation").
    pub fn new(config: ScenarioConfig, school: SchoolConfig) -> Result<Self> {
        school.validate()?;
        if let PathSpec::Random(track) = &config.path {
            // Every track must take every slot: the widest within the tightest bend allowed.
            let widest = school.offsets().iter().map(|o| o[1].abs()).fold(0.0, f64::max);
            if widest * track.max_curvature > Slot::MAX_BEND {
                return Err(Error::config_with(
                    "formation",
                    format!(
                        "reaches {} m across the path, but a random track may bend with \
                         a radius of 1 / track_max_curvature = {} m, and a slot must stay \
                         within {} of it: narrow the formation (spacing) or lower \
                         track_max_curvature",
                        crate::error::num(widest),
                        crate::error::num_to(1.0 / track.max_curvature, 3),
                        Slot::MAX_BEND
                    ),
                    &["spacing", "track_max_curvature"],
                ));
            }
        }
        let first = FishEnv::new(config)?;
        let offsets = school.offsets();
        let mut env = SchoolEnv {
            fish: vec![first; school.n_fish],
            school,
            offsets,
            fixed_slots: None,
            swimming: Vec::new(),
            infos: Vec::new(),
            rows: Vec::new(),
            velocities: Vec::new(),
            started: false,
        };
        env.build_fixed_slots()?;
        env.check_starts()?;
        let width = env.obs_dim();
        env.rows = vec![0.0; width * env.school.n_fish];
        env.swimming = vec![false; env.school.n_fish];
        env.velocities = Vec::with_capacity(env.school.n_fish);
        env.infos = vec![FishInfo::default(); env.school.n_fish];
        Ok(env)
    }

    /// On a fixed path, every fish's slot and reference table (so a step reads one row, as
    /// a lone fish's does); a random track's slots are built at each reset instead.
    fn build_fixed_slots(&mut self) -> Result<()> {
        let mut probe = self.fish[0].clone();
        if probe.config().fixed_path()?.is_none() {
            return Ok(());
        }
        probe.reset(Some(0))?;
        let base = Arc::clone(&probe.scenario().expect("reset").path);
        let mut slots = Vec::with_capacity(self.offsets.len());
        for &offset in &self.offsets {
            if on_reference(offset) {
                slots.push(None);
                continue;
            }
            let slot = Arc::new(Slot::new(&base, offset[0], offset[1])?);
            let mut fish = probe.clone();
            fish.enter_slot(Arc::clone(&slot), None)?;
            let table = Arc::new(ReferenceTable::new(fish.scenario().expect("reset")));
            slots.push(Some((slot, table)));
        }
        self.fixed_slots = Some(slots);
        Ok(())
    }

    /// The school's settings.
    pub fn school(&self) -> &SchoolConfig {
        &self.school
    }

    /// Each fish's (along, across) slot offset (m).
    pub fn offsets(&self) -> &[[f64; 2]] {
        &self.offsets
    }

    /// Number of fish.
    pub fn n_fish(&self) -> usize {
        self.fish.len()
    }

    /// The fish (each a single-fish env on its slot).
    pub fn fish(&self) -> &[FishEnv] {
        &self.fish
    }

    /// Whether each fish is still swimming (its episode has not ended).
    pub fn swimming(&self) -> &[bool] {
        &self.swimming
    }

    /// The school's part of each fish's info, as of the last reset/step.
    pub fn infos(&self) -> &[FishInfo] {
        &self.infos
    }

    /// The terminal term of fish `i`'s last reward: the single-fish env's, or
    /// −`collision_penalty` when another fish collided with it (which replaces any other
    /// end). The reward is the sum of the single-fish terms with this one in place of the
    /// single-fish terminal term, and the formation term. 0 before a reset.
    pub fn terminal_reward(&self, i: usize) -> f64 {
        let (fish, info) = (&self.fish[i], &self.infos[i]);
        let Some(step) = fish.last_info() else { return 0.0 };
        match info.fish_collision && step.end_reason != Some(EndReason::Collision) {
            true => -fish.config().reward.collision_penalty,
            false => step.reward.terminal,
        }
    }

    /// Entries of one fish's observation: the single-fish env's, then the neighbours'.
    pub fn obs_dim(&self) -> usize {
        self.fish[0].obs_dim() + NEIGHBOUR_DIM * self.school.neighbour_count()
    }

    /// (low, high) of one fish's observation.
    pub fn observation_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        let (mut low, mut high) = self.fish[0].observation_bounds();
        let (p, v) = (POSITION_BOUND as f32, SPEED_BOUND as f32);
        for _ in 0..self.school.neighbour_count() {
            low.extend([0.0, -p, -p, -v, -v]);
            high.extend([1.0, p, p, v, v]);
        }
        (low, high)
    }

    /// The step limit of every fish's episode (the single-fish env's).
    pub fn step_limit(&self) -> usize {
        self.fish[0].step_limit()
    }

    /// Starts an episode: the first fish resets as a lone fish would (`Some(seed)` reseeds,
    /// `None` continues its stream), every other fish takes that episode's draws, and each
    /// moves onto its slot. Writes the observations into `obs` (`n_fish × obs_dim`).
    ///
    /// No two fish start within `fish_collision_distance` of each other (world distance): a
    /// fixed path's starts are checked at construction, and a random track on which two
    /// slots would start that close (a bend brings slots closer than their offsets) is
    /// redrawn, continuing the stream, up to [`START_DRAWS`] times (construction refuses
    /// settings under which half the probe tracks fail). Nothing ends at the start: every
    /// fish swims after a reset. A failed reset leaves the school as it was.
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<()> {
        self.check_obs(obs)?;
        let mut first = self.fish[0].clone();
        if let Some(previous) = self.fish.iter().find(|f| f.scenario().is_some()) {
            // An unseeded reset continues the first fish's stream, as a lone fish's would.
            first.continue_stream_of(previous);
        }
        let mut seed = seed;
        let mut draws = 0;
        let (fish, own) = loop {
            let (fish, own) = self.draw_episode(&mut first, seed)?;
            draws += 1;
            match self.start_collision(&fish) {
                None => break (fish, own),
                // Another track, from the stream where this draw left it.
                Some(_) if self.fixed_slots.is_none() && draws < START_DRAWS => seed = None,
                Some(pair) => {
                    let on = format!("on {draws} tracks drawn in a row");
                    return Err(self.start_error(pair, &on));
                }
            }
        };
        // Nothing above changed `self`: a failed reset leaves the school as it was.
        self.fish = fish;
        self.started = true;
        let width = self.obs_dim();
        for (i, obs) in own.iter().enumerate() {
            self.infos[i] = FishInfo::default();
            self.rows[i * width..][..OBS_DIM].copy_from_slice(obs);
            self.write_extra(i);
        }
        self.update_school(&[]);
        for (info, swimming) in self.infos.iter_mut().zip(&mut self.swimming) {
            // The start is not a step: nothing to reward or count yet, and nothing ends (no
            // two fish start within the collision distance, checked above).
            (info.reward, info.formation_reward, info.fish_safety_violations) = (0.0, 0.0, 0);
            info.fish_collision = false;
            info.end_reason = None;
            *swimming = true;
        }
        obs.copy_from_slice(&self.rows);
        Ok(())
    }

    /// One episode's fish and their first observations: `first` resets with `seed` (its
    /// stream advances), every fish is a copy of it moved onto its slot.
    fn draw_episode(
        &self,
        first: &mut FishEnv,
        seed: Option<u64>,
    ) -> Result<(Vec<FishEnv>, Vec<Observation>)> {
        let first_obs = first.reset(seed)?;
        // A random track's slots are this episode's own.
        let base = Arc::clone(&first.scenario().expect("reset").path);
        let mut fish = Vec::with_capacity(self.fish.len());
        let mut own = Vec::with_capacity(self.fish.len());
        for (i, &offset) in self.offsets.iter().enumerate() {
            let mut f = first.clone();
            let fixed = self.fixed_slots.as_ref().and_then(|s| s[i].clone());
            own.push(match (fixed, on_reference(offset)) {
                (_, true) => first_obs,
                (Some((slot, table)), false) => f.enter_slot(slot, Some(table))?,
                (None, false) => {
                    let slot = Slot::new(&base, offset[0], offset[1]).map_err(|e| {
                        Error::config("formation", format!("on this episode's track: {e}"))
                    })?;
                    f.enter_slot(Arc::new(slot), None)?
                }
            });
            fish.push(f);
        }
        Ok((fish, own))
    }

    /// The first pair of `fish` (i < j) closer than `fish_collision_distance`, with their
    /// distance: by the test a step makes ([`centre_distance`]).
    fn start_collision(&self, fish: &[FishEnv]) -> Option<(usize, usize, f64)> {
        let collide = self.school.fish_collision_distance;
        (0..fish.len())
            .flat_map(|j| (0..j).map(move |i| (i, j)))
            .map(|(i, j)| (i, j, centre_distance(&fish[i], &fish[j])))
            .find(|&(_, _, d)| d < collide)
    }

    /// The error for slots `i` and `j` starting `d` m apart `on` some path: it names the
    /// keywords that place them (`offsets`, or `spacing` and `formation`).
    fn start_error(&self, (i, j, d): (usize, usize, f64), on: &str) -> Error {
        let (o, p) = (self.offsets[i], self.offsets[j]);
        let gap = (o[0] - p[0]).hypot(o[1] - p[1]);
        let collide = self.school.fish_collision_distance;
        let mut related = vec!["fish_collision_distance"];
        if self.fixed_slots.is_none() {
            related.push("track_max_curvature");
        }
        let (field, fix) = match self.school.offsets {
            Some(_) => ("offsets", "move the offsets apart"),
            None => {
                related.insert(0, "formation");
                ("spacing", "widen the spacing")
            }
        };
        Error::config_with(
            field,
            format!(
                "fish_{i} and fish_{j} would start {} m apart {on}, within \
                 fish_collision_distance = {} m (a bend brings their slots, {} m apart in the \
                 path frame, closer): {fix} or lower fish_collision_distance",
                crate::error::num_to(d, 4),
                crate::error::num(collide),
                crate::error::num_to(gap, 4)
            ),
            &related,
        )
    }

    /// Refuses settings whose fish would start in collision: on a fixed path, at its one
    /// start; on a random track, on more than half of [`START_PROBES`] probe tracks (a reset
    /// redraws a track on which they would, so it then fails with odds below 2^-64).
    fn check_starts(&self) -> Result<()> {
        if self.fish.len() < 2 {
            return Ok(());
        }
        let probes = if self.fixed_slots.is_some() { 1 } else { START_PROBES };
        let mut failed = Vec::new();
        for seed in 0..probes {
            let mut first = self.fish[0].clone();
            let (fish, _) = self.draw_episode(&mut first, Some(seed))?;
            failed.extend(self.start_collision(&fish));
        }
        match (self.fixed_slots.is_some(), failed.first()) {
            (true, Some(&pair)) => Err(self.start_error(pair, "on this path")),
            (false, Some(&pair)) if 2 * failed.len() > probes as usize => {
                let on = format!("on {} of {probes} probe tracks", failed.len());
                Err(self.start_error(pair, &on))
            }
            _ => Ok(()),
        }
    }

    fn check_obs(&self, obs: &[f32]) -> Result<()> {
        let want = self.fish.len() * self.obs_dim();
        if obs.len() != want {
            return Err(Error::argument(
                "obs",
                format!("must hold n_fish × obs_dim = {want} entries, got {}", obs.len()),
            ));
        }
        Ok(())
    }

    /// Advances every swimming fish one sampling time under its normalised action
    /// (`actions[i]` for fish i; a finished fish's is ignored) and writes the observations
    /// into `obs` (a finished fish's row keeps its last). A rejected call (a non-finite action
    /// of a swimming fish, no reset, every fish finished) changes nothing.
    pub fn step(&mut self, actions: &[[f64; 2]], obs: &mut [f32]) -> Result<()> {
        self.check_obs(obs)?;
        if !self.started {
            return Err(Error::state("call reset() before step()"));
        }
        if actions.len() != self.fish.len() {
            return Err(Error::argument(
                "actions",
                format!(
                    "must hold one action per fish ({}), got {}",
                    self.fish.len(),
                    actions.len()
                ),
            ));
        }
        if !self.swimming.iter().any(|&s| s) {
            return Err(Error::state("every fish's episode has ended: call reset()"));
        }
        for (i, (fish, action)) in self.fish.iter().zip(actions).enumerate() {
            if self.swimming[i] {
                fish.acceleration_of(*action)
                    .map_err(|e| Error::argument(format!("actions[{i}]"), e.to_string()))?;
            }
        }
        let mut own: Observation = [0.0; OBS_DIM];
        let mut stepped = [false; config::MAX_FISH];
        let width = self.obs_dim();
        for i in 0..self.fish.len() {
            if self.swimming[i] {
                self.fish[i].advance(actions[i], &mut own)?;
                self.rows[i * width..][..OBS_DIM].copy_from_slice(&own);
                self.write_extra(i);
                stepped[i] = true;
            }
        }
        self.update_school(&stepped[..self.fish.len()]);
        obs.copy_from_slice(&self.rows);
        Ok(())
    }

    fn write_extra(&mut self, i: usize) {
        let width = self.obs_dim();
        let own = self.fish[i].obs_dim();
        self.fish[i].write_extra_observation(&mut self.rows[i * width + OBS_DIM..i * width + own]);
    }

    /// The school's part of the step: distances between fish, collisions and violations,
    /// formation errors and the shared term, rewards, the neighbours' entries. `stepped`
    /// says which fish swam this step (empty at reset: all of them).
    fn update_school(&mut self, stepped: &[bool]) {
        let n = self.fish.len();
        let did_step = |i: usize| stepped.get(i).copied().unwrap_or(true);
        let (collide, safe) =
            (self.school.fish_collision_distance, self.school.fish_safety_distance);
        // Formation errors and their sum over the fish that swam.
        let mut error_sum = 0.0;
        let mut swimmers = 0usize;
        for i in (0..n).filter(|&i| did_step(i)) {
            let step = self.fish[i].last_info().expect("reset");
            self.infos[i].formation_error = step.tracking_error;
            error_sum += step.tracking_error;
            swimmers += 1;
        }
        let k = self.school.neighbour_count();
        let width = self.obs_dim();
        // Each fish's ground velocity once (every fish is some other's neighbour).
        let mut velocities = std::mem::take(&mut self.velocities);
        velocities.clear();
        if k > 0 {
            velocities.extend(self.fish.iter().map(ground_velocity));
        }
        for i in (0..n).filter(|&i| did_step(i)) {
            let me = &self.fish[i];
            let mut nearest = [(f64::INFINITY, usize::MAX); config::MAX_NEIGHBOURS];
            let mut min = f64::INFINITY;
            for (j, other) in self.fish.iter().enumerate().filter(|&(j, _)| j != i) {
                // A diverged fish's NaN is skipped by the select.
                let d = centre_distance(me, other);
                min = if d < min { d } else { min };
                crate::obstacles::insert_nearest(&mut nearest[..k.max(1)], d, j);
            }
            // The observed neighbours, from the measured state (as the rest of the row).
            let seen = *me.measured_state();
            let (sin, cos) = match me.water().is_noisy() {
                true => seen[PSI].sin_cos(),
                false => me.heading_trig(),
            };
            let mine = velocities.get(i).copied().unwrap_or([0.0, 0.0]);
            let row = &mut self.rows[i * width + me.obs_dim()..(i + 1) * width];
            for (slot, &(_, j)) in row.chunks_exact_mut(NEIGHBOUR_DIM).zip(&nearest[..k]) {
                if j == usize::MAX {
                    slot.copy_from_slice(&[0.0, POSITION_BOUND as f32, 0.0, 0.0, 0.0]);
                    continue;
                }
                let other = &self.fish[j];
                let (dx, dy) = (other.state()[X] - seen[X], other.state()[Y] - seen[Y]);
                let v = velocities[j];
                let (bx, by) = to_body(dx, dy, sin, cos);
                let (bvx, bvy) = to_body(v[0] - mine[0], v[1] - mine[1], sin, cos);
                let (p, s) = (POSITION_BOUND, SPEED_BOUND);
                slot.copy_from_slice(&[
                    1.0,
                    bx.clamp(-p, p) as f32,
                    by.clamp(-p, p) as f32,
                    bvx.clamp(-s, s) as f32,
                    bvy.clamp(-s, s) as f32,
                ]);
            }
            let step: StepInfo = *me.last_info().expect("reset");
            let penalty = self.fish[i].config().reward.collision_penalty;
            let info = &mut self.infos[i];
            info.nearest_fish_distance = min;
            info.fish_collision = min < collide;
            info.fish_safety_violation = min < safe;
            info.fish_safety_violations += u32::from(info.fish_safety_violation);
            let others = swimmers - 1;
            info.formation_reward = match others {
                0 => 0.0,
                _ => {
                    -self.school.formation_weight * (error_sum - info.formation_error)
                        / others as f64
                }
            };
            info.end_reason = step.end_reason;
            info.reward = step.reward.total + info.formation_reward;
            if info.fish_collision && step.end_reason != Some(EndReason::Collision) {
                // Terminal terms do not add up: the collision replaces any other end, its
                // penalty the terminal term ([`SchoolEnv::terminal_reward`]), summed in the
                // order of the terms.
                let r = &step.reward;
                info.reward = r.tracking + r.effort + r.obstacle + r.progress - penalty
                    + info.formation_reward;
                info.end_reason = Some(EndReason::Collision);
            }
        }
        for i in (0..n).filter(|&i| did_step(i)) {
            self.swimming[i] = self.infos[i].end_reason.is_none();
        }
        self.velocities = velocities;
    }

    /// The global state, `STATE_DIM` entries per fish (u, v, ψ, X, Y, the slot's point now,
    /// swimming as 1 or 0), then each obstacle slot's centre and radius (m; +inf, +inf, 0
    /// for an unused slot): what a centralised critic sees. An error before the first reset.
    pub fn state(&self) -> Result<Vec<f64>> {
        if !self.started {
            return Err(Error::state("call reset() before state()"));
        }
        let mut out = Vec::with_capacity(self.state_dim());
        for (fish, &swimming) in self.fish.iter().zip(&self.swimming) {
            let s = fish.state();
            let slot = fish.reference_state(fish.time()).map_or([f64::NAN; 2], |r| r.0);
            out.extend([s[U], s[V], s[PSI], s[X], s[Y], slot[0], slot[1], f64::from(swimming)]);
        }
        let obstacles = self.fish[0].scenario().map_or(&[][..], |sc| &sc.obstacles[..]);
        for i in 0..self.fish[0].config().obstacle_slots() {
            let o = obstacles.get(i);
            out.extend(o.map_or([f64::INFINITY, f64::INFINITY, 0.0], |o| {
                [o.centre[0], o.centre[1], o.radius]
            }));
        }
        Ok(out)
    }

    /// Entries of [`SchoolEnv::state`].
    pub fn state_dim(&self) -> usize {
        STATE_DIM * self.fish.len() + 3 * self.fish[0].config().obstacle_slots()
    }

    /// Keeps each fish's last positions for rendering.
    pub fn record_trail(&mut self, on: bool) {
        self.fish.iter_mut().for_each(|f| f.record_trail(on));
    }

    /// The school as versioned bytes ([`crate::snapshot`]).
    pub fn snapshot(&self) -> Vec<u8> {
        snapshot::to_bytes("SchoolEnv", self)
    }

    /// A school restored from [`SchoolEnv::snapshot`]'s bytes, continuing where that one was.
    pub fn from_snapshot(bytes: &[u8]) -> Result<Self> {
        snapshot::from_bytes("SchoolEnv", bytes)
    }
}

impl crate::snapshot::Restore for SchoolEnv {
    fn restore(&mut self) -> Result<()> {
        self.school.validate()?;
        let n = self.school.n_fish;
        if self.offsets != self.school.offsets() {
            return Err(Error::config("offsets", "must be the school config's"));
        }
        let lengths = [self.fish.len(), self.swimming.len(), self.infos.len()];
        if lengths.iter().any(|&l| l != n) {
            return Err(Error::config(
                "fish",
                format!("must hold n_fish = {n} fish, got {lengths:?}"),
            ));
        }
        for (i, fish) in self.fish.iter_mut().enumerate() {
            fish.restore().map_err(|e| e.rename_fields(|f| format!("fish[{i}].{f}")))?;
        }
        let first = self.fish[0].config().clone();
        for (i, fish) in self.fish.iter().enumerate() {
            let slot = fish.scenario().and_then(|sc| sc.slot.as_ref());
            let offset = slot.map_or([0.0, 0.0], |s| [s.along, s.across]);
            let started = fish.scenario().is_some();
            if *fish.config() != first
                || (started && offset != self.offsets[i])
                || started != self.started
            {
                return Err(Error::config(
                    format!("fish[{i}]"),
                    "must be on the school's scenario, in its slot",
                ));
            }
        }
        if self.rows.len() != n * self.obs_dim() {
            return Err(Error::config("rows", "must hold one observation row per fish"));
        }
        self.velocities = Vec::with_capacity(n);
        self.build_fixed_slots()
    }
}
