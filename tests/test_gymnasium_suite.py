"""The generic parts of Gymnasium's own test suite, written for every registered id.

Gymnasium's tests (tests/envs/test_envs.py, tests/utils/test_env_checker.py,
tests/vector/test_vector_env.py, tests/vector/test_autoreset.py, tests/wrappers/vector/,
tests/envs/registration/) were the reference; these are our own tests of the same behaviour:
the env checker, the passive checker, determinism of a seeded rollout through an episode end,
pickling mid-episode, the spec's round trips, the wrappers every env must support, and the
native vector env against Gymnasium's `SyncVectorEnv` over the same ids.

"""

from __future__ import annotations

import importlib.util
import pickle
import warnings

import cloudpickle
import gymnasium as gym
import numpy as np
import pytest
from gymnasium.envs.registration import EnvSpec
from gymnasium.utils import passive_env_checker
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import fishenv

ENV_IDS = list(fishenv.ENV_IDS)
HAS_MOVIEPY = importlib.util.find_spec("moviepy") is not None

# A short step limit (the env's own), so that vector rollouts see truncations as well as the
# terminations of biased random actions.
SHORT = {"episode_steps": 60}


def _action_stream(seed: int, shape: tuple[int, ...], bias: float = 0.5):
    """Random float32 actions pushed off the track by `bias`, so episodes end early."""
    rng = np.random.default_rng(seed)
    while True:
        yield np.clip(rng.uniform(-1.0, 1.0, shape) + bias, -1.0, 1.0).astype(np.float32)


def _assert_info_equal(a: dict, b: dict, context: str = "") -> None:
    assert a.keys() == b.keys(), context
    for key in a:
        assert type(a[key]) is type(b[key]), f"{context} {key}"
        if isinstance(a[key], dict):  # nested (the water a reset drew)
            _assert_info_equal(a[key], b[key], f"{context} {key}")
            continue
        if isinstance(a[key], np.ndarray) and a[key].dtype == object:
            assert a[key].tolist() == b[key].tolist(), f"{context} {key}"
            continue
        np.testing.assert_array_equal(a[key], b[key], err_msg=f"{context} {key}")
        if isinstance(a[key], np.ndarray):
            assert a[key].dtype == b[key].dtype, f"{context} {key}"


def _assert_step_equal(a: tuple, b: tuple, context: str = "") -> None:
    obs_a, rew_a, term_a, trunc_a, info_a = a
    obs_b, rew_b, term_b, trunc_b, info_b = b
    np.testing.assert_array_equal(obs_a, obs_b, err_msg=context)
    assert obs_a.dtype == obs_b.dtype
    assert (rew_a, term_a, trunc_a) == (rew_b, term_b, trunc_b), context
    assert type(rew_a) is type(rew_b)
    _assert_info_equal(info_a, info_b, context)


# --- the single env ---------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_env_checker_passes(env_id):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gym.make(env_id, render_mode="rgb_array").unwrapped)
        check_env(gym.make(env_id).unwrapped, skip_render_check=True)
    assert [str(w.message) for w in caught] == []


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_passive_checker_raises_no_warning(env_id):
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
            _, _, terminated, truncated, _ = env.step(next(actions))
            if terminated or truncated:
                env.reset()
        frame = env.render()
        env.close()
    assert [str(w.message) for w in caught] == []
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_seeded_rollouts_are_bit_identical_across_an_episode_end(env_id):
    env_a, env_b = gym.make(env_id), gym.make(env_id)
    reset_a, reset_b = env_a.reset(seed=7), env_b.reset(seed=7)
    np.testing.assert_array_equal(reset_a[0], reset_b[0])
    _assert_info_equal(reset_a[1], reset_b[1], "reset")
    assert env_a.observation_space.contains(reset_a[0])
    actions = _action_stream(1, (2,))
    ends = 0
    for t in range(3000):
        if ends >= 2:
            break
        action = next(actions)
        step_a, step_b = env_a.step(action), env_b.step(action.copy())
        _assert_step_equal(step_a, step_b, f"step {t}")
        if step_a[2] or step_a[3]:
            ends += 1
            # Unseeded: each env's own generator continues (a new random track), equally.
            reset_a, reset_b = env_a.reset(), env_b.reset()
            np.testing.assert_array_equal(reset_a[0], reset_b[0])
            _assert_info_equal(reset_a[1], reset_b[1], "reset")
    assert ends >= 2
    # The same seed again starts the first rollout again.
    np.testing.assert_array_equal(env_a.reset(seed=7)[0], gym.make(env_id).reset(seed=7)[0])


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("dumper", [pickle, cloudpickle], ids=["pickle", "cloudpickle"])
def test_pickled_mid_episode_continues_identically(env_id, dumper):
    env = gym.make(env_id)
    env.reset(seed=3)
    actions = _action_stream(2, (2,))
    for _ in range(25):
        env.step(next(actions))
    copy = pickle.loads(dumper.dumps(env))
    assert copy.spec == env.spec
    np.testing.assert_array_equal(copy.unwrapped.state, env.unwrapped.state)
    for t in range(150):
        action = next(actions)
        step, step_copy = env.step(action), copy.step(action)
        _assert_step_equal(step, step_copy, f"step {t}")
        if step[2] or step[3]:
            np.testing.assert_array_equal(env.reset()[0], copy.reset()[0])


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_spec_round_trips_and_remakes_the_same_env(env_id):
    spec = gym.spec(env_id)
    assert spec.id == env_id and spec.namespace == "fishenv" and spec.version == 0
    assert gym.registry[env_id] is spec
    assert spec.vector_entry_point == "fishenv.vector:FishVectorEnv"
    env = gym.make(env_id)
    assert env.spec.id == env_id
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


MAKE_VEC_KWARGS = {
    "default": {},
    "num_envs": {"num_envs": 3},
    "sync": {"vectorization_mode": "sync"},
    "render_mode": {"render_mode": "rgb_array"},
    "keyword": {"speed": 0.3},
    "max_episode_steps": {"max_episode_steps": 5},
    "sync_max_episode_steps": {"vectorization_mode": "sync", "max_episode_steps": 5},
}


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("kwargs", list(MAKE_VEC_KWARGS))
def test_make_vec_spec_remakes_the_same_vector_env(env_id, kwargs):
    envs = gym.make_vec(env_id, **MAKE_VEC_KWARGS[kwargs])
    again = gym.make_vec(envs.spec)
    assert envs.spec == again.spec and envs.spec.id == env_id
    assert type(envs) is type(again) and envs.num_envs == again.num_envs
    assert envs.observation_space == again.observation_space
    assert envs.single_action_space == again.single_action_space
    assert envs.render_mode == again.render_mode
    np.testing.assert_array_equal(envs.reset(seed=2)[0], again.reset(seed=2)[0])
    actions = np.zeros((envs.num_envs, 2), np.float32)
    for _ in range(6):
        out, out_again = envs.step(actions), again.step(actions)
        for a, b in zip(out[:4], out_again[:4], strict=True):
            np.testing.assert_array_equal(a, b)
        if "max_episode_steps" in kwargs and out[3].any():
            break
    else:
        assert "max_episode_steps" not in kwargs, "a 5-step limit truncates within 6 steps"
    envs.close()
    again.close()


# --- the wrappers any env must support ---------------------------------------------------------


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
@pytest.mark.parametrize("wrapper", list(WRAPPERS))
def test_common_wrappers(env_id, wrapper):
    env = WRAPPERS[wrapper](gym.make(env_id, **SHORT))
    steps = _run(env)
    assert all(np.all(np.isfinite(step[0])) for step in steps)
    if wrapper != "NormalizeObservation":  # the others keep the env's observations
        assert all(env.observation_space.contains(step[0]) for step in steps)
    if wrapper in ("FlattenObservation", "ClipAction"):
        # Neither changes the numbers of a Box env with in-range float32 actions.
        plain = _run(gym.make(env_id, **SHORT))
        for a, b in zip(steps, plain, strict=True):
            _assert_step_equal(a, b)
    if wrapper == "RescaleAction":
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
    env = gym.wrappers.TimeAwareObservation(gym.make(env_id))
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    for _ in range(10):
        obs, *_ = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)


# --- the native vector env against Gymnasium's SyncVectorEnv ---------------------------------


def _sync(env_id, n=4, **kwargs):
    return SyncVectorEnv([lambda: gym.make(env_id, **kwargs)] * n)


def _compare_vector_rollouts(native, sync, steps=200, seed=0):
    """Steps both with the same actions; returns how many autoresets were seen."""
    n = native.num_envs
    obs_n, info_n = native.reset(seed=seed)
    obs_s, info_s = sync.reset(seed=seed)
    np.testing.assert_array_equal(obs_n, obs_s)
    _assert_vector_info_equal(info_n, info_s, "reset")
    biases = np.linspace(0.0, 0.9, n)[:, None]  # some sub-envs terminate, others truncate
    rng = np.random.default_rng(seed)
    ends = 0
    for t in range(steps):
        actions = np.clip(rng.uniform(-1, 1, (n, 2)) + biases, -1, 1).astype(np.float32)
        out_n, out_s = native.step(actions), sync.step(actions)
        for a, b, name in zip(
            out_n[:4], out_s[:4], ["obs", "rewards", "term", "trunc"], strict=True
        ):
            np.testing.assert_array_equal(a, b, err_msg=f"step {t} {name}")
            assert a.dtype == b.dtype and a.shape == b.shape, f"step {t} {name}"
        _assert_vector_info_equal(out_n[4], out_s[4], f"step {t}")
        ends += int(np.sum(out_n[2] | out_n[3]))
    return ends


# Documented extras of the native vector env's info (FishVectorEnv's docstring).
NATIVE_EXTRA_KEYS = {"autoreset", "_autoreset"}


def _assert_vector_info_equal(native: dict, sync: dict, context: str) -> None:
    assert set(native) - NATIVE_EXTRA_KEYS == set(sync), context
    for key, value in sync.items():
        if isinstance(value, dict):  # nested (the water a reset drew)
            _assert_vector_info_equal(native[key], value, f"{context} {key}")
            continue
        if value.dtype == object:
            assert native[key].tolist() == value.tolist(), f"{context} {key}"
        else:
            np.testing.assert_array_equal(native[key], value, err_msg=f"{context} {key}")
        assert native[key].dtype == value.dtype, f"{context} {key}"
        assert native[key].shape == value.shape, f"{context} {key}"


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_make_vec_equals_sync_vector_env_through_autoresets(env_id):
    native = gym.make_vec(env_id, num_envs=4, **SHORT)
    sync = _sync(env_id, **SHORT)
    assert native.metadata["autoreset_mode"] == sync.metadata["autoreset_mode"]
    assert native.single_observation_space == sync.single_observation_space
    assert native.single_action_space == sync.single_action_space
    assert native.observation_space == sync.observation_space
    assert native.action_space == sync.action_space
    assert native.num_envs == sync.num_envs == 4
    assert _compare_vector_rollouts(native, sync) >= 8
    native.close()
    sync.close()


@pytest.mark.parametrize("env_id", ["fishenv/CircleObstacles-v0", "fishenv/RandomTrack-v0"])
def test_make_vec_without_short_limit_equals_sync(env_id):
    # The ids' own limits; ends come from terminations only.
    native, sync = gym.make_vec(env_id, num_envs=4), _sync(env_id)
    assert _compare_vector_rollouts(native, sync, steps=100) >= 1


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_np_random_seed_equals_sync(env_id):
    native, sync = gym.make_vec(env_id, num_envs=4), _sync(env_id)
    native.reset(seed=11)
    sync.reset(seed=11)
    assert native.np_random_seed == sync.np_random_seed


def test_np_random_seed_after_seeded_reset_is_deterministic():
    a, b = gym.make_vec(ENV_IDS[0], num_envs=4), gym.make_vec(ENV_IDS[0], num_envs=4)
    a.reset(seed=11)
    b.reset(seed=11)
    assert a.np_random_seed == b.np_random_seed


@pytest.mark.parametrize("num_envs", [2, 4])
def test_render_frames_equal_sync(num_envs):
    env_id = "fishenv/CircleObstacles-v0"
    native = gym.make_vec(env_id, num_envs=num_envs, render_mode="rgb_array")
    sync = _sync(env_id, num_envs, render_mode="rgb_array")
    native.reset(seed=0)
    sync.reset(seed=0)
    actions = np.zeros((num_envs, 2), np.float32)
    for _ in range(5):
        native.step(actions)
        sync.step(actions)
    frames_n, frames_s = native.render(), sync.render()
    assert len(frames_n) == len(frames_s) == num_envs
    for a, b in zip(frames_n, frames_s, strict=True):
        assert a.dtype == b.dtype == np.uint8
        np.testing.assert_array_equal(a, b)


def test_render_gives_one_frame_per_sub_env():
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=6, render_mode="rgb_array")
    envs.reset(seed=0)
    assert len(envs.render()) == 6


def test_render_without_mode_warns():
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=2)
    envs.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert envs.render() is None


@pytest.mark.parametrize(
    "bad", [np.zeros((3, 2), np.float32), np.zeros((4, 3), np.float32), [[0.0, 0.0]] * 3]
)
def test_wrong_shaped_actions_raise_value_error(bad):
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=4)
    envs.reset(seed=0)
    with pytest.raises(ValueError):
        envs.step(bad)


def test_step_before_reset_raises_reset_needed():
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=2)
    with pytest.raises(gym.error.ResetNeeded):
        envs.step(np.zeros((2, 2), np.float32))


def test_step_with_a_scalar_raises_the_sync_exception_type():
    native, sync = gym.make_vec("fishenv/SCurve-v0", num_envs=4), _sync("fishenv/SCurve-v0")
    native.reset(seed=0)
    sync.reset(seed=0)
    with pytest.raises(TypeError):
        sync.step(0)
    with pytest.raises(TypeError):
        native.step(0)


@pytest.mark.parametrize("dtype", [np.int64, np.int32])
def test_integer_actions_are_accepted(dtype):
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=4)
    envs.reset(seed=0)
    ints = np.array([[1, 0], [0, -1], [-1, 1], [0, 0]], dtype=dtype)
    out_int = envs.step(ints)
    reference = gym.make_vec("fishenv/SCurve-v0", num_envs=4)
    reference.reset(seed=0)
    out_float = reference.step(ints.astype(np.float32))
    for a, b in zip(out_int[:4], out_float[:4], strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("env_id", ["fishenv/CircleObstacles-v0", "fishenv/RandomTrack-v0"])
def test_same_step_autoreset_equals_sync(env_id):
    mode = AutoresetMode.SAME_STEP
    native = gym.make_vec(env_id, num_envs=4, autoreset_mode=mode, **SHORT)
    sync = SyncVectorEnv([lambda: gym.make(env_id, **SHORT)] * 4, autoreset_mode=mode)
    assert native.metadata["autoreset_mode"] == mode
    obs_n, _ = native.reset(seed=0)
    obs_s, _ = sync.reset(seed=0)
    np.testing.assert_array_equal(obs_n, obs_s)
    actions = _action_stream(0, (4, 2))
    ends = 0
    for t in range(150):
        action = next(actions)
        out_n, out_s = native.step(action), sync.step(action)
        for a, b in zip(out_n[:4], out_s[:4], strict=True):
            np.testing.assert_array_equal(a, b, err_msg=f"step {t}")
        info_n, info_s = out_n[4], out_s[4]
        done = out_s[2] | out_s[3]
        ends += int(done.sum())
        if done.any():
            np.testing.assert_array_equal(info_n["_final_obs"], info_s["_final_obs"])
            for i in np.flatnonzero(done):
                np.testing.assert_array_equal(info_n["final_obs"][i], info_s["final_obs"][i])
                for key, value in info_s["final_info"].items():
                    np.testing.assert_array_equal(info_n["final_info"][key][i], value[i])
    assert ends > 0


def test_disabled_autoreset_with_reset_mask_equals_sync():
    env_id, mode = "fishenv/Track-v0", AutoresetMode.DISABLED
    native = gym.make_vec(env_id, num_envs=4, autoreset_mode=mode, **SHORT)
    sync = SyncVectorEnv([lambda: gym.make(env_id, **SHORT)] * 4, autoreset_mode=mode)
    np.testing.assert_array_equal(native.reset(seed=0)[0], sync.reset(seed=0)[0])
    actions = _action_stream(0, (4, 2))
    for t in range(150):
        action = next(actions)
        out_n, out_s = native.step(action), sync.step(action)
        for a, b in zip(out_n[:4], out_s[:4], strict=True):
            np.testing.assert_array_equal(a, b, err_msg=f"step {t}")
        done = out_s[2] | out_s[3]
        if done.any():
            # One dict each: SyncVectorEnv.reset pops "reset_mask" from the dict it is given.
            np.testing.assert_array_equal(
                native.reset(options={"reset_mask": done.copy()})[0],
                sync.reset(options={"reset_mask": done.copy()})[0],
            )


# --- vector wrappers ---------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", ["fishenv/CircleObstacles-v0", "fishenv/RandomTrack-v0"])
def test_vector_record_episode_statistics_equals_sync(env_id):
    from gymnasium.wrappers.vector import RecordEpisodeStatistics

    native = RecordEpisodeStatistics(gym.make_vec(env_id, num_envs=4, **SHORT))
    sync = RecordEpisodeStatistics(_sync(env_id, **SHORT))
    native.reset(seed=0)
    sync.reset(seed=0)
    actions = _action_stream(0, (4, 2))
    returns = np.zeros(4)
    pending = np.zeros(4, bool)
    episodes = 0
    for _ in range(200):
        action = next(actions)
        _, rew_n, term_n, trunc_n, info_n = native.step(action)
        _, _, _, _, info_s = sync.step(action)
        returns = np.where(pending, 0.0, returns + rew_n)
        done = term_n | trunc_n
        assert ("episode" in info_n) == ("episode" in info_s) == done.any()
        if done.any():
            for key in ("r", "l"):
                np.testing.assert_array_equal(info_n["episode"][key], info_s["episode"][key])
            np.testing.assert_array_equal(info_n["_episode"], done)
            np.testing.assert_allclose(info_n["episode"]["r"][done], returns[done], rtol=1e-6)
            episodes += int(done.sum())
        pending = done
    assert episodes >= 8
    assert list(native.return_queue) == list(sync.return_queue)
    assert list(native.length_queue) == list(sync.length_queue)


def test_vector_normalize_observation_and_clip_action_equal_sync():
    from gymnasium.wrappers.vector import ClipAction, NormalizeObservation

    env_id = "fishenv/Track-v0"
    native = NormalizeObservation(ClipAction(gym.make_vec(env_id, num_envs=4, **SHORT)))
    sync = NormalizeObservation(ClipAction(_sync(env_id, **SHORT)))
    np.testing.assert_array_equal(native.reset(seed=0)[0], sync.reset(seed=0)[0])
    rng = np.random.default_rng(0)
    for t in range(100):
        action = rng.uniform(-3, 3, (4, 2)).astype(np.float32)  # clipped by the wrapper
        out_n, out_s = native.step(action), sync.step(action)
        for a, b in zip(out_n[:4], out_s[:4], strict=True):
            np.testing.assert_array_equal(a, b, err_msg=f"step {t}")
    np.testing.assert_array_equal(native.obs_rms.mean, sync.obs_rms.mean)


@pytest.mark.skipif(not HAS_MOVIEPY, reason="RecordVideo needs moviepy (not installed)")
def test_vector_record_video(tmp_path):
    from gymnasium.wrappers.vector import RecordVideo

    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=2, render_mode="rgb_array", **SHORT)
    folder = tmp_path / "videos"  # a new folder: an existing one is a warning (an error here)
    envs = RecordVideo(envs, str(folder), step_trigger=lambda t: t == 0, video_length=20)
    envs.reset(seed=0)
    for _ in range(25):
        envs.step(np.zeros((2, 2), np.float32))
    envs.close()
    assert list(folder.glob("*.mp4"))
