"""How an action is read, the same on every id (so on one id here): malformed actions raise,
naming `action`, and change nothing; finite out-of-range ones are clipped; other array forms,
lists and integers equal their float32 value. Per id, test_conformance_env.py steps random
actions (the observations stay in their space) and one malformed action of each kind."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import fishenv  # noqa: F401  (registers the ids)

#: The id the action forms are read on here (the reading is the same on every id).
ENV_ID = "fishenv/MovingObstacles-v0"


# --------------------------------------------------------------------------- malformed actions

GOOD = [np.array(a, dtype=np.float32) for a in ([0.5, -0.25], [1.0, 0.75], [-0.5, 0.125])]

BAD_ACTIONS = {
    "nan-x": np.array([np.nan, 0.0], dtype=np.float32),
    "nan-y": np.array([0.0, np.nan], dtype=np.float32),
    "inf-x": np.array([np.inf, 0.0], dtype=np.float32),
    "inf-y": np.array([0.0, np.inf], dtype=np.float32),
    "-inf-x": np.array([-np.inf, 0.0], dtype=np.float32),
    "-inf-y": np.array([0.0, -np.inf], dtype=np.float32),
    "nan-float64": np.array([0.1, np.nan]),
    "nan-list": [float("nan"), 0.0],
    "inf-tuple": (0.0, float("inf")),
    "nan-float16": np.array([np.nan, 0.0], dtype=np.float16),
    "shape-()": np.array(0.5, dtype=np.float32),
    "shape-(1,)": np.zeros(1, dtype=np.float32),
    "shape-(3,)": np.zeros(3, dtype=np.float32),
    "shape-(2,1)": np.zeros((2, 1), dtype=np.float32),
    "shape-(1,2)": np.zeros((1, 2), dtype=np.float32),
    "shape-(0,)": np.zeros(0, dtype=np.float64),
    "shape-(2,2)": np.zeros((2, 2)),
    "bool-array": np.array([True, False]),
    "object-array": np.array([0.5, 0.5], dtype=object),
    "str-array": np.array(["a", "b"]),
    "str": "ab",
    "None": None,
    "dict": {0: 0.5, 1: 0.5},
    "nested-list": [[0.5], [0.5]],
    "nested-list-2x2": [[0.5, 0.5], [0.5, 0.5]],
    "list-of-3": [0.1, 0.2, 0.3],
    "list-of-1": [0.1],
    "empty-list": [],
    "list-with-str": [0.1, "a"],
    "list-with-None": [None, 0.1],
    "list-of-bools": [True, False],
    "float": 0.5,
    "numpy-scalar": np.float32(0.5),
    "set": {0.1, 0.2},
}


def _pair(env_id: str):
    a, b = gym.make(env_id), gym.make(env_id)
    a.reset(seed=9)
    b.reset(seed=9)
    for action in GOOD[:2]:
        a.step(action)
        b.step(action)
    return a, b


def _assert_steps_equal(ra, rb):
    assert np.array_equal(ra[0], rb[0])
    assert ra[1] == rb[1] and ra[2] is rb[2] and ra[3] is rb[3]
    ia, ib = ra[4], rb[4]
    assert ia.keys() == ib.keys()
    for key in ia:
        if isinstance(ia[key], np.ndarray):
            assert np.array_equal(ia[key], ib[key]), key
        else:
            assert ia[key] == ib[key], key


@pytest.mark.parametrize("bad", list(BAD_ACTIONS.values()), ids=list(BAD_ACTIONS))
def test_bad_action_raises_and_changes_nothing(bad):
    env, twin = _pair(ENV_ID)
    u = env.unwrapped
    state, time, steps = u.state, u.time, u.core.steps
    with pytest.raises(ValueError, match="`action`"):
        env.step(bad)
    # Straight on the core too (no wrapper in between).
    with pytest.raises(ValueError, match="`action`"):
        u.core.step(bad)
    assert np.array_equal(u.state, state)
    assert u.time == time and u.core.steps == steps
    assert np.array_equal(u.state, twin.unwrapped.state)
    _assert_steps_equal(env.step(GOOD[2]), twin.step(GOOD[2]))
    assert u.time == twin.unwrapped.time


COMPLEX_ACTIONS = {
    "complex-array": np.array([0.5, 0.5], dtype=np.complex128),
    "complex64-array": np.array([0.5, 0.5], dtype=np.complex64),
    "list-of-np-complex": [np.complex128(0.5), 0.5],
    "list-of-complex": [0.5, 0.5 + 0j],
}


@pytest.mark.parametrize("bad", list(COMPLEX_ACTIONS.values()), ids=list(COMPLEX_ACTIONS))
def test_complex_actions_are_a_type_error_and_change_nothing(bad):
    # numpy's __float__ of a complex drops the imaginary part: refused, not truncated.
    env, twin = _pair("fishenv/CircleObstacles-v0")
    with pytest.raises(TypeError, match="`action`.*real"):
        env.step(bad)
    _assert_steps_equal(env.step(GOOD[2]), twin.step(GOOD[2]))


def test_bad_action_before_reset_is_still_a_value_error():
    env = gym.make("fishenv/Track-v0").unwrapped
    with pytest.raises(ValueError, match="`action`"):
        env.step(np.array([np.nan, 0.0], dtype=np.float32))
    with pytest.raises(ValueError, match="`action`"):
        env.step("ab")


def test_bad_action_messages_say_what_is_wrong():
    env = gym.make("fishenv/Track-v0").unwrapped
    env.reset(seed=0)
    cases = {
        "finite": np.array([np.nan, 0.0], dtype=np.float32),
        "shape": np.zeros(3, dtype=np.float32),
        "dtype": np.array([True, False]),
        "length 3": [0.1, 0.2, 0.3],
        "component 1": [0.1, "a"],
        "bool": [True, 0.5],
    }
    for needle, bad in cases.items():
        with pytest.raises(ValueError) as excinfo:
            env.step(bad)
        message = str(excinfo.value)
        assert message.startswith("invalid `action`"), message
        assert needle in message, message


# --------------------------------------------------------------------------- clipping and forms

CLIPPED = [
    ([100.0, -100.0], [1.0, -1.0]),
    ([1.5, 0.2], [1.0, 0.2]),
    ([-1.5, 1.0000001], [-1.0, 1.0]),
    ([3e38, -3e38], [1.0, -1.0]),
    ([0.3, -7.0], [0.3, -1.0]),
]


@pytest.mark.parametrize(("raw", "clipped"), CLIPPED)
def test_out_of_bounds_actions_are_clipped(raw, clipped):
    env, twin = _pair(ENV_ID)
    for _ in range(3):
        ra = env.step(np.array(raw, dtype=np.float32))
        rb = twin.step(np.array(clipped, dtype=np.float32))
        _assert_steps_equal(ra, rb)
        assert np.array_equal(env.unwrapped.state, twin.unwrapped.state)
        if ra[2] or ra[3]:
            break


EXACT = [0.5, -0.25]
FORMS = {
    "list": list(EXACT),
    "tuple": tuple(EXACT),
    "float64": np.array(EXACT, dtype=np.float64),
    "float16": np.array(EXACT, dtype=np.float16),
    "longdouble": np.array(EXACT, dtype=np.longdouble),
    "list-of-np-floats": [np.float32(0.5), np.float64(-0.25)],
    "strided-view": np.array([0.5, 9.0, -0.25, 9.0], dtype=np.float32)[::2],
    "read-only": np.frombuffer(np.array(EXACT, dtype=np.float32).tobytes(), dtype=np.float32),
    "big-endian": np.array(EXACT, dtype=">f8"),
}


@pytest.mark.parametrize("form", list(FORMS.values()), ids=list(FORMS))
def test_other_action_forms_equal_the_float32_result(form):
    env, twin = _pair("fishenv/CircleObstacles-v0")
    for _ in range(3):
        _assert_steps_equal(env.step(form), twin.step(np.array(EXACT, dtype=np.float32)))


def test_int_list_equals_float_list():
    env, twin = _pair("fishenv/Track-v0")
    _assert_steps_equal(env.step([1, 0]), twin.step(np.array([1.0, 0.0], dtype=np.float32)))
    _assert_steps_equal(env.step((-1, 2)), twin.step(np.array([-1.0, 1.0], dtype=np.float32)))


@pytest.mark.parametrize("dtype", [np.int64, np.int32, np.uint8, np.int8])
def test_int_arrays_equal_float_arrays_as_in_the_vector_env(dtype):
    env, twin = _pair("fishenv/Track-v0")
    ints = np.array([1, 0] if dtype == np.uint8 else [-1, 2], dtype=dtype)
    floats = np.clip(ints.astype(np.float32), -1, 1)
    _assert_steps_equal(env.step(ints), twin.step(floats))


def test_action_is_not_mutated():
    env = gym.make("fishenv/Track-v0")
    env.reset(seed=0)
    action = np.array([5.0, -5.0], dtype=np.float32)
    env.step(action)
    assert np.array_equal(action, [5.0, -5.0])
