"""The rules every shell shares (fishenv/_rules.py, and the core's action rules): the single
env, the native vector env, the SB3 adapter and the school seed, check `options` and render
modes and read actions the same way, and a rejected call changes nothing."""

from __future__ import annotations

import importlib.util
import random
import re
import warnings
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fishenv import FishEnv
from fishenv.vector import FishVectorEnv, batch_actions

SCENARIO = "fishenv/RandomTrack-v0"  # the first observation depends on the drawn track
N = 2  # sub-envs of the batch shells, fish of the school
GOOD = np.array([0.5, -0.25], dtype=np.float32)


class Shell:
    """One shell behind one interface: `make`, `reset` (the first observations, stacked),
    `step` with one action-like `x` for every sub-env (or fish), `step_batch` with a whole
    batch, and its `np_random`."""

    name = ""
    accepted_options: tuple[str, ...] = ()
    render_modes: tuple[str, ...] = ("rgb_array", "human")

    def make(self, **kwargs: Any) -> Any:
        raise NotImplementedError

    def reset(self, env: Any, seed: Any = None, options: Any = None) -> np.ndarray:
        return np.asarray(env.reset(seed=seed, options=options)[0])

    def step(self, env: Any, x: Any) -> np.ndarray:
        return self.step_batch(env, [x] * N)

    def step_batch(self, env: Any, batch: Any) -> np.ndarray:
        return np.asarray(env.step(batch)[0])

    def generator(self, env: Any) -> np.random.Generator:
        return env.np_random

    def __repr__(self) -> str:
        return self.name


class Single(Shell):
    name = "FishEnv"

    def make(self, **kwargs):
        return FishEnv(preset="RandomTrack", **kwargs)

    def step(self, env, x):
        return env.step(x)[0]

    def step_batch(self, env, batch):
        raise AssertionError("the single env steps one action")


class Vector(Shell):
    name = "FishVectorEnv"
    accepted_options = ("reset_mask",)
    render_modes = ("rgb_array",)

    def make(self, **kwargs):
        return FishVectorEnv(num_envs=N, preset="RandomTrack", **kwargs)


class SB3(Shell):
    name = "FishSB3VecEnv"
    render_modes = ("rgb_array",)

    def make(self, **kwargs):
        pytest.importorskip("stable_baselines3")
        from fishenv.sb3 import FishSB3VecEnv

        return FishSB3VecEnv(SCENARIO, N, **kwargs)

    def reset(self, env, seed=None, options=None):
        # SB3 sets them apart, before reset(): the options first, so that refused options
        # leave the pending seeds (and np_random, which seed() reseeds) as they were.
        if options is not None:
            env.set_options(options)
        if seed is not None:
            env.seed(seed)
        return env.reset()

    def step_batch(self, env, batch):
        return env.step(batch)[0]


class School(Shell):
    name = "FishSchoolEnv"

    def make(self, **kwargs):
        pytest.importorskip("pettingzoo")
        from fishenv.multi import parallel_env

        return parallel_env(SCENARIO, n_fish=N, spacing=0.4, **kwargs)

    def reset(self, env, seed=None, options=None):
        obs, _ = env.reset(seed=seed, options=options)
        return np.stack([obs[a] for a in env.possible_agents])

    def step(self, env, x):
        obs = env.step({agent: x for agent in env.agents})[0]
        return np.stack([obs[a] for a in sorted(obs)])

    def step_batch(self, env, batch):
        raise AssertionError("the school steps a dict")


SHELLS = [Single(), Vector(), SB3(), School()]
BATCH_SHELLS = [Vector(), SB3()]


def _twins(shell: Shell, seed: int = 3, steps: int = 2) -> tuple[Any, Any]:
    """Two shells reset with `seed` and stepped alike."""
    pair = shell.make(), shell.make()
    for env in pair:
        shell.reset(env, seed=seed)
        for _ in range(steps):
            shell.step(env, GOOD)
    return pair


def _assert_unchanged(shell: Shell, env: Any, twin: Any) -> None:
    """`env` (which saw a rejected call) steps exactly as `twin` (which did not)."""
    for action in (GOOD, np.array([-1.0, 1.0], np.float32)):
        np.testing.assert_array_equal(shell.step(env, action), shell.step(twin, action))


def _global_rngs() -> tuple[Any, Any]:
    return np.random.get_state()[1].copy(), random.getstate()  # noqa: NPY002 - the global one


def _assert_globals_untouched(before: tuple[Any, Any]) -> None:
    after = _global_rngs()
    np.testing.assert_array_equal(before[0], after[0])
    assert before[1] == after[1]


# ------------------------------------------------------------------------------------ seeds


@pytest.mark.parametrize("shell", SHELLS, ids=repr)
def test_the_first_unseeded_reset_draws_from_entropy(shell):
    # Two fresh shells start on different tracks (the school's used to start at seed 0)...
    a, b = shell.make(), shell.make()
    before = _global_rngs()
    first_a, first_b = shell.reset(a), shell.reset(b)
    assert not np.array_equal(first_a, first_b)
    # ... drawn from the shell's own generator, not from numpy's or Python's global one.
    _assert_globals_untouched(before)


@pytest.mark.parametrize("shell", SHELLS, ids=repr)
def test_seeded_resets_are_identical_and_unseeded_ones_continue_the_stream(shell):
    a, b = shell.make(), shell.make()
    first = shell.reset(a, seed=7)
    np.testing.assert_array_equal(first, shell.reset(b, seed=7))
    np.testing.assert_array_equal(shell.reset(a, seed=np.int64(7)), first)  # numpy ints too
    # A later unseeded reset continues each generator: a new track, the same in both.
    shell.reset(b, seed=7)
    second = shell.reset(a)
    assert not np.array_equal(second, first)
    np.testing.assert_array_equal(second, shell.reset(b))


@pytest.mark.parametrize("shell", SHELLS, ids=repr)
def test_a_seeded_reset_reseeds_np_random_as_gymnasium_does(shell):
    a, b = shell.make(), shell.make()
    shell.reset(a, seed=11)
    shell.reset(b, seed=11)
    assert shell.generator(a).bit_generator.state == shell.generator(b).bit_generator.state


BAD_SEEDS = {
    "negative": (-1, ValueError),
    "float": (1.5, TypeError),
    "integral-float": (2.0, TypeError),
    "numpy-float": (np.float64(1.0), TypeError),
    "bool": (True, TypeError),
    "numpy-bool": (np.bool_(True), TypeError),
    "str": ("3", TypeError),
    "too-large": (2**64, ValueError),
}


@pytest.mark.parametrize("shell", SHELLS, ids=repr)
@pytest.mark.parametrize("bad", list(BAD_SEEDS), ids=list(BAD_SEEDS))
def test_bad_seeds_are_refused_the_same_way_and_change_nothing(shell, bad):
    seed, error = BAD_SEEDS[bad]
    env, twin = _twins(shell)
    state = shell.generator(env).bit_generator.state
    with pytest.raises(error, match="`seed`"):
        shell.reset(env, seed=seed)
    assert shell.generator(env).bit_generator.state == state
    _assert_unchanged(shell, env, twin)


@pytest.mark.parametrize("shell", BATCH_SHELLS, ids=repr)
def test_a_batch_seed_must_leave_room_for_every_sub_env(shell):
    env = shell.make()
    with pytest.raises(ValueError, match=r"`seed`: must be in \[0, 2\*\*64 - 2\]"):
        shell.reset(env, seed=2**64 - 1)
    shell.reset(env, seed=2**64 - 2)  # sub-envs 2**64 - 2 and 2**64 - 1


def test_sb3_seed_none_draws_from_its_own_generator_not_numpys_global_one():
    shell = SB3()
    venv = shell.make()
    before = _global_rngs()
    seeds = venv.seed(None)
    _assert_globals_untouched(before)
    assert len(seeds) == N and seeds[1] == seeds[0] + 1 and 0 <= seeds[0] < 2**63
    other = shell.make()
    other.seed(seeds[0])
    np.testing.assert_array_equal(venv.reset(), other.reset())
    # seed(s) reseeds np_random as Gymnasium's reset(seed=s) does: seed(None) then repeats.
    venv.seed(5)
    other.seed(5)
    assert venv.seed(None) == other.seed(None)


# ---------------------------------------------------------------------------------- options


@pytest.mark.parametrize("shell", SHELLS, ids=repr)
def test_unknown_options_are_refused_by_name_and_change_nothing(shell):
    env, twin = _twins(shell)
    state = shell.generator(env).bit_generator.state
    accepted = ", ".join(repr(k) for k in shell.accepted_options) or "none"
    with pytest.raises(
        ValueError, match=rf"`options`: unknown option 'bogus'; accepted: {accepted}"
    ):
        shell.reset(env, seed=5, options={"bogus": 1})
    with pytest.raises(ValueError, match=r"unknown options 'a', 'b'"):
        shell.reset(env, options={"a": 1, "b": 2})
    with pytest.raises(TypeError, match="`options` must be a dict or None, got str"):
        shell.reset(env, seed=5, options="bogus")
    # Neither reseeded nor reset anything.
    assert shell.generator(env).bit_generator.state == state
    _assert_unchanged(shell, env, twin)
    # No options, or an empty dict, are fine everywhere.
    shell.reset(env, seed=5, options={})
    shell.reset(twin, seed=5)
    _assert_unchanged(shell, env, twin)


def test_the_school_ignores_only_pettingzoos_api_probe():
    shell = School()
    env, twin = _twins(shell)
    shell.reset(env, seed=4, options={"options": 1})  # what PettingZoo's api tests pass
    shell.reset(twin, seed=4)
    _assert_unchanged(shell, env, twin)
    with pytest.raises(ValueError, match=r"accepted: none \(ignored: 'options'\)"):
        shell.reset(env, options={"options": 1, "seed": 2})


# ----------------------------------------------------------------------------- render modes


@pytest.mark.parametrize("shell", SHELLS, ids=repr)
@pytest.mark.parametrize("mode", ["bogus", "ansi", 3, ["rgb_array"]])
def test_bad_render_modes_are_refused_by_name(shell, mode):
    modes = list(shell.render_modes)
    with pytest.raises(ValueError, match=re.escape(f"`render_mode`: must be one of {modes}")):
        shell.make(render_mode=mode)


@pytest.mark.parametrize("shell", SHELLS, ids=repr)
def test_a_frame_without_a_render_mode_warns_and_is_none(shell):
    env = shell.make()
    shell.reset(env, seed=0)
    render = env.get_images if isinstance(shell, SB3) else env.render
    with pytest.warns(UserWarning, match="called without a render_mode"):
        frames = render()
    assert frames is None or all(f is None for f in frames)


# ---------------------------------------------------------------------------------- actions

BAD_ACTIONS = {
    # name: (action, the exception every shell raises)
    "nan": (np.array([np.nan, 0.0], np.float32), ValueError),
    "inf-float64": (np.array([0.0, np.inf]), ValueError),
    "inf-list": ([float("inf"), 0.0], ValueError),
    "shape-(3,)": (np.zeros(3, np.float32), ValueError),
    "shape-(1,2)": (np.zeros((1, 2), np.float32), ValueError),
    "shape-()": (np.array(0.5), ValueError),
    "list-of-3": ([0.1, 0.2, 0.3], ValueError),
    "list-of-1": ([0.1], ValueError),
    "bool-array": (np.array([True, False]), ValueError),
    "bool-in-list": ([True, 0.5], ValueError),
    "numpy-bool-in-list": ([np.True_, 0.5], ValueError),
    "str-array": (np.array(["a", "b"]), ValueError),
    "object-array": (np.array([0.5, 0.5], dtype=object), ValueError),
    "str-in-list": ([0.1, "a"], ValueError),
    "None-in-list": ([None, 0.1], ValueError),
    "huge-int-in-list": ([10**400, 0], ValueError),
    "nested": ([[0.5], [0.5]], ValueError),
    "None": (None, ValueError),
    "float": (0.5, ValueError),
    "str": ("ab", ValueError),
    "dict": ({0: 0.5, 1: 0.5}, ValueError),
    "complex-array": (np.array([0.5, 0.5], np.complex128), TypeError),
    "complex-in-list": ([0.5, 0.5 + 0j], TypeError),
    "numpy-complex-in-list": ([np.complex64(0.5), 0.5], TypeError),
}


@pytest.mark.parametrize("shell", SHELLS, ids=repr)
@pytest.mark.parametrize("bad", list(BAD_ACTIONS), ids=list(BAD_ACTIONS))
def test_the_same_bad_action_is_refused_alike_and_changes_nothing(shell, bad):
    action, error = BAD_ACTIONS[bad]
    env, twin = _twins(shell)
    with pytest.raises(error, match=r"`action") as caught:
        shell.step(env, action)
    message = str(caught.value)
    if isinstance(shell, School):
        assert "actions['fish_" in message, message  # the argument as the caller wrote it
    _assert_unchanged(shell, env, twin)


@pytest.mark.parametrize("shell", BATCH_SHELLS, ids=repr)
def test_batch_arrays_follow_the_same_rules(shell):
    env, twin = _twins(shell)
    for batch, error, needle in [
        (np.zeros((N, 2), np.complex64), TypeError, "real floating-point dtype"),
        (np.zeros((N, 2), bool), ValueError, "floating-point or integer dtype"),
        (np.zeros((N + 1, 2), np.float32), ValueError, rf"shape \({N}, 2\), got \({N + 1}, 2\)"),
        (np.zeros((N, 3), np.complex64), ValueError, "shape"),  # the shape is checked first
        ([[0.1, 0.2]] * (N + 1), ValueError, rf"shape \({N}, 2\), got a sequence of length"),
        (0.5, TypeError, "must be an array"),  # not a batch: as SyncVectorEnv
        (None, TypeError, "must be an array"),
    ]:
        with pytest.raises(error, match=rf"`actions`: .*{needle}"):
            shell.step_batch(env, batch)
    _assert_unchanged(shell, env, twin)


def test_accepted_batches_read_as_the_single_env_reads_them():
    a = np.full((N, 2), 0.25, np.float32)
    assert batch_actions(a, N) is a  # the fast path: no copy
    wide = np.array([[3.0, -np.inf], [np.nan, 1e300]])
    got = batch_actions(wide, N)
    assert got.dtype == np.float32 and got.flags.c_contiguous
    np.testing.assert_array_equal(got, np.array([[1.0, -np.inf], [np.nan, 1.0]], np.float32))
    for batch in ([[0.25, 0.25], (0.25, 0.25)], a.astype(np.float16), [a[0], list(a[1])]):
        np.testing.assert_array_equal(batch_actions(batch, N), a)
    np.testing.assert_array_equal(batch_actions(np.ones((N, 2), np.int8) * 7, N), np.ones((N, 2)))


# ------------------------------------------------- the property: accept and refuse identically

REALS = st.one_of(
    st.floats(-1e6, 1e6),
    st.integers(-(10**6), 10**6),
    st.sampled_from([np.float32(0.5), np.float64(-2.0), np.int64(1), np.uint8(3)]),
)
ODD = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),  # NaN, ±inf, beyond float32
    st.integers(-(10**400), 10**400),  # beyond float64
    st.booleans(),
    st.complex_numbers(max_magnitude=10),
    st.none(),
    st.text(max_size=2),
    st.sampled_from([np.bool_(False), np.complex128(1j), np.float16(np.nan), np.str_("1")]),
)
COMPONENTS = st.one_of(REALS, REALS, ODD)  # mostly numbers, so that many actions pass
DTYPES = ["float16", "float32", "float64", "longdouble", "int8", "int64", "uint16"]
DTYPES += ["float32", "float64", "bool", "complex64", "complex128", "object", "U3"]
SHAPES = [(2,), (2,), (2,), (), (0,), (1,), (3,), (1, 2), (2, 1), (2, 2)]


@st.composite
def arrays(draw):
    dtype = np.dtype(draw(st.sampled_from(DTYPES)))
    shape = draw(st.sampled_from(SHAPES))
    size = int(np.prod(shape))
    values = draw(
        st.lists(
            st.floats(-1e6, 1e6) | st.sampled_from([np.nan, np.inf, -np.inf, 1e300]),
            min_size=size,
            max_size=size,
        )
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # casting NaN or 1e300 to a narrower dtype
        return np.array(values, dtype=np.float64).astype(dtype).reshape(shape)


ACTION_LIKE = st.one_of(
    arrays(),
    st.tuples(COMPONENTS, COMPONENTS),
    st.lists(COMPONENTS, min_size=2, max_size=2),
    st.lists(COMPONENTS, max_size=3),
    st.lists(st.lists(st.floats(-2, 2), max_size=2), max_size=2),
    ODD,
    st.dictionaries(st.integers(0, 1), st.floats(-1, 1), max_size=2),
    st.builds(set, st.lists(st.floats(-1, 1), max_size=2)),
)


def _outcome(step: Any) -> str:
    try:
        step()
    except (TypeError, ValueError) as exc:
        return type(exc).__name__
    return "accepted"


def _installed(shell: Shell) -> bool:
    extra = {"FishSB3VecEnv": "stable_baselines3", "FishSchoolEnv": "pettingzoo"}.get(shell.name)
    return extra is None or importlib.util.find_spec(extra) is not None


@pytest.fixture(scope="module")
def made():
    """One of each shell (those whose extra is installed), reset before every example."""
    return [(shell, shell.make()) for shell in SHELLS if _installed(shell)]


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(x=ACTION_LIKE)
def _property(made, x):
    outcomes = {}
    for shell, env in made:
        shell.reset(env, seed=0)
        outcomes[shell.name] = _outcome(lambda shell=shell, env=env: shell.step(env, x))
        if isinstance(x, np.ndarray) and not isinstance(shell, (Single, School)):
            # The batch as one array: the same rules, the same outcome.
            shell.reset(env, seed=0)
            batch = np.stack([x] * N)
            outcomes[f"{shell.name} (array)"] = _outcome(
                lambda shell=shell, env=env, batch=batch: shell.step_batch(env, batch)
            )
    assert len(set(outcomes.values())) == 1, (x, outcomes)


def test_every_shell_accepts_and_refuses_the_same_actions(made):
    with warnings.catch_warnings():
        # numpy's own deprecations on odd inputs are the same for every shell; not the point.
        warnings.simplefilter("ignore", DeprecationWarning)
        _property(made)
