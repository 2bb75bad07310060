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
from fishenv.envs import checked_seed

_END_REASONS = np.array(_core.VecEnvCore.end_reasons(), dtype=object)


def batch_actions(actions: Any, num_envs: int) -> np.ndarray:
    """`actions` as the contiguous float32 (num_envs, 2) array the batch core steps with.

    Wider floats are clipped to [-1, 1] before narrowing, as the single env clips; NaN and
    ±inf stay as they are, so the core rejects them (clipping would turn inf into ±1).

    Raises:
        ValueError: a non-float dtype, a ragged nesting or a shape other than (num_envs, 2),
            naming `actions`.
        TypeError: complex actions (their imaginary part would be dropped).
    """
    try:
        array = np.asarray(actions)
    except (ValueError, TypeError) as exc:
        shape = f"({num_envs}, 2)"
        raise ValueError(f"invalid `actions`: not an array of shape {shape}: {exc}") from None
    if array.dtype.kind == "c":
        raise TypeError(f"invalid `actions`: must be real, got dtype {array.dtype}")
    if array.dtype.kind != "f":
        raise ValueError(f"invalid `actions`: must have a floating-point dtype, got {array.dtype}")
    if array.shape != (num_envs, 2):
        raise ValueError(f"invalid `actions`: must have shape ({num_envs}, 2), got {array.shape}")
    if array.dtype != np.float32:
        array = np.where(np.isfinite(array), np.clip(array, -1.0, 1.0), array)
    return np.ascontiguousarray(array, dtype=np.float32)


class FishVectorEnv(VectorEnv):
    """N robotic-fish envs of one scenario, stepped together in Rust.

    Equivalent to N `gymnasium.make(id)` envs: sub-env i of `reset(seed=s)` is seeded with
    s + i (a list gives one seed per sub-env; None continues each sub-env's own generator),
    and N = 1 matches the single env step for step, bit for bit, for float32 actions (the
    action space's dtype; other float dtypes are clipped and converted to float32 first).
    Autoreset is Gymnasium's next-step mode (`metadata["autoreset_mode"]`): the step after a
    sub-env ends resets it, ignores its action and returns its reset observation with reward 0.

    Args:
        num_envs: number of sub-envs, ≥ 1.
        preset: the scenario preset (set by the registered id).
        render_mode: None or "rgb_array" (frames of the first `render_envs` sub-envs).
        num_threads: threads stepping the batch (1: the calling thread).
        copy: return copies of the output arrays (default); False returns the core's own
            arrays (observations, rewards, flags and every info array), overwritten in place
            by the next step (zero-copy); `end_reason` and the `_key` masks are read-only.
        render_envs: how many sub-envs `render()` draws (default 4).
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

    def __init__(
        self,
        num_envs: int = 1,
        preset: str = "Track",
        render_mode: str | None = None,
        num_threads: int = 1,
        copy: bool = True,
        render_envs: int = 4,
        **config: Any,
    ):
        for name, value in (("num_envs", num_envs), ("num_threads", num_threads)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise TypeError(f"`{name}` must be an int, got {type(value).__name__}")
            limit = 10_000_000 if name == "num_envs" else 1024
            if not 1 <= value <= limit:
                raise ValueError(f"invalid `{name}`: must be in [1, {limit}], got {value}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"invalid `render_mode`: must be one of {self.metadata['render_modes']} "
                f"or None, got {render_mode!r}"
            )
        self._core = _core.VecEnvCore(preset, int(num_envs), int(num_threads), config)
        self.num_envs = int(num_envs)
        self.render_mode = render_mode
        self._copy = bool(copy)
        self._render_envs = max(1, min(int(render_envs), self.num_envs))
        self.metadata = {**self.metadata, "render_fps": max(1, round(1.0 / self._core.dt))}
        self.single_action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        low, high = _core.observation_bounds()
        self.single_observation_space = spaces.Box(low, high, dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self._obs, self._rewards, self._terminated, self._truncated = self._core.outputs()
        self._mask = np.ones(self.num_envs, dtype=bool)
        self._mask.flags.writeable = False
        # The core's info arrays, overwritten in place by every reset and step.
        self._columns: dict[str, np.ndarray] = self._core.info()
        self._end_codes: np.ndarray = self._columns.pop("end_reason_code")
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
        if render_mode is not None:
            self._core.record_trail(True)

    def _seeds(self, seed: int | list[int | None] | None) -> list[int | None]:
        n = self.num_envs
        if seed is None:
            if self._seeded:
                return [None] * n
            # First reset without a seed: draw one from Gymnasium's entropy-seeded generator.
            seed = int(self.np_random.integers(2**63 - n))
        if isinstance(seed, (list, tuple)):
            if len(seed) != n:
                raise ValueError(f"invalid `seed`: a list needs {n} entries, got {len(seed)}")
            seeds = [None if s is None else checked_seed(s) for s in seed]
            if not self._seeded:
                # A sub-env never seeded gets its own entropy-drawn seed, as a single env would.
                seeds = [int(self.np_random.integers(2**63)) if s is None else s for s in seeds]
            return seeds
        first = checked_seed(seed)
        if first + n > 2**64:
            raise ValueError(f"invalid `seed`: seed + num_envs must be below 2**64, got {first}")
        return [first + i for i in range(n)]

    def reset(
        self,
        *,
        seed: int | list[int | None] | None = None,
        options: dict[str, Any] | None = None,
    ) -> tuple[np.ndarray, dict[str, Any]]:
        if options:
            raise ValueError(f"invalid `options`: no reset options are supported, got {options!r}")
        # A reset that raises leaves Gymnasium's generator as it was.
        saved = self._np_random, self._np_random_seed
        try:
            seeds = self._seeds(seed)
            if seed is not None and not isinstance(seed, (list, tuple)):
                super().reset(seed=operator.index(seed))
            self._core.reset(seeds)
        except BaseException:
            self._np_random, self._np_random_seed = saved
            raise
        self._seeded = True
        self._has_reset = True
        obs = self._obs.copy() if self._copy else self._obs
        return obs, self._info()

    def step(
        self, actions: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        if not self._has_reset:
            raise gym.error.ResetNeeded("call reset() before step()")
        self._core.step(batch_actions(actions, self.num_envs))
        if self._copy:
            out = (
                self._obs.copy(),
                self._rewards.copy(),
                self._terminated.copy(),
                self._truncated.copy(),
            )
        else:
            out = (self._obs, self._rewards, self._terminated, self._truncated)
        return (*out, self._info())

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
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode to make_vec()")
            return None
        return tuple(self._core.render(i) for i in range(self._render_envs))

    def close_extras(self, **kwargs: Any) -> None:
        self._has_reset = False
