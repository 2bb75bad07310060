"""The Stable-Baselines3 contract: SB3's env checker on every id, the SB3 VecEnv adapter
(`fishenv.sb3.FishSB3VecEnv`) against `DummyVecEnv` over `gymnasium.make` and the single envs
on every id, the adapter against the native vector env's episodes, its surface (attributes,
methods, images, errors, threads, the step limit), SB3's VecEnv wrappers over it, and
`make_vec_env` with `DummyVecEnv` and `SubprocVecEnv` equal for one seed. Runs where SB3 is
installed.

SB3's own tests (tests/test_env_checker.py, tests/test_vec_envs.py, tests/test_vec_normalize.py,
tests/test_vec_monitor.py) were the yardstick; these are our own tests of the same behaviour.
Training, reloading and `evaluate --sb3` are test_sb3.py's.
"""

from __future__ import annotations

import doctest
import importlib.util
import multiprocessing
import pickle
import warnings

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
    VecCheckNan,
    VecFrameStack,
    VecMonitor,
    VecNormalize,
    VecVideoRecorder,
)
from stable_baselines3.common.vec_env.base_vec_env import tile_images  # noqa: E402

import fishenv.sb3  # noqa: E402
from fishenv.sb3 import FishSB3VecEnv  # noqa: E402
from fishenv.vector import FishVectorEnv  # noqa: E402

ENV_IDS = list(fishenv.ENV_IDS)
HAS_MOVIEPY = importlib.util.find_spec("moviepy") is not None

#: Short episodes of both kinds: lost track (0.5 m off the path, terminated) and the env's
#: own step limit (truncated), so a few hundred steps cross many episode ends.
SHORT = {"episode_steps": 40, "lose_track_distance": 0.5}


def _actions(rng, n, bias=0.3):
    return np.clip(rng.uniform(-1.0, 1.0, (n, 2)) + bias, -1.0, 1.0).astype(np.float32)


def _random_actions(rng, n):
    # Beyond the box on purpose: the env clips, on both sides alike.
    return rng.uniform(-1.3, 1.3, (n, 2)).astype(np.float32)


def _same(a, b, where: str) -> None:
    if not np.array_equal(a, b):  # the quick check; NaNs equal in the thorough one
        np.testing.assert_array_equal(a, b, err_msg=where)


def _assert_infos_equal(ours: list[dict], theirs: list[dict], context: str = "") -> None:
    assert len(ours) == len(theirs)
    for i, (mine, their) in enumerate(zip(ours, theirs, strict=True)):
        assert mine.keys() == their.keys(), f"{context} sub-env {i}"
        for key, value in their.items():
            _same(mine[key], value, f"{context} {i} {key}")


# --- the env checker ------------------------------------------------------------------------------


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_sb3_check_env_passes_without_warnings(env_id):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(gym.make(env_id).unwrapped, warn=True)
        check_env(gym.make(env_id), warn=True)
        check_env(gym.make(env_id, render_mode="rgb_array"), warn=True, skip_render_check=False)
    assert [str(w.message) for w in caught] == []


# --- the adapter against DummyVecEnv, the single envs and the native vector env -----------------


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_adapter_equals_dummy_vec_env_and_single_envs_bit_for_bit(env_id):
    n, seed = 3, 21
    ours = FishSB3VecEnv(env_id, n, **SHORT)
    theirs = DummyVecEnv([lambda: gym.make(env_id, **SHORT) for _ in range(n)])
    singles = [gym.make(env_id, **SHORT) for _ in range(n)]
    assert ours.observation_space == theirs.observation_space
    assert ours.action_space == theirs.action_space
    assert ours.seed(seed) == theirs.seed(seed) == [seed + i for i in range(n)]
    obs = ours.reset()
    np.testing.assert_array_equal(obs, theirs.reset())
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(obs[i], env.reset(seed=seed + i)[0])
    _assert_infos_equal(ours.reset_infos, theirs.reset_infos, "reset")
    rng = np.random.default_rng(0)
    ends = {"terminated": 0, "truncated": 0}
    for t in range(150):
        # The first sub-env is pushed off the track; the others act at random, beyond the box.
        actions = _random_actions(rng, n)
        actions[0] = _actions(rng, 1, bias=0.5)[0]
        obs, rewards, dones, infos = ours.step(actions)
        t_obs, t_rewards, t_dones, t_infos = theirs.step(actions)
        assert obs.dtype == t_obs.dtype == np.float32
        assert rewards.dtype == np.float64 and dones.dtype == t_dones.dtype == np.bool_
        np.testing.assert_array_equal(obs, t_obs, err_msg=f"step {t}")
        # The adapter keeps the env's float64 reward; DummyVecEnv stores float32.
        np.testing.assert_array_equal(rewards.astype(np.float32), t_rewards)
        np.testing.assert_array_equal(dones, t_dones)
        for i, env in enumerate(singles):
            mine, their = infos[i], t_infos[i]
            # DummyVecEnv adds no `is_success`; everything it reports, the adapter does equally.
            assert set(mine) - {"is_success"} == set(their), f"step {t} sub-env {i}"
            for key, value in their.items():
                _same(mine[key], value, f"step {t} {i} {key}")
            s_obs, s_reward, term, trunc, s_info = env.step(actions[i])
            assert rewards[i] == s_reward  # the env's float64, not DummyVecEnv's float32
            assert dones[i] == (term or trunc)
            assert mine["TimeLimit.truncated"] == (trunc and not term)
            for key, value in s_info.items():
                _same(mine[key], value, f"step {t} {i} {key}")
            assert ("terminal_observation" in mine) == bool(dones[i])
            if dones[i]:
                ends["truncated" if trunc else "terminated"] += 1
                np.testing.assert_array_equal(mine["terminal_observation"], s_obs)
                assert mine["is_success"] == (s_info["end_reason"] == "goal")
                s_obs, _ = env.reset()  # the generator continued: a new track
                assert ours.reset_infos[i] == {}  # the batch reports the ended step's info
            np.testing.assert_array_equal(obs[i], s_obs)
    assert ends["terminated"] >= 2 and ends["truncated"] >= 2 and sum(ends.values()) >= 6, ends


def _adapter_episodes(venv, policy, steps):
    """Each sub-env's finished episodes (observation arrays) through the SB3 adapter."""
    obs = venv.reset()
    current, finished = [[o] for o in obs], [[] for _ in obs]
    for _ in range(steps):
        obs, _, dones, infos = venv.step(policy(obs))
        for i, done in enumerate(dones):
            if done:  # same-step autoreset: obs[i] already starts the next episode
                finished[i].append(np.array([*current[i], infos[i]["terminal_observation"]]))
                current[i] = [obs[i]]
            else:
                current[i].append(obs[i])
    return finished


def _native_episodes(envs, policy, steps, seed):
    """The same through FishVectorEnv (next-step autoreset: the reset step ignores actions)."""
    obs, _ = envs.reset(seed=seed)
    current, finished = [[o] for o in obs], [[] for _ in obs]
    for _ in range(steps):
        obs, _, terms, truncs, info = envs.step(policy(obs))
        for i in range(len(obs)):
            if info["autoreset"][i]:
                current[i] = [obs[i]]
            else:
                current[i].append(obs[i])
                if terms[i] or truncs[i]:
                    finished[i].append(np.array(current[i]))
    return finished


def test_adapter_plays_the_native_vector_envs_episodes():
    """Same seeds, same observation-dependent policy: every sub-env plays the same episodes
    through the adapter as through the native vector env (which lags one step per reset)."""
    n, seed = 3, 40
    weights = np.random.default_rng(1).normal(0.0, 0.5, (29, 2))

    def policy(obs):
        return np.tanh(obs @ weights).astype(np.float32)

    ours = FishSB3VecEnv("fishenv/RandomTrack-v0", n, **SHORT)
    ours.seed(seed)
    mine = _adapter_episodes(ours, policy, 400)
    native = _native_episodes(FishVectorEnv(n, preset="RandomTrack", **SHORT), policy, 400, seed)
    assert sum(len(e) for e in native) >= 6
    for a, b in zip(mine, native, strict=True):
        assert len(a) >= len(b) >= 1
        for x, y in zip(a, b, strict=False):
            np.testing.assert_array_equal(x, y)


def test_two_threads_equal_one_thread():
    """Above 64 sub-envs per thread the batch splits over the pool: same results."""
    n, rng = 130, np.random.default_rng(5)
    one = FishSB3VecEnv("fishenv/RandomTrack-v0", n, **SHORT)
    two = FishSB3VecEnv("fishenv/RandomTrack-v0", n, num_threads=2, **SHORT)
    one.seed(3), two.seed(3)
    np.testing.assert_array_equal(one.reset(), two.reset())
    ended = 0
    for _ in range(120):
        actions = _random_actions(rng, n)
        (o1, r1, d1, i1), (o2, r2, d2, i2) = one.step(actions), two.step(actions)
        np.testing.assert_array_equal(o1, o2)
        np.testing.assert_array_equal(r1, r2)
        np.testing.assert_array_equal(d1, d2)
        for i in np.flatnonzero(d1):
            np.testing.assert_array_equal(
                i1[i]["terminal_observation"], i2[i]["terminal_observation"]
            )
        ended += int(d1.sum())
    assert ended > n


def test_max_episode_steps_is_the_envs_own_limit():
    venv = FishSB3VecEnv("fishenv/SCurve-v0", 2, max_episode_steps=5)
    venv.reset()
    for step in range(1, 6):
        _, _, dones, infos = venv.step(np.zeros((2, 2), dtype=np.float32))
        assert dones.all() == (step == 5)
    assert infos[0]["end_reason"] == "time_limit" and infos[0]["TimeLimit.truncated"]
    assert infos[0]["time"] == pytest.approx(5 * 0.02)  # the ended step's info


# --- the adapter's surface ------------------------------------------------------------------


def test_module_doctests_run():
    result = doctest.testmod(fishenv.sb3, verbose=False, report=True, raise_on_error=False)
    assert result.failed == 0 and result.attempted >= 3


def test_adapter_bad_input_names_the_argument():
    with pytest.raises(ValueError, match="`num_envs`.*got 0"):
        FishSB3VecEnv("fishenv/SCurve-v0", 0)
    with pytest.raises(TypeError, match="`num_envs`"):
        FishSB3VecEnv("fishenv/SCurve-v0", 2.0)
    with pytest.raises(ValueError, match="`env_id`.*CartPole"):
        FishSB3VecEnv("CartPole-v1", 1)
    with pytest.raises(ValueError, match="`dt`"):
        FishSB3VecEnv("fishenv/SCurve-v0", 1, dt=-1.0)
    venv = FishSB3VecEnv("fishenv/SCurve-v0", 2)
    venv.reset()
    with pytest.raises(ValueError, match=r"`actions`.*\(2, 2\)"):
        venv.step_async(np.zeros((3, 2), dtype=np.float32))
    with pytest.raises(ValueError, match="`actions`.*bool"):
        venv.step_async(np.zeros((2, 2), dtype=bool))
    with pytest.raises(ValueError, match="`actions`.*finite"):
        venv.step(np.array([[0.5, 0.5], [np.inf, 0.0]], dtype=np.float32))
    # float64 actions are clipped before narrowing; non-finite ones are refused, not clipped.
    for bad in (np.inf, -np.inf, np.nan):
        with pytest.raises(ValueError, match="`actions`.*finite"):
            venv.step(np.array([[0.5, 0.5], [bad, 0.0]], dtype=np.float64))
    # The rejected steps moved no sub-env: the next one equals a fresh adapter's first step.
    fresh = FishSB3VecEnv("fishenv/SCurve-v0", 2)
    fresh.reset()
    actions = np.full((2, 2), 0.5, dtype=np.float32)
    np.testing.assert_array_equal(venv.step(actions)[0], fresh.step(actions)[0])
    with pytest.raises(RuntimeError, match="step_async"):
        venv.step_wait()


def test_adapter_attributes_methods_and_images():
    venv = FishSB3VecEnv("fishenv/CircleObstacles-v0", 2, render_mode="rgb_array")
    venv.reset()
    assert venv.get_attr("dt") == [0.05, 0.05]
    assert venv.get_attr("render_mode", indices=1) == ["rgb_array"]
    assert venv.get_attr("spec", indices=[0])[0].id == "fishenv/CircleObstacles-v0"
    with pytest.raises(AttributeError, match="`attr_name`.*'state'"):
        venv.get_attr("state")
    with pytest.raises(AttributeError, match="read-only.*'dt'"):
        venv.set_attr("dt", 0.1)
    with pytest.raises(IndexError, match="`indices`.*got 2"):
        venv.get_attr("dt", indices=[2])
    frames = venv.env_method("render", indices=[1])
    assert len(frames) == 1 and frames[0].shape == (480, 480, 3)
    with pytest.raises(AttributeError, match="`method_name`.*'reset'"):
        venv.env_method("reset")
    assert venv.env_is_wrapped(gym.wrappers.TimeLimit) == [False, False]
    # The tiled frame of get_images() that VecVideoRecorder encodes.
    images = venv.get_images()
    assert len(images) == 2 and images[0].shape == (480, 480, 3) and images[0].dtype == np.uint8
    np.testing.assert_array_equal(images[1], frames[0])
    frame = venv.render(mode="rgb_array")
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    np.testing.assert_array_equal(frame, tile_images(images))
    venv.close()
    with pytest.raises(ValueError, match="`render_mode`"):
        FishSB3VecEnv("fishenv/SCurve-v0", 1, render_mode="human")


# --- SB3's VecEnv wrappers over the adapter ----------------------------------------------------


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


def test_vec_check_nan_accepts_the_adapter_and_catches_bad_actions():
    venv = VecCheckNan(FishSB3VecEnv("fishenv/RandomTrack-v0", 3, **SHORT), raise_exception=True)
    venv.seed(0)
    venv.reset()
    rng = np.random.default_rng(2)
    for _ in range(150):  # through episode ends: reset observations are checked too
        obs, rewards, dones, _ = venv.step(_random_actions(rng, 3))
        assert np.isfinite(obs).all() and np.isfinite(rewards).all()
    with pytest.raises(ValueError, match="nan"):
        venv.step(np.full((3, 2), np.nan, dtype=np.float32))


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
                            video_length=10)  # fmt: skip
    _step_wrapped(venv, steps=15)
    venv.close()
    assert list(tmp_path.glob("*.mp4"))


# --- SB3's own vector envs over the registered ids --------------------------------------------


def _rollout(venv, steps, seed=0):
    venv.seed(seed)
    out = [venv.reset()]
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        obs, rewards, dones, infos = venv.step(_actions(rng, venv.num_envs))
        out.append((obs, np.asarray(rewards, np.float32), dones, infos))
    venv.close()
    return out


@pytest.mark.slow  # worker processes that import SB3 and torch: seconds each
@pytest.mark.parametrize("start_method", ["forkserver", "spawn"])
def test_make_vec_env_dummy_equals_subproc(start_method):
    # Cross-process determinism: SB3 cloudpickles the env factories (not envs) into its
    # workers, which import fishenv, draw the random tracks and reset after episode ends.
    env_id = "fishenv/RandomTrack-v0"
    if start_method == "forkserver":
        # The workers start from a server that has imported SB3 and fishenv once.
        multiprocessing.set_forkserver_preload(["stable_baselines3", "fishenv"])
    runs = []
    for cls, kwargs in (
        (DummyVecEnv, {}),
        (SubprocVecEnv, {"start_method": start_method}),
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
    assert ends >= 4, "episodes ended and were reset inside the workers"
