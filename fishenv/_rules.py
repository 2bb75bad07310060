"""The rules the four shells share, each stated once.

`FishEnv` (envs.py), `FishVectorEnv` (vector.py), `FishSB3VecEnv` (sb3.py) and the school
`FishSchoolEnv` (multi.py) take their seeds, reset options, render modes and actions through
this module and add no rule of their own; each declares only what is its own: how many
generators it seeds, the options and render modes it accepts, the name of its action
argument.

* **Seeds** (`checked_seed`, `reset_seeds`): an int in [0, 2**64), not a bool; sub-env
  (or fish school, or env) generator i of `reset(seed=s)` is seeded with s + i; `None`
  continues every generator, except at the shell's first reset, which draws s from the
  shell's own `np_random` (Gymnasium's: entropy-seeded by `gymnasium.utils.seeding`, never a
  global generator) and goes on as for `reset(seed=s)`. `unchanged_on_error` restores that
  generator when a reset fails.
* **Options** (`checked_options`): None or a dict whose keys the shell accepts; an unknown
  key is refused by name, with the accepted ones listed.
* **Render modes** (`checked_render_mode`, `warn_without_render_mode`).
* **Actions** (`parse_actions`): the Rust core's `read_action` rules (rust/src/python/action.rs),
  for one action and for a batch alike.
"""

from __future__ import annotations

import contextlib
import operator
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.utils import seeding

from fishenv import _core

#: Seeds are in [0, SEED_BOUND): the Rust generator's (a u64) range.
SEED_BOUND = 2**64

#: A first unseeded reset draws its seed below this bound (as `FishEnv` always has).
ENTROPY_SEED_BOUND = 2**63


# ----------------------------------------------------------------------------------- seeds


def checked_seed(seed: Any, name: str = "seed") -> int:
    """`seed` as an int in [0, 2**64) (the Rust generator's range), or an error naming it:
    `TypeError` for anything but an int (a bool, a float, a str), `ValueError` outside."""
    if isinstance(seed, (bool, np.bool_)):
        raise TypeError(f"`{name}` must be an int or None, got bool")
    try:
        value = operator.index(seed)
    except TypeError:
        raise TypeError(f"`{name}` must be an int or None, got {type(seed).__name__}") from None
    if not 0 <= value < SEED_BOUND:
        raise ValueError(f"invalid `{name}`: must be in [0, 2**64) or None, got {value}")
    return value


def first_seed(seed: Any, n: int) -> int:
    """The first of the `n` consecutive seeds s, ..., s + n - 1 of `seed` (all below 2**64)."""
    first = checked_seed(seed)
    if first + n > SEED_BOUND:
        raise ValueError(
            f"invalid `seed`: must be in [0, 2**64 - {n}] (seed + i seeds generator i of {n}), "
            f"got {first}"
        )
    return first


def reset_seeds(
    seed: Any,
    n: int,
    *,
    first_reset: bool,
    np_random: Callable[[], np.random.Generator],
    per_generator: bool = False,
) -> list[int | None]:
    """The seed of each of a shell's `n` generators for `reset(seed=seed)`; None continues
    that generator's own stream.

    * an int s: generator i gets s + i (s + n - 1 below 2**64);
    * a list or tuple of n ints or Nones (only with `per_generator`, the vector env's
      `reset(seed=[...])`): each checked as a seed;
    * None: every generator continues, except at the first reset (`first_reset`), which
      draws s from `np_random()` (the shell's own, entropy-seeded generator) and seeds as
      for s. A None in a list at the first reset draws that generator's own seed likewise.

    Draws only from `np_random()` (so the caller restores it if the reset then fails:
    `unchanged_on_error`); checks everything before drawing anything.
    """
    if per_generator and isinstance(seed, (list, tuple)):
        if len(seed) != n:
            raise ValueError(f"invalid `seed`: a list needs {n} entries, got {len(seed)}")
        seeds = [None if s is None else checked_seed(s) for s in seed]
        if first_reset and None in seeds:
            rng = np_random()
            seeds = [int(rng.integers(ENTROPY_SEED_BOUND)) if s is None else s for s in seeds]
        return seeds
    if seed is None:
        if not first_reset:
            return [None] * n
        first = int(np_random().integers(ENTROPY_SEED_BOUND - n + 1))
    else:
        first = first_seed(seed, n)
    return [first + i for i in range(n)]


@contextlib.contextmanager
def unchanged_on_error(shell: Any) -> Iterator[None]:
    """Restores `shell`'s Gymnasium generator (`_np_random`, `_np_random_seed`, and the
    generator's state) if the block raises: a rejected reset draws nothing."""
    rng, rng_seed = shell._np_random, shell._np_random_seed
    state = None if rng is None else rng.bit_generator.state
    try:
        yield
    except BaseException:
        if rng is not None:
            rng.bit_generator.state = state
        shell._np_random, shell._np_random_seed = rng, rng_seed
        raise


class OwnGenerator:
    """Gymnasium's `np_random` and `np_random_seed` for a shell whose base class has none
    (PettingZoo's `ParallelEnv`, SB3's `VecEnv`): the same generator `gymnasium.Env` keeps,
    made by `gymnasium.utils.seeding.np_random` (from entropy) when first used, and
    `reseed(s)` as a seeded reset of a Gymnasium env does it."""

    _np_random: np.random.Generator | None = None
    _np_random_seed: int | None = None

    @property
    def np_random(self) -> np.random.Generator:
        """The shell's own generator (entropy-seeded when first used)."""
        if self._np_random is None:
            self._np_random, self._np_random_seed = seeding.np_random()
        return self._np_random

    @np_random.setter
    def np_random(self, value: np.random.Generator) -> None:
        self._np_random, self._np_random_seed = value, -1

    @property
    def np_random_seed(self) -> int:
        """The seed of `np_random` (-1 where it was set directly), as `gymnasium.Env`'s."""
        if self._np_random_seed is None:
            self._np_random, self._np_random_seed = seeding.np_random()
        return self._np_random_seed

    def reseed(self, seed: int) -> None:
        """`np_random` seeded with `seed`, as `gymnasium.Env.reset(seed=seed)` seeds it."""
        self._np_random, self._np_random_seed = seeding.np_random(seed)


# --------------------------------------------------------------------------------- options


def checked_options(
    options: Any, accepted: Sequence[str] = (), ignored: Sequence[str] = ()
) -> dict[str, Any]:
    """`options` (None or a dict) as a dict of the `accepted` keys given; `ignored` keys are
    dropped; any other key is a `ValueError` naming it and listing the accepted ones, a
    value other than None or a dict a `TypeError`. Checks only: the caller acts on none of
    it before every check has passed."""
    if options is None:
        return {}
    if not isinstance(options, Mapping):
        raise TypeError(f"`options` must be a dict or None, got {type(options).__name__}")
    unknown = [key for key in options if key not in accepted and key not in ignored]
    if unknown:
        names = ", ".join(repr(key) for key in unknown)
        allowed = ", ".join(repr(key) for key in accepted) or "none"
        message = f"invalid `options`: unknown option{'s' * (len(unknown) > 1)} {names}"
        message += f"; accepted: {allowed}"
        if ignored:
            message += f" (ignored: {', '.join(repr(key) for key in ignored)})"
        raise ValueError(message)
    return {key: value for key, value in options.items() if key in accepted}


# ---------------------------------------------------------------------------- render modes


def checked_render_mode(render_mode: Any, modes: Sequence[str]) -> str | None:
    """`render_mode` if it is None or one of `modes`, else a `ValueError` naming it."""
    if render_mode is None or (isinstance(render_mode, str) and render_mode in modes):
        return render_mode
    raise ValueError(
        f"invalid `render_mode`: must be one of {list(modes)} or None, got {render_mode!r}"
    )


def warn_without_render_mode(call: str, fix: str) -> None:
    """Gymnasium's warning for a frame asked of a shell made without a render mode."""
    gym.logger.warn(f"{call} called without a render_mode; {fix}")


# --------------------------------------------------------------------------------- actions


def parse_actions(
    actions: Any, n: int, *, float32: bool = True, names: list[str] | None = None
) -> np.ndarray:
    """`actions`, a batch of `n` actions, by the single env's action rules (the Rust core's
    `read_action`, rust/src/python/action.rs), as an (n, 2) array: float32 for the vector
    core (a float32 (n, 2) array is returned as it is; other values are read as float64 and
    clipped to [-1, 1] where finite before narrowing), float64 with `float32=False`.

    Raises:
        TypeError: not a batch at all (a number, None: nothing to iterate, as
            `SyncVectorEnv` raises); a complex dtype or component.
        ValueError: a wrong shape, a bool, str or object dtype or component, naming
            `actions` (a row of a sequence: `actions[i]`, or `names[i]`).
    """
    return _core.parse_actions(actions, n, float32, names)
