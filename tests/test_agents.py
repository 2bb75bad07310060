"""The reference agents' Python API: NMPC on the paper's presets, errors, determinism, the
equality of a Rust episode with the same episode stepped through gymnasium.make, and Rust
episodes seeded and reset through Gymnasium's wrappers."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from baselines.harness.episodes import record_policy_episode
from fishenv.agents import NMPC, PurePursuit, nmpc_keys

PAPER_IDS = ["fishenv/SCurve-v0", "fishenv/Cloverleaf-v0", "fishenv/CircleObstacles-v0"]


def python_episode(env_id: str, agent: NMPC, seed: int) -> dict[str, np.ndarray]:
    env = gym.make(env_id)
    env.reset(seed=seed)
    agent.reset(env)

    def act(_obs, e):
        """The agent's action, checked before the env sees it."""
        action = agent.act(e)
        assert action.dtype == np.float32 and action.shape == (2,)
        assert e.action_space.contains(action)
        return action

    # Recorded as the harness records any policy stepped through gymnasium.make.
    return record_policy_episode(env, act, seed)


@pytest.mark.parametrize("qp_solver", ["clarabel", "active_set"])
@pytest.mark.parametrize("env_id", PAPER_IDS)
def test_rust_episode_equals_the_gymnasium_loop_bit_for_bit(env_id, qp_solver):
    rust = NMPC(qp_solver=qp_solver).run_episode(gym.make(env_id), seed=0)
    python = python_episode(env_id, NMPC(qp_solver=qp_solver), seed=0)
    np.testing.assert_array_equal(rust["states"], python["states"])
    np.testing.assert_array_equal(rust["rewards"], python["rewards"])
    assert rust["end_reason"] == python["end_reason"] == "goal"


@pytest.mark.parametrize(
    ("env_id", "max_cross_track"),
    [
        ("fishenv/SCurve-v0", 0.05),
        ("fishenv/Cloverleaf-v0", 0.08),
        ("fishenv/CircleObstacles-v0", 0.6),
    ],
)
def test_nmpc_reaches_the_goal_within_its_cross_track_bound_on_the_paper_presets(
    env_id, max_cross_track
):
    episode = NMPC().run_episode(gym.make(env_id), seed=0)
    assert episode["end_reason"] == "goal"
    assert np.abs(episode["cross_track_error"]).max() <= max_cross_track
    assert not episode["fallbacks"].any()
    distances = episode["obstacle_distances"]
    if distances.shape[1]:
        closest = distances.min(axis=0)
        assert np.all((closest >= 0.3) & (closest <= 0.4)), closest
        assert not episode["safety_violation"].any()


def test_paper_horizons_are_adopted_per_scenario():
    for env_id, expected in [
        ("fishenv/SCurve-v0", (5, 3, 0.02)),
        ("fishenv/CircleObstacles-v0", (10, 3, 0.05)),
    ]:
        env = gym.make(env_id)
        env.reset(seed=0)
        agent = NMPC()
        assert agent.horizons is None
        agent.reset(env)
        assert agent.horizons == pytest.approx(expected)
    agent = NMPC(prediction_horizon=8, control_horizon=2, dt=0.04)
    env = gym.make("fishenv/SCurve-v0")
    env.reset(seed=0)
    agent.reset(env)
    assert agent.horizons == pytest.approx((8, 2, 0.04))


def test_last_solve_and_prediction_after_act():
    env = gym.make("fishenv/CircleObstacles-v0")
    env.reset(seed=0)
    agent = NMPC()
    agent.reset(env)
    assert agent.last_solve["status"] == "not_run"
    assert agent.predicted_trajectory.shape == (0, 5)
    agent.act(env)
    report = agent.last_solve
    assert report["status"] == "solved" and report["fallback"] is False
    assert 1 <= report["sqp_iterations"] <= 3 and report["qp_iterations"] >= 1
    assert 0 < report["solve_time"] < 1.0
    assert report["max_slack"] >= 0
    prediction = agent.predicted_trajectory
    assert prediction.shape == (11, 5)
    np.testing.assert_array_equal(prediction[0], env.unwrapped.state)


def test_qp_iteration_limit_falls_back_and_says_so():
    env = gym.make("fishenv/SCurve-v0")
    env.reset(seed=0)
    agent = NMPC(qp_max_iterations=1)
    agent.reset(env)
    statuses = []
    for _ in range(20):
        action = agent.act(env)
        assert np.all(np.isfinite(action)) and np.all(np.abs(action) <= 1)
        statuses.append(agent.last_solve["status"])
        assert agent.last_solve["fallback"] is True
        env.step(action)
    assert statuses[0] == "fallback_safe_action"
    assert set(statuses[1:]) == {"fallback_shifted_plan"}


def test_bad_use_raises_clear_errors():
    with pytest.raises(ValueError, match="unknown NMPC keyword `horizon`"):
        NMPC(horizon=3)
    with pytest.raises(ValueError, match="`control_horizon`"):
        NMPC(prediction_horizon=2, control_horizon=5)
    with pytest.raises(ValueError, match="`position_weight`"):
        NMPC(position_weight=float("nan"))
    with pytest.raises(TypeError, match="`sqp_iterations`"):
        NMPC(sqp_iterations=1.5)
    with pytest.raises(ValueError, match='`qp_solver`.*"clarabel" or "active_set"'):
        NMPC(qp_solver="osqp")
    with pytest.raises(TypeError, match="`qp_solver`"):
        NMPC(qp_solver=1)
    with pytest.raises(TypeError, match="fishenv environment"):
        NMPC().reset(gym.make("CartPole-v1"))
    env = gym.make("fishenv/SCurve-v0")
    with pytest.raises(gym.error.ResetNeeded):
        NMPC().reset(env)
    env.reset(seed=0)
    with pytest.raises(gym.error.ResetNeeded, match="agent.reset"):
        NMPC().act(env)
    assert "prediction_horizon" in nmpc_keys()


@pytest.mark.slow  # 8 closed-loop NMPC episodes
def test_random_tracks_with_obstacles_keep_clear():
    collisions, violations = 0, 0
    for seed in range(8):
        env = gym.make("fishenv/RandomTrack-v0", obstacle_count=(2, 3))
        episode = NMPC().run_episode(env, seed=seed)
        collisions += episode["end_reason"] == "collision"
        violations += int(episode["safety_violation"].any())
        assert episode["end_reason"] in ("goal", "time_limit")
    assert collisions == 0 and violations == 0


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
