"""The schemas the Rust core owns: the keyword table (`fishenv.config_keys()`, validation and
`env.unwrapped.config`) and the info columns (`fishenv.info_columns()`), checked against
every view built from them."""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest
from _rollout import MOVING_IDS
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fishenv
import fishenv.agents
from baselines.harness.episodes import record_policy_episode
from fishenv.agents import PurePursuit

ENV_IDS = list(fishenv.ENV_IDS)
KEYS = fishenv.config_keys()
NUMERIC = {name: spec for name, spec in KEYS.items() if "low" in spec}
GYM_SUFFIX = " was raised from the environment creator"


def _home(name: str) -> str:
    """An id the keyword applies to (random-track keywords need a random track): Track-v0
    if it takes it (`config_keys(env_id)` lists what an id takes), else RandomTrack-v0."""
    if name in fishenv.config_keys("fishenv/Track-v0"):
        return "fishenv/Track-v0"
    return "fishenv/RandomTrack-v0"


def _value(spec: dict, x: float):
    """`x` in the keyword's kind (a pair holds `x` twice)."""
    if spec["kind"].startswith("pair"):
        return (int(x), int(x)) if "int" in spec["kind"] else (x, x)
    if "len" in spec:  # a list of numbers (or ranges): `x` in each
        return [x] * spec["len"]
    return int(x) if "int" in spec["kind"] else x


def _inside(spec: dict) -> list[float]:
    """The two numbers just inside the range's ends."""
    step = 1 if "int" in spec["kind"] else None
    lo = (
        spec["low"]
        if spec["low_inclusive"]
        else (spec["low"] + 1 if step else np.nextafter(spec["low"], math.inf))
    )
    hi = (
        spec["high"]
        if spec["high_inclusive"]
        else (spec["high"] - 1 if step else np.nextafter(spec["high"], -math.inf))
    )
    return [float(lo), float(hi)]


def _outside(spec: dict) -> list[float]:
    """The two numbers just outside the range's ends."""
    if "int" in spec["kind"]:
        return [
            spec["low"] - 1 if spec["low_inclusive"] else spec["low"],
            spec["high"] + 1 if spec["high_inclusive"] else spec["high"],
        ]
    lo = np.nextafter(spec["low"], -math.inf) if spec["low_inclusive"] else spec["low"]
    hi = np.nextafter(spec["high"], math.inf) if spec["high_inclusive"] else spec["high"]
    return [float(lo), float(hi)]


def _make(env_id: str, **config) -> fishenv.FishEnv:
    """The env itself (gymnasium.make would take `max_episode_steps` for its own wrapper)."""
    return fishenv.FishEnv(fishenv.ENV_IDS[env_id], **config)


def _message(exc: BaseException) -> str:
    return str(exc).split(GYM_SUFFIX)[0]


def _builds_or_cross_field(env_id: str, name: str, value) -> None:
    """`value` is inside `name`'s range: the env builds and steps, unless a cross-field
    constraint (an error naming `name` among "the settings") rules it out."""
    try:
        env = _make(env_id, **{name: value})
    except ValueError as exc:
        message = _message(exc)
        assert f"`{name}`" in message and "(the settings:" in message, message
        return
    obs, _ = env.reset(seed=0)
    obs, reward, *_ = env.step(np.array([0.5, -0.5], dtype=np.float32))
    assert np.isfinite(obs).all() and math.isfinite(reward)


@pytest.mark.parametrize("name", sorted(NUMERIC))
def test_each_numeric_keyword_accepts_its_range_and_rejects_beyond_it(name):
    spec, env_id = NUMERIC[name], _home(name)
    for x in _inside(spec):
        _builds_or_cross_field(env_id, name, _value(spec, x))
    for x in _outside(spec):
        with pytest.raises(ValueError) as excinfo:
            _make(env_id, **{name: _value(spec, x)})
        assert f"`{name}`" in _message(excinfo.value), _message(excinfo.value)


@settings(
    max_examples=150, deadline=None, database=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(st.sampled_from(sorted(NUMERIC)), st.floats(0, 1), st.floats(1e-9, 1e3))
def test_numeric_keywords_follow_config_keys(name, fraction, beyond):
    """A value drawn inside the advertised range builds (or meets a cross-field constraint);
    one drawn beyond either end is rejected naming the keyword."""
    spec, env_id = NUMERIC[name], _home(name)
    lo, hi = _inside(spec)
    inside = lo + fraction * (hi - lo)
    _builds_or_cross_field(
        env_id, name, _value(spec, math.floor(inside) if "int" in spec["kind"] else inside)
    )
    for outside in (
        spec["low"] - beyond * max(1.0, abs(spec["low"])),
        spec["high"] + beyond * max(1.0, abs(spec["high"])),
    ):
        if "int" in spec["kind"]:
            outside = math.floor(outside) if outside < spec["low"] else math.ceil(outside)
        with pytest.raises(ValueError) as excinfo:
            _make(env_id, **{name: _value(spec, outside)})
        assert f"`{name}`" in _message(excinfo.value)


def _trace(env: gym.Env, seed: int, n_steps: int = 400) -> list:
    actions = np.random.default_rng(seed).uniform(-1, 1, (n_steps, 2)).astype(np.float32)
    obs, _ = env.reset(seed=seed)
    trace = [obs.tobytes()]
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        trace.append((obs.tobytes(), reward, terminated, truncated, info["end_reason"]))
        if terminated or truncated:
            trace.append(env.reset()[0].tobytes())
    return trace


OVERRIDES = [
    {},
    {"speed": 0.35, "dt": 0.04, "reward_effort": 0.2, "goal_bonus": 2.0, "obstacle_zeta": 0.05},
    {
        "obstacles": [(3.0, 3.0, 0.3)],
        "safety_distance": 0.5,
        "integrator": "rk4",
        "episode_steps": 150,
    },
]


@pytest.mark.parametrize("overrides", OVERRIDES, ids=["defaults", "weights", "obstacles"])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_config_rebuilds_the_same_env(env_id, overrides):
    env = gym.make(env_id, **overrides)
    config = env.unwrapped.config
    # Complete and plain: every keyword that applies, JSON-serialisable as it is.
    assert json.loads(json.dumps(config)) == config
    assert {"speed", "dt", "reward_tracking", "goal_bonus", "obstacles", "start"} <= set(config)
    for name, value in overrides.items():
        assert json.dumps(config[name]) == json.dumps(value)
    again = gym.make(env_id, **config)
    assert again.unwrapped.config == config
    assert _trace(again, 3) == _trace(env, 3)


def test_random_track_config_carries_its_settings():
    env = gym.make("fishenv/RandomTrack-v0", track_waypoints=4, obstacle_count=(1, 2), closed=True)
    config = env.unwrapped.config
    assert config["track_waypoints"] == 4 and config["obstacle_count"] == [1, 2]
    assert config["closed"] is True and "waypoints" not in config
    # Keywords apply in the table's order: a random-track keyword after `waypoints` is refused
    # whatever the dict's order, not silently dropped.
    for kwargs in (
        {"waypoints": [(0, 0), (3, 0)], "track_extent": 4.0},
        {"track_extent": 4.0, "waypoints": [(0, 0), (3, 0)]},
    ):
        with pytest.raises(ValueError, match="`track_extent`"):
            gym.make("fishenv/RandomTrack-v0", **kwargs)


# --------------------------------------------------------------------------- info columns

COLUMNS = fishenv.info_columns()
NAMES = [c["name"] for c in COLUMNS]
SCALARS = [c for c in COLUMNS if c["width"] == "one" and c["dtype"] != "str"]
#: Keys only envs whose obstacles can move carry.
MOVING = [c["name"] for c in COLUMNS if c["width"] == "per_moving_obstacle"]


def _dtype(value) -> np.dtype:
    return np.asarray(value).dtype


def test_info_columns_are_described():
    assert len(NAMES) == len(set(NAMES)) >= 15
    assert {
        "tracking_error",
        "cost",
        "safety_violations",
        "obstacle_distances",
        "end_reason",
    } <= set(NAMES)
    for c in COLUMNS:
        assert c["doc"] and c["dtype"] in ("float64", "bool", "int64", "str")
    assert {c["name"]: c["unit"] for c in COLUMNS}["time"] == "s"


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_single_vector_and_episode_views_carry_the_schema(env_id):
    env = gym.make(env_id)
    _, reset_info = env.reset(seed=0)
    *_, info = env.step(env.action_space.sample())
    # Disturbed water adds the numbers a reset drew (`water`) to the reset info only.
    # (The moving ids' water is not calm either: they cap the speed through it.)
    disturbed = {"fishenv/RandomTrackCurrents-v0", *MOVING_IDS}
    assert ("water" in reset_info) is (env_id in disturbed)
    reset_info.pop("water", None)
    names = NAMES if env_id in MOVING_IDS else [n for n in NAMES if n not in MOVING]
    for view in (reset_info, info):
        assert sorted(view) == sorted(names)
        for c in SCALARS:
            assert _dtype(view[c["name"]]) == np.dtype(c["dtype"]), c["name"]
        assert isinstance(view["end_reason"], str)
    slots = info["obstacle_distances"].shape

    envs = gym.make_vec(env_id, num_envs=3)
    _, vector_info = envs.reset(seed=0)
    *_, vector_info = envs.step(envs.action_space.sample())
    vector_info.pop("water", None)
    assert sorted(k for k in vector_info if not k.startswith("_")) == sorted([*names, "autoreset"])
    assert all(f"_{name}" in vector_info for name in names)
    for c in SCALARS:
        column = vector_info[c["name"]]
        assert column.shape == (3,) and column.dtype == np.dtype(c["dtype"]), c["name"]
    assert vector_info["obstacle_distances"].shape == (3, *slots)
    for name in set(MOVING) & set(names):
        assert info[name].shape == (*slots, 2)
        assert vector_info[name].shape == (3, *slots, 2), name
    assert vector_info["end_reason"].dtype == object

    record = PurePursuit().run_episode(env.unwrapped, seed=0, max_steps=20)
    steps = record["steps"]
    for c in SCALARS:
        assert record[c["name"]].shape == (steps,), c["name"]
        assert record[c["name"]].dtype == np.dtype(c["dtype"]), c["name"]
    assert record["obstacle_distances"].shape == (steps + 1, *slots)
    for name in set(MOVING) & set(names):
        assert record[name].shape == (steps + 1, *slots, 2), name
    assert isinstance(record["end_reason"], str)

    # The harness's record of a Python policy: the same keys, shapes and dtypes.
    short = gym.make(env_id, episode_steps=20)
    harness = record_policy_episode(short, lambda obs, env: np.zeros(2, np.float32), seed=0)
    assert sorted(harness) == sorted(record)
    for key, value in harness.items():
        if isinstance(value, np.ndarray):
            assert value.dtype == record[key].dtype, key
            assert value.shape[1:] == record[key].shape[1:], key


def test_episode_record_columns_equal_the_step_infos():
    env = gym.make("fishenv/CircleObstacles-v0")
    record = PurePursuit().run_episode(env.unwrapped, seed=0, max_steps=60)
    replay = gym.make("fishenv/CircleObstacles-v0")
    replay.reset(seed=0)
    for t, action in enumerate(record["actions"]):
        *_, info = replay.step(action.astype(np.float32))
        for c in SCALARS:
            assert record[c["name"]][t] == info[c["name"]], (t, c["name"])


# --------------------------------------------------------------------------- agent keywords

AGENT_KEYS = {
    "NMPC": (fishenv.agents.NMPC, fishenv.agents.nmpc_keys()),
    "PurePursuit": (PurePursuit, fishenv.agents.pure_pursuit_keys()),
    "DWA": (fishenv.agents.DWA, fishenv.agents.dwa_keys()),
}
AGENT_NUMERIC = [
    (agent, name) for agent, (_, keys) in AGENT_KEYS.items() for name in keys if "low" in keys[name]
]


@pytest.mark.parametrize(("agent", "name"), AGENT_NUMERIC)
def test_each_agent_keyword_accepts_its_range_and_rejects_beyond_it(agent, name):
    cls, keys = AGENT_KEYS[agent]
    spec = keys[name]
    assert spec["doc"] and "default" in spec
    for x in _inside(spec):
        try:
            cls(**{name: _value(spec, x)})
        except ValueError as exc:
            # Only a cross-field constraint may refuse a value inside the range.
            message = str(exc)
            assert f"`{name}`" in message and (
                "(the settings:" in message or "cannot all be 0" in message
            ), message
    for x in _outside(spec):
        with pytest.raises(ValueError) as excinfo:
            cls(**{name: _value(spec, x)})
        assert f"`{name}`" in str(excinfo.value), str(excinfo.value)


def test_agent_keywords_describe_the_defaults():
    nmpc = AGENT_KEYS["NMPC"][1]
    assert nmpc["sqp_iterations"]["default"] == 3 and nmpc["prediction_horizon"]["default"] is None
    assert nmpc["qp_max_iterations"]["high"] == 1000
    assert AGENT_KEYS["PurePursuit"][1]["lookahead_distance"]["default"] == 1.0
    assert AGENT_KEYS["DWA"][1]["samples_per_axis"]["default"] == 21
    with pytest.raises(
        ValueError, match="unknown DWA keyword `horizn`; accepted: samples_per_axis"
    ):
        fishenv.agents.DWA(horizn=1.0)
