"""Configuration keywords: every error is raised at make() time and names its keyword;
every preset accepts every keyword as an override."""

from __future__ import annotations

import math
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fishenv
from fishenv import FishEnv

ENV_IDS = list(fishenv.ENV_IDS)
KEYS = list(fishenv.config_keys())
NAN, INF = math.nan, math.inf
GYM_SUFFIX = " was raised from the environment creator"


def _message(excinfo) -> str:
    """The env's own message (Gymnasium appends the kwargs to a TypeError's message)."""
    return str(excinfo.value).split(GYM_SUFFIX)[0]


def _named(message: str) -> set[str]:
    """The `keywords` quoted in a message, without any [index] suffix."""
    return {name.split("[")[0] for name in re.findall(r"`([^`]+)`", message)}


TRACK, SCURVE, RANDOM = "fishenv/Track-v0", "fishenv/SCurve-v0", "fishenv/RandomTrack-v0"
ERRORS = [
    # (id, keywords, exception, keyword named in the message)
    (TRACK, {"bogus": 1}, ValueError, "bogus"),
    (SCURVE, {"Speed": 0.3}, ValueError, "Speed"),
    (TRACK, {"waypoints": [(0, 0)]}, ValueError, "waypoints"),
    (TRACK, {"waypoints": []}, ValueError, "waypoints"),
    (TRACK, {"waypoints": [(0, 0), (NAN, 1)]}, ValueError, "waypoints"),
    (TRACK, {"waypoints": [(0, 0), (1, INF)]}, ValueError, "waypoints"),
    (TRACK, {"waypoints": [(0, 0), (1, 1), (1, 1), (2, 0)]}, ValueError, "waypoints"),
    (TRACK, {"waypoints": [(0, 0), (0, 0)]}, ValueError, "waypoints"),
    (TRACK, {"waypoints": [(0, 0), (1, 0)], "closed": True}, ValueError, "waypoints"),
    (TRACK, {"waypoints": [(0, 0, 0), (1, 1, 1)]}, ValueError, "waypoints[0]"),
    (TRACK, {"waypoints": "ab"}, TypeError, "waypoints"),
    (TRACK, {"waypoints": 3}, TypeError, "waypoints"),
    (TRACK, {"waypoints": [(0, 0), (1, True)]}, TypeError, "waypoints[1][1]"),
    (SCURVE, {"dt": 0}, ValueError, "dt"),
    (SCURVE, {"dt": -0.01}, ValueError, "dt"),
    (SCURVE, {"dt": NAN}, ValueError, "dt"),
    (SCURVE, {"dt": INF}, ValueError, "dt"),
    (SCURVE, {"dt": 1.5}, ValueError, "dt"),
    (SCURVE, {"speed": 0}, ValueError, "speed"),
    (SCURVE, {"speed": -0.5}, ValueError, "speed"),
    (SCURVE, {"speed": NAN}, ValueError, "speed"),
    (SCURVE, {"speed_ramp": 0.0}, ValueError, "speed_ramp"),
    (SCURVE, {"obstacles": [(1, 1, -0.1)]}, ValueError, "obstacles[0]"),
    (SCURVE, {"obstacles": [(1, 1, 0.1), (2, 2, -1)]}, ValueError, "obstacles[1]"),
    (SCURVE, {"obstacles": [(NAN, 1, 0.1)]}, ValueError, "obstacles[0]"),
    (SCURVE, {"obstacles": [(1, 1)]}, ValueError, "obstacles[0]"),
    (SCURVE, {"obstacles": [("a", 1, 1)]}, TypeError, "obstacles[0][0]"),
    (SCURVE, {"obstacles": 5}, TypeError, "obstacles"),
    *[
        (SCURVE, {"start": [NAN if j == i else 0.0 for j in range(5)]}, ValueError, "start")
        for i in range(5)
    ],
    (SCURVE, {"start": [0, 0, 0, INF, 0]}, ValueError, "start"),
    (SCURVE, {"start": [0, 0, 0, 0]}, ValueError, "start"),
    (SCURVE, {"start": [0, 0, 0, 0, 0, 0]}, ValueError, "start"),
    (SCURVE, {"start": "abcde"}, TypeError, "start"),
    (SCURVE, {"max_acceleration": 0}, ValueError, "max_acceleration"),
    (SCURVE, {"max_acceleration": -5.0}, ValueError, "max_acceleration"),
    (SCURVE, {"integrator": "bogus"}, ValueError, "integrator"),
    (SCURVE, {"integrator": 3}, TypeError, "integrator"),
    (SCURVE, {"safety_distance": -1}, ValueError, "safety_distance"),
    (SCURVE, {"body_radius": -1}, ValueError, "body_radius"),
    (SCURVE, {"lose_track_distance": 0}, ValueError, "lose_track_distance"),
    (SCURVE, {"goal_tolerance": -1}, ValueError, "goal_tolerance"),
    (SCURVE, {"yaw_regularisation": 0}, ValueError, "yaw_regularisation"),
    (SCURVE, {"reward_tracking": -1}, ValueError, "reward_tracking"),
    (SCURVE, {"goal_bonus": NAN}, ValueError, "goal_bonus"),
    (SCURVE, {"obstacle_zeta": 0}, ValueError, "obstacle_zeta"),
    (SCURVE, {"max_episode_steps": 0}, ValueError, "max_episode_steps"),
    (SCURVE, {"max_episode_steps": 1.5}, TypeError, "max_episode_steps"),
    (SCURVE, {"closed": True}, ValueError, "closed"),
    ("fishenv/Cloverleaf-v0", {"closed": False}, ValueError, "closed"),
    ("fishenv/CircleObstacles-v0", {"closed": True}, ValueError, "closed"),
    (TRACK, {"closed": "yes"}, TypeError, "closed"),
    (SCURVE, {"track_waypoints": 5}, ValueError, "track_waypoints"),
    (TRACK, {"track_extent": 5.0}, ValueError, "track_extent"),
    ("fishenv/Cloverleaf-v0", {"track_segment_length": 1.0}, ValueError, "track_segment_length"),
    ("fishenv/CircleObstacles-v0", {"track_max_turn": 1.0}, ValueError, "track_max_turn"),
    (TRACK, {"obstacle_count": (1, 2)}, ValueError, "obstacle_count"),
    (TRACK, {"obstacle_radius_range": (0.1, 0.2)}, ValueError, "obstacle_radius_range"),
    (SCURVE, {"speed": "fast"}, TypeError, "speed"),
    (SCURVE, {"dt": "0.1"}, TypeError, "dt"),
    (SCURVE, {"safety_distance": None}, TypeError, "safety_distance"),
    (SCURVE, {"speed": True}, TypeError, "speed"),
    (SCURVE, {"goal_tolerance": [0.1]}, TypeError, "goal_tolerance"),
    (RANDOM, {"track_waypoints": 1}, ValueError, "track_waypoints"),
    (RANDOM, {"track_waypoints": 1.5}, TypeError, "track_waypoints"),
    (RANDOM, {"track_extent": INF}, ValueError, "track_extent"),
    (RANDOM, {"track_segment_length": 0.0}, ValueError, "track_segment_length"),
    (RANDOM, {"track_max_turn": NAN}, ValueError, "track_max_turn"),
    (RANDOM, {"obstacle_count": (3, 1)}, ValueError, "obstacle_count"),
    (RANDOM, {"obstacle_count": (1.5, 2)}, ValueError, "obstacle_count"),
    (RANDOM, {"obstacle_count": (0, 40)}, ValueError, "obstacle_count"),
    (RANDOM, {"obstacle_radius_range": (-1, 1)}, ValueError, "obstacle_radius_range"),
]


@pytest.mark.parametrize(
    ("env_id", "kwargs", "error", "named"),
    ERRORS,
    ids=[f"{e[0].split('/')[1]}-{'-'.join(e[1])}-{i}" for i, e in enumerate(ERRORS)],
)
def test_config_errors_name_the_keyword(env_id, kwargs, error, named):
    with pytest.raises(error) as excinfo:
        gym.make(env_id, **kwargs)
    message = _message(excinfo)
    assert f"`{named}`" in message, message
    assert type(excinfo.value) is error


def test_unknown_keyword_lists_the_accepted_ones():
    with pytest.raises(ValueError) as excinfo:
        gym.make(TRACK, spede=0.3)
    message = str(excinfo.value)
    assert "`spede`" in message
    assert all(key in message for key in KEYS)


@pytest.mark.parametrize("value", [0, -1, -7, 1.5, True, "10", None])
def test_max_episode_steps_errors_on_the_class(value):
    if value is None:
        env = FishEnv("SCurve", max_episode_steps=value)  # None: the derived horizon
        env.reset(seed=0)
        assert env.core.max_episode_steps == 2605
        return
    error = ValueError if isinstance(value, int) and not isinstance(value, bool) else TypeError
    with pytest.raises(error, match="`max_episode_steps`"):
        FishEnv("SCurve", max_episode_steps=value)


def test_config_keys_describe_every_keyword():
    keys = fishenv.config_keys()
    assert len(keys) >= 30
    for name in ("waypoints", "closed", "speed", "obstacles", "dt", "start", "safety_distance"):
        assert {"kind", "unit", "default", "doc"} <= set(keys[name]) and keys[name]["doc"]
    assert keys["speed"]["unit"] == "m/s" and keys["dt"]["unit"] == "s"
    # The ranges are the ones validation enforces (they once drifted apart in the docs).
    assert (keys["dt"]["low"], keys["dt"]["high"]) == (1e-4, 1.0)
    assert keys["dt"]["low_inclusive"] and keys["dt"]["high_inclusive"]
    assert (keys["speed"]["low"], keys["speed"]["high"]) == (1e-3, 20.0)
    assert keys["yaw_regularisation"]["low"] == 1e-6
    assert keys["max_acceleration"]["low_inclusive"] is False
    assert keys["integrator"]["choices"] == ["euler", "rk4"]
    # Defaults are the Track preset's, or an id's own.
    assert keys["dt"]["default"] == 0.05 and keys["track_extent"]["default"] == 5.0
    scurve = fishenv.config_keys("fishenv/SCurve-v0")
    assert scurve["dt"]["default"] == 0.02 and scurve["waypoints"]["default"] is None
    with pytest.raises(ValueError, match="`env_id`"):
        fishenv.config_keys("fishenv/Nope-v0")


# --------------------------------------------------------------------------- overrides


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_preset_accepts_overrides(env_id):
    env = gym.make(env_id, speed=0.3, obstacles=[(2, 6, 0.2)], safety_distance=0.4)
    env.reset(seed=0)
    core = env.unwrapped.core
    config = env.unwrapped.config
    assert config["speed"] == 0.3
    assert config["obstacles"] == [[2.0, 6.0, 0.2]]
    assert core.safety_distance == 0.4
    obstacles = core.obstacles()
    np.testing.assert_array_equal(obstacles[0], [2.0, 6.0, 0.2])
    if "RandomTrack" not in env_id:
        assert obstacles.shape == (1, 3)
    # The reference now moves at 0.3 m/s once the ramp (0.5 m/s²) is over.
    s1, s2 = core.reference(20.0)[2], core.reference(21.0)[2]
    assert s2 - s1 == pytest.approx(0.3, abs=1e-9)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_preset_accepts_waypoints(env_id):
    env = gym.make(env_id, waypoints=[(1, 1), (1, 5)])
    _, info = env.reset(seed=0)
    u = env.unwrapped
    length, closed = u.core.path_info()
    assert length == pytest.approx(4.0) and closed is False
    # Without `start` the fish starts at rest on the new path's first point, heading along it.
    np.testing.assert_allclose(u.state, [0, 0, math.pi / 2, 1, 1], atol=1e-9)
    assert info["tracking_error"] == pytest.approx(0.0, abs=1e-9)


def test_track_keywords_are_visible_in_the_config():
    square = [(0.0, 0.0), (4.0, 0.0), (4.0, 4.0), (0.0, 4.0)]
    start = [0.1, 0.0, 0.2, 0.5, -0.5]
    env = gym.make(
        TRACK,
        waypoints=square,
        closed=True,
        speed=0.4,
        speed_ramp=0.8,
        obstacles=[(2.0, 2.0, 0.5), (5.0, 5.0, 0.1)],
        dt=0.1,
        start=start,
        safety_distance=0.6,
        max_acceleration=3.0,
        integrator="rk4",
        body_radius=0.05,
        lose_track_distance=2.0,
        goal_tolerance=0.2,
    )
    env.reset(seed=0)
    u = env.unwrapped
    config = u.config
    assert config["waypoints"] == [list(p) for p in square]
    assert config["closed"] is True
    assert config["speed"] == 0.4 and config["speed_ramp"] == 0.8
    assert config["obstacles"] == [[2.0, 2.0, 0.5], [5.0, 5.0, 0.1]]
    assert config["dt"] == 0.1 and u.dt == 0.1 and u.core.dt == 0.1
    assert config["start"] == start
    assert config["safety_distance"] == 0.6 == u.core.safety_distance
    assert config["max_acceleration"] == 3.0 == u.core.max_acceleration
    assert config["integrator"] == "rk4"
    assert config["body_radius"] == 0.05
    assert config["lose_track_distance"] == 2.0
    assert config["goal_tolerance"] == 0.2
    assert u.core.preset == "Track" and "preset" not in config
    assert u.core.random_track is False
    np.testing.assert_array_equal(u.state, start)
    assert u.core.path_info()[1] is True
    assert env.metadata["render_fps"] == 10
    # max_acceleration scales the action: full surge for one step adds 3 m/s² × 0.1 s.
    env.step(np.array([1.0, 0.0], dtype=np.float32))
    assert u.state[0] == pytest.approx(0.1 + 0.3, abs=1e-12)
    assert u.time == 0.1


def test_reward_weights_scale_the_terms():
    def first_step(**kw):
        env = FishEnv("Track", start=[0, 0, 0, 0, 1.0], obstacles=[(2, 1, 0.1)], **kw)
        env.reset(seed=0)
        return env.step(np.array([0.5, 0.5], dtype=np.float32))[4]

    base = first_step()
    scaled = first_step(reward_tracking=3.0, reward_effort=0.5, reward_obstacle=2.0)
    assert base["reward_tracking"] < 0 and base["reward_effort"] < 0
    assert scaled["reward_tracking"] == pytest.approx(3.0 * base["reward_tracking"])
    assert scaled["reward_effort"] == pytest.approx(50.0 * base["reward_effort"])
    assert scaled["reward_obstacle"] == pytest.approx(20.0 * base["reward_obstacle"])
    off = first_step(reward_tracking=0.0, reward_effort=0.0, reward_obstacle=0.0)
    assert off["reward_tracking"] == off["reward_effort"] == off["reward_obstacle"] == 0.0


def test_random_track_keywords_shape_the_track():
    small = gym.make(RANDOM, track_waypoints=3, track_extent=3.0, track_segment_length=1.5)
    default = gym.make(RANDOM)
    crowded = gym.make(RANDOM, obstacle_count=(3, 3), obstacle_radius_range=(0.25, 0.25))
    for seed in range(8):
        small.reset(seed=seed)
        default.reset(seed=seed)
        crowded.reset(seed=seed)
        assert small.unwrapped.core.random_track is True
        pts = small.unwrapped.core.path_positions()
        assert np.all(np.abs(pts - 5.0) <= 3.0 + 1e-9)
        # 3 waypoints, legs of about 1.5 m (jitter 30 %): a much shorter track.
        assert small.unwrapped.core.path_info()[0] < 0.6 * default.unwrapped.core.path_info()[0]
        obstacles = crowded.unwrapped.core.obstacles()
        assert obstacles.shape == (3, 3)
        np.testing.assert_array_equal(obstacles[:, 2], [0.25] * 3)
    closed = gym.make(RANDOM, closed=True)
    closed.reset(seed=0)
    assert closed.unwrapped.core.path_info()[1] is True
    none = gym.make(RANDOM, obstacle_count=(0, 0))
    none.reset(seed=0)
    assert none.unwrapped.core.obstacles().shape == (0, 3)


def test_numpy_scalars_and_arrays_are_accepted():
    env = gym.make(
        TRACK,
        speed=np.float32(0.25),
        dt=np.float64(0.04),
        waypoints=np.array([[0.0, 0.0], [3.0, 0.0]]),
        start=np.zeros(5),
    )
    env.reset(seed=0)
    config = env.unwrapped.config
    assert config["speed"] == 0.25 and config["dt"] == 0.04
    assert config["waypoints"] == [[0.0, 0.0], [3.0, 0.0]]


# --------------------------------------------------------------------------- property test

BOGUS = ["bogus", "Speed", "dt_", "obstacle", "render_fps"]
_float = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-20, 20),
    st.sampled_from([0.0, -0.0, 1e-300, 5e-324, 1e300, 0.5, 1.0, 2.0]),
)
_elem = st.one_of(st.floats(-1e3, 1e3), st.sampled_from([NAN, INF, -INF, 1e300, 0.0]))
_pair = st.tuples(_elem, _elem)
_triple = st.tuples(_elem, _elem, st.one_of(st.floats(0, 2), _elem))
VALUES = st.one_of(
    _float,
    st.integers(-10, 10**9),
    st.booleans(),
    st.text(max_size=6),
    st.sampled_from(["euler", "rk4", "Euler"]),
    st.none(),
    st.lists(_elem, max_size=6),
    st.lists(_pair, max_size=6),
    st.lists(_triple, max_size=4),
    st.lists(st.lists(_elem, max_size=4), max_size=4),
    st.lists(st.one_of(st.text(max_size=2), st.none(), st.booleans()), max_size=3),
)


def _check_kwargs(env_id: str, kwargs: dict) -> None:
    try:
        env = gym.make(env_id, **kwargs)
    except (ValueError, TypeError) as exc:
        message = str(exc).split(GYM_SUFFIX)[0]
        assert _named(message) & set(kwargs), f"{type(exc).__name__}: {message}"
        return
    except BaseException as exc:  # noqa: BLE001 - a PanicException is a BaseException
        raise AssertionError(f"unexpected {type(exc).__name__}: {exc}") from exc
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        obs, _ = env.reset(seed=0)
        observations = [obs]
        rng = np.random.default_rng(0)
        for _ in range(10):
            obs, reward, terminated, truncated, _ = env.step(
                rng.uniform(-1, 1, 2).astype(np.float32)
            )
            observations.append(obs)
            assert math.isfinite(reward)
            if terminated or truncated:
                obs, _ = env.reset()
                observations.append(obs)
    observations = np.array(observations)
    assert np.isfinite(observations).all(), observations
    assert [str(w.message) for w in caught] == []
    env.close()


@settings(
    max_examples=300,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(st.dictionaries(st.sampled_from(KEYS + BOGUS), VALUES, max_size=4))
def test_random_keywords_build_or_raise_naming_one(kwargs):
    _check_kwargs(TRACK, kwargs)


RANDOM_KEYS = [k for k in KEYS if k.startswith(("track_", "obstacle_"))] + ["closed", "speed"]


@settings(
    max_examples=100,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(st.dictionaries(st.sampled_from(RANDOM_KEYS), VALUES, max_size=3))
def test_random_track_keywords_build_or_raise_naming_one(kwargs):
    _check_kwargs(RANDOM, kwargs)


# --------------------------------------------------------------------------- edge values


@pytest.mark.parametrize("value", [1e-200, 5e-324, 9.9e-7])
def test_yaw_regularisation_below_its_range_is_rejected(value):
    # Below 1e-6 m/s, epsilon² underflows against the speeds and the yaw law becomes 0/0.
    with pytest.raises(ValueError, match="`yaw_regularisation`.*1e-06|`yaw_regularisation`"):
        gym.make(TRACK, yaw_regularisation=value)


def test_smallest_yaw_regularisation_keeps_the_observation_finite():
    env = gym.make(TRACK, yaw_regularisation=1e-6)
    env.reset(seed=0)
    u = env.unwrapped
    for _ in range(5):
        obs, reward, *_ = u.step(np.array([1.0, 1.0], dtype=np.float32))
        assert np.isfinite(obs).all(), obs
        assert env.observation_space.contains(obs)
        assert math.isfinite(reward)


def test_subnormal_dt_is_a_value_error():
    with pytest.raises(ValueError, match="`dt`"):
        gym.make(TRACK, dt=5e-324)


def test_huge_waypoints_error_names_waypoints():
    with pytest.raises(ValueError) as excinfo:
        gym.make(TRACK, waypoints=[(0.0, 0.0), (1e300, 0.0)])
    assert "`waypoints`" in str(excinfo.value)


@pytest.mark.parametrize(
    "kwargs", [{"track_max_turn": 0.0}, {"track_segment_length": 5e-324}], ids=["turn", "leg"]
)
def test_random_track_config_is_rejected_at_make_or_resets(kwargs):
    # Configuration errors belong to make(); a config make() accepts must reset.
    try:
        env = gym.make(RANDOM, **kwargs)
    except ValueError as exc:
        # No track meets the settings: the error names a random-track keyword to relax.
        assert any(name.startswith("track_") for name in _named(str(exc))), str(exc)
        return
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        assert np.isfinite(obs).all()


# Found by the property tests above: the error names the keyword the caller passed.
@pytest.mark.parametrize(
    ("env_id", "kwargs", "named"),
    [
        (TRACK, {"episode_steps": 0}, "`episode_steps`"),
        (TRACK, {"max_episode_steps": 0}, "`max_episode_steps`"),
        (RANDOM, {"track_extent": 0.5}, "`track_extent`"),
        (RANDOM, {"track_extent": 0.3}, "`track_extent`"),
    ],
)
def test_errors_name_the_keyword_given(env_id, kwargs, named):
    with pytest.raises(ValueError, match=named):
        gym.make(env_id, **kwargs)
