"""The harness's one policy protocol (`baselines.harness.policies`): each adapter plays the
same episode as the object it wraps, a policy's `reset` follows the env's, and a bad
`module:callable` is named."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from baselines.harness.episodes import record_policy_episode, run_episode
from baselines.harness.policies import AgentPolicy, CallablePolicy, load_policy
from fishenv.agents import DWA


def test_an_agent_policy_runs_in_rust_as_it_steps_through_the_env():
    rust = run_episode(gym.make("fishenv/CircleObstacles-v0"), AgentPolicy(DWA()), seed=0)
    stepped = record_policy_episode(
        gym.make("fishenv/CircleObstacles-v0"), AgentPolicy(DWA()), seed=0
    )
    for key in ("states", "actions", "rewards", "obstacle_distances"):
        np.testing.assert_array_equal(rust[key], stepped[key], err_msg=key)
    assert rust["end_reason"] == stepped["end_reason"] == "goal"


def test_reset_is_called_after_the_env_reset_and_before_the_first_action():
    calls = []

    class Recorder:
        def reset(self, env):
            calls.append(("reset", env.unwrapped.core.time, env.unwrapped.core.steps))

        def __call__(self, obs, env):
            calls.append(("act", env.unwrapped.core.time, env.unwrapped.core.steps))
            return np.zeros(2, np.float32)

    env = gym.make("fishenv/SCurve-v0", episode_steps=3)
    env.reset(seed=0)
    env.step(np.zeros(2, np.float32))  # mid-episode: the recorder's reset must see a new one
    record = run_episode(env, Recorder(), seed=0)
    assert record["steps"] == 3
    assert calls == [("reset", 0.0, 0), ("act", 0.0, 0), ("act", 0.02, 1), ("act", 0.04, 2)]


def test_a_callable_policy_sees_the_observation_only(tmp_path, monkeypatch):
    seen = []
    policy = CallablePolicy(lambda obs: seen.append(obs.copy()) or [0.5, 0.0], name="half")
    record = run_episode(gym.make("fishenv/SCurve-v0", episode_steps=4), policy, seed=0)
    assert policy.name == "half" and len(seen) == 4 and seen[0].shape == (29,)
    np.testing.assert_array_equal(record["actions"], [[0.5, 0.0]] * 4)
    (tmp_path / "mine.py").write_text("def straight(obs):\n    return [1.0, 0.0]\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    loaded = load_policy("mine:straight", "--policy")
    assert loaded.name == "straight" and loaded(seen[0], None) == [1.0, 0.0]


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("mine", "expected module:callable"),
        (":f", "expected module:callable"),
        ("no_such_module_here:f", "ModuleNotFoundError"),
        ("math:pi", "pi is not callable"),
    ],
)
def test_a_bad_module_callable_is_named(spec, message):
    with pytest.raises(ValueError, match=message) as exc:
        load_policy(spec, "--policy")
    assert str(exc.value).startswith(f"--policy {spec!r}: ")
