"""The native vector env: N fishenv envs stepped in one Rust call.

`gymnasium.make_vec("fishenv/RandomTrack-v0", num_envs=N)` returns a `FishVectorEnv`
(every id registers it as its `vector_entry_point`). Physics, observation, reward and
autoreset happen in Rust, with the GIL released and, with `num_threads > 1`, split over a
thread pool; the outputs are numpy arrays the core writes in place.
"""

from __future__ import annotations

import operator
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from fishenv import _core
from fishenv._rules import (
    checked_options,
    checked_render_mode,
    checked_seed,
    parse_actions,
    reset_seeds,
    unchanged_on_error,
    warn_without_render_mode,
)

#: The per-obstacle info block's columns as (key, offset, len) in each slot's row, from the
#: core's info schema (`_core.obstacle_block()`).
_OBSTACLE_BLOCK: list[tuple[str, int, int]] = _core.obstacle_block()

_END_REASONS = np.array(_core.VecEnvCore.end_reasons(), dtype=object)


def batch_actions(actions: Any, num_envs: int) -> np.ndarray:
    """`actions` as the float32 (num_envs, 2) array the batch core steps with, read by the
    single env's action rules (`fishenv._rules.parse_actions`; one place for them all).

    A float32 (num_envs, 2) array is returned as it is (no copy). Each action is a numpy
    array with a float or integer dtype, a list or tuple of 2 real numbers, or an array-like;
    the batch is an (num_envs, 2) array or a list or tuple of num_envs actions. Wider floats
    and integers are read as float64 and clipped to [-1, 1] before narrowing, as the single
    env clips; NaN and ±inf stay as they are, so the core rejects them.

    Raises:
        TypeError: not a batch at all (a number, None, ...), as Gymnasium's `SyncVectorEnv`
            raises for actions it cannot iterate; complex actions (their imaginary part would
            be dropped).
        ValueError: a bool, str or object dtype or component (as the single env), a shape
            other than (num_envs, 2) or a row of a sequence that is not one action, naming
            `actions` (`actions[i]` for a row).
    """
    return parse_actions(actions, num_envs)


def autoreset_mode_of(mode: Any) -> AutoresetMode:
    """`mode` (an `AutoresetMode` or its value, "NextStep", "SameStep", "Disabled") as the
    enum; a `ValueError` naming `autoreset_mode` otherwise."""
    if isinstance(mode, AutoresetMode):
        return mode
    try:
        return AutoresetMode(mode)
    except (ValueError, TypeError):
        values = [m.value for m in AutoresetMode]
        raise ValueError(
            f"invalid `autoreset_mode`: must be an AutoresetMode or one of {values}, got {mode!r}"
        ) from None


class FishVectorEnv(VectorEnv):
    """N robotic-fish envs of one scenario, stepped together in Rust.

    Equivalent to `gymnasium.vector.SyncVectorEnv` over N `gymnasium.make(id)` envs
    (tests/test_conformance_vector.py checks it step for step): sub-env i of `reset(seed=s)`
    is seeded with s + i (a list gives one seed per sub-env; None continues each sub-env's
    own generator; `np_random_seed` is the tuple of the sub-envs' seeds), and N = 1 matches
    the single env step for step, bit for bit, for float32 actions (the action space's dtype;
    other float and integer dtypes are converted to float64, clipped and narrowed first).

    Autoreset (`metadata["autoreset_mode"]`) is Gymnasium's next-step mode by default: the
    step after a sub-env ends resets it, ignores its action and returns its reset observation
    with reward 0. `autoreset_mode=AutoresetMode.SAME_STEP` resets it within the step that
    ended it, as `SyncVectorEnv` does (the step's reward and flags, the reset observation
    and info; the last observation and info in `info["final_obs"]`, `info["final_info"]`).
    `AutoresetMode.DISABLED` never resets: `reset(options={"reset_mask": mask})` resets the
    masked sub-envs only (in any mode, after a first full reset; the others' infos are
    zero with their masks False, as SyncVectorEnv gives them), and a step while an ended
    sub-env awaits its reset raises `ResetNeeded` (SyncVectorEnv asserts).

    Args:
        num_envs: number of sub-envs, ≥ 1.
        preset: the scenario preset (set by the registered id).
        render_mode: None or "rgb_array" (`render()`: one frame per sub-env).
        num_threads: threads stepping the batch (1: the calling thread).
        copy: return copies of the output arrays (default); False returns the core's own
            arrays (observations, rewards, flags and every info array), overwritten in place
            by the next step (zero-copy); `end_reason` and the `_key` masks are read-only.
        render_envs: draw only the first `render_envs` sub-envs (default: all of them).
        autoreset_mode: an `AutoresetMode` or its value ("NextStep", "SameStep",
            "Disabled"); `gymnasium.make_vec(id, num_envs=N, autoreset_mode=...)` (Gymnasium
            refuses `vector_kwargs` for a vector entry point).
        **config: the scenario keywords of `fishenv.config_keys()`, as for the single env.

    Info: the single env's keys as arrays of shape (num_envs,) (`obstacle_distances`:
    (num_envs, slots)), each with Gymnasium's `_key` mask (all True), plus `end_reason`
    (object array, "" while running) and `autoreset` (the sub-envs reset by this step).

    >>> import gymnasium as gym
    >>> import fishenv
    >>> envs = gym.make_vec("fishenv/CircleObstacles-v0", num_envs=4)
    >>> obs, info = envs.reset(seed=0)
    >>> obs.shape, envs.metadata["autoreset_mode"].value
    ((4, 29), 'NextStep')
    >>> obs, rewards, terminations, truncations, info = envs.step(envs.action_space.sample())
    >>> rewards.shape, info["tracking_error"].shape
    ((4,), (4,))
    """

    metadata = {
        "autoreset_mode": AutoresetMode.NEXT_STEP,
        "render_modes": ["rgb_array"],
        "render_fps": 20,
    }
    #: The keys `reset(options=...)` accepts.
    reset_options: tuple[str, ...] = ("reset_mask",)

    def __init__(
        self,
        num_envs: int = 1,
        preset: str = "Track",
        render_mode: str | None = None,
        num_threads: int = 1,
        copy: bool = True,
        render_envs: int | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        **config: Any,
    ):
        for name, value in (("num_envs", num_envs), ("num_threads", num_threads)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise TypeError(f"`{name}` must be an int, got {type(value).__name__}")
            limit = 10_000_000 if name == "num_envs" else 1024
            if not 1 <= value <= limit:
                raise ValueError(f"invalid `{name}`: must be in [1, {limit}], got {value}")
        checked_render_mode(render_mode, self.metadata["render_modes"])
        mode = autoreset_mode_of(autoreset_mode)
        self._core = _core.VecEnvCore(
            preset,
            int(num_envs),
            int(num_threads),
            config,
            same_step=mode == AutoresetMode.SAME_STEP,
            disabled=mode == AutoresetMode.DISABLED,
        )
        self.autoreset_mode = mode
        self.num_envs = int(num_envs)
        # Disturbed water: a reset info carries the numbers it was drawn with (`water`).
        self._reports_water = bool(self._core.reports_water)
        self.render_mode = render_mode
        self._copy = bool(copy)
        if render_envs is None:
            self._render_envs = self.num_envs
        else:
            self._render_envs = max(1, min(operator.index(render_envs), self.num_envs))
        self.metadata = {
            **self.metadata,
            "autoreset_mode": mode,
            "render_fps": max(1, round(1.0 / self._core.dt)),
        }
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        low, high = self._core.observation_bounds()
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._obs, self._rewards, self._terminated, self._truncated = self._core.outputs()
        self._final_obs = self._core.final_observations()
        self._mask = np.ones(self.num_envs, dtype=bool)
        self._mask.flags.writeable = False
        # The core's info arrays, overwritten in place by every reset and step.
        self._columns: dict[str, np.ndarray] = self._core.info()
        self._end_codes: np.ndarray = self._columns.pop("end_reason_code")
        # The scalar columns of each info block, in the block's order (`sub_infos` rows).
        scalar = [(k, c) for k, c in self._columns.items() if c.ndim == 1 and k != "autoreset"]
        self._blocks = [
            [k for k, c in scalar if c.dtype == dtype] for dtype in (np.float64, np.bool_, np.int64)
        ]
        # `end_reason` as strings, updated only where a code changed since the last call
        # (a full rewrite of an object array costs ~40 ns per sub-env); read-only, so that
        # what copy=False hands out cannot drift from the codes.
        self._end_reason = _END_REASONS[self._end_codes]
        self._end_reason.flags.writeable = False
        self._shown_codes = self._end_codes.copy()
        # Every sub-env reports every key at every step: one shared all-True mask per key.
        keys = [*self._columns, "end_reason"]
        self._masks = {f"_{key}": self._mask for key in keys}
        self._seeded = False
        self._has_reset = False
        self._sub_seeds: list[int] = [-1] * self.num_envs
        if render_mode is not None:
            self._core.record_trail(True)

    @property
    def np_random_seed(self) -> tuple[int, ...]:  # type: ignore[override]
        """The seed of each sub-env's last seeded reset, as `SyncVectorEnv` reports its envs'
        (-1 before the first reset)."""
        return tuple(self._sub_seeds)

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets every sub-env (or, with `options={"reset_mask": mask}`, the masked ones):
        (observations, info).

        `seed`: an int s seeds sub-env i with s + i (s + num_envs - 1 below 2**64); a list
        gives one int or None per sub-env; None continues each sub-env's generator, except
        at the first reset, which draws s from `np_random` (entropy-seeded) and seeds as for
        s. `options`: None or a dict of `reset_options` (`reset_mask`); an unknown key is a
        `ValueError` naming it. A rejected reset changes nothing, `np_random` included. The
        rules are `fishenv._rules`', shared by every fishenv shell.
        """
        options = checked_options(options, self.reset_options)
        mask = None
        if "reset_mask" in options:
            mask = self._reset_mask(options["reset_mask"])
        # A reset that raises leaves Gymnasium's generator as it was.
        with unchanged_on_error(self):
            if mask is not None and not self._has_reset:
                raise gym.error.ResetNeeded("call reset() without a reset_mask first")
            seeds = reset_seeds(
                seed,
                self.num_envs,
                first_reset=not self._seeded,
                np_random=lambda: self.np_random,
                per_generator=True,
            )
            if seed is not None and not isinstance(seed, (list, tuple)):
                super().reset(seed=checked_seed(seed))
            if mask is None:
                self._core.reset(seeds)
            else:
                self._core.reset(seeds, mask.tolist())
        for i, s in enumerate(seeds):
            if s is not None and (mask is None or mask[i]):
                self._sub_seeds[i] = s
        self._seeded = True
        self._has_reset = True
        obs = self._obs.copy() if self._copy else self._obs
        info = self._info()
        if mask is not None:
            # As SyncVectorEnv: only the reset sub-envs report their info.
            info = _masked_info(info, mask)
        if self._reports_water:
            reset = range(self.num_envs) if mask is None else np.flatnonzero(mask).tolist()
            info = self._with_water(info, reset)
        return obs, info

    def _with_water(self, info: dict[str, Any], reset: Any) -> dict[str, Any]:
        """`info` with the reset sub-envs' `water`, batched as SyncVectorEnv batches it."""
        for i in reset:
            info = self._add_info(info, {"water": self._core.water(i)}, i)
        return info

    def _reset_mask(self, mask: Any) -> np.ndarray:
        """`options["reset_mask"]` checked as SyncVectorEnv checks it."""
        n = self.num_envs
        if not isinstance(mask, np.ndarray):
            raise TypeError(f"`options['reset_mask']` must be a numpy array, got {type(mask)}")
        if mask.shape != (n,):
            raise ValueError(f"`options['reset_mask']` must have shape `({n},)`, got {mask.shape}")
        if mask.dtype != np.bool_:
            raise TypeError(f"`options['reset_mask']` must have `dtype=np.bool_`, got {mask.dtype}")
        if not mask.any():
            raise ValueError(
                "`options['reset_mask']` must contain a boolean array with at least one True "
                f"value, got reset_mask={mask}"
            )
        return mask.copy()

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._has_reset:
            raise gym.error.ResetNeeded("call reset() before step()")
        self._core.step(parse_actions(actions, self.num_envs))
        final: dict[str, Any] = {}
        if self.autoreset_mode == AutoresetMode.SAME_STEP:
            ended = np.flatnonzero(self._columns["autoreset"])
            if ended.size:
                final = self._same_step_final(ended)
        if self._copy:
            out = (
                self._obs.copy(),
                self._rewards.copy(),
                self._terminated.copy(),
                self._truncated.copy(),
            )
        else:
            out = (self._obs, self._rewards, self._terminated, self._truncated)
        info = self._info()
        info.update(final)
        if self._reports_water and self.autoreset_mode != AutoresetMode.DISABLED:
            # The sub-envs reset by this step report their reset info's `water`.
            info = self._with_water(info, np.flatnonzero(self._columns["autoreset"]).tolist())
        return (*out, info)

    def _same_step_final(self, ended: np.ndarray) -> dict[str, Any]:
        """SyncVectorEnv's same-step keys for the sub-envs `ended` (which ended and were reset
        within this step): `final_obs` (object array, None elsewhere), `final_info` (the last
        step's info, zeros elsewhere, with its masks), and their masks; the top-level info of
        those sub-envs becomes their reset info."""
        n = self.num_envs
        mask = np.zeros(n, dtype=bool)
        mask[ended] = True
        final_obs = np.full(n, None, dtype=object)
        for i in ended.tolist():  # only the sub-envs that ended
            final_obs[i] = self._final_obs[i].copy()
        final_info = _masked_info(self._info(), mask)
        # The reset info of the ended sub-envs, in place of their last step's.
        blocks = self._core.sub_infos(ended.tolist())
        for keys, block in zip(self._blocks, blocks[:3], strict=True):
            for k, key in enumerate(keys):
                self._columns[key][ended] = block[:, k]
        obstacles = blocks[3]  # (k, slots, width): laid out as _core.obstacle_block() says
        for key, offset, length in _OBSTACLE_BLOCK:
            if key in self._columns:
                part = (
                    obstacles[..., offset]
                    if length == 1
                    else obstacles[..., offset : offset + length]
                )
                self._columns[key][ended] = part
        self._end_codes[ended] = blocks[4]
        return {
            "final_obs": final_obs,
            "_final_obs": mask,
            "final_info": final_info,
            "_final_info": mask.copy(),
        }

    def _info(self) -> dict[str, Any]:
        changed = np.flatnonzero(self._end_codes != self._shown_codes)
        if changed.size:
            codes = self._end_codes[changed]
            self._end_reason.flags.writeable = True
            self._end_reason[changed] = _END_REASONS[codes]
            self._end_reason.flags.writeable = False
            self._shown_codes[changed] = codes
        if self._copy:
            info = {key: column.copy() for key, column in self._columns.items()}
            info["end_reason"] = self._end_reason.copy()
        else:
            info = dict(self._columns)
            info["end_reason"] = self._end_reason
        info.update(self._masks)
        return info

    def render(self) -> tuple[np.ndarray, ...] | None:
        """One (480, 480, 3) uint8 frame per sub-env (the first `render_envs` if given), as
        `SyncVectorEnv.render` returns."""
        if self.render_mode is None:
            warn_without_render_mode("render()", "pass render_mode to make_vec()")
            return None
        return tuple(self._core.render(i) for i in range(self._render_envs))

    def close_extras(self, **kwargs: Any) -> None:
        self._has_reset = False


def _masked_info(info: dict[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """`info` as SyncVectorEnv batches the infos of the sub-envs in `mask` only: values of the
    others zero (None in object arrays), every `_key` mask `mask`."""
    out: dict[str, Any] = {}
    for key, value in info.items():
        if key.startswith("_"):
            continue
        if value.dtype == object:
            array = np.full(value.shape, None, dtype=object)
        else:
            array = np.zeros_like(value)
        array[mask] = value[mask]
        out[key] = array
        out[f"_{key}"] = mask.copy()
    return out
