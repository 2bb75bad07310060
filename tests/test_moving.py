"""Moving obstacles and limited sensing from Python: the `obstacles` dicts and their errors,
where `info` puts the obstacles, the obstacle velocities in the observation, the sensing
range, the vector env and the frames, and NMPC on the moving ids (the issue's criteria)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import fishenv
from fishenv.agents import DWA, NMPC

TRAIL_COLOUR = np.array([170, 170, 175], dtype=np.uint8)
STRAIGHT = [(0.0, 0.0), (5.0, 0.0), (10.0, 0.0)]


def _straight(*obstacles, **kwargs) -> gym.Env:
    return gym.make("fishenv/Track-v0", waypoints=STRAIGHT, obstacles=list(obstacles), **kwargs)


def test_the_config_round_trips_static_rows_and_moving_dicts():
    obstacles = [
        [2.0, 1.0, 0.3],
        {"position": [4.0, 0.5], "radius": 0.2, "velocity": [0.0, -0.1]},
        {"position": [6.0, 0.0], "radius": 0.2, "velocity": [0.1, 0.2], "bounds": [5, -1, 7, 1]},
        {"waypoints": [[8.0, 1.0], [8.0, -1.0]], "speed": 0.3, "radius": 0.25, "loop": True},
    ]
    env = _straight(*obstacles)
    config = env.unwrapped.core.config()
    assert config["obstacles"][0] == [2.0, 1.0, 0.3]
    assert config["obstacles"][2]["bounds"] == [5.0, -1.0, 7.0, 1.0]
    assert config["obstacles"][3] == {
        "waypoints": [[8.0, 1.0], [8.0, -1.0]],
        "speed": 0.3,
        "radius": 0.25,
        "loop": True,
    }
    again = gym.make("fishenv/Track-v0", **config)
    assert again.unwrapped.core.config() == config
    # A dict at rest is a row again.
    at_rest = _straight({"position": [3.0, 0.0], "radius": 0.2})
    assert at_rest.unwrapped.core.config()["obstacles"] == [[3.0, 0.0, 0.2]]


@pytest.mark.parametrize(
    ("obstacle", "error", "names"),
    [
        ({"position": [1, 1]}, ValueError, "obstacles[0].radius"),
        ({"position": [1, 1], "radius": 0.2, "colour": 1}, ValueError, "obstacles[0].colour"),
        ({"position": [1, 1], "radius": 0.2, "velocity": [1]}, ValueError, "velocity"),
        ({"position": [1, 1], "radius": 0.2, "velocity": "fast"}, TypeError, "velocity"),
        (
            {"position": [1, 1], "radius": 0.2, "velocity": [0.1, 0], "bounds": [2, 0, 3, 2]},
            ValueError,
            "bounds",
        ),
        ({"waypoints": [[0, 0], [1, 0]], "radius": 0.2}, ValueError, "obstacles[0].speed"),
        ({"waypoints": "ab", "speed": 1, "radius": 0.2}, TypeError, "waypoints"),
        (
            {"waypoints": [[0, 0], [1, 0]], "speed": 1, "radius": 0.2, "loop": "yes"},
            TypeError,
            "loop",
        ),
        ({"position": [1, 1], "radius": -1}, ValueError, "radius"),
        ([1.0, 2.0], ValueError, "obstacles[0]"),
    ],
)
def test_bad_obstacles_are_refused_naming_the_key(obstacle, error, names):
    with pytest.raises(error, match=names.replace("[", r"\[").replace("]", r"\]")):
        _straight(obstacle)


def test_info_reports_each_obstacle_where_its_motion_has_it():
    env = _straight(
        {"position": [6.0, 1.0], "radius": 0.2, "velocity": [-0.2, 0.1]}, [3.0, 2.0, 0.1]
    )
    _, info = env.reset(seed=0)
    np.testing.assert_array_equal(info["obstacle_positions"], [[6.0, 1.0], [3.0, 2.0]])
    for _ in range(40):
        *_, info = env.step(np.zeros(2, np.float32))
    t = env.unwrapped.core.time
    assert t == pytest.approx(40 * 0.05)
    np.testing.assert_allclose(
        info["obstacle_positions"], [[6.0 - 0.2 * t, 1.0 + 0.1 * t], [3.0, 2.0]]
    )
    np.testing.assert_array_equal(info["obstacle_velocities"], [[-0.2, 0.1], [0.0, 0.0]])
    fish = env.unwrapped.state[3:]
    distances = np.hypot(*(info["obstacle_positions"] - fish).T)
    np.testing.assert_allclose(info["obstacle_distances"], distances, rtol=1e-12)
    # Obstacles at rest: no such keys, the info as it always was.
    _, static = gym.make("fishenv/CircleObstacles-v0").reset(seed=0)
    assert "obstacle_positions" not in static and "obstacle_velocities" not in static


def test_obstacle_velocities_enter_the_observation_in_the_body_frame_before_the_flow_sensor():
    moving = {"position": [3.0, 0.5], "radius": 0.2, "velocity": [-0.3, 0.1]}
    env = _straight(moving, observe_obstacle_velocities=True, observe_current=True)
    assert env.observation_space.shape == (37,)
    obs, _ = env.reset(seed=0)
    # The fish starts along +x: body frame = world frame; one obstacle, two empty slots.
    np.testing.assert_allclose(obs[29:31], [-0.3, 0.1], rtol=1e-6)
    np.testing.assert_array_equal(obs[31:35], 0.0)
    np.testing.assert_array_equal(obs[35:], 0.0)  # calm water
    assert env.observation_space.contains(obs)
    # Turned by 90° the obstacle's velocity reads (vy, −vx) in the body frame.
    turned = _straight(moving, observe_obstacle_velocities=True, start=[0, 0, np.pi / 2, 0, 0])
    obs, _ = turned.reset(seed=0)
    np.testing.assert_allclose(obs[29:31], [0.1, 0.3], rtol=1e-6, atol=1e-7)


def test_obstacles_beyond_the_sensing_range_are_absent_from_the_observation():
    near, far = [1.5, 0.5, 0.2], [8.0, 0.5, 0.2]
    obs, info = _straight(near, far, sensing_range=2.0).reset(seed=0)
    all_obs, _ = _straight(near, far).reset(seed=0)
    # The near one is in slot 0 either way; the far one only without a range.
    np.testing.assert_array_equal(obs[16:20], all_obs[16:20])
    assert all_obs[23] == 1.0 and obs[23] == 0.0
    np.testing.assert_array_equal(obs[20:24], [10.0, 0.0, 0.0, 0.0])
    # Safety and distances still see every obstacle.
    assert np.isfinite(info["obstacle_distances"]).all()


def test_the_vector_env_reports_the_moving_obstacles_as_the_single_env():
    envs = gym.make_vec("fishenv/RandomTrackMoving-v0", num_envs=3)
    single = [gym.make("fishenv/RandomTrackMoving-v0") for _ in range(3)]
    obs, info = envs.reset(seed=[4, 5, 6])
    rng = np.random.default_rng(0)
    for i, env in enumerate(single):
        o, reference = env.reset(seed=4 + i)
        np.testing.assert_array_equal(obs[i], o)
        np.testing.assert_array_equal(
            info["obstacle_positions"][i], reference["obstacle_positions"]
        )
    for _ in range(30):
        actions = rng.uniform(-1, 1, (3, 2)).astype(np.float32)
        obs, _, _, _, info = envs.step(actions)
        for i, env in enumerate(single):
            o, *_, reference = env.step(actions[i])
            np.testing.assert_array_equal(obs[i], o)
            for key in ("obstacle_positions", "obstacle_velocities", "obstacle_distances"):
                np.testing.assert_array_equal(info[key][i], reference[key])
    assert info["obstacle_positions"].shape == (3, 3, 2)


def test_frames_draw_each_moving_obstacles_recent_track():
    env = _straight(
        {"position": [5.0, 1.5], "radius": 0.2, "velocity": [0.0, -0.3]}, render_mode="rgb_array"
    )
    env.reset(seed=0)
    first = env.render()
    assert not (first == TRAIL_COLOUR).all(axis=2).any()
    for _ in range(40):
        env.step(np.zeros(2, np.float32))
    frame = env.render()
    trail = (frame == TRAIL_COLOUR).all(axis=2)
    assert trail.sum() > 10
    # The trail lies on the obstacle's line x = 5, behind it (above: it moves down).
    rows, cols = np.nonzero(trail)
    assert np.ptp(cols) <= 4 and np.ptp(rows) > 10


def test_nmpc_keeps_clear_of_the_moving_obstacles_on_the_circle_course():
    env = gym.make("fishenv/MovingObstacles-v0")
    record = NMPC().run_episode(env.unwrapped, seed=0)
    assert record["end_reason"] == "goal"
    assert record["obstacle_distances"].min() >= 0.3
    assert record["obstacle_positions"].shape == (record["steps"] + 1, 3, 2)


@pytest.mark.slow  # 50 closed-loop NMPC episodes
def test_nmpc_crosses_50_random_tracks_with_moving_obstacles_without_a_collision():
    env = gym.make("fishenv/RandomTrackMoving-v0")
    ends, unsafe, obstacles = [], [], 0
    for seed in range(50):
        record = NMPC().run_episode(env.unwrapped, seed=10_000 + seed)
        ends.append(record["end_reason"])
        obstacles += int(np.isfinite(record["obstacle_distances"][0]).sum())
        if record["safety_violations"][-1] > 0:
            unsafe.append(seed)
    assert "collision" not in ends
    assert ends.count("goal") == 50
    # The safety distance held on at least 95 % of the episodes.
    assert len(unsafe) <= 2, unsafe
    assert obstacles >= 50, "the tracks had obstacles to avoid"


def test_dwa_runs_on_the_moving_ids_and_the_static_assumption_is_reported_apart():
    env = gym.make("fishenv/MovingObstacles-v0")
    predicted = DWA().run_episode(env.unwrapped, seed=0)
    assert predicted["end_reason"] == "goal"
    assert predicted["obstacle_distances"].min() > 0.2
    assert fishenv.agents.dwa_keys()["predict_obstacles"]["default"] is True
