"""The native vector env against Gymnasium's own SyncVectorEnv over `gymnasium.make` envs:
the same seeds and actions give equal observations, rewards, flags and infos (every key,
values and dtypes, the `_key` masks included) in every autoreset mode, through episode ends;
render, `np_random_seed` and bad actions as Gymnasium's vector envs treat them."""

from __future__ import annotations

from collections.abc import Sequence

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import fishenv

N = 3
STEPS = 300
# Short episodes, so that 300 steps hold several ends (truncations at least) per sub-env.
CONFIG = {"episode_steps": 40}
# The native env's one key that SyncVectorEnv has not (the sub-envs reset by this step).
EXTRA = {"autoreset", "_autoreset"}


def _pair(env_id, mode, n=N, **kwargs):
    native = gym.make_vec(env_id, num_envs=n, autoreset_mode=mode, **CONFIG, **kwargs)
    sync = SyncVectorEnv(
        [lambda: gym.make(env_id, **CONFIG, **kwargs) for _ in range(n)], autoreset_mode=mode
    )
    return native, sync


def _equal(a, b, where):
    """Equal values and dtypes, recursively through dicts and object arrays."""
    if isinstance(b, tuple):
        assert isinstance(a, tuple) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _equal(x, y, f"{where}[{i}]")
        return
    if isinstance(b, dict):
        assert isinstance(a, dict), where
        assert set(a) - EXTRA == set(b) - EXTRA, (where, set(a) ^ set(b))
        for key in b:
            _equal(a[key], b[key], f"{where}[{key!r}]")
        return
    if isinstance(b, np.ndarray) and b.dtype == object:
        assert isinstance(a, np.ndarray) and a.dtype == object and a.shape == b.shape, where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            if y is None or isinstance(y, str):
                assert x == y, (where, i, x, y)
            else:
                _equal(x, y, f"{where}[{i}]")
        return
    assert np.asarray(a).dtype == np.asarray(b).dtype, (where, np.asarray(a).dtype)
    np.testing.assert_array_equal(a, b, err_msg=where)


def _run(native, sync, mode, seed=7):
    _equal(native.reset(seed=seed), sync.reset(seed=seed), "reset")
    rng = np.random.default_rng(seed)
    ends = 0
    for t in range(STEPS):
        actions = rng.uniform(-1.0, 1.0, (native.num_envs, 2)).astype(np.float32)
        got, want = native.step(actions), sync.step(actions)
        _equal(got, want, f"step {t}")
        done = want[2] | want[3]
        ends += int(done.sum())
        if mode == AutoresetMode.DISABLED and done.any():
            options = {"reset_mask": done.copy()}
            seeds = [int(s) for s in rng.integers(1000, size=native.num_envs)]
            reset_got = native.reset(seed=seeds, options=dict(options))
            _equal(reset_got, sync.reset(seed=seeds, options=dict(options)), f"reset {t}")
    assert ends >= 2 * native.num_envs
    assert native.np_random_seed == sync.np_random_seed


@pytest.mark.parametrize("env_id", list(fishenv.ENV_IDS))
def test_next_step_matches_sync_vector_env(env_id):
    _run(*_pair(env_id, AutoresetMode.NEXT_STEP), AutoresetMode.NEXT_STEP)


@pytest.mark.parametrize("mode", [AutoresetMode.SAME_STEP, AutoresetMode.DISABLED])
@pytest.mark.parametrize("env_id", list(fishenv.ENV_IDS))
def test_other_autoreset_modes_match_sync_vector_env(env_id, mode):
    native, sync = _pair(env_id, mode)
    assert native.metadata["autoreset_mode"] == mode
    _run(native, sync, mode)


@pytest.mark.parametrize("mode", ["NextStep", "SameStep", "Disabled"])
def test_autoreset_mode_by_its_value(mode):
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=2, autoreset_mode=mode)
    assert envs.metadata["autoreset_mode"] == AutoresetMode(mode)
    with pytest.raises(ValueError, match="`autoreset_mode`"):
        gym.make_vec("fishenv/SCurve-v0", num_envs=2, autoreset_mode="bogus")


def test_disabled_mode_refuses_to_step_an_ended_sub_env():
    envs = gym.make_vec(
        "fishenv/SCurve-v0", num_envs=2, autoreset_mode=AutoresetMode.DISABLED, episode_steps=3
    )
    envs.reset(seed=0)
    for _ in range(3):
        *_, truncated, _ = envs.step(np.zeros((2, 2), np.float32))
    assert truncated.all()
    with pytest.raises(gym.error.ResetNeeded, match="sub-env 0 has ended"):
        envs.step(np.zeros((2, 2), np.float32))
    obs, info = envs.reset(options={"reset_mask": np.array([False, True])})
    assert list(info["_tracking_error"]) == [False, True]
    with pytest.raises(gym.error.ResetNeeded, match="sub-env 0"):
        envs.step(np.zeros((2, 2), np.float32))
    envs.reset(options={"reset_mask": np.array([True, False])})
    envs.step(np.zeros((2, 2), np.float32))
    for bad, error in [
        ([True, False], TypeError),
        (np.array([1, 0]), TypeError),
        (np.array([True]), ValueError),
        (np.array([False, False]), ValueError),
    ]:
        with pytest.raises(error, match="reset_mask"):
            envs.reset(options={"reset_mask": bad})


@pytest.mark.parametrize("seed", [42, None, [5, None, 9, 11]])
def test_np_random_seed_as_sync_reports_it(seed):
    native, sync = _pair("fishenv/SCurve-v0", AutoresetMode.NEXT_STEP, n=4)
    native.reset(seed=seed)
    sync.reset(seed=seed)
    got, want = native.np_random_seed, sync.np_random_seed
    assert isinstance(got, tuple) and len(got) == len(want) == 4
    if seed == 42:
        assert got == want == (42, 43, 44, 45)
    elif seed is None:
        assert all(isinstance(s, int) and s >= 0 for s in got)  # entropy-drawn, as Sync's
    else:
        assert (got[0], got[2], got[3]) == (want[0], want[2], want[3]) == (5, 9, 11)
    native.reset(seed=None)
    assert native.np_random_seed == got  # an unseeded reset keeps the seeds, as Sync's envs


def test_render_gives_one_frame_per_sub_env_as_record_video_needs(tmp_path):
    envs = gym.make_vec("fishenv/CircleObstacles-v0", num_envs=5, render_mode="rgb_array")
    envs.reset(seed=0)
    frames = envs.render()
    # What RecordVideo._capture_frame asserts, and what it then reads of each frame.
    assert isinstance(frames, Sequence) and len(frames) == envs.num_envs == 5
    assert all(f.shape == (480, 480, 3) and f.dtype == np.uint8 for f in frames)
    envs.close()
    pytest.importorskip("moviepy")
    recorded = gym.wrappers.vector.RecordVideo(
        gym.make_vec("fishenv/CircleObstacles-v0", num_envs=3, render_mode="rgb_array"),
        str(tmp_path / "videos"),  # a new folder: an existing one is a warning (an error here)
        episode_trigger=lambda episode: episode == 0,
        video_length=3,
    )
    recorded.reset(seed=0)
    for _ in range(4):
        recorded.step(np.zeros((3, 2), np.float32))
    recorded.close()
    assert list((tmp_path / "videos").glob("*.mp4"))


def test_bad_actions_raise_what_sync_vector_env_raises():
    native, sync = _pair("fishenv/SCurve-v0", AutoresetMode.NEXT_STEP, n=2)
    native.reset(seed=0)
    sync.reset(seed=0)
    for actions in [0, 0.5, None, np.zeros((3, 2), np.float32), np.zeros((2, 3), np.float32)]:
        with pytest.raises(Exception) as want:
            sync.step(actions)
        with pytest.raises(type(want.value), match="`actions`"):
            native.step(actions)


def test_integer_actions_are_accepted_as_the_single_env_reads_ints():
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=2)
    reference = gym.make_vec("fishenv/SCurve-v0", num_envs=2)
    envs.reset(seed=0)
    reference.reset(seed=0)
    for ints in [
        np.array([[1, -1], [0, 3]]),
        np.array([[1, 0], [0, 1]], np.uint8),
        [[0, 1], [1, 0]],
    ]:
        floats = np.clip(np.asarray(ints, np.float64), -1, 1).astype(np.float32)
        _equal(envs.step(ints), reference.step(floats), f"{ints!r}")
    for bad, error in [
        (np.zeros((2, 2), bool), ValueError),
        (np.zeros((2, 2), complex), TypeError),
        (np.zeros((2, 2), object), ValueError),
        (np.array([["a", "b"], ["c", "d"]]), ValueError),
    ]:
        with pytest.raises(error, match="`actions`"):
            envs.step(bad)
