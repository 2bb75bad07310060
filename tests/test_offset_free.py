"""Offset-free NMPC (`current_model="estimated"`) on the env's own plant with water currents,
damping, actuator lag and turbulence: it tracks and keeps clear as the paper's NMPC does in
calm water; the default ("none") stays the paper's controller (test_golden holds it bit for
bit). The Rust tests (rust/tests/currents.rs) check the same on a plant simulated there.
"""

from __future__ import annotations

import functools
import math
import pickle

import gymnasium as gym
import numpy as np
import pytest

from fishenv.agents import DWA, NMPC, nmpc_keys

DIRECTIONS = [k * math.pi / 4 for k in range(8)]
#: The first direction in the fast lane, the other seven in the slow one (`pytest -m slow`).
SOME_DIRECTIONS = [DIRECTIONS[0]] + [
    pytest.param(d, marks=pytest.mark.slow) for d in DIRECTIONS[1:]
]


def uniform(speed: float, direction: float) -> list[dict]:
    return [{"kind": "uniform", "speed": speed, "direction": direction}]


def episode(env_id: str, agent, seed: int = 0, **config) -> dict:
    env = gym.make(env_id, **config)
    return agent.run_episode(env, seed=seed)


@pytest.mark.parametrize("direction", DIRECTIONS)
def test_s_curve_within_5_cm_in_a_current(direction):
    agent = NMPC(current_model="estimated")
    e = episode("fishenv/SCurve-v0", agent, current=uniform(0.2, direction))
    worst = np.abs(e["cross_track_error"]).max()
    assert e["end_reason"] == "goal"
    assert worst <= 0.05, f"max |cross-track| {worst:.4f} m"
    expected = 0.2 * np.array([math.cos(direction), math.sin(direction)])
    assert np.allclose(agent.current_estimate, expected, atol=0.02), agent.current_estimate


@pytest.mark.parametrize("direction", SOME_DIRECTIONS)
def test_cloverleaf_within_8_cm_in_a_current(direction):
    e = episode(
        "fishenv/Cloverleaf-v0", NMPC(current_model="estimated"), current=uniform(0.2, direction)
    )
    worst = np.abs(e["cross_track_error"]).max()
    assert e["end_reason"] == "goal"
    assert worst <= 0.08, f"max |cross-track| {worst:.4f} m"


@functools.cache
def _calm_circle_peak_tracking_error() -> float:
    calm = NMPC().run_episode(gym.make("fishenv/CircleObstacles-v0"), seed=0)
    return float(np.max(calm["tracking_error"]))


@pytest.mark.parametrize("direction", SOME_DIRECTIONS)
def test_circle_obstacles_kept_clear_in_a_current(direction):
    e = episode(
        "fishenv/CircleObstacles-v0",
        NMPC(current_model="estimated"),
        current=uniform(0.2, direction),
    )
    assert e["end_reason"] == "goal"
    closest = np.min(e["obstacle_distances"])
    assert closest >= 0.3, f"closest centre distance {closest:.4f} m"
    deviation = np.abs(e["cross_track_error"]).max()
    assert deviation <= 0.6, f"max |cross-track| {deviation:.4f} m"
    # The time-indexed tracking error cannot meet 0.6 m: the paper's NMPC in calm water peaks
    # at 0.749 m (it falls behind the reference while passing an obstacle); held to that.
    assert np.max(e["tracking_error"]) <= _calm_circle_peak_tracking_error()


def test_a_cross_current_leaves_no_offset_on_a_straight_track():
    config = {"waypoints": [[0, 0], [20, 0]], "current": uniform(0.3, math.pi / 2)}
    means = {}
    for model in ["none", "estimated", "oracle"]:
        e = episode("fishenv/Track-v0", NMPC(current_model=model), **config)
        cte = np.abs(e["cross_track_error"])
        means[model] = cte[len(cte) // 2 :].mean()
    assert means["estimated"] <= 0.005, means
    assert means["estimated"] < means["none"], means
    assert means["oracle"] < means["none"], means


@pytest.mark.slow  # 20 closed-loop episodes
def test_no_collision_in_turbulence_with_damping_and_lag():
    config = {
        "current": [{"kind": "gauss_markov", "intensity": 0.1, "time_constant": 2.0}],
        "damping": [0.1, 0.3],
        "actuator_lag": 0.05,
    }
    ends, closest = [], []
    for seed in range(20):
        e = episode("fishenv/CircleObstacles-v0", NMPC(current_model="estimated"), seed, **config)
        ends.append(e["end_reason"])
        closest.append(np.min(e["obstacle_distances"]))
    assert "collision" not in ends, ends
    # The default margin (0.02 m) lets the turbulence into the safety distance (measured:
    # closest 0.249 m); the margin its bound calls for holds it.
    assert min(closest) < 0.3
    assert min(closest) > 0.2


@pytest.mark.slow  # 20 closed-loop episodes
def test_a_margin_from_the_disturbance_bound_holds_the_safety_distance_in_turbulence():
    """Turbulence of std σ and correlation time τ changes the current over the horizon
    H = Np T by a std of σ √(1 − e^(−2H/τ)) = 0.063 m/s (σ 0.1 m/s, τ 2 s, H 0.5 s), which
    the constant-current prediction misses: a drift of about H/2 times it, 0.016 m (1σ) per
    axis, 0.047 m at 3σ; the 50 ms lag adds its own share. With the speed limited to twice the
    reference, a clearance margin of 0.07 m keeps every step outside the 0.3 m safety
    distance over the 20 seeds (measured closest: 0.306 m; 0.292 m with a 0.05 m margin)."""
    config = {
        "current": [{"kind": "gauss_markov", "intensity": 0.1, "time_constant": 2.0}],
        "damping": [0.1, 0.3],
        "actuator_lag": 0.05,
        # The disturbed scenarios' speed limit (2x the reference): without it NMPC dodges at
        # up to 2.4 m/s, where the lag's share of the miss grows with the speed.
        "max_speed": 1.0,
    }
    for seed in range(20):
        agent = NMPC(current_model="estimated", clearance_margin=0.07)
        e = episode("fishenv/CircleObstacles-v0", agent, seed, **config)
        assert e["end_reason"] == "goal", (seed, e["end_reason"])
        assert not e["safety_violation"].any(), (seed, np.min(e["obstacle_distances"]))


def test_observation_noise_is_absorbed():
    config = {"current": uniform(0.2, 1.0), "observation_noise": [0.01, 0.0, 0.0]}
    e = episode("fishenv/SCurve-v0", NMPC(current_model="estimated"), **config)
    assert e["end_reason"] == "goal"
    assert np.abs(e["cross_track_error"]).max() <= 0.08


def test_estimate_survives_pickling_and_reset_clears_it():
    env = gym.make("fishenv/SCurve-v0", current=uniform(0.2, 2.0))
    env.reset(seed=0)
    agent = NMPC(current_model="estimated")
    agent.reset(env)
    for _ in range(100):
        env.step(agent.act(env))
    estimate = agent.current_estimate
    assert math.hypot(*estimate) > 0.1
    copy = pickle.loads(pickle.dumps(agent))
    assert copy.current_estimate == estimate
    assert copy.last_solve["current_estimate"] == agent.last_solve["current_estimate"]
    np.testing.assert_array_equal(copy.act(env), agent.act(env))
    env.reset(seed=1)
    agent.reset(env)
    assert agent.current_estimate == (0.0, 0.0)


def test_oracle_uses_the_true_current_and_none_reports_zero():
    env = gym.make("fishenv/SCurve-v0", current=uniform(0.2, 0.5))
    env.reset(seed=0)
    oracle, none = NMPC(current_model="oracle"), NMPC()
    oracle.reset(env)
    none.reset(env)
    oracle.act(env)
    none.act(env)
    assert np.allclose(oracle.current_estimate, [0.2 * math.cos(0.5), 0.2 * math.sin(0.5)])
    assert none.current_estimate == (0.0, 0.0)
    assert none.last_solve["bias"] == (0.0, 0.0)


def test_the_predicted_speed_keeps_the_plants_bound():
    env = gym.make("fishenv/SCurve-v0", max_speed=0.45, current=uniform(0.2, 1.0))
    env.reset(seed=0)
    agent = NMPC(current_model="estimated")
    agent.reset(env)
    worst = 0.0
    for _ in range(400):
        env.step(agent.act(env))
        plan = agent.predicted_trajectory
        worst = max(worst, float(np.hypot(plan[:, 0], plan[:, 1]).max()))
        assert agent.last_solve["speed_slack"] <= 1e-3
    assert worst <= 0.45 + 1e-3, worst


def test_dwa_with_a_current_model_keeps_clear():
    e = episode(
        "fishenv/CircleObstacles-v0", DWA(current_model="estimated"), current=uniform(0.2, 0.0)
    )
    assert e["end_reason"] != "collision"


def test_keywords_are_described_and_checked():
    keys = nmpc_keys()
    assert keys["current_model"]["choices"] == ["none", "estimated", "oracle"]
    assert keys["current_model"]["default"] == "none"
    with pytest.raises(ValueError, match="current_model"):
        NMPC(current_model="sometimes")
    with pytest.raises(ValueError, match="estimator_position_noise"):
        NMPC(estimator_position_noise=-0.1)


@pytest.mark.parametrize(
    "env_id",
    [
        "fishenv/SCurve-v0",
        pytest.param("fishenv/CircleObstacles-v0", marks=pytest.mark.slow),
        "fishenv/Track-v0",
    ],
)
def test_in_calm_water_every_current_model_is_the_papers_controller(env_id):
    # The innovation is exactly zero in calm water (the estimator predicts with the model and
    # the float32 action the env applies), so the estimate stays exactly zero and the model's
    # own code runs: the actions are bit for bit the default's.
    nominal = NMPC().run_episode(gym.make(env_id), seed=0)["actions"]
    dwa = DWA().run_episode(gym.make(env_id), seed=0)["actions"]
    for model in ["estimated", "oracle"]:
        actions = NMPC(current_model=model).run_episode(gym.make(env_id), seed=0)["actions"]
        np.testing.assert_array_equal(actions, nominal)
        actions = DWA(current_model=model).run_episode(gym.make(env_id), seed=0)["actions"]
        np.testing.assert_array_equal(actions, dwa)
