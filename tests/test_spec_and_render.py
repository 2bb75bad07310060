"""The env's step limit as Gymnasium sees it (spec, TimeLimit, TimeAwareObservation) and
`render_mode="human"` without a window."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import gymnasium as gym
import numpy as np
import pytest
from _rollout import obs_dim
from gymnasium.wrappers import TimeAwareObservation, TimeLimit

import fishenv
from fishenv.agents import PurePursuit
from fishenv.envs import STEP_LIMIT_BOUND

ENV_IDS = list(fishenv.ENV_IDS)
ZERO = np.zeros(2, np.float32)
# A short straight path: at rest, the fish is truncated (not terminated) at the step limit.
SHORT = {"waypoints": [(0.0, 0.0), (1.0, 0.0)]}


def _wrappers(env: gym.Env) -> list[type]:
    kinds = []
    while isinstance(env, gym.Wrapper):
        kinds.append(type(env))
        env = env.env
    return kinds


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_spec_carries_the_envs_own_step_limit(env_id):
    env = gym.make(env_id)
    limit = env.spec.max_episode_steps
    assert type(limit) is int and limit > 0
    assert env.unwrapped.spec.max_episode_steps == limit
    # The registered spec adds no TimeLimit: the env truncates itself, as before.
    assert gym.spec(env_id).max_episode_steps is None
    assert TimeLimit not in _wrappers(env)
    for seed in range(3):
        env.reset(seed=seed)
        if env.unwrapped.core.random_track:  # each drawn track derives its own limit
            assert limit == STEP_LIMIT_BOUND >= env.unwrapped.core.max_episode_steps
        else:
            assert env.unwrapped.core.max_episode_steps == limit


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_time_aware_observation_works_on_every_id(env_id):
    env = TimeAwareObservation(gym.make(env_id))
    obs, _ = env.reset(seed=0)
    assert obs.shape == (obs_dim(env_id) + 1,) and obs[-1] == 0
    obs, *_ = env.step(ZERO)
    assert obs[-1] == 1
    assert env.observation_space.contains(obs)
    normalised = TimeAwareObservation(gym.make(env_id, episode_steps=40), normalize_time=True)
    normalised.reset(seed=0)
    assert normalised.step(ZERO)[0][-1] == pytest.approx(1 / 40)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_a_given_step_limit_is_the_specs(env_id):
    assert gym.make(env_id, episode_steps=5000).spec.max_episode_steps == 5000
    assert gym.make(env_id, max_episode_steps=7).spec.max_episode_steps == 7  # the TimeLimit's


def test_the_spec_follows_keywords_that_change_the_derived_limit():
    env = gym.make("fishenv/SCurve-v0", dt=0.01)
    env.reset(seed=0)
    assert env.spec.max_episode_steps == env.unwrapped.core.max_episode_steps > 2605  # SCurve-v0


@pytest.mark.parametrize("n", [1, 4])
def test_episode_steps_truncates_with_time_limit_at_exactly_step_n(n):
    env = gym.make("fishenv/Track-v0", episode_steps=n, **SHORT)
    env.reset(seed=0)
    for k in range(1, n + 1):
        *_, terminated, truncated, info = env.step(ZERO)
        assert not terminated and truncated == (k == n)
        assert info["end_reason"] == ("time_limit" if k == n else "")
    episode = PurePursuit().run_episode(gym.make("fishenv/SCurve-v0", episode_steps=n), seed=0)
    assert episode["steps"] == n and episode["end_reason"] == "time_limit"


def test_make_max_episode_steps_is_gymnasiums_time_limit():
    # `make` keeps `max_episode_steps` from the env (its creator never sees it): its
    # TimeLimit truncates at step n with the env's end_reason still "" (documented).
    env = gym.make("fishenv/SCurve-v0", max_episode_steps=3)
    env.reset(seed=0)
    assert TimeLimit in _wrappers(env) and env.spec.max_episode_steps == 3
    flags = [env.step(ZERO)[3] for _ in range(3)]
    assert flags == [False, False, True]


def test_a_make_from_the_spec_cuts_where_the_env_does():
    env = gym.make("fishenv/Track-v0", **SHORT)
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
