"""Behaviour at the seams between Gymnasium's wrappers, the Rust core, the agents and the
harness: step limits set through make(), seeding of Rust episodes and fresh vector envs,
clipping of wide float actions, the violation count, the harness's failure modes."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

from baselines import evaluate
from fishenv.agents import NMPC, PurePursuit


def test_the_envs_own_step_limit_through_make_and_make_vec():
    env = gym.make("fishenv/SCurve-v0", episode_steps=5)
    env.reset(seed=0)
    assert env.unwrapped.core.max_episode_steps == 5
    for _ in range(5):
        *_, terminated, truncated, info = env.step(np.zeros(2, np.float32))
    assert truncated and not terminated and info["end_reason"] == "time_limit"
    longer = gym.make("fishenv/CircleObstacles-v0", episode_steps=2000, lose_track_distance=1e4)
    longer.reset(seed=0)
    assert longer.unwrapped.core.max_episode_steps == 2000  # above the derived 1346
    episode = PurePursuit().run_episode(gym.make("fishenv/SCurve-v0", episode_steps=7), seed=0)
    assert episode["steps"] == 7 and episode["end_reason"] == "time_limit"
    # make() keeps max_episode_steps for Gymnasium's TimeLimit; make_vec passes it on.
    wrapped = gym.make("fishenv/SCurve-v0", max_episode_steps=3)
    wrapped.reset(seed=0)
    assert wrapped.unwrapped.core.max_episode_steps == 2605
    flags = [wrapped.step(np.zeros(2, np.float32))[3] for _ in range(3)]
    assert flags == [False, False, True]
    vec = gym.make_vec("fishenv/SCurve-v0", num_envs=1, max_episode_steps=3)
    vec.reset(seed=0)
    assert [vec.step(np.zeros((1, 2), np.float32))[3][0] for _ in range(3)] == [False, False, True]


def test_rust_episodes_reset_through_the_wrappers():
    a = NMPC().run_episode(gym.make("fishenv/RandomTrack-v0"), max_steps=3)
    b = NMPC().run_episode(gym.make("fishenv/RandomTrack-v0"), max_steps=3)
    assert not np.array_equal(a["states"], b["states"])  # unseeded: entropy, not seed 0
    env = gym.make("fishenv/SCurve-v0")
    PurePursuit().run_episode(env, seed=0, max_steps=4)
    env.step(np.zeros(2, np.float32))  # the wrappers saw the reset: no ResetNeeded
    with pytest.raises(ValueError, match="`max_steps`"):
        PurePursuit().run_episode(env, seed=0, max_steps=0)
    with pytest.raises(ValueError, match="`seed`"):
        PurePursuit().run_episode(env, seed=-1)


def test_fresh_vector_env_seeds_unseeded_sub_envs_apart():
    envs = gym.make_vec("fishenv/RandomTrack-v0", num_envs=3)
    obs, _ = envs.reset(seed=[None, None, 5])
    assert not np.array_equal(obs[0], obs[1])
    single = gym.make("fishenv/RandomTrack-v0")
    np.testing.assert_array_equal(obs[2], single.reset(seed=5)[0])


def test_vector_env_clips_wide_float64_actions_like_the_single_env():
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=1)
    envs.reset(seed=0)
    obs, *_ = envs.step(np.array([[1e300, -1e300]]))
    single = gym.make("fishenv/SCurve-v0")
    single.reset(seed=0)
    expected, *_ = single.step(np.array([1.0, -1.0], np.float32))
    np.testing.assert_array_equal(obs[0], expected)
    with pytest.raises(ValueError, match="`num_threads`"):
        gym.make_vec("fishenv/SCurve-v0", num_envs=1, num_threads=2**70)


def test_start_inside_the_safety_distance_is_flagged_not_counted():
    env = gym.make("fishenv/CircleObstacles-v0", start=[0, 0, 1.57, 5.0, 7.75])
    _, info = env.reset(seed=0)
    assert info["safety_violation"] and info["cost"] == 1.0
    assert info["safety_violations"] == 0
    *_, info = env.step(np.zeros(2, np.float32))
    assert info["safety_violations"] == 1


def test_harness_failure_modes(tmp_path, capsys, monkeypatch):
    with pytest.raises(SystemExit) as exc:
        evaluate.main(["--seeds", "-1", "--out", str(tmp_path)])
    assert exc.value.code == 2 and "seeds must be in" in capsys.readouterr().err
    assert evaluate.main(["--agents", "--out", str(tmp_path), "--no-plots"]) == 1
    assert "nothing to evaluate" in capsys.readouterr().err
    (tmp_path / "exploding.py").write_text("raise RuntimeError('boom')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    out = tmp_path / "out"
    code = evaluate.main(
        [
            "--agents",
            "pp",
            "--policy",
            "exploding:f",
            "--scenarios",
            "scurve",
            "--out",
            str(out),
            "--no-plots",
        ]
    )
    assert code == 1
    report = json.loads((out / "metrics.json").read_text())
    assert "RuntimeError: boom" in " ".join(report["errors"])
    assert "pp" in report["scenarios"]["scurve"]["agents"]
