"""The water keywords from Python: currents, turbulence, damping, lag, noise, the speed limit,
ranges drawn at reset, and what `info`, the reset info and the frames show of them."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest

import fishenv

CURRENT_COLOUR = np.array([150, 195, 235], dtype=np.uint8)


def _rollout(env: gym.Env, seed: int, steps: int = 200) -> list:
    obs, info = env.reset(seed=seed)
    out = [obs.tobytes()]
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        obs, reward, terminated, truncated, info = env.step(
            rng.uniform(-1, 1, 2).astype(np.float32)
        )
        out.append((obs.tobytes(), reward, info["current_x"], info["current_y"]))
        if terminated or truncated:
            break
    return out


def test_a_uniform_current_is_reported_at_the_fish_and_moves_it():
    speed, direction = 0.25, 2.5
    env = gym.make(
        "fishenv/SCurve-v0", current=[{"kind": "uniform", "speed": speed, "direction": direction}]
    )
    _, info = env.reset(seed=0)
    expected = (speed * math.cos(direction), speed * math.sin(direction))
    assert (info["current_x"], info["current_y"]) == expected
    start = env.unwrapped.state.copy()
    for _ in range(50):
        *_, info = env.step(np.zeros(2, np.float32))
    state = env.unwrapped.state
    # At rest in the water, the fish moves with it: 50 steps of 0.02 s.
    np.testing.assert_allclose(state[3:] - start[3:], np.array(expected) * 1.0, atol=1e-12)
    assert state[0] == 0.0 and state[1] == 0.0


def test_a_vortex_turns_about_its_centre_at_the_lamb_oseen_speed():
    centre, gamma, core = (0.0, 6.0), 1.0, 0.2
    env = gym.make(
        "fishenv/SCurve-v0",
        current=[{"kind": "vortex", "center": centre, "circulation": gamma, "core_radius": core}],
    )
    _, info = env.reset(seed=0)
    # The S-curve starts at (0, 5): 1 m below the centre, so the flow is along +X.
    r = 1.0
    speed = gamma / (2 * math.pi * r) * (1 - math.exp(-(r**2) / core**2))
    assert info["current_x"] == pytest.approx(speed, rel=1e-12)
    assert info["current_y"] == pytest.approx(0.0, abs=1e-15)


def test_the_config_round_trips_with_ranges_and_components():
    water = {
        "current": [
            {"kind": "uniform", "speed": [0.1, 0.3], "direction": [-3.0, 3.0]},
            {"kind": "shear", "point": [5, 5], "direction": 0.0, "speed": 0.05, "gradient": 0.02},
            {"kind": "gauss_markov", "intensity": 0.05, "time_constant": [1.0, 2.0]},
        ],
        "damping": [[0.0, 0.2], 0.1],
        "actuator_lag": 0.02,
        "actuator_gain": [0.9, 1.1],
        "observation_noise": [0.001, 0.0, [0.0, 0.01]],
        "max_speed": 1.0,
    }
    env = gym.make("fishenv/CircleObstacles-v0", **water)
    config = env.unwrapped.config
    for key, value in water.items():
        if key == "current":
            assert [c["kind"] for c in config[key]] == [c["kind"] for c in value]
            assert config[key][0]["speed"] == [0.1, 0.3]
            assert config[key][1]["point"] == [5.0, 5.0]
        else:
            assert config[key] == value, key
    again = gym.make("fishenv/CircleObstacles-v0", **config)
    assert _rollout(env, 4) == _rollout(again, 4)


def test_ranges_are_drawn_at_each_reset_and_reported_in_the_reset_info():
    env = gym.make("fishenv/RandomTrackCurrents-v0")
    drawn = []
    for seed in range(10):
        _, info = env.reset(seed=seed)
        water = info["water"]
        uniform = water["current"][0]
        assert uniform["kind"] == "uniform" and 0 <= uniform["speed"] < 0.3
        assert 0.8 <= water["actuator_gain"] < 1.2 and 0 <= water["actuator_lag"] < 0.05
        assert water["max_speed"] == 1.0
        drawn.append(water["actuator_gain"])
    assert len(set(drawn)) == 10
    assert (
        env.reset(seed=3)[1]["water"]
        == gym.make("fishenv/RandomTrackCurrents-v0").reset(seed=3)[1]["water"]
    )
    # Calm water reports nothing extra.
    assert "water" not in gym.make("fishenv/SCurve-v0").reset(seed=0)[1]


def test_the_speed_limit_binds_the_plant():
    env = gym.make("fishenv/CircleObstacles-v0", max_speed=0.7)
    env.reset(seed=0)
    fastest = 0.0
    for _ in range(200):
        *_, terminated, truncated, _ = env.step(np.array([1.0, 0.3], np.float32))
        u, v = env.unwrapped.state[:2]
        fastest = max(fastest, math.hypot(u, v))
        if terminated or truncated:
            break
    assert 0.69 < fastest <= 0.7 + 1e-12


def test_turbulence_and_noise_are_seeded():
    kwargs = dict(
        current=[{"kind": "gauss_markov", "intensity": 0.1, "time_constant": 2.0}],
        observation_noise=[0.01, 0.01, 0.01],
    )
    a, b = gym.make("fishenv/SCurve-v0", **kwargs), gym.make("fishenv/SCurve-v0", **kwargs)
    assert _rollout(a, 7) == _rollout(b, 7)
    assert _rollout(a, 7) != _rollout(a, 8)
    currents = np.array([step[2:] for step in _rollout(a, 7, 400)[1:]])
    assert 0.02 < currents.std() < 0.3, "turbulence of intensity 0.1 m/s"


@pytest.mark.parametrize(
    ("kwargs", "error", "names"),
    [
        ({"current": [{"kind": "uniform", "speed": 0.2}]}, ValueError, "`current[0].direction`"),
        ({"current": [{"kind": "tide"}]}, ValueError, "`current[0].kind`"),
        ({"current": [{"speed": 0.2}]}, ValueError, "`current[0].kind`"),
        (
            {"current": [{"kind": "uniform", "speed": 11, "direction": 0}]},
            ValueError,
            "`current[0].speed`: must be a finite number in [-10, 10] m/s",
        ),
        (
            {"current": [{"kind": "uniform", "speed": 0.1, "direction": 0, "x": 1}]},
            ValueError,
            "`current[0].x`",
        ),
        (
            {"current": [{"kind": "vortex", "center": [1], "circulation": 1, "core_radius": 1}]},
            ValueError,
            "`current[0].center`",
        ),
        ({"current": "uniform"}, TypeError, "`current`"),
        ({"current": [3]}, TypeError, "`current[0]`"),
        ({"damping": [0.1]}, ValueError, "`damping`"),
        ({"damping": [0.1, -1]}, ValueError, "`damping`"),
        ({"damping": [[0.3, 0.1], 0]}, ValueError, "low <= high"),
        ({"actuator_lag": 11}, ValueError, "`actuator_lag`"),
        ({"actuator_gain": "1"}, TypeError, "`actuator_gain`"),
        ({"observation_noise": [0, 0]}, ValueError, "`observation_noise`"),
        ({"observation_noise": [0, 0, float("nan")]}, ValueError, "`observation_noise`"),
        ({"max_speed": 0.0}, ValueError, "`max_speed`"),
    ],
)
def test_bad_water_is_refused_naming_the_keyword(kwargs, error, names):
    with pytest.raises(error) as excinfo:
        fishenv.FishEnv("SCurve", **kwargs)
    assert names in str(excinfo.value), str(excinfo.value)


def test_frames_draw_the_current_field_and_calm_frames_do_not():
    calm = gym.make("fishenv/CircleObstacles-v0", render_mode="rgb_array")
    flowing = gym.make(
        "fishenv/CircleObstacles-v0",
        render_mode="rgb_array",
        current=[{"kind": "uniform", "speed": 1e-3, "direction": 0.0}],
    )
    calm.reset(seed=0)
    flowing.reset(seed=0)
    a, b = calm.render(), flowing.render()
    arrows = np.all(b == CURRENT_COLOUR, axis=-1)
    assert not np.all(a == CURRENT_COLOUR, axis=-1).any()
    assert arrows.sum() > 500
    # Only arrow pixels differ (the scene above them is drawn the same).
    differ = np.any(a != b, axis=-1)
    assert np.array_equal(differ, arrows & differ)
    # The field is drawn across the whole frame, not only near the fish.
    _, cols = np.nonzero(arrows)
    assert np.ptp(cols) > 0.8 * a.shape[1]


def test_the_vector_env_steps_disturbed_water_as_the_single_env():
    kwargs = dict(
        current=[
            {"kind": "uniform", "speed": 0.2, "direction": 1.0},
            {"kind": "gauss_markov", "intensity": 0.05, "time_constant": 1.0},
        ],
        damping=[0.1, 0.1],
        actuator_lag=0.05,
        observation_noise=[0.001, 0.001, 0.001],
    )
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=3, **kwargs)
    singles = [gym.make("fishenv/SCurve-v0", **kwargs) for _ in range(3)]
    obs, info = envs.reset(seed=5)
    for i, env in enumerate(singles):
        o, single_info = env.reset(seed=5 + i)
        np.testing.assert_array_equal(obs[i], o)
        assert list(info["water"]["damping"][i]) == single_info["water"]["damping"]
    rng = np.random.default_rng(0)
    for _ in range(100):
        actions = rng.uniform(0.0, 0.3, (3, 2)).astype(np.float32)
        obs, rewards, terminated, truncated, info = envs.step(actions)
        assert not (terminated | truncated).any()
        for i, env in enumerate(singles):
            o, r, *_, single_info = env.step(actions[i])
            np.testing.assert_array_equal(obs[i], o)
            assert rewards[i] == r
            assert info["current_x"][i] == single_info["current_x"]


def test_a_flow_sensor_adds_the_body_frame_current_to_the_observation():
    from gymnasium.utils.env_checker import check_env

    kwargs = dict(
        current=[{"kind": "uniform", "speed": 0.2, "direction": 0.3}], observe_current=True
    )
    env = gym.make("fishenv/CircleObstacles-v0", **kwargs)
    assert env.observation_space.shape == (31,)
    check_env(env.unwrapped, skip_render_check=True)
    plain = gym.make("fishenv/CircleObstacles-v0", current=kwargs["current"])
    obs, _ = env.reset(seed=1)
    base, _ = plain.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(50):
        np.testing.assert_array_equal(obs[:29], base)  # the 29 entries are as without it
        psi = env.unwrapped.state[2]
        cx, cy = 0.2 * math.cos(0.3), 0.2 * math.sin(0.3)
        expected = [
            cx * math.cos(psi) + cy * math.sin(psi),
            cy * math.cos(psi) - cx * math.sin(psi),
        ]
        np.testing.assert_allclose(obs[29:], expected, atol=1e-7)
        action = rng.uniform(-0.3, 0.3, 2).astype(np.float32)
        obs, *_ = env.step(action)
        base, *_ = plain.step(action)
    # The vector env and the SB3 adapter carry the same 31 entries.
    envs = gym.make_vec("fishenv/CircleObstacles-v0", num_envs=2, **kwargs)
    vector_obs, _ = envs.reset(seed=1)
    assert envs.single_observation_space.shape == (31,) and vector_obs.shape == (2, 31)
    np.testing.assert_array_equal(vector_obs[0], env.reset(seed=1)[0])
    assert gym.make("fishenv/CircleObstacles-v0").observation_space.shape == (29,)


def test_the_sb3_adapter_carries_the_flow_sensor():
    pytest.importorskip("stable_baselines3")
    from fishenv.sb3 import FishSB3VecEnv

    envs = FishSB3VecEnv("fishenv/SCurve-v0", num_envs=2, observe_current=True)
    assert envs.observation_space.shape == (31,)
    assert envs.reset().shape == (2, 31)
    envs.step_async(np.zeros((2, 2), np.float32))
    obs, *_ = envs.step_wait()
    # Calm water: a flow sensor reads zero.
    assert obs.shape == (2, 31) and not obs[:, 29:].any()


def test_the_core_evaluates_the_episodes_field_anywhere():
    core = fishenv.FishEnv(
        "SCurve",
        current=[{"kind": "vortex", "center": [0, 6], "circulation": 1.0, "core_radius": 0.2}],
    ).core
    with pytest.raises(gym.error.ResetNeeded):
        core.current_at(np.zeros((1, 2)))
    obs, info = core.reset(0)
    field = core.current_at(np.array([[0.0, 5.0], [0.0, 7.0], [1.0, 6.0]]))
    assert field.shape == (3, 2)
    np.testing.assert_array_equal(field[0], [info["current_x"], info["current_y"]])
    np.testing.assert_allclose(field[1], -field[0], atol=1e-15)  # across the centre: opposite
    with pytest.raises(ValueError, match="`points`"):
        core.current_at(np.zeros((2, 3)))
