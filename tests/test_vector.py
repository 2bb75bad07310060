"""The native vector env: Gymnasium 1.x API, equivalence with single envs bit for bit
(through autoresets), seeding, info batching, bad input."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from _rollout import obs_dim
from gymnasium.vector import AutoresetMode

import fishenv
from fishenv.vector import FishVectorEnv


def _actions(rng, n, scale=1.0):
    return (scale * rng.uniform(-1.2, 1.2, (n, 2))).astype(np.float32)


@pytest.mark.parametrize("env_id", list(fishenv.ENV_IDS))
def test_make_vec_returns_the_native_vector_env(env_id):
    envs = gym.make_vec(env_id, num_envs=3, vectorization_mode="vector_entry_point")
    assert isinstance(envs, FishVectorEnv)
    assert isinstance(gym.make_vec(env_id, num_envs=2), FishVectorEnv)  # the default mode
    assert envs.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    single = gym.make(env_id)
    assert envs.single_observation_space == single.observation_space
    assert envs.single_action_space == single.action_space
    assert envs.observation_space.shape == (3, obs_dim(env_id)) and envs.action_space.shape == (
        3,
        2,
    )
    obs, info = envs.reset(seed=0)
    assert obs.dtype == np.float32 and envs.observation_space.contains(obs)
    obs, rewards, terminations, truncations, info = envs.step(envs.action_space.sample())
    assert rewards.shape == terminations.shape == truncations.shape == (3,)
    assert rewards.dtype == np.float64 and terminations.dtype == np.bool_
    for key in ("tracking_error", "cross_track_error", "cost", "end_reason", "reward_progress"):
        assert info[key].shape[0] == 3 and info[f"_{key}"].all()
    assert info["obstacle_distances"].shape[0] == 3
    envs.close()


@pytest.mark.parametrize("env_id", ["fishenv/CircleObstacles-v0", "fishenv/RandomTrack-v0"])
@pytest.mark.parametrize("num_envs", [1, 64])
def test_equal_to_single_envs_bit_for_bit_through_resets(env_id, num_envs):
    envs = gym.make_vec(env_id, num_envs=num_envs)
    singles = [gym.make(env_id) for _ in range(num_envs)]
    obs, info = envs.reset(seed=10)
    for i, env in enumerate(singles):
        single_obs, single_info = env.reset(seed=10 + i)
        np.testing.assert_array_equal(obs[i], single_obs)
        assert info["tracking_error"][i] == single_info["tracking_error"]
    pending = [False] * num_envs
    rng = np.random.default_rng(3)
    resets = 0
    for _ in range(400 if num_envs == 1 else 150):
        actions = _actions(rng, num_envs)
        obs, rewards, terms, truncs, info = envs.step(actions)
        for i, env in enumerate(singles):
            if pending[i]:
                single_obs, _ = env.reset()
                reward, term, trunc = 0.0, False, False
                pending[i] = False
                resets += 1
                assert info["autoreset"][i]
                assert info["end_reason"][i] == ""  # the reset's info, not the ended step's
            else:
                single_obs, reward, term, trunc, single_info = env.step(actions[i])
                pending[i] = term or trunc
                for key, value in single_info.items():
                    np.testing.assert_array_equal(info[key][i], value, err_msg=key)
            np.testing.assert_array_equal(obs[i], single_obs)
            assert (rewards[i], terms[i], truncs[i]) == (reward, term, trunc)
    assert resets > 0


def test_threads_do_not_change_the_numbers():
    outputs = []
    for threads in (1, 2):
        envs = gym.make_vec("fishenv/RandomTrack-v0", num_envs=300, num_threads=threads)
        envs.reset(seed=1)
        rng = np.random.default_rng(0)
        trace = []
        for _ in range(60):
            obs, rewards, terms, truncs, _ = envs.step(_actions(rng, 300))
            trace.append((obs, rewards, terms, truncs))
        outputs.append(trace)
    for a, b in zip(*outputs, strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)


def test_seeds_lists_and_continuation():
    envs = gym.make_vec("fishenv/RandomTrack-v0", num_envs=4)
    obs_a, _ = envs.reset(seed=[5, 6, 7, 8])
    obs_b, _ = envs.reset(seed=5)
    np.testing.assert_array_equal(obs_a, obs_b)
    obs_c, _ = envs.reset(seed=[5, None, 7, 9])
    np.testing.assert_array_equal(obs_c[0], obs_a[0])
    np.testing.assert_array_equal(obs_c[2], obs_a[2])
    assert not np.array_equal(obs_c[3], obs_a[3])
    next_a, _ = envs.reset()  # continues every stream
    other = gym.make_vec("fishenv/RandomTrack-v0", num_envs=4)
    other.reset(seed=5)
    other.reset(seed=[5, None, 7, 9])
    next_b, _ = other.reset()
    # Sub-env 1 continued a different stream in each batch; the others match.
    np.testing.assert_array_equal(next_a[[0, 2, 3]], next_b[[0, 2, 3]])


def test_copy_false_hands_out_the_cores_own_arrays():
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=2, copy=False)
    obs0, _ = envs.reset(seed=0)
    obs1, *_ = envs.step(np.zeros((2, 2), np.float32))
    assert obs0 is obs1  # zero-copy: the same buffer, overwritten in place
    *_, info1 = envs.step(np.full((2, 2), 0.5, np.float32))
    *_, info2 = envs.step(np.full((2, 2), 0.5, np.float32))
    for key in ("tracking_error", "obstacle_distances", "reward_effort", "cost", "end_reason"):
        assert info1[key] is info2[key], key  # the core's info arrays too
    copied = gym.make_vec("fishenv/SCurve-v0", num_envs=2)
    a, info_a = copied.reset(seed=0)
    kept = {key: np.copy(value) for key, value in info_a.items()}
    b, *_, info_b = copied.step(np.full((2, 2), 0.5, np.float32))
    assert a is not b and not np.array_equal(a, b)
    assert not np.array_equal(info_a["time"], info_b["time"])
    for key, value in info_a.items():  # an earlier info is not overwritten by later steps
        np.testing.assert_array_equal(value, kept[key], err_msg=key)


def test_max_episode_steps_truncates_in_the_core():
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=2, max_episode_steps=3)
    envs.reset(seed=0)
    flags = [envs.step(np.zeros((2, 2), np.float32))[3] for _ in range(4)]
    assert [f.tolist() for f in flags] == [[False] * 2, [False] * 2, [True] * 2, [False] * 2]


def test_bad_input_names_the_argument_and_changes_nothing():
    envs = gym.make_vec("fishenv/CircleObstacles-v0", num_envs=4)
    with pytest.raises(gym.error.ResetNeeded):
        envs.step(np.zeros((4, 2), np.float32))
    envs.reset(seed=0)
    envs.step(np.full((4, 2), 0.3, np.float32))
    before = [env.copy() for env in envs.step(np.full((4, 2), 0.1, np.float32))[:4]]
    reference = gym.make_vec("fishenv/CircleObstacles-v0", num_envs=4)
    reference.reset(seed=0)
    reference.step(np.full((4, 2), 0.3, np.float32))
    reference.step(np.full((4, 2), 0.1, np.float32))
    bad = np.full((4, 2), 0.1, np.float32)
    bad[2, 1] = np.nan
    for actions, match in [
        (bad, "`actions`: must be finite; env 2"),
        (np.zeros((3, 2), np.float32), r"`actions`: must have shape \(4, 2\)"),
        (np.zeros((4, 2), bool), "`actions`: must have a floating-point or integer dtype"),
        (np.zeros(8, np.float32), "actions"),
    ]:
        with pytest.raises(ValueError, match=match):
            envs.step(actions)
    good = np.full((4, 2), -0.2, np.float32)
    after = envs.step(good)
    expected = reference.step(good)
    for x, y in zip(after[:4], expected[:4], strict=True):
        np.testing.assert_array_equal(x, y)
    assert before[0].shape == (4, 29)
    with pytest.raises(ValueError, match="`seed`: a list needs 4 entries"):
        envs.reset(seed=[1, 2])
    with pytest.raises(ValueError, match="`num_envs`"):
        gym.make_vec("fishenv/SCurve-v0", num_envs=0)
    with pytest.raises(TypeError, match="`num_threads`"):
        gym.make_vec("fishenv/SCurve-v0", num_envs=2, num_threads=1.5)
    with pytest.raises(ValueError, match="`bogus`: unknown keyword; accepted: waypoints"):
        gym.make_vec("fishenv/SCurve-v0", num_envs=2, bogus=1)


def test_render_draws_every_sub_env_or_the_first_render_envs():
    envs = gym.make_vec("fishenv/CircleObstacles-v0", num_envs=6, render_mode="rgb_array")
    envs.reset(seed=0)
    frames = envs.render()
    assert len(frames) == 6 and all(
        f.shape == (480, 480, 3) and f.dtype == np.uint8 for f in frames
    )
    few = gym.make_vec(
        "fishenv/CircleObstacles-v0", num_envs=6, render_mode="rgb_array", render_envs=4
    )
    few.reset(seed=0)
    assert len(few.render()) == 4


@pytest.mark.parametrize("bad", [np.inf, -np.inf, np.nan])
def test_non_finite_wide_float_actions_are_rejected_not_clipped(bad):
    # float64 actions are clipped before narrowing to float32; ±inf must not become ±1.
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=2, vectorization_mode="vector_entry_point")
    envs.reset(seed=0)
    actions = np.array([[0.5, 0.5], [bad, 0.0]], dtype=np.float64)
    with pytest.raises(ValueError, match="`actions`: must be finite"):
        envs.step(actions)
    envs.close()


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
