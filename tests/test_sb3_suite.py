"""The generic parts of Stable-Baselines3's own tests, written for fishenv: SB3's `check_env`
on every id, `make_vec_env` with `DummyVecEnv` and `SubprocVecEnv` (equal for one seed), SB3's
VecEnv wrappers over `fishenv.sb3.FishSB3VecEnv`, that adapter against `DummyVecEnv` over
`gymnasium.make` on every id, and the CleanRL-style PPO example (examples/ppo_cleanrl.py).

SB3's tests (tests/test_env_checker.py, tests/test_vec_envs.py, tests/test_vec_normalize.py,
tests/test_vec_monitor.py) were the reference; these are our own tests of the same behaviour.
"""

from __future__ import annotations

import importlib.util
import multiprocessing
import pickle
import re
import subprocess
import sys
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import fishenv

pytest.importorskip("stable_baselines3")

from stable_baselines3.common.env_checker import check_env  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402
from stable_baselines3.common.vec_env import (  # noqa: E402
    DummyVecEnv,
    SubprocVecEnv,
    VecFrameStack,
    VecMonitor,
    VecNormalize,
    VecVideoRecorder,
)

from fishenv.sb3 import FishSB3VecEnv  # noqa: E402

ENV_IDS = list(fishenv.ENV_IDS)
ROOT = Path(__file__).resolve().parents[1]
HAS_MOVIEPY = importlib.util.find_spec("moviepy") is not None

#: Short episodes of both kinds: the env's own step limit (truncated) and, with the biased
#: actions below, lost tracks (terminated).
SHORT = {"episode_steps": 40, "lose_track_distance": 0.5}


def _actions(rng, n, bias=0.3):
    return np.clip(rng.uniform(-1.0, 1.0, (n, 2)) + bias, -1.0, 1.0).astype(np.float32)


def _assert_infos_equal(ours: list[dict], theirs: list[dict], context: str = "") -> None:
    assert len(ours) == len(theirs)
    for i, (mine, their) in enumerate(zip(ours, theirs, strict=True)):
        assert mine.keys() == their.keys(), f"{context} sub-env {i}"
        for key, value in their.items():
            np.testing.assert_array_equal(mine[key], value, err_msg=f"{context} {i} {key}")


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_check_env_on_the_made_env(env_id):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gym.make(env_id), warn=True)
        check_env(gym.make(env_id, render_mode="rgb_array"), warn=True, skip_render_check=False)
    assert [str(w.message) for w in caught] == []


def _rollout(venv, steps, seed=0):
    venv.seed(seed)
    out = [venv.reset()]
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        obs, rewards, dones, infos = venv.step(_actions(rng, venv.num_envs))
        out.append((obs, np.asarray(rewards, np.float32), dones, infos))
    venv.close()
    return out


def test_make_vec_env_dummy_equals_subproc():
    env_id = "fishenv/CircleObstacles-v0"
    # forkserver: the workers start from a server that has imported SB3 and fishenv once.
    multiprocessing.set_forkserver_preload(["stable_baselines3", "fishenv"])
    runs = []
    for cls, kwargs in (
        (DummyVecEnv, {}),
        (SubprocVecEnv, {"start_method": "forkserver"}),
    ):
        # "module:id": a worker imports fishenv (registering the ids) before making the env.
        venv = make_vec_env(
            f"fishenv:{env_id}", n_envs=2, seed=3, env_kwargs=SHORT, vec_env_cls=cls,
            vec_env_kwargs=kwargs,
        )  # fmt: skip
        assert venv.num_envs == 2
        runs.append(_rollout(venv, 100, seed=3))
    dummy, subproc = runs
    np.testing.assert_array_equal(dummy[0], subproc[0])
    ends = 0
    for t, (a, b) in enumerate(zip(dummy[1:], subproc[1:], strict=True)):
        for x, y in zip(a[:3], b[:3], strict=True):
            np.testing.assert_array_equal(x, y, err_msg=f"step {t}")
        # Monitor's "episode" holds a wall-clock time: compare its return and length only.
        strip = [{k: v for k, v in info.items() if k != "episode"} for info in a[3]]
        _assert_infos_equal(strip, [{k: v for k, v in i.items() if k != "episode"} for i in b[3]])
        for mine, their in zip(a[3], b[3], strict=True):
            assert ("episode" in mine) == ("episode" in their)
            if "episode" in mine:
                assert (mine["episode"]["r"], mine["episode"]["l"]) == (
                    their["episode"]["r"],
                    their["episode"]["l"],
                )
        ends += int(a[2].sum())
    assert ends >= 4


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_adapter_equals_dummy_vec_env_over_make(env_id):
    n, seed = 3, 21
    ours = FishSB3VecEnv(env_id, n, **SHORT)
    theirs = DummyVecEnv([lambda: gym.make(env_id, **SHORT)] * n)
    assert ours.observation_space == theirs.observation_space
    assert ours.action_space == theirs.action_space
    assert ours.seed(seed) == theirs.seed(seed)
    np.testing.assert_array_equal(ours.reset(), theirs.reset())
    _assert_infos_equal(ours.reset_infos, theirs.reset_infos, "reset")
    rng = np.random.default_rng(seed)
    ends = 0
    for t in range(150):
        actions = _actions(rng, n)
        obs, rewards, dones, infos = ours.step(actions)
        t_obs, t_rewards, t_dones, t_infos = theirs.step(actions)
        np.testing.assert_array_equal(obs, t_obs, err_msg=f"step {t}")
        assert obs.dtype == t_obs.dtype == np.float32
        # The adapter keeps the env's float64 reward; DummyVecEnv stores float32.
        np.testing.assert_array_equal(rewards.astype(np.float32), t_rewards)
        np.testing.assert_array_equal(dones, t_dones)
        assert dones.dtype == t_dones.dtype == np.bool_
        # DummyVecEnv adds no `is_success`; everything it reports, the adapter reports equally.
        for i, (mine, their) in enumerate(zip(infos, t_infos, strict=True)):
            assert set(mine) - {"is_success"} == set(their), f"step {t} sub-env {i}"
            for key, value in their.items():
                np.testing.assert_array_equal(mine[key], value, err_msg=f"step {t} {i} {key}")
            assert ("terminal_observation" in mine) == bool(dones[i])
        ends += int(dones.sum())
    assert ends >= 6


def _step_wrapped(venv, steps=100, seed=0):
    rng = np.random.default_rng(seed)
    venv.seed(seed)
    history = [venv.reset().copy()]
    for _ in range(steps):
        obs, rewards, dones, infos = venv.step(_actions(rng, venv.num_envs))
        # VecNormalize rescales; VecFrameStack's space repeats each bound n_stack times in
        # place (np.repeat) while its observations concatenate whole frames, so a Box with
        # uneven bounds (fishenv's) does not contain its own stacked frames (SB3 2.9).
        if not isinstance(venv, (VecNormalize, VecFrameStack)):
            assert all(venv.observation_space.contains(row) for row in obs)
        # A copy: VecFrameStack hands out its stack buffer, which its reset() zeroes in place.
        history.append((obs.copy(), rewards, dones, infos))
    venv.reset()
    return history


def test_vec_normalize_over_the_adapter_equals_over_dummy():
    env_id = "fishenv/RandomTrack-v0"
    ours = VecNormalize(FishSB3VecEnv(env_id, 4, **SHORT), gamma=0.98)
    theirs = VecNormalize(DummyVecEnv([lambda: gym.make(env_id, **SHORT)] * 4), gamma=0.98)
    a, b = _step_wrapped(ours), _step_wrapped(theirs)
    np.testing.assert_array_equal(a[0], b[0])
    for x, y in zip(a[1:], b[1:], strict=True):
        np.testing.assert_array_equal(x[0], y[0])  # normalised observations
        np.testing.assert_array_equal(x[2], y[2])
        assert np.all(np.abs(x[0]) <= ours.clip_obs)
        # Rewards: float64 into the running statistics here, float32 there.
        np.testing.assert_allclose(x[1], y[1], rtol=1e-4, atol=1e-5)
    np.testing.assert_array_equal(ours.obs_rms.mean, theirs.obs_rms.mean)
    raw = ours.get_original_obs()
    np.testing.assert_array_equal(ours.normalize_obs(raw), ours.normalize_obs(raw.copy()))
    # The statistics pickle without the venv, as VecNormalize.save does.
    restored = pickle.loads(pickle.dumps(ours))
    np.testing.assert_array_equal(restored.obs_rms.var, ours.obs_rms.var)


def test_vec_monitor_over_the_adapter():
    venv = VecMonitor(FishSB3VecEnv("fishenv/CircleObstacles-v0", 4, **SHORT))
    history = _step_wrapped(venv)
    returns, lengths = np.zeros(4), np.zeros(4, int)
    episodes = 0
    for _, rewards, dones, infos in history[1:]:
        returns += rewards
        lengths += 1
        for i in np.flatnonzero(dones):
            episode = infos[i]["episode"]
            assert episode["l"] == lengths[i] <= SHORT["episode_steps"]
            assert episode["r"] == pytest.approx(returns[i], rel=1e-5, abs=1e-5)
            assert "terminal_observation" in infos[i]
            returns[i], lengths[i] = 0.0, 0
            episodes += 1
        for i in np.flatnonzero(~dones):
            assert "episode" not in infos[i]
    assert episodes >= 8


def test_vec_frame_stack_over_the_adapter():
    n_stack, width = 4, 29
    venv = VecFrameStack(FishSB3VecEnv("fishenv/Track-v0", 4, **SHORT), n_stack=n_stack)
    assert venv.observation_space.shape == (n_stack * width,)
    plain = FishSB3VecEnv("fishenv/Track-v0", 4, **SHORT)
    stacked, raw = _step_wrapped(venv), _step_wrapped(plain)
    first = stacked[0]
    assert first.shape == (4, n_stack * width)
    np.testing.assert_array_equal(first[:, -width:], raw[0])
    assert not first[:, :-width].any()  # zeros before the first observation
    ends = 0
    for x, y in zip(stacked[1:], raw[1:], strict=True):
        np.testing.assert_array_equal(x[0][:, -width:], y[0])  # the newest frame last
        np.testing.assert_array_equal(x[2], y[2])
        for i in np.flatnonzero(x[2]):
            ends += 1
            # A new episode starts its stack afresh; the terminal one keeps the old frames.
            assert not x[0][i, :-width].any()
            terminal = x[3][i]["terminal_observation"]
            assert terminal.shape == (n_stack * width,)
            np.testing.assert_array_equal(terminal[-width:], y[3][i]["terminal_observation"])
    assert ends >= 4


@pytest.mark.skipif(not HAS_MOVIEPY, reason="VecVideoRecorder needs moviepy (not installed)")
def test_vec_video_recorder_over_the_adapter(tmp_path):
    venv = FishSB3VecEnv("fishenv/SCurve-v0", 2, render_mode="rgb_array", **SHORT)
    venv = VecVideoRecorder(venv, str(tmp_path), record_video_trigger=lambda t: t == 0,
                            video_length=20)  # fmt: skip
    _step_wrapped(venv, steps=30)
    venv.close()
    assert list(tmp_path.glob("*.mp4"))


def test_adapter_renders_the_frame_vec_video_recorder_reads():
    # Without moviepy: the tiled frame of get_images() that VecVideoRecorder would encode.
    venv = FishSB3VecEnv("fishenv/SCurve-v0", 2, render_mode="rgb_array")
    venv.reset()
    frame = venv.render(mode="rgb_array")
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert len(venv.get_images()) == 2


# --- the CleanRL-style PPO example ------------------------------------------------------------


def test_ppo_example_runs_and_logs_episodic_returns():
    pytest.importorskip("torch")
    done = subprocess.run(
        [
            sys.executable,
            "examples/ppo_cleanrl.py",
            *"--total-timesteps 2048 --seed 1".split(),
            "--update-epochs",
            "2",
        ],  # fmt: skip
        capture_output=True,
        text=True,
        timeout=120,
        cwd=ROOT,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    returns = re.findall(r"episodic_return=(-?[0-9.]+(?:e[-+]?\d+)?)", done.stdout)
    assert returns, done.stdout[-2000:]
    assert all(np.isfinite(float(r)) for r in returns)
    # One rollout: every episode that ended before its last step masked one autoreset step.
    masked = int(re.search(r"masked_steps=(\d+)", done.stdout).group(1))
    assert 0 < masked <= len(returns)
