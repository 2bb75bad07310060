//! N environments stepped in one call, with next-step autoreset, writing into the caller's
//! buffers, optionally split over a thread pool.
//!
//! Autoreset follows Gymnasium 1.x's next-step mode by default: a sub-env that ended at step t
//! is reset by step t + 1, which ignores its action and reports the reset observation with
//! reward 0, no termination and no truncation. [`Autoreset::SameStep`] (Stable-Baselines3's
//! `VecEnv` convention) resets it within step t instead: the step's observation becomes the
//! new episode's first, the last one goes to the `final_obs` buffer, and the step's reward,
//! flags and info stay those of the step that ended.

use crate::env::info::{N_BOOL, N_F64, N_INT};
use crate::env::{EndReason, FishEnv, Observation, OBS_DIM};
use crate::error::{num, try_filled, Error, Result};
use crate::scenario::ScenarioConfig;

/// Per-env info of one batch step: one row-major block per dtype, the columns of
/// [`crate::env::info`] in its order (`N_F64`, `N_BOOL`, `N_INT` entries per env).
#[derive(Debug, Clone, Default)]
pub struct InfoBuffers {
    /// The float64 columns ([`crate::env::info::F64_NAMES`]).
    pub f64_columns: Vec<f64>,
    /// The bool columns ([`crate::env::info::BOOL_NAMES`]).
    pub bool_columns: Vec<bool>,
    /// The int64 columns ([`crate::env::info::INT_NAMES`]).
    pub int_columns: Vec<i64>,
    /// Obstacle info, `slots` rows of [`FishEnv::obstacle_info_width`] per env, row-major:
    /// the distance (m; +inf for unused slots), then with moving obstacles x, y, vx, vy.
    pub obstacles: Vec<f64>,
    /// End reason code ([`EndReason::code`]: 0 running).
    pub end_reason: Vec<u8>,
    /// Whether this step reset the env (next-step autoreset): its info is the reset info.
    pub reset: Vec<bool>,
}

/// When an ended sub-env is reset.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Autoreset {
    /// By the next step (Gymnasium 1.x's default), which ignores that sub-env's action.
    #[default]
    NextStep,
    /// Within the step that ended it (SB3); the last observation goes to `final_obs`.
    SameStep,
    /// Never (Gymnasium's disabled mode): the caller resets ended sub-envs with
    /// [`VecEnv::reset_masked`]; a step while one awaits its reset is refused.
    Disabled,
}

impl InfoBuffers {
    fn sized(n: usize, slots: usize) -> Self {
        InfoBuffers {
            f64_columns: vec![0.0; n * N_F64],
            bool_columns: vec![false; n * N_BOOL],
            int_columns: vec![0; n * N_INT],
            obstacles: vec![f64::INFINITY; n * slots],
            end_reason: vec![0; n],
            reset: vec![false; n],
        }
    }
}

/// Owned output buffers of a whole batch ([`VecEnv::outputs`]), lent to `reset` and `step`
/// through [`Outputs::buffers`].
#[derive(Debug, Clone)]
pub struct Outputs {
    /// Observations, [`VecEnv::obs_width`] per env.
    pub obs: Vec<f32>,
    /// Rewards.
    pub rewards: Vec<f64>,
    /// Terminations.
    pub terminated: Vec<bool>,
    /// Truncations.
    pub truncated: Vec<bool>,
    /// Info columns.
    pub info: InfoBuffers,
}

impl Outputs {
    /// All of them as the [`Buffers`] a reset or step writes into.
    pub fn buffers(&mut self) -> Buffers<'_> {
        let info = &mut self.info;
        Buffers {
            obs: &mut self.obs,
            rewards: &mut self.rewards,
            terminated: &mut self.terminated,
            truncated: &mut self.truncated,
            f64_columns: &mut info.f64_columns,
            bool_columns: &mut info.bool_columns,
            int_columns: &mut info.int_columns,
            obstacles: &mut info.obstacles,
            end_reason: &mut info.end_reason,
            reset: &mut info.reset,
            final_obs: &mut [],
        }
    }
}

/// The caller's output buffers for a range of envs: every slice is split together.
pub struct Buffers<'a> {
    /// Observations, [`VecEnv::obs_width`] per env.
    pub obs: &'a mut [f32],
    /// Rewards.
    pub rewards: &'a mut [f64],
    /// Terminations.
    pub terminated: &'a mut [bool],
    /// Truncations.
    pub truncated: &'a mut [bool],
    /// See [`InfoBuffers::f64_columns`].
    pub f64_columns: &'a mut [f64],
    /// See [`InfoBuffers::bool_columns`].
    pub bool_columns: &'a mut [bool],
    /// See [`InfoBuffers::int_columns`].
    pub int_columns: &'a mut [i64],
    /// See [`InfoBuffers::obstacles`].
    pub obstacles: &'a mut [f64],
    /// See [`InfoBuffers::end_reason`].
    pub end_reason: &'a mut [u8],
    /// Next-step mode, this step reset the env (its info is the reset info); same-step mode,
    /// the env ended and was reset in this step (its info is the last step's).
    pub reset: &'a mut [bool],
    /// Same-step autoreset only: the last observation of each episode that ended at this
    /// step, `obs_width` per env (rows of other envs are left as they were). Empty otherwise.
    pub final_obs: &'a mut [f32],
}

impl<'a> Buffers<'a> {
    /// Adds the buffer of last observations that same-step autoreset needs.
    pub fn with_final_obs(mut self, final_obs: &'a mut [f32]) -> Self {
        self.final_obs = final_obs;
        self
    }

    /// Checks every buffer holds `n` envs' worth.
    fn check(&self, n: usize, slots: usize, width: usize, autoreset: Autoreset) -> Result<()> {
        let final_obs = if autoreset == Autoreset::SameStep { n * width } else { 0 };
        let sizes = [
            ("final_obs", self.final_obs.len(), final_obs),
            ("observations", self.obs.len(), n * width),
            ("rewards", self.rewards.len(), n),
            ("terminated", self.terminated.len(), n),
            ("truncated", self.truncated.len(), n),
            ("info", self.f64_columns.len(), n * N_F64),
            ("info", self.bool_columns.len(), n * N_BOOL),
            ("info", self.int_columns.len(), n * N_INT),
            ("info", self.obstacles.len(), n * slots),
            ("info", self.end_reason.len(), n),
            ("info", self.reset.len(), n),
        ];
        for (name, got, want) in sizes {
            if got != want {
                return Err(Error::argument(
                    name,
                    format!("buffer holds {got} entries, needs {want}"),
                ));
            }
        }
        Ok(())
    }

    /// Splits every buffer after `mid` envs.
    fn split_at(self, mid: usize, slots: usize, width: usize) -> (Buffers<'a>, Buffers<'a>) {
        // `final_obs` is empty (next-step mode) or `width` per env.
        let final_width = if self.final_obs.is_empty() { 0 } else { width };
        macro_rules! split {
            ($($field:ident * $w:expr),*) => {{
                $(let $field = self.$field.split_at_mut(mid * $w);)*
                (
                    Buffers { $($field: $field.0,)* },
                    Buffers { $($field: $field.1,)* },
                )
            }};
        }
        split!(
            obs * width,
            rewards * 1,
            terminated * 1,
            truncated * 1,
            f64_columns * N_F64,
            bool_columns * N_BOOL,
            int_columns * N_INT,
            obstacles * slots,
            end_reason * 1,
            reset * 1,
            final_obs * final_width
        )
    }

    /// Writes env `i`'s outputs (local index within these buffers) from its last info; its
    /// observation row is already written. Inlined into the step loop, whose ranges
    /// [`Buffers::check_rows`] has checked, so the compiler drops most bounds checks.
    #[inline(always)]
    fn write(&mut self, i: usize, slots: usize, env: &FishEnv, reset: bool) {
        let info = env.last_info().expect("reset or step sets info");
        let (f64_rows, _) = self.f64_columns.as_chunks_mut::<N_F64>();
        f64_rows[i] = info.f64_row();
        let (bool_rows, _) = self.bool_columns.as_chunks_mut::<N_BOOL>();
        bool_rows[i] = info.bool_row();
        let (int_rows, _) = self.int_columns.as_chunks_mut::<N_INT>();
        int_rows[i] = info.int_row();
        env.write_obstacle_info(&mut self.obstacles[i * slots..(i + 1) * slots]);
        self.end_reason[i] = EndReason::code(info.end_reason);
        self.reset[i] = reset;
        // A reset step reports the reset: reward 0, neither flag.
        let (terminated, truncated) = info.flags();
        self.terminated[i] = terminated & !reset;
        self.truncated[i] = truncated & !reset;
        self.rewards[i] = if reset { 0.0 } else { info.reward.total };
    }

    /// Checks (once per range, not per env) that every per-env buffer holds `n` rows.
    #[inline]
    fn check_rows(&self, n: usize) {
        assert!(
            self.rewards.len() == n
                && self.terminated.len() == n
                && self.truncated.len() == n
                && self.end_reason.len() == n
                && self.reset.len() == n
                && self.f64_columns.len() == n * N_F64
                && self.bool_columns.len() == n * N_BOOL
                && self.int_columns.len() == n * N_INT,
            "buffers checked by Buffers::check"
        );
    }

    /// Env `i`'s observation row of `width` entries: the observation, and the entries after
    /// it (the flow sensor's, with `observe_current`; none otherwise).
    fn obs_row(&mut self, i: usize, width: usize) -> (&mut Observation, &mut [f32]) {
        let (head, tail) = self.obs[i * width..(i + 1) * width].split_at_mut(OBS_DIM);
        (head.try_into().expect("OBS_DIM entries"), tail)
    }

    /// Writes env `i`'s observation `obs` and, after it, what the env adds (its flow sensor).
    fn put_obs(&mut self, i: usize, width: usize, obs: &Observation, env: &FishEnv) {
        let (head, tail) = self.obs_row(i, width);
        *head = *obs;
        env.write_extra_observation(tail);
    }
}

/// A batch of N envs of one scenario config.
pub struct VecEnv {
    envs: Vec<FishEnv>,
    /// The env ended at the last step and is reset by the next one.
    pending_reset: Vec<bool>,
    /// Every env was reset by the last `reset`, which succeeded (steps refused otherwise).
    ready: bool,
    slots: usize,
    /// Obstacle-info numbers per env: slots × [`FishEnv::obstacle_info_width`].
    obstacle_info: usize,
    /// Observation entries per env.
    width: usize,
    pool: Option<rayon::ThreadPool>,
    threads: usize,
    autoreset: Autoreset,
}

impl std::fmt::Debug for VecEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VecEnv")
            .field("num_envs", &self.envs.len())
            .field("threads", &self.threads)
            .finish()
    }
}

/// Envs per task below which splitting over threads costs more than it saves.
const MIN_CHUNK: usize = 64;

impl VecEnv {
    /// `n` envs of `config` (one validated prototype, cloned, so fixed paths are shared),
    /// stepped by `threads` threads (1: the caller's thread only).
    pub fn new(config: ScenarioConfig, n: usize, threads: usize) -> Result<Self> {
        if n == 0 || n > 10_000_000 {
            return Err(Error::argument("num_envs", format!("must be in [1, 10000000], got {n}")));
        }
        if threads == 0 || threads > 1024 {
            return Err(Error::argument(
                "num_threads",
                format!("must be in [1, 1024], got {threads}"),
            ));
        }
        let prototype = FishEnv::new(config)?;
        let slots = prototype.config().obstacle_slots();
        let obstacle_info = slots * prototype.obstacle_info_width();
        let width = prototype.obs_dim();
        let pool = if threads > 1 {
            let pool =
                rayon::ThreadPoolBuilder::new().num_threads(threads).build().map_err(|e| {
                    Error::argument("num_threads", format!("cannot start threads: {e}"))
                })?;
            Some(pool)
        } else {
            None
        };
        // Fallible: a batch too large for memory is an error, not an abort. The clones share
        // the prototype's config and path and allocate nothing until their first reset.
        Ok(VecEnv {
            envs: try_filled(prototype, n, "the batch's envs")?,
            pending_reset: try_filled(false, n, "the batch's envs")?,
            ready: false,
            slots,
            obstacle_info,
            width,
            pool,
            threads,
            autoreset: Autoreset::NextStep,
        })
    }

    /// Observation entries per env ([`FishEnv::obs_dim`]).
    pub fn obs_width(&self) -> usize {
        self.width
    }

    /// Number of envs.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// Always false: `new` needs n ≥ 1.
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// Obstacle slots per env (the entries of `obstacle_distances`).
    pub fn slots(&self) -> usize {
        self.slots
    }

    /// Numbers per env in the obstacle info buffer ([`InfoBuffers::obstacles`]).
    pub fn obstacle_info(&self) -> usize {
        self.obstacle_info
    }

    /// Threads stepping the batch.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// When ended sub-envs are reset (next-step by default).
    pub fn autoreset(&self) -> Autoreset {
        self.autoreset
    }

    /// Chooses when ended sub-envs are reset. Refused while a next-step reset is pending
    /// (the next step would report it in the other mode's terms): switch after `reset`.
    pub fn set_autoreset(&mut self, mode: Autoreset) -> Result<()> {
        if mode != self.autoreset && self.pending_reset.iter().any(|&p| p) {
            return Err(Error::state(
                "cannot change the autoreset mode while a sub-env awaits its next-step reset; \
                 call reset() first",
            ));
        }
        self.autoreset = mode;
        Ok(())
    }

    /// The sub-envs (read-only).
    pub fn envs(&self) -> &[FishEnv] {
        &self.envs
    }

    /// Fresh output buffers sized for this batch (Rust callers; the Python core writes into
    /// numpy arrays of its own instead).
    pub fn outputs(&self) -> Outputs {
        let n = self.envs.len();
        Outputs {
            obs: vec![0.0; n * self.width],
            rewards: vec![0.0; n],
            terminated: vec![false; n],
            truncated: vec![false; n],
            info: InfoBuffers::sized(n, self.obstacle_info),
        }
    }

    /// Keep each sub-env's trail for rendering.
    pub fn record_trail(&mut self, on: bool) {
        for e in &mut self.envs {
            e.record_trail(on);
        }
    }

    /// Resets every env: `seeds[i]` reseeds env i (`None` continues its stream). Writes the
    /// reset observations and infos (rewards 0, flags false). If an env's reset fails, the
    /// error is returned and steps are refused until a reset succeeds (the batch would
    /// otherwise be half in new episodes, half in old ones).
    pub fn reset(&mut self, seeds: &[Option<u64>], mut out: Buffers<'_>) -> Result<()> {
        let n = self.envs.len();
        if seeds.len() != n {
            return Err(Error::argument("seed", format!("needs {n} seeds, got {}", seeds.len())));
        }
        out.check(n, self.obstacle_info, self.width, self.autoreset)?;
        self.ready = false;
        for (i, (env, seed)) in self.envs.iter_mut().zip(seeds).enumerate() {
            let before = env.heap_bytes();
            out.put_obs(i, self.width, &env.reset(*seed)?, env);
            out.write(i, self.obstacle_info, env, true);
            out.reset[i] = false;
            if i == 0 {
                // Sub-envs allocate their first episode's memory (a random track each) one by
                // one, where a failure would abort: find out from the first one whether the
                // rest fits, with room to spare, before any of them asks.
                let grown = env.heap_bytes().saturating_sub(before);
                ensure_available(grown.saturating_mul(2 * (n - 1)), "resetting the batch's envs")?;
            }
        }
        self.pending_reset.fill(false);
        self.ready = true;
        Ok(())
    }

    /// Resets only the envs where `mask` is set (`seeds[i]` as in [`VecEnv::reset`]); the
    /// others, and their rows of every buffer, are left as they are. Needs a full `reset`
    /// first. Every env's reset succeeds once the batch has been reset (see
    /// [`FishEnv::reset`]), so no batch is left half reset.
    pub fn reset_masked(
        &mut self,
        seeds: &[Option<u64>],
        mask: &[bool],
        mut out: Buffers<'_>,
    ) -> Result<()> {
        let n = self.envs.len();
        if seeds.len() != n {
            return Err(Error::argument("seed", format!("needs {n} seeds, got {}", seeds.len())));
        }
        if mask.len() != n {
            return Err(Error::argument(
                "reset_mask",
                format!("must have {n} entries, got {}", mask.len()),
            ));
        }
        out.check(n, self.obstacle_info, self.width, self.autoreset)?;
        if !self.ready {
            return Err(Error::state("call reset() without a reset_mask before a masked reset"));
        }
        for (i, env) in self.envs.iter_mut().enumerate() {
            if !mask[i] {
                continue;
            }
            out.put_obs(i, self.width, &env.reset(seeds[i])?, env);
            out.write(i, self.obstacle_info, env, true);
            out.reset[i] = false;
            self.pending_reset[i] = false;
        }
        Ok(())
    }

    /// Steps every env with its normalised action (`actions[2i..2i+2]`), resetting those that
    /// ended at the previous step instead. A non-finite action rejects the whole call before
    /// any env moves; past the checks nothing fails (a constructed env's reset does not, see
    /// [`FishEnv::reset`]), so no batch is left half stepped.
    pub fn step(&mut self, actions: &[f32], out: Buffers<'_>) -> Result<()> {
        let n = self.envs.len();
        if actions.len() != 2 * n {
            return Err(Error::argument(
                "actions",
                format!("must have shape ({n}, 2), got {} values", actions.len()),
            ));
        }
        out.check(n, self.obstacle_info, self.width, self.autoreset)?;
        // One pass without an early exit (it vectorises); the position only on failure.
        if !actions.iter().fold(true, |finite, a| finite & a.is_finite()) {
            let bad = actions.iter().position(|a| !a.is_finite()).expect("a non-finite action");
            return Err(Error::argument(
                "actions",
                format!("must be finite; env {} has {}", bad / 2, num(actions[bad].into())),
            ));
        }
        if !self.ready {
            return Err(Error::state("call reset() before step()"));
        }
        if self.autoreset == Autoreset::Disabled {
            if let Some(i) = self.pending_reset.iter().position(|&p| p) {
                return Err(Error::state(format!(
                    "sub-env {i} has ended and autoreset is disabled: reset it first \
                     (reset(options={{\"reset_mask\": mask}}))"
                )));
            }
        }
        let same_step = self.autoreset == Autoreset::SameStep;
        let shape = Shape { slots: self.obstacle_info, width: self.width, same_step };
        let chunk = n.div_ceil(self.threads).max(MIN_CHUNK);
        match &self.pool {
            Some(pool) if n > chunk => pool.install(|| {
                step_split(&mut self.envs, &mut self.pending_reset, actions, out, shape, chunk)
            }),
            _ => step_range(&mut self.envs, &mut self.pending_reset, actions, out, shape),
        }
    }
}

/// An error unless `bytes` can be allocated now (the memory is given back at once).
fn ensure_available(bytes: usize, what: &str) -> Result<()> {
    if bytes == 0 {
        return Ok(());
    }
    let mut probe = Vec::<u8>::new();
    probe.try_reserve_exact(bytes).map_err(|_| Error::out_of_memory(what, bytes))
}

/// What every chunk of a batch step needs to know besides its envs and buffers.
#[derive(Clone, Copy)]
struct Shape {
    /// Obstacle-info numbers per env.
    slots: usize,
    /// Observation entries per env.
    width: usize,
    same_step: bool,
}

/// Splits the batch in halves down to `chunk` envs and steps the halves in parallel.
fn step_split(
    envs: &mut [FishEnv],
    pending: &mut [bool],
    actions: &[f32],
    out: Buffers<'_>,
    shape: Shape,
    chunk: usize,
) -> Result<()> {
    if envs.len() <= chunk {
        return step_range(envs, pending, actions, out, shape);
    }
    let mid = envs.len() / 2;
    let (e0, e1) = envs.split_at_mut(mid);
    let (p0, p1) = pending.split_at_mut(mid);
    let (a0, a1) = actions.split_at(2 * mid);
    let (o0, o1) = out.split_at(mid, shape.slots, shape.width);
    let (r0, r1) = rayon::join(
        || step_split(e0, p0, a0, o0, shape, chunk),
        || step_split(e1, p1, a1, o1, shape, chunk),
    );
    r0.and(r1)
}

/// Steps a contiguous range of envs on this thread.
fn step_range(
    envs: &mut [FishEnv],
    pending: &mut [bool],
    actions: &[f32],
    mut out: Buffers<'_>,
    shape: Shape,
) -> Result<()> {
    out.check_rows(envs.len());
    for (i, (env, reset_now)) in envs.iter_mut().zip(pending.iter_mut()).enumerate() {
        let reset = *reset_now;
        let width = shape.width;
        if reset {
            out.put_obs(i, width, &env.reset(None)?, env);
        } else {
            let action = [actions[2 * i] as f64, actions[2 * i + 1] as f64];
            let (obs, extra) = out.obs_row(i, width);
            env.advance(action, obs)?;
            env.write_extra_observation(extra);
        }
        out.write(i, shape.slots, env, reset);
        let ended = !reset && env.last_info().is_some_and(|info| info.end_reason.is_some());
        if ended && shape.same_step {
            let row = i * width..(i + 1) * width;
            out.final_obs[row.clone()].copy_from_slice(&out.obs[row]);
            out.put_obs(i, width, &env.reset(None)?, env);
            out.reset[i] = true;
            *reset_now = false;
        } else {
            *reset_now = ended;
        }
    }
    Ok(())
}
