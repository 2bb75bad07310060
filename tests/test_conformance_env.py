"""The Gymnasium env contract, once per registered id: the env checkers, the spaces, seeding
and determinism, the reset/step API, the spec and the step limit as Gymnasium sees it, the
wrappers any env must support, rendering, pickling and the rejection of malformed actions.

Gymnasium's own tests (tests/envs/test_envs.py, tests/envs/registration/,
tests/utils/test_env_checker.py, tests/wrappers/) were the yardstick; these are our own tests
of the same behaviour. How each action form is read is id-independent and lives in
test_actions.py; the documented observation, reward and episode-end rules in
test_env_rules.py; the vector env, the SB3 adapter and the school in the other
test_conformance_* modules.
"""

from __future__ import annotations

import copy
import os
import pickle
import subprocess
import sys
import textwrap
import warnings

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest
from _rollout import MOVING_IDS, MOVING_INFO_KEYS, assert_records_equal, continue_rollout, obs_dim
from _rollout import actions as _uniform_actions
from gymnasium import spaces
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils import passive_env_checker
from gymnasium.utils.env_checker import check_env
from gymnasium.wrappers import TimeAwareObservation, TimeLimit

import fishenv
from fishenv import FishEnv
from fishenv.agents import PurePursuit
from fishenv.envs import STEP_LIMIT_BOUND

ENV_IDS = list(fishenv.ENV_IDS)
ZERO = np.zeros(2, np.float32)
FISH_COLOUR = np.array([220, 40, 40], dtype=np.uint8)
#: The info keys of every step (the moving ids add MOVING_INFO_KEYS).
INFO_KEYS = {
    "tracking_error",
    "cross_track_error",
    "along_track_error",
    "progress",
    "time",
    "current_x",
    "current_y",
    "obstacle_distances",
    "safety_violation",
    "cost",
    "safety_violations",
    "reward_tracking",
    "reward_effort",
    "reward_obstacle",
    "reward_progress",
    "reward_terminal",
    "end_reason",
}
# The env's own step limit, short, so that wrapper rollouts see truncations too.
SHORT = {"episode_steps": 60}
# A short straight path: at rest, the fish is truncated (not terminated) at the step limit.
STRAIGHT_1M = {"waypoints": [(0.0, 0.0), (1.0, 0.0)]}
COPIERS = {
    "pickle": lambda obj: pickle.loads(pickle.dumps(obj)),
    "deepcopy": copy.deepcopy,
    "cloudpickle": lambda obj: cloudpickle.loads(cloudpickle.dumps(obj)),
}


def _action_stream(seed: int, shape: tuple[int, ...], bias: float = 0.5):
    """Random float32 actions pushed off the track by `bias`, so episodes end early."""
    rng = np.random.default_rng(seed)
    while True:
        yield np.clip(rng.uniform(-1.0, 1.0, shape) + bias, -1.0, 1.0).astype(np.float32)


def _biased_actions(seed: int, n: int) -> np.ndarray:
    stream = _action_stream(seed, (2,))
    return np.array([next(stream) for _ in range(n)])


def _assert_info_equal(a: dict, b: dict, context: str = "") -> None:
    assert a.keys() == b.keys(), context
    for key in a:
        assert type(a[key]) is type(b[key]), f"{context} {key}"
        if isinstance(a[key], dict):  # nested (the water a reset drew)
            _assert_info_equal(a[key], b[key], f"{context} {key}")
            continue
        if isinstance(a[key], np.ndarray):
            assert a[key].dtype == b[key].dtype, f"{context} {key}"
        if not np.array_equal(a[key], b[key]):  # the quick check; NaNs equal in the thorough one
            np.testing.assert_array_equal(a[key], b[key], err_msg=f"{context} {key}")


def _assert_step_equal(a: tuple, b: tuple, context: str = "") -> None:
    obs_a, rew_a, term_a, trunc_a, info_a = a
    obs_b, rew_b, term_b, trunc_b, info_b = b
    np.testing.assert_array_equal(obs_a, obs_b, err_msg=context)
    assert obs_a.dtype == obs_b.dtype
    assert (rew_a, term_a, trunc_a) == (rew_b, term_b, trunc_b), context
    assert type(rew_a) is type(rew_b)
    _assert_info_equal(info_a, info_b, context)


def _wrappers(env: gym.Env) -> list[type]:
    kinds = []
    while isinstance(env, gym.Wrapper):
        kinds.append(type(env))
        env = env.env
    return kinds


# --- the checkers and the spaces ----------------------------------------------------------------


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_checker_passes_without_warnings(env_id):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # With its render check: each of metadata["render_modes"] made from the spec.
        check_env(gym.make(env_id).unwrapped)
        check_env(gym.make(env_id, render_mode="rgb_array").unwrapped)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_passive_checker_is_silent_through_episode_ends(env_id):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gym.make(env_id, render_mode="rgb_array")  # wrapped in the PassiveEnvChecker
        base = env.unwrapped
        passive_env_checker.check_observation_space(base.observation_space)
        passive_env_checker.check_action_space(base.action_space)
        passive_env_checker.env_reset_passive_checker(base, seed=0)
        passive_env_checker.env_step_passive_checker(base, base.action_space.sample())
        passive_env_checker.env_render_passive_checker(base)
        env.reset(seed=1)
        actions = _action_stream(0, (2,))
        for _ in range(150):
            _, reward, terminated, truncated, info = env.step(next(actions))
            assert type(reward) is float
            assert type(terminated) is bool and type(truncated) is bool
            assert set(info) == INFO_KEYS | (MOVING_INFO_KEYS if env_id in MOVING_IDS else set())
            if terminated or truncated:
                env.reset()
        frame = env.render()
        env.close()
    assert [str(w.message) for w in caught] == []
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_spaces_hold_every_observation_under_random_actions(env_id):
    env = gym.make(env_id)
    assert env.action_space == spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
    space = env.observation_space
    assert isinstance(space, spaces.Box)
    assert space.shape == (obs_dim(env_id),) and space.dtype == np.float32
    assert np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))
    obs, _ = env.reset(seed=3)
    assert obs.dtype == np.float32 and space.contains(obs)
    for _ in range(20):
        obs, *_ = env.step(env.action_space.sample())
        assert obs.dtype == np.float32 and space.contains(obs)
    # Many random actions, beyond the box (the env clips), through many episode ends (25,000
    # steps hold more than 10 ends on every id).
    n = 25_000
    actions = np.random.default_rng(2024).uniform(-1.5, 1.5, (n, 2)).astype(np.float32)
    observations = np.empty((2 * n + 1, obs_dim(env_id)), dtype=np.float32)
    rewards = np.empty(n, dtype=np.float64)
    obs, _ = env.reset(seed=0)
    observations[0] = obs
    n_obs, episodes, ends = 1, 0, set()
    step = env.step
    for i in range(n):
        obs, reward, terminated, truncated, info = step(actions[i])
        observations[n_obs] = obs
        rewards[i] = reward
        n_obs += 1
        if terminated or truncated:
            ends.add(info["end_reason"])
            obs, _ = env.reset()
            observations[n_obs] = obs
            n_obs += 1
            episodes += 1
    observations = observations[:n_obs]
    assert np.isfinite(observations).all() and np.isfinite(rewards).all()
    assert (observations >= space.low).all() and (observations <= space.high).all()
    assert np.isfinite(env.unwrapped.state).all()
    assert episodes > 10 and "diverged" not in ends
    # Random actions explore: the speeds reach 1 m/s somewhere, or the plant's speed cap.
    cap = env.unwrapped.config["max_speed"]
    if cap is None:
        assert np.abs(observations[:, :2]).max() > 1.0
    else:
        assert np.hypot(*observations[:, :2].T).max() >= 0.999 * cap


# --- seeding and determinism --------------------------------------------------------------------


def _seeded_records(env_id: str, actions: np.ndarray) -> list:
    env = gym.make(env_id)
    obs, info = env.reset(seed=7)
    assert env.observation_space.contains(obs)
    return [("reset", obs, info), *continue_rollout(env, actions)]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_seeded_rollouts_are_bit_identical_across_episode_ends(env_id):
    # Biased actions end episodes early; the unseeded resets after them continue each env's
    # own generator (a new random track), equally.
    actions = _biased_actions(1, 1500)
    first = _seeded_records(env_id, actions)
    assert sum(r[0] == "step" for r in first) == len(actions)
    assert sum(r[0] == "step" and (r[3] or r[4]) for r in first) >= 2, "episode ends"
    assert_records_equal(first, _seeded_records(env_id, actions))
    # A different action stream changes the rollout (the comparison can fail).
    other = _seeded_records(env_id, _biased_actions(2, 1500))
    assert not all(
        np.array_equal(a[1], b[1]) for a, b in zip(first, other, strict=False) if a[0] == b[0]
    )
    # The same seed again starts the first rollout again, on a used env.
    env = gym.make(env_id)
    env.reset(seed=7)
    continue_rollout(env, actions[:200])
    np.testing.assert_array_equal(env.reset(seed=7)[0], first[0][1])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_a_seeded_reset_then_unseeded_resets_reproduce(env_id):
    def sequence():
        env = gym.make(env_id)
        core = env.unwrapped.core
        out = []
        for seed in (3, None, None, 5, None, 123456789):
            obs, info = env.reset(seed=seed)
            out.append((obs, core.path_positions(), core.obstacles(), info))
        return out

    a, b = sequence(), sequence()
    for (oa, pa, xa, ia), (ob, pb, xb, ib) in zip(a, b, strict=True):
        np.testing.assert_array_equal(oa, ob)
        np.testing.assert_array_equal(pa, pb)
        np.testing.assert_array_equal(xa, xb)
        _assert_info_equal(ia, ib)
    if env_id.startswith("fishenv/RandomTrack"):
        # The unseeded resets continue the stream: a new track each time.
        assert not np.array_equal(a[0][1], a[1][1])
        assert not np.array_equal(a[1][1], a[2][1])
    else:
        # Only the random tracks draw anything at reset: every seed gives the same start.
        for obs, _, _, info in a[1:]:
            np.testing.assert_array_equal(obs, a[0][0])
            _assert_info_equal(info, a[0][3])


# --- the reset/step API -------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_step_before_reset_raises_reset_needed(env_id):
    env = gym.make(env_id)
    with pytest.raises(gym.error.ResetNeeded):
        env.step(env.action_space.sample())
    raw = gym.make(env_id).unwrapped
    with pytest.raises(gym.error.ResetNeeded):
        raw.step(ZERO)
    with pytest.raises(gym.error.ResetNeeded):
        raw.core.step(ZERO)
    with pytest.raises(gym.error.ResetNeeded):
        raw.core.path_positions()
    with pytest.raises(gym.error.ResetNeeded):
        raw.core.obstacles()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_time_advances_by_dt_per_step_and_reset_rewinds_it(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    u = env.unwrapped
    assert u.time == 0.0
    assert u.dt == u.core.dt > 0
    expected = 0.0
    for k in range(1, 31):
        _, _, terminated, truncated, info = env.step(np.array([0.1, 0.0], np.float32))
        expected += u.dt
        assert u.time == expected
        assert info["time"] == u.time
        assert u.core.steps == k
        assert not (terminated or truncated)
    env.reset()
    assert u.time == 0.0 and u.core.steps == 0


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_state_is_a_read_only_float64_copy(env_id):
    env = gym.make(env_id).unwrapped
    env.reset(seed=0)
    state = env.state
    assert isinstance(state, np.ndarray)
    assert state.dtype == np.float64 and state.shape == (5,)
    with pytest.raises(AttributeError):
        env.state = np.zeros(5)
    with pytest.raises(AttributeError):
        env.time = 1.0
    before = env.state.copy()
    state[:] = 123.0  # a copy: writing into it does not touch the env
    np.testing.assert_array_equal(env.state, before)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_close_twice_is_fine(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    env.close()
    env.close()
    never_reset = gym.make(env_id)
    never_reset.close()
    never_reset.close()


def test_reset_rejects_options():
    env = gym.make("fishenv/Track-v0")
    with pytest.raises(ValueError, match="options"):
        env.reset(seed=0, options={"x": 1})


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_a_malformed_action_raises_and_changes_nothing_and_wide_ones_are_clipped(env_id):
    # Each action form is read the same on every id (test_actions.py has them all); here one
    # of each kind per id: through the wrappers and straight on the core.
    env, twin = gym.make(env_id), gym.make(env_id)
    for made in (env, twin):
        made.reset(seed=9)
        made.step(np.array([0.5, -0.25], np.float32))
    u = env.unwrapped
    state, time, steps = u.state, u.time, u.core.steps
    for bad in (np.array([np.nan, 0.0], np.float32), np.zeros(3, np.float32), "ab"):
        with pytest.raises(ValueError, match="`action`"):
            env.step(bad)
        with pytest.raises(ValueError, match="`action`"):
            u.core.step(bad)
    np.testing.assert_array_equal(u.state, state)
    assert u.time == time and u.core.steps == steps
    np.testing.assert_array_equal(u.state, twin.unwrapped.state)
    _assert_step_equal(
        env.step(np.array([100.0, -1.5], np.float32)), twin.step(np.array([1.0, -1.0], np.float32))
    )
    assert u.time == twin.unwrapped.time


# --- the spec and the step limit ----------------------------------------------------------------


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_spec_round_trips_and_remakes_the_same_env(env_id):
    spec = gym.spec(env_id)
    assert spec.id == env_id and spec.namespace == "fishenv" and spec.version == 0
    assert gym.registry[env_id] is spec
    assert spec.entry_point == "fishenv.envs:FishEnv"
    assert spec.vector_entry_point == "fishenv.vector:FishVectorEnv"
    env = gym.make(env_id)
    assert env.spec.id == env_id and env.unwrapped.core.preset == fishenv.ENV_IDS[env_id]
    assert EnvSpec.from_json(spec.to_json()) == spec
    assert EnvSpec.from_json(env.spec.to_json()) == env.spec
    text = env.spec.pprint(disable_print=True, include_entry_points=True)
    assert env_id in text and "fishenv.envs:FishEnv" in text
    # The env's spec makes the same env as its id (and as its pickled spec).
    for other in (gym.make(env.spec), gym.make(pickle.loads(pickle.dumps(env.spec)))):
        assert other.spec == env.spec
        assert other.unwrapped.config == env.unwrapped.config
        np.testing.assert_array_equal(other.reset(seed=5)[0], env.reset(seed=5)[0])
        action = np.array([0.3, -0.2], np.float32)
        _assert_step_equal(other.step(action), env.step(action))
    # A keyword given to make lands in the spec, and the spec remakes it.
    custom = gym.make(env_id, speed=0.3)
    assert custom.spec.kwargs["speed"] == 0.3
    assert gym.make(custom.spec).unwrapped.config == custom.unwrapped.config


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_spec_carries_the_envs_own_step_limit(env_id):
    env = gym.make(env_id)
    limit = env.spec.max_episode_steps
    assert type(limit) is int and limit > 0
    assert env.unwrapped.spec.max_episode_steps == limit
    # The registered spec adds no TimeLimit: the env truncates itself.
    assert gym.spec(env_id).max_episode_steps is None
    assert TimeLimit not in _wrappers(env)
    for seed in range(3):
        env.reset(seed=seed)
        if env.unwrapped.core.random_track:  # each drawn track derives its own limit
            assert limit == STEP_LIMIT_BOUND >= env.unwrapped.core.max_episode_steps
        else:
            assert env.unwrapped.core.max_episode_steps == limit
    # A given limit is the spec's: the env's own (episode_steps) or the TimeLimit's.
    assert gym.make(env_id, episode_steps=5000).spec.max_episode_steps == 5000
    assert gym.make(env_id, max_episode_steps=7).spec.max_episode_steps == 7


def test_the_spec_follows_keywords_that_change_the_derived_limit():
    env = gym.make("fishenv/SCurve-v0", dt=0.01)
    env.reset(seed=0)
    assert env.spec.max_episode_steps == env.unwrapped.core.max_episode_steps > 2605  # SCurve-v0


@pytest.mark.parametrize("n", [1, 5])
def test_episode_steps_is_the_envs_own_limit_in_make_make_vec_and_run_episode(n):
    env = gym.make("fishenv/Track-v0", episode_steps=n, **STRAIGHT_1M)
    env.reset(seed=0)
    assert env.unwrapped.core.max_episode_steps == n
    assert TimeLimit not in _wrappers(env)
    for k in range(1, n + 1):
        *_, terminated, truncated, info = env.step(ZERO)
        assert not terminated and truncated == (k == n)
        assert info["end_reason"] == ("time_limit" if k == n else "")
    episode = PurePursuit().run_episode(gym.make("fishenv/SCurve-v0", episode_steps=n), seed=0)
    assert episode["steps"] == n and episode["end_reason"] == "time_limit"
    vec = gym.make_vec("fishenv/SCurve-v0", num_envs=1, episode_steps=n)
    vec.reset(seed=0)
    flags = [vec.step(np.zeros((1, 2), np.float32))[3][0] for _ in range(n)]
    assert flags == [False] * (n - 1) + [True]
    # Above the derived limit too (CircleObstacles-v0 derives 1346).
    longer = gym.make("fishenv/CircleObstacles-v0", episode_steps=2000, lose_track_distance=1e4)
    longer.reset(seed=0)
    assert longer.unwrapped.core.max_episode_steps == 2000


def test_max_episode_steps_in_make_is_gymnasiums_time_limit_and_make_vec_passes_it_on():
    # `make` keeps `max_episode_steps` from the env (its creator never sees it): its TimeLimit
    # truncates at step n with the env's own limit and end_reason untouched.
    env = gym.make("fishenv/SCurve-v0", max_episode_steps=3)
    env.reset(seed=0)
    assert TimeLimit in _wrappers(env) and env.spec.max_episode_steps == 3
    assert env.unwrapped.core.max_episode_steps == 2605
    steps = [env.step(ZERO) for _ in range(3)]
    assert [s[3] for s in steps] == [False, False, True]
    assert not any(s[2] for s in steps) and steps[-1][4]["end_reason"] == ""
    vec = gym.make_vec("fishenv/SCurve-v0", num_envs=1, max_episode_steps=3)
    vec.reset(seed=0)
    assert [vec.step(np.zeros((1, 2), np.float32))[3][0] for _ in range(3)] == [False, False, True]


def test_a_make_from_the_spec_cuts_where_the_env_does():
    env = gym.make("fishenv/Track-v0", **STRAIGHT_1M)
    again = gym.make(env.spec)  # now with Gymnasium's TimeLimit at the env's own limit
    assert TimeLimit in _wrappers(again)
    for made in (env, again):
        made.reset(seed=0)
        steps, truncated = 0, False
        while not truncated:
            *_, terminated, truncated, info = made.step(ZERO)
            steps += 1
            assert not terminated
        assert steps == env.spec.max_episode_steps and info["end_reason"] == "time_limit"


def test_default_rollouts_reach_the_same_end_with_and_without_the_specs_time_limit():
    env = gym.make("fishenv/CircleObstacles-v0")
    wrapped = gym.make(env.spec)
    actions = np.random.default_rng(0).uniform(-0.2, 0.2, (1400, 2)).astype(np.float32)
    for made in (env, wrapped):
        made.reset(seed=0)
    for action in actions:
        a, b = env.step(action), wrapped.step(action)
        assert np.array_equal(a[0], b[0]) and a[1:4] == b[1:4]
        if a[2] or a[3]:
            assert a[4]["end_reason"] == b[4]["end_reason"] != ""
            break


# --- the wrappers any env must support ----------------------------------------------------------


def _run(env, steps=80, seed=0):
    obs, _ = env.reset(seed=seed)
    out = [(obs, 0.0, False, False, {})]
    actions = _action_stream(seed, env.action_space.shape, bias=0.0)
    for _ in range(steps):
        action, box = next(actions), env.action_space
        # Into a rescaled box (RescaleAction); as they are into [-1, 1] or ClipAction's (-inf, inf).
        if box.is_bounded() and not (np.all(box.low == -1) and np.all(box.high == 1)):
            action = (box.low + (action + 1.0) / 2.0 * (box.high - box.low)).astype(box.dtype)
        step = env.step(action)
        out.append(step)
        if step[2] or step[3]:
            env.reset()
    return out


WRAPPERS = {
    "FlattenObservation": lambda env: gym.wrappers.FlattenObservation(env),
    "NormalizeObservation": lambda env: gym.wrappers.NormalizeObservation(env),
    "ClipAction": lambda env: gym.wrappers.ClipAction(env),
    "RescaleAction": lambda env: gym.wrappers.RescaleAction(
        env, np.zeros(2, np.float32), np.full(2, 2.0, np.float32)
    ),
}


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_common_wrappers(env_id):
    plain = _run(gym.make(env_id, **SHORT))
    for name, wrap in WRAPPERS.items():
        env = wrap(gym.make(env_id, **SHORT))
        steps = _run(env)
        assert all(np.all(np.isfinite(step[0])) for step in steps), name
        if name != "NormalizeObservation":  # the others keep the env's observations
            assert all(env.observation_space.contains(step[0]) for step in steps), name
        if name in ("FlattenObservation", "ClipAction"):
            # Neither changes the numbers of a Box env with in-range float32 actions.
            for a, b in zip(steps, plain, strict=True):
                _assert_step_equal(a, b, name)
        if name == "RescaleAction":
            assert env.action_space.low.tolist() == [0.0, 0.0]
            env.reset(seed=0)
            env.step(np.array([2.0, 0.0], np.float32))  # the box's top maps to +1


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_record_episode_statistics(env_id):
    env = gym.wrappers.RecordEpisodeStatistics(gym.make(env_id, **SHORT))
    env.reset(seed=0)
    actions = _action_stream(4, (2,))
    total, length, episodes = 0.0, 0, 0
    for _ in range(200):
        _, reward, terminated, truncated, info = env.step(next(actions))
        total += reward
        length += 1
        if terminated or truncated:
            assert info["episode"]["l"] == length <= SHORT["episode_steps"]
            assert info["episode"]["r"] == pytest.approx(total, rel=1e-6, abs=1e-9)
            total, length, episodes = 0.0, 0, episodes + 1
            env.reset()
        else:
            assert "episode" not in info
    assert episodes >= 2 and len(env.return_queue) == episodes


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_time_aware_observation(env_id):
    env = TimeAwareObservation(gym.make(env_id))
    obs, _ = env.reset(seed=0)
    assert obs.shape == (obs_dim(env_id) + 1,) and obs[-1] == 0
    assert env.observation_space.contains(obs)
    obs, *_ = env.step(ZERO)
    assert obs[-1] == 1
    for _ in range(10):
        obs, *_ = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
    normalised = TimeAwareObservation(gym.make(env_id, episode_steps=40), normalize_time=True)
    normalised.reset(seed=0)
    assert normalised.step(ZERO)[0][-1] == pytest.approx(1 / 40)


# --- rendering ----------------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_render_rgb_array(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    assert isinstance(first, np.ndarray)
    assert first.dtype == np.uint8 and first.shape == (480, 480, 3)
    assert np.all(first == FISH_COLOUR, axis=-1).sum() > 20
    for _ in range(25):
        env.step(np.array([1.0, 0.2], np.float32))
    second = env.render()
    assert second.shape == (480, 480, 3) and second.dtype == np.uint8
    assert np.any(first != second, axis=-1).sum() > 50
    assert np.all(second == FISH_COLOUR, axis=-1).sum() > 20
    env.close()


def test_render_fps_follows_dt():
    assert gym.make("fishenv/SCurve-v0").metadata["render_fps"] == 50
    assert gym.make("fishenv/CircleObstacles-v0").metadata["render_fps"] == 20
    assert gym.make("fishenv/Track-v0", dt=0.1).metadata["render_fps"] == 10


def test_render_before_reset_raises_reset_needed():
    raw = FishEnv("Track", render_mode="rgb_array")
    with pytest.raises(gym.error.ResetNeeded):
        raw.render()


def test_render_without_mode_warns_and_returns_none():
    env = FishEnv("Track")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None


def test_core_render_size_is_checked():
    env = FishEnv("Track")
    env.reset(seed=0)
    frame = env.core.render(64, 32)
    assert frame.shape == (32, 64, 3) and frame.dtype == np.uint8
    with pytest.raises(ValueError, match="width"):
        env.core.render(8, 480)


@pytest.mark.parametrize("mode", ["rgb", "ansi", "", "RGB_ARRAY"])
def test_invalid_render_mode_raises(mode):
    with pytest.raises(ValueError, match="render_mode"):
        FishEnv("Track", render_mode=mode)
    # gymnasium.make warns about the unknown mode before the env rejects it.
    with (
        pytest.warns(UserWarning, match="render_mode"),
        pytest.raises(ValueError, match="render_mode"),
    ):
        gym.make("fishenv/Track-v0", render_mode=mode)


HUMAN = textwrap.dedent(
    """
    import warnings

    import gymnasium as gym
    import numpy as np

    import fishenv

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env = gym.make("fishenv/SCurve-v0", render_mode="human")
        env.reset(seed=0)
        assert caught == [], [str(w.message) for w in caught]  # check_env does this much
        for _ in range(3):
            env.step(np.zeros(2, np.float32))
        env.close()
    print(len(caught))
    print(caught[0].message if caught else "")
    """
)


@pytest.mark.parametrize(
    ("display", "reason"),
    [(None, "neither DISPLAY nor WAYLAND_DISPLAY is set"), (":99", "backend is 'agg'")],
)
def test_human_render_without_a_window_warns_once(display, reason):
    if display is None and not sys.platform.startswith("linux"):
        pytest.skip("the display check is Linux's")
    pytest.importorskip("matplotlib")
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["MPLBACKEND"] = "Agg"
    if display is not None:
        env["DISPLAY"] = display
    root = os.path.dirname(os.path.dirname(fishenv.__file__))  # the fishenv under test
    env["PYTHONPATH"] = os.pathsep.join([root, env.get("PYTHONPATH", "")])
    done = subprocess.run(
        [sys.executable, "-c", HUMAN], env=env, cwd=root, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    out = done.stdout.splitlines()
    assert out[0] == "1"
    assert 'render_mode="human" shows nothing' in out[1] and reason.lower() in out[1].lower()
    assert 'render_mode="rgb_array"' in out[1]


# --- pickling -----------------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_mid_episode_copies_continue_bit_identically(env_id):
    # A tight lost-track distance ends episodes within the run on the fixed paths too.
    env = gym.make(env_id, lose_track_distance=0.5)
    env.reset(seed=7)
    for action in _uniform_actions(37, seed=1):
        env.step(action)
    actions = _uniform_actions(400, seed=2)
    copies = {how: copier(env) for how, copier in COPIERS.items()}
    for how, clone in copies.items():
        assert clone.spec == env.spec, how
        np.testing.assert_array_equal(clone.unwrapped.state, env.unwrapped.state, err_msg=how)
    ours = continue_rollout(env, actions)
    assert sum(r[0] == "step" and (r[3] or r[4]) for r in ours) >= 2, "episodes ended"
    for how, clone in copies.items():
        assert clone.unwrapped.core is not env.unwrapped.core, how
        assert_records_equal(ours, continue_rollout(clone, actions))
        # The copy is independent: stepping it leaves the original where it was.
        before = env.unwrapped.state
        clone.step(np.ones(2, dtype=np.float32))
        np.testing.assert_array_equal(env.unwrapped.state, before, err_msg=how)


def _flat(value):
    """The leaves of nested dicts and lists."""
    if isinstance(value, dict):
        return [leaf for v in value.values() for leaf in _flat(v)]
    if isinstance(value, list):
        return [leaf for v in value for leaf in _flat(v)]
    return [value]


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_every_info_value_is_plain_and_pickles(env_id):
    env = gym.make(env_id)
    _, info = env.reset(seed=0)
    infos = [info]
    for action in _uniform_actions(300):
        *_, terminated, truncated, info = env.step(action)
        infos.append(info)
        if terminated or truncated:
            infos.append(env.reset()[1])
    for info in infos:
        for key, value in info.items():
            if key == "water":  # a reset in disturbed water: the numbers it drew
                value = _flat(value)
                assert all(isinstance(v, (float, str)) or v is None for v in value), value
                continue
            assert isinstance(value, (bool, int, float, str, np.ndarray, np.generic)), key
    again = pickle.loads(pickle.dumps(infos))
    for info, back in zip(infos, again, strict=True):
        for key in info:
            if key == "water":
                assert back[key] == info[key]
                continue
            np.testing.assert_array_equal(info[key], back[key])
