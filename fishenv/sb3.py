"""Stable-Baselines3 adapter: the native vector env behind SB3's `VecEnv` interface.

SB3 does not take Gymnasium vector envs; it expects its own `VecEnv`, with *same-step*
autoreset: the step that ends an episode returns the first observation of the next one and
puts the last one in `infos[i]["terminal_observation"]`. `FishSB3VecEnv` steps the Rust
batch of `fishenv.vector.FishVectorEnv` in its same-step mode (one call per step, the GIL
released), equal bit for bit to SB3's `DummyVecEnv` over `gymnasium.make` envs seeded the
same way for float32 actions (the action space's dtype, what SB3's algorithms pass; wider
floats are clipped, then narrowed to float32, as for `FishVectorEnv`).

Needs the optional extra: `pip install "fishenv[sb3]"`. `import fishenv` never imports this
module (the core stays free of torch).

>>> from fishenv.sb3 import FishSB3VecEnv
>>> venv = FishSB3VecEnv("fishenv/RandomTrack-v0", num_envs=4)
>>> venv.seed(0)  # sub-env i is reset with seed 0 + i, as for FishVectorEnv
[0, 1, 2, 3]
>>> venv.reset().shape
(4, 29)
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

try:
    from stable_baselines3.common.vec_env import VecEnv
    from stable_baselines3.common.vec_env.base_vec_env import (
        VecEnvIndices,
        VecEnvObs,
        VecEnvStepReturn,
    )
except ImportError:
    raise ImportError(
        'fishenv.sb3 needs Stable-Baselines3 and torch: pip install "fishenv[sb3]"'
    ) from None

from fishenv import _core
from fishenv._rules import (
    ENTROPY_SEED_BOUND,
    OwnGenerator,
    checked_options,
    checked_render_mode,
    checked_seed,
    first_seed,
    parse_actions,
    reset_seeds,
    unchanged_on_error,
    warn_without_render_mode,
)
from fishenv.envs import FishEnv
from fishenv.vector import _END_REASONS

#: Sub-env attributes `get_attr` answers (every sub-env shares them).
SHARED_ATTRIBUTES = ("render_mode", "dt", "spec", "observation_space", "action_space")


class FishSB3VecEnv(OwnGenerator, VecEnv):
    """`num_envs` fishenv envs of one id in one Rust batch, as a Stable-Baselines3 `VecEnv`.

    Semantics are those of SB3's `DummyVecEnv` over `gymnasium.make(env_id, **config)`:

    * `seed(s)` then `reset()` resets sub-env i with seed s + i (SB3's and `FishVectorEnv`'s
      convention; `seed(None)` draws s from the adapter's own `np_random`, never from
      numpy's global generator as SB3's base class does); `reset()` without a pending seed
      continues each sub-env's own generator, except the first, which draws s from
      `np_random` (entropy-seeded) as `FishVectorEnv` does. Seeds and options are used once;
      the envs take no reset options (`set_options` refuses an unknown key by name). The
      rules are `fishenv._rules`', shared by every fishenv shell.
    * `step_wait()` returns (obs (N, 29) float32, rewards (N,) float64 — the env's own value,
      dones (N,) bool, infos): where an episode ended, the sub-env was reset in the same
      Rust call (its generator continued: a new random track) and `obs[i]` is the new
      episode's first observation; `infos[i]["terminal_observation"]` is the last one,
      `infos[i]["TimeLimit.truncated"]` is `truncated and not terminated`, and
      `infos[i]["is_success"]` is whether it reached the goal (SB3's success key). The
      other info keys are the single env's, for the step taken. `reset_infos[i]` holds the
      reset info after `reset()`, and is empty after an autoreset (the batch reports the
      ended step's info there).

    Args:
        env_id: a registered id whose entry point is `fishenv.FishEnv`
            (default `"fishenv/RandomTrack-v0"`).
        num_envs: number of sub-envs, in [1, 10000000].
        num_threads: threads stepping the batch (1: the calling thread).
        render_mode: None or "rgb_array" (`get_images()`: one (480, 480, 3) frame per
            sub-env; `render()` tiles them).
        **config: the scenario keywords of `fishenv.config_keys()`, as for
            `gymnasium.make_vec` (`max_episode_steps=n` sets the env's own step limit).

    Raises:
        ValueError: `env_id` not a fishenv id, `num_envs`/`num_threads` out of range or a
            bad `render_mode` (naming it); bad scenario keywords raise the env's own
            `ValueError`/`TypeError`.
    """

    #: The render modes the adapter accepts besides None.
    accepted_render_modes: tuple[str, ...] = ("rgb_array",)
    #: The keys reset options may hold: none.
    reset_options: tuple[str, ...] = ()

    def __init__(
        self,
        env_id: str = "fishenv/RandomTrack-v0",
        num_envs: int = 8,
        *,
        num_threads: int = 1,
        render_mode: str | None = None,
        **config: Any,
    ):
        spec = gym.spec(env_id)  # an unknown id raises Gymnasium's error naming it
        entry = spec.entry_point
        if entry != "fishenv.envs:FishEnv" and entry is not FishEnv:
            raise ValueError(
                f"invalid `env_id`: must be a fishenv id (e.g. one of fishenv.ENV_IDS), "
                f"got {env_id!r} (entry point {entry!r})"
            )
        kwargs = dict(spec.kwargs)
        preset = kwargs.pop("preset", "Track")
        # The id's own limit, unless the caller sets the step limit (by either name).
        steps_given = "episode_steps" in config or "max_episode_steps" in config
        if spec.max_episode_steps is not None and not steps_given:
            kwargs["max_episode_steps"] = spec.max_episode_steps
        for name, value in (("num_envs", num_envs), ("num_threads", num_threads)):
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
                raise TypeError(f"`{name}` must be an int, got {type(value).__name__}")
        checked_render_mode(render_mode, self.accepted_render_modes)
        self._core = _core.VecEnvCore(
            preset, int(num_envs), int(num_threads), {**kwargs, **config}, same_step=True
        )
        self.env_id, self.spec, self.config = env_id, spec, {**kwargs, **config}
        self.dt: float = self._core.dt
        self.render_mode = render_mode
        if render_mode is not None:
            self._core.record_trail(True)
        low, high = self._core.observation_bounds()
        super().__init__(
            int(num_envs),
            spaces.Box(low, high, dtype=np.float32),
            spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32),
        )
        self._obs, self._rewards, self._terminated, self._truncated = self._core.outputs()
        self._final_obs = self._core.final_observations()
        self._actions: np.ndarray | None = None
        self._seeded = False

    def seed(self, seed: int | None = None) -> Sequence[int | None]:
        """Sets the seeds of the next `reset()`: sub-env i gets `seed + i` (a `seed` in
        [0, 2**64 - num_envs]); None draws `seed` from the adapter's own `np_random` (SB3's
        base class would draw it from numpy's global generator). A bad `seed` raises
        (`TypeError`, `ValueError`, as `FishVectorEnv.reset` does) and changes nothing.

        Returns:
            The seed of each sub-env.
        """
        n = self.num_envs
        if seed is None:
            first = int(self.np_random.integers(ENTROPY_SEED_BOUND - n + 1))
        else:
            first = first_seed(seed, n)
            self.reseed(first)
        self._seeds = [first + i for i in range(n)]
        return list(self._seeds)

    def set_options(self, options: list[dict] | dict | None = None) -> None:
        """Sets the options of the next `reset()`: the envs accept none (`reset_options`),
        so an unknown key raises `ValueError` naming it and changes nothing."""
        for each in options if isinstance(options, (list, tuple)) else [options]:
            checked_options(each, self.reset_options)
        super().set_options(options)

    def reset(self) -> VecEnvObs:
        """Resets every sub-env (with the seeds and options set since the last reset).

        Returns:
            The first observations, shape (num_envs, 29), float32; infos in `reset_infos`.
        """
        for options in self._options:
            checked_options(options, self.reset_options)
        pending = [None if s is None else checked_seed(s) for s in self._seeds]
        with unchanged_on_error(self):
            seeds = reset_seeds(
                None if all(s is None for s in pending) else pending,
                self.num_envs,
                first_reset=not self._seeded,
                np_random=lambda: self.np_random,
                per_generator=True,
            )
            self._core.reset(seeds)
        self._seeded = True
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = self._infos()
        if self._core.reports_water:
            # A reset in disturbed water reports the numbers it drew, as the single env does.
            for i, info in enumerate(self.reset_infos):
                info["water"] = self._core.water(i)
        return self._obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        """Stores the actions of the next `step_wait`: shape (num_envs, 2), in [-1, 1]
        (finite values outside are clipped; non-finite ones make `step_wait` raise
        `ValueError` and leave every sub-env as it was), each read by the single env's
        action rules (`fishenv.vector.batch_actions`): a bad one raises here, naming
        `actions`."""
        self._actions = parse_actions(actions, self.num_envs)

    def step_wait(self) -> VecEnvStepReturn:
        """Steps every sub-env with the stored actions; those whose episode ended are reset
        in the same call.

        Returns:
            (obs, rewards, dones, infos) as described in the class docstring.
        """
        if self._actions is None:
            raise RuntimeError("step_wait() called without step_async()")
        actions, self._actions = self._actions, None
        self._core.step(actions)
        infos = self._infos()
        terminated, truncated = self._terminated, self._truncated
        dones = terminated | truncated
        for i in np.flatnonzero(dones):
            info = infos[i]
            info["terminal_observation"] = self._final_obs[i].copy()
            info["is_success"] = info["end_reason"] == "goal"
            self.reset_infos[i] = {}
        for i, info in enumerate(infos):
            info["TimeLimit.truncated"] = bool(truncated[i] and not terminated[i])
        return self._obs.copy(), self._rewards.copy(), dones, infos

    def _infos(self) -> list[dict[str, Any]]:
        """The batch's info as one dict per sub-env, with the single env's keys and types."""
        columns = self._core.info()
        columns.pop("autoreset")
        reasons = _END_REASONS[columns.pop("end_reason_code")].tolist()
        # Per-slot arrays (distances; positions and velocities of moving obstacles) stay
        # arrays, copied: the core overwrites its arrays at the next step.
        arrays = {k: list(columns.pop(k).copy()) for k in list(columns) if columns[k].ndim > 1}
        keys = [*columns, *arrays, "end_reason"]
        values = (c.tolist() for c in columns.values())
        rows = zip(*values, *arrays.values(), reasons, strict=True)
        return [dict(zip(keys, row, strict=True)) for row in rows]

    def close(self) -> None:
        self._actions = None

    def get_images(self) -> Sequence[np.ndarray | None]:
        """One (480, 480, 3) uint8 frame per sub-env (render_mode "rgb_array"), else Nones."""
        if self.render_mode != "rgb_array":
            warn_without_render_mode("get_images()", "pass render_mode='rgb_array'")
            return [None] * self.num_envs
        return [self._core.render(i) for i in range(self.num_envs)]

    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """One of `SHARED_ATTRIBUTES` for each indexed sub-env (the sub-envs live in Rust
        and share them); any other name raises `AttributeError` naming it."""
        if attr_name not in SHARED_ATTRIBUTES:
            raise AttributeError(
                f"invalid `attr_name`: the sub-envs expose {', '.join(SHARED_ATTRIBUTES)}; "
                f"got {attr_name!r}"
            )
        return [getattr(self, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Not supported: the sub-envs live in Rust; raises `AttributeError` naming it."""
        raise AttributeError(
            f"invalid `attr_name`: the sub-envs' attributes are read-only, got {attr_name!r}"
        )

    def env_method(
        self,
        method_name: str,
        *method_args: Any,
        indices: VecEnvIndices = None,
        **method_kwargs: Any,
    ) -> list[Any]:
        """`"render"` (a (480, 480, 3) frame per indexed sub-env); any other name raises
        `AttributeError` naming it."""
        if method_name != "render" or method_args or method_kwargs:
            raise AttributeError(
                f"invalid `method_name`: the sub-envs offer render() only, got {method_name!r}"
            )
        return [self._core.render(i) for i in self._indices(indices)]

    def env_is_wrapped(
        self, wrapper_class: type[gym.Wrapper], indices: VecEnvIndices = None
    ) -> list[bool]:
        """False for each indexed sub-env: the sub-envs are Rust envs, with no wrappers."""
        return [False] * len(self._indices(indices))

    def _indices(self, indices: VecEnvIndices) -> list[int]:
        if indices is None:
            return list(range(self.num_envs))
        if isinstance(indices, (int, np.integer)):
            indices = [int(indices)]
        out = [int(i) for i in indices]
        for i in out:
            if not 0 <= i < self.num_envs:
                raise IndexError(f"invalid `indices`: must be in [0, {self.num_envs}), got {i}")
        return out
