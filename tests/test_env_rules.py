"""The paper's presets and the documented observation, reward and episode-end rules,
checked with numbers. The Gymnasium contract of every id (checkers, spaces, seeding, the
reset/step API, the spec, rendering, pickling) is test_conformance_env.py's."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import fishenv
from fishenv import FishEnv

ENV_IDS = list(fishenv.ENV_IDS)
STRAIGHT = [(0.0, 0.0), (10.0, 0.0)]


def _action(ax: float, ay: float) -> np.ndarray:
    return np.array([ax, ay], dtype=np.float32)


# --------------------------------------------------------------------------- observation


def test_observation_bounds_match_the_documented_table():
    space = gym.make("fishenv/Track-v0").observation_space
    low, high = space.low, space.high
    np.testing.assert_array_equal(high[0:2], [5, 5])
    np.testing.assert_array_equal(high[2:4], [1, 1])
    np.testing.assert_array_equal(high[4:6], [5, 5])
    np.testing.assert_array_equal(high[6:16], np.full(10, 10))
    np.testing.assert_array_equal(high[16:28], [10, 10, 5, 1] * 3)
    assert high[28] == 1
    np.testing.assert_array_equal(low[:16], -high[:16])
    np.testing.assert_array_equal(low[16:28], [-10, -10, 0, 0] * 3)
    assert low[28] == 0


# --------------------------------------------------------------------------- paper presets


@pytest.mark.parametrize(
    ("env_id", "start", "dt"),
    [
        ("fishenv/SCurve-v0", [0, 0, math.pi / 2, 0, 5], 0.02),
        ("fishenv/Cloverleaf-v0", [0, 0, math.pi / 2, 10, 5], 0.02),
        ("fishenv/CircleObstacles-v0", [0, 0, math.pi / 2, 8, 5], 0.05),
    ],
)
def test_paper_presets(env_id, start, dt):
    env = gym.make(env_id)
    obs, info = env.reset(seed=0)
    u = env.unwrapped
    np.testing.assert_array_equal(u.state, np.array(start, dtype=np.float64))
    assert u.dt == dt
    assert u.core.max_acceleration == 5.0
    assert u.core.safety_distance == 0.3
    # The paper's start state lies on its reference, heading along it.
    assert abs(info["cross_track_error"]) < 1e-6
    assert info["tracking_error"] < 1e-6
    assert obs[3] == pytest.approx(1.0, abs=1e-6)  # cos(heading error)
    assert obs[2] == pytest.approx(0.0, abs=1e-6)
    np.testing.assert_array_equal(obs[0:2], [0, 0])
    assert info["end_reason"] == ""


def test_paper_paths():
    s_curve = gym.make("fishenv/SCurve-v0").unwrapped
    s_curve.reset(seed=0)
    pts = s_curve.core.path_positions()
    np.testing.assert_allclose(pts[0], [0, 5], atol=1e-9)
    np.testing.assert_allclose(pts[-1], [10, 1.5], atol=1e-9)
    assert s_curve.core.path_info()[1] is False

    clover = gym.make("fishenv/Cloverleaf-v0").unwrapped
    clover.reset(seed=0)
    assert np.min(np.hypot(*(clover.core.path_positions() - [10, 5]).T)) < 1e-6
    assert clover.core.path_info()[1] is True

    circle = gym.make("fishenv/CircleObstacles-v0").unwrapped
    circle.reset(seed=0)
    pts = circle.core.path_positions()
    np.testing.assert_allclose(np.hypot(*(pts - [5, 5]).T), 3.0, atol=1e-3)
    length, closed = circle.core.path_info()
    assert closed is True
    assert length == pytest.approx(2 * math.pi * 3, rel=1e-3)


def test_circle_obstacles_preset():
    env = gym.make("fishenv/CircleObstacles-v0")
    obs, info = env.reset(seed=0)
    u = env.unwrapped
    np.testing.assert_array_equal(
        u.core.obstacles(), [[5.0, 8.0, 0.2], [2.0, 5.0, 0.2], [5.0, 2.0, 0.2]]
    )
    assert u.core.safety_distance == 0.3
    np.testing.assert_allclose(info["obstacle_distances"], [math.sqrt(18), 6.0, math.sqrt(18)])
    # Nearest first, in the body frame (x forward = +Y world, y left = -X world).
    np.testing.assert_allclose(obs[16:28], [3, 3, 0.2, 1, -3, 3, 0.2, 1, 0, 6, 0.2, 1], atol=1e-6)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_info_obstacle_distances_are_euclidean(env_id):
    env = gym.make(env_id)
    obs, info = env.reset(seed=5)
    u = env.unwrapped
    rng = np.random.default_rng(1)
    for _ in range(100):
        obstacles = u.core.obstacles()
        dist = info["obstacle_distances"]
        # One slot per obstacle the scenario can have (random tracks: up to 3), +inf if unused,
        # so every episode's info has the same shape (vector envs stack it).
        slots = 3 if "RandomTrack" in env_id else len(obstacles)
        assert dist.shape == (slots,)
        expected = np.hypot(obstacles[:, 0] - u.state[3], obstacles[:, 1] - u.state[4])
        np.testing.assert_allclose(dist[: len(obstacles)], expected, rtol=1e-12, atol=1e-12)
        assert np.all(np.isposinf(dist[len(obstacles) :]))
        assert isinstance(info["tracking_error"], float)
        assert isinstance(info["cross_track_error"], float)
        assert isinstance(info["end_reason"], str)
        assert info["end_reason"] in ("", "collision", "goal", "lost_track", "time_limit")
        present = obs[19:28:4]
        assert present.sum() == min(3, len(obstacles))
        obs, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        if terminated or truncated:
            assert info["end_reason"] != ""
            obs, info = env.reset()
        else:
            assert info["end_reason"] == ""


def test_track_without_obstacles_pads_the_obstacle_block():
    env = gym.make("fishenv/Track-v0")
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(obs[16:28], [10, 0, 0, 0] * 3)
    assert info["obstacle_distances"].shape == (0,)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_observation_matches_state_and_info(env_id):
    # Without measurement noise (RandomTrackCurrents has some), the observation is of the
    # true state.
    env = gym.make(env_id, observation_noise=[0, 0, 0])
    env.reset(seed=2)
    u = env.unwrapped
    for _ in range(40):
        obs, _, terminated, truncated, info = env.step(_action(0.6, 0.1))
        if terminated or truncated:
            break
        assert obs[0] == np.float32(np.clip(u.state[0], -5, 5))
        assert obs[1] == np.float32(np.clip(u.state[1], -5, 5))
        assert obs[4] == np.float32(np.clip(info["cross_track_error"], -5, 5))
        assert obs[5] == np.float32(np.clip(info["along_track_error"], -5, 5))
        assert obs[2] ** 2 + obs[3] ** 2 == pytest.approx(1.0, abs=1e-6)
        length = u.core.path_info()[0]
        assert obs[28] == np.float32(np.clip(info["progress"] / length, 0, 1))


def test_lookahead_points_are_reference_in_body_frame():
    env = FishEnv("Track", waypoints=STRAIGHT)
    env.reset(seed=0)
    for _ in range(30):
        obs, *_ = env.step(_action(0.3, 0.0))
    x, y = env.state[3], env.state[4]
    for k in range(1, 6):
        rx, ry, _ = env.core.reference(env.time + 0.4 * k)
        # heading 0 on the straight x-axis path: body frame = world frame shifted
        assert obs[6 + 2 * (k - 1)] == pytest.approx(rx - x, abs=1e-5)
        assert obs[7 + 2 * (k - 1)] == pytest.approx(ry - y, abs=1e-5)


def test_reference_timing_ramps_from_rest():
    env = FishEnv("Track", waypoints=STRAIGHT, speed=0.5, speed_ramp=0.5)
    env.reset(seed=0)
    # s(t) = a t²/2 until t = v/a = 1 s, then v²/(2a) + v (t - v/a), clamped at the length.
    for t, s in [(0.0, 0.0), (0.5, 0.0625), (1.0, 0.25), (3.0, 1.25), (10.0, 4.75)]:
        rx, ry, s_ref = env.core.reference(t)
        assert s_ref == pytest.approx(s, abs=1e-9)
        assert (rx, ry) == pytest.approx((s, 0.0), abs=1e-9)
    assert env.core.reference(1000.0)[2] == pytest.approx(10.0)
    # Default horizon: 1.5 × the reference's duration plus 10 s.
    duration = 1.0 + (10.0 - 0.25) / 0.5
    assert env.core.max_episode_steps == math.ceil((1.5 * duration + 10.0) / 0.05)


# --------------------------------------------------------------------------- reward and episode end


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_reward_is_the_sum_of_its_terms(env_id):
    env = gym.make(env_id)
    _, info = env.reset(seed=4)
    assert all(info[f"reward_{k}"] == 0.0 for k in ("tracking", "effort", "obstacle", "progress"))
    rng = np.random.default_rng(4)
    previous_progress = info["progress"]
    for _ in range(300):
        action = rng.uniform(-1, 1, 2).astype(np.float32)
        _, reward, terminated, truncated, info = env.step(action)
        total = (
            info["reward_tracking"]
            + info["reward_effort"]
            + info["reward_obstacle"]
            + info["reward_progress"]
            + info["reward_terminal"]
        )
        assert reward == total
        assert info["reward_tracking"] == -1.0 * info["tracking_error"] * info["tracking_error"]
        effort = float(np.sum(np.clip(action.astype(np.float64), -1, 1) ** 2))
        assert info["reward_effort"] == pytest.approx(-0.01 * effort, rel=1e-12, abs=1e-15)
        assert info["reward_progress"] == pytest.approx(
            info["progress"] - previous_progress, abs=1e-9
        )
        previous_progress = info["progress"]
        if terminated or truncated:
            _, info = env.reset()
            previous_progress = info["progress"]


def test_obstacle_reward_is_eq_19():
    env = gym.make("fishenv/CircleObstacles-v0")
    env.reset(seed=0)
    u = env.unwrapped
    for _ in range(60):
        _, _, terminated, truncated, info = env.step(_action(0.5, 0.1))
        u_, v_ = u.state[0], u.state[1]
        d = info["obstacle_distances"]
        expected = -0.1 * float(np.sum(1.0 * (u_**2 + v_**2) / (d**2 + 0.01)))
        assert info["reward_obstacle"] == pytest.approx(expected, rel=1e-12, abs=1e-15)
        if terminated or truncated:
            break
    assert info["reward_obstacle"] < 0


@pytest.mark.parametrize("env_id", ["fishenv/CircleObstacles-v0", "fishenv/RandomTrack-v0"])
def test_cost_flags_safety_distance(env_id):
    env = gym.make(env_id, safety_distance=2.5)
    _, info = env.reset(seed=0)
    safety = env.unwrapped.core.safety_distance
    assert safety == 2.5
    rng = np.random.default_rng(0)
    seen = set()

    def check(info, count, at_reset=False):
        d = info["obstacle_distances"]
        violated = bool(d.size and d.min() < safety)
        seen.add(violated)
        assert info["cost"] == (1.0 if violated else 0.0)
        assert info["safety_violation"] is violated
        # The count is of steps: the start state is flagged but not counted.
        count = 0 if at_reset else count + violated
        assert info["safety_violations"] == count
        return count

    count = check(info, 0, at_reset=True)
    for _ in range(600):
        _, _, terminated, truncated, info = env.step(rng.uniform(-1, 1, 2).astype(np.float32))
        count = check(info, count)
        if terminated or truncated:
            _, info = env.reset()
            count = check(info, 0, at_reset=True)
    assert seen == {True, False}


def test_random_obstacles_keep_clear_of_the_start():
    env = gym.make("fishenv/RandomTrack-v0")
    counts = set()
    for seed in range(60):
        _, info = env.reset(seed=seed)
        obstacles = env.unwrapped.core.obstacles()
        counts.add(len(obstacles))
        assert len(obstacles) <= 3
        if len(obstacles):
            assert np.all((obstacles[:, 2] >= 0.1) & (obstacles[:, 2] <= 0.3))
            near = info["obstacle_distances"][: len(obstacles)]
            assert np.all(near > 1.5 + obstacles[:, 2])
        assert info["cost"] == 0.0 and info["safety_violations"] == 0
    assert counts == {0, 1, 2, 3}


def _straight_with_obstacle(**kw):
    return FishEnv("Track", waypoints=STRAIGHT, obstacles=[(3.0, 0.0, 0.2)], **kw)


def test_collision_terminates():
    env = _straight_with_obstacle(safety_distance=1.0)
    obs, info = env.reset(seed=0)
    np.testing.assert_array_equal(env.state, [0, 0, 0, 0, 0])
    assert obs[16:20] == pytest.approx([3.0, 0.0, 0.2, 1.0])
    violations = 0
    for _ in range(400):
        obs, reward, terminated, truncated, info = env.step(_action(0.2, 0.0))
        assert env.state[2] == 0.0 and env.state[4] == 0.0  # straight along +X
        d = info["obstacle_distances"][0]
        assert d == pytest.approx(abs(3.0 - env.state[3]), abs=1e-12)
        violations += d < 1.0
        assert info["safety_violations"] == violations
        if terminated or truncated:
            break
    assert terminated and not truncated
    assert info["end_reason"] == "collision"
    assert info["obstacle_distances"][0] < 0.2
    assert info["cost"] == 1.0
    assert violations >= 2
    assert info["reward_terminal"] == -10.0
    assert reward < -10.0 + 1.0


def test_collision_uses_body_radius():
    env = _straight_with_obstacle(body_radius=0.5)
    env.reset(seed=0)
    for _ in range(400):
        _, _, terminated, truncated, info = env.step(_action(0.2, 0.0))
        if terminated or truncated:
            break
    assert info["end_reason"] == "collision"
    assert 0.2 <= info["obstacle_distances"][0] < 0.7


def test_collision_penalty_is_configurable():
    env = _straight_with_obstacle(collision_penalty=3.5)
    env.reset(seed=0)
    for _ in range(400):
        _, _, terminated, _, info = env.step(_action(0.2, 0.0))
        if terminated:
            break
    assert info["end_reason"] == "collision"
    assert info["reward_terminal"] == -3.5


def test_goal_reached_by_scripted_policy():
    env = gym.make("fishenv/Track-v0", waypoints=[(0.0, 0.0), (2.0, 0.0)])
    env.reset(seed=0)
    u = env.unwrapped
    length, closed = u.core.path_info()
    assert length == pytest.approx(2.0) and closed is False
    steps = 0
    while True:
        action = _action(0.2, 0.0) if steps < 20 else _action(0.0, 0.0)
        obs, reward, terminated, truncated, info = env.step(action)
        steps += 1
        if terminated or truncated:
            break
        assert steps < 200
    assert terminated and not truncated
    assert info["end_reason"] == "goal"
    assert info["reward_terminal"] == 5.0
    assert info["progress"] >= 2.0 - 0.1
    assert u.state[3] >= 1.9
    assert obs[28] == pytest.approx(info["progress"] / length, abs=1e-6)
    # 1 m/s after 1 s of 1 m/s², covering 0.5 m; then 1.4 m at 1 m/s.
    assert 45 <= steps <= 50


def test_lost_track_terminates_with_signed_cross_track_error():
    for heading, sign in [(math.pi / 2, 1.0), (-math.pi / 2, -1.0)]:
        env = FishEnv("Track", waypoints=STRAIGHT, start=[0, 0, heading, 2.0, 0])
        env.reset(seed=0)
        for _ in range(400):
            obs, _, terminated, truncated, info = env.step(_action(0.4, 0.0))
            if terminated or truncated:
                break
            assert sign * info["cross_track_error"] <= 3.0
            assert np.sign(obs[4]) == sign or obs[4] == 0
        assert terminated and not truncated
        assert info["end_reason"] == "lost_track"
        assert sign * info["cross_track_error"] > 3.0
        assert obs[4] == np.float32(np.clip(info["cross_track_error"], -5, 5))
        assert info["reward_terminal"] == -10.0


def test_truncated_at_max_episode_steps_in_the_core():
    env = FishEnv("Track", max_episode_steps=5)
    env.reset(seed=0)
    assert env.core.max_episode_steps == 5
    for k in range(1, 6):
        _, reward, terminated, truncated, info = env.step(_action(0.0, 0.0))
        assert not terminated
        assert truncated == (k == 5)
        assert info["end_reason"] == ("time_limit" if k == 5 else "")
        assert info["reward_terminal"] == 0.0


def test_default_horizon_truncates_at_rest():
    env = FishEnv("Track", waypoints=[(0.0, 0.0), (1.0, 0.0)])
    env.reset(seed=0)
    n = env.core.max_episode_steps
    steps, truncated = 0, False
    while not truncated and steps <= n:
        _, _, terminated, truncated, info = env.step(_action(0.0, 0.0))
        steps += 1
        assert not terminated
    assert steps == n
    assert info["end_reason"] == "time_limit"


def test_along_track_error_is_positive_ahead_of_the_reference():
    env = FishEnv("Track", waypoints=STRAIGHT, start=[0, 0, 0, 1.5, 0])
    obs, info = env.reset(seed=0)
    assert info["along_track_error"] == pytest.approx(1.5, abs=1e-9)
    assert info["progress"] == pytest.approx(1.5, abs=1e-9)
    assert info["tracking_error"] == pytest.approx(1.5, abs=1e-9)
    assert obs[5] == pytest.approx(1.5, abs=1e-6)
    assert obs[28] == pytest.approx(0.15, abs=1e-6)
    behind = FishEnv("Track", waypoints=STRAIGHT, start=[0, 0, 0, 0, 0])
    behind.reset(seed=0)
    for _ in range(60):  # at rest while the reference moves on
        obs, _, _, _, info = behind.step(_action(0.0, 0.0))
    assert info["along_track_error"] < -0.5
    assert obs[5] == np.float32(info["along_track_error"])


# --------------------------------------------------------------------------- package surface


def test_package_surface():
    from importlib.metadata import version

    assert fishenv.__version__ == version("fishenv")
    assert issubclass(fishenv.InternalError, fishenv.FishenvError)
    assert issubclass(fishenv.FishenvError, Exception)
    assert fishenv._core.OBS_DIM == 29
    assert set(fishenv.ENV_IDS) <= set(gym.registry)
    for env_id, preset in fishenv.ENV_IDS.items():
        env = gym.make(env_id)
        assert env.unwrapped.core.preset == preset
        assert env.unwrapped.core.random_track is preset.startswith("RandomTrack")
        assert env.spec.id == env_id


def test_start_inside_the_safety_distance_is_flagged_not_counted():
    env = gym.make("fishenv/CircleObstacles-v0", start=[0, 0, 1.57, 5.0, 7.75])
    _, info = env.reset(seed=0)
    assert info["safety_violation"] and info["cost"] == 1.0
    assert info["safety_violations"] == 0
    *_, info = env.step(np.zeros(2, np.float32))
    assert info["safety_violations"] == 1
