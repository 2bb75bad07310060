"""The vector env contract: the native vector env (`gymnasium.make_vec`'s default for every
id) against Gymnasium's own SyncVectorEnv over `gymnasium.make` envs, in every autoreset mode,
through episode ends: the same observations, rewards, flags and infos (every key, values and
dtypes, the `_key` masks), spaces, `np_random_seed`, frames per sub-env, the spec; bad actions
as SyncVectorEnv treats them; and the native env's own surface (seed lists, threads,
`copy=False`, `render_envs`, the `autoreset` key, errors naming the argument).

Gymnasium's own tests (tests/vector/test_vector_env.py, test_autoreset.py,
tests/envs/registration/test_make_vec.py, tests/wrappers/vector/) were the yardstick; these
are our own tests of the same behaviour. AsyncVectorEnv is test_processes_threads.py's.
"""

from __future__ import annotations

import importlib.util
import pickle
from collections.abc import Sequence

import gymnasium as gym
import numpy as np
import pytest
from _rollout import obs_dim
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import fishenv
from fishenv.vector import FishVectorEnv

ENV_IDS = list(fishenv.ENV_IDS)
HAS_MOVIEPY = importlib.util.find_spec("moviepy") is not None
MODES = [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED]
# Short episodes of both kinds: the env's own step limit (truncated) and, with the biased
# actions below, lost tracks (terminated).
SHORT = {"episode_steps": 30, "lose_track_distance": 0.3}
# The native env's one key that SyncVectorEnv has not (the sub-envs reset by this step).
EXTRA = {"autoreset", "_autoreset"}


def _action_stream(seed: int, shape: tuple[int, ...], bias: float = 0.5):
    """Random float32 actions pushed off the track by `bias`, so episodes end early."""
    rng = np.random.default_rng(seed)
    while True:
        yield np.clip(rng.uniform(-1.0, 1.0, shape) + bias, -1.0, 1.0).astype(np.float32)


def _sync(env_id, n=4, mode=AutoresetMode.NEXT_STEP, **kwargs):
    fns = [lambda: gym.make(env_id, **kwargs) for _ in range(n)]
    return SyncVectorEnv(fns, autoreset_mode=mode)


def _equal(a, b, where):
    """Equal values and dtypes, recursively through tuples, dicts and object arrays; the
    native env's `autoreset` keys aside."""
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
    a, b = np.asarray(a), np.asarray(b)
    assert a.dtype == b.dtype and a.shape == b.shape, (where, a.dtype, b.dtype, a.shape, b.shape)
    if not np.array_equal(a, b):  # the quick check; NaNs equal in the thorough one
        np.testing.assert_array_equal(a, b, err_msg=where)


def _run_against(native, sync, mode, steps, seed=7):
    """Steps both with the same random actions, comparing everything; returns the
    (terminations, truncations) seen. The first sub-env's actions are pushed off the track
    (it loses it), the last one's are small (it runs into the step limit)."""
    n = native.num_envs
    got, want = native.reset(seed=seed), sync.reset(seed=seed)
    _equal(got, want, "reset")
    assert native.np_random_seed == sync.np_random_seed
    assert not got[1]["autoreset"].any() and got[1]["_autoreset"].all()
    rng = np.random.default_rng(seed)
    biases, scales = np.linspace(0.9, 0.0, n)[:, None], np.linspace(1.0, 0.05, n)[:, None]
    ended = np.zeros(n, bool)  # the sub-envs whose last step ended their episode
    kinds = np.zeros(2, int)
    for t in range(steps):
        actions = np.clip(scales * rng.uniform(-1, 1, (n, 2)) + biases, -1, 1)
        got, want = native.step(actions.astype(np.float32)), sync.step(actions.astype(np.float32))
        _equal(got, want, f"step {t}")
        done = want[2] | want[3]
        # The sub-envs this step reset: the last step's ends (next-step), this step's
        # (same-step), none (disabled).
        reset = {AutoresetMode.NEXT_STEP: ended, AutoresetMode.SAME_STEP: done}.get(mode, 0 * done)
        np.testing.assert_array_equal(got[4]["autoreset"], reset, err_msg=f"step {t}")
        assert got[4]["_autoreset"].all()
        kinds += [int(want[2].sum()), int(want[3].sum())]
        ended = done
        if mode == AutoresetMode.DISABLED and done.any():
            options = {"reset_mask": done.copy()}
            seeds = [int(s) for s in rng.integers(1000, size=n)]
            # One dict each: SyncVectorEnv.reset pops "reset_mask" from the dict it is given.
            reset_got = native.reset(seed=seeds, options=dict(options))
            _equal(reset_got, sync.reset(seed=seeds, options=dict(options)), f"reset {t}")
            ended = np.zeros(n, bool)
    assert native.np_random_seed == sync.np_random_seed
    return tuple(kinds)


# --- the native env equals SyncVectorEnv --------------------------------------------------------


@pytest.mark.parametrize("mode", MODES, ids=[m.value for m in MODES])
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_native_equals_sync_vector_env_through_episode_ends(env_id, mode):
    n = 3
    if mode == AutoresetMode.NEXT_STEP:  # the default, of make_vec's default mode
        native = gym.make_vec(env_id, num_envs=n, **SHORT)
        assert isinstance(native, FishVectorEnv)
        explicit = gym.make_vec(env_id, num_envs=2, vectorization_mode="vector_entry_point")
        assert isinstance(explicit, FishVectorEnv)
    else:
        native = gym.make_vec(env_id, num_envs=n, autoreset_mode=mode, **SHORT)
    sync = _sync(env_id, n, mode, **SHORT)
    assert native.metadata["autoreset_mode"] == sync.metadata["autoreset_mode"] == mode
    single = gym.make(env_id)
    assert native.single_observation_space == sync.single_observation_space
    assert native.single_observation_space == single.observation_space
    assert native.single_action_space == sync.single_action_space == single.action_space
    assert native.observation_space == sync.observation_space
    assert native.observation_space.shape == (n, obs_dim(env_id))
    assert native.action_space == sync.action_space and native.action_space.shape == (n, 2)
    assert native.num_envs == sync.num_envs == n
    terminations, truncations = _run_against(native, sync, mode, steps=100)
    assert terminations >= 1 and truncations >= 1, (terminations, truncations)
    assert terminations + truncations >= 2 * n
    native.close()
    sync.close()


@pytest.mark.parametrize(
    ("env_id", "n", "steps"),
    [
        ("fishenv/CircleObstacles-v0", 1, 200),
        ("fishenv/RandomTrack-v0", 1, 200),
        ("fishenv/CircleObstacles-v0", 64, 60),
        ("fishenv/RandomTrack-v0", 64, 60),
    ],
)
def test_native_equals_make_vecs_sync_mode_at_the_ids_own_limits(env_id, n, steps):
    # One sub-env and 64; the ids' own step limits (ends come from terminations); the sync
    # reference as make_vec builds it, seeding sub-env i with seed + i.
    native = gym.make_vec(env_id, num_envs=n)
    sync = gym.make_vec(env_id, num_envs=n, vectorization_mode="sync")
    assert isinstance(sync, SyncVectorEnv)
    terminations, _ = _run_against(native, sync, AutoresetMode.NEXT_STEP, steps)
    assert terminations >= 1
    obs, _ = native.reset(seed=10)
    for i in (0, n - 1):
        np.testing.assert_array_equal(obs[i], gym.make(env_id).reset(seed=10 + i)[0])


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


def test_max_episode_steps_truncates_in_the_core():
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=2, max_episode_steps=3)
    envs.reset(seed=0)
    flags = [envs.step(np.zeros((2, 2), np.float32))[3] for _ in range(4)]
    assert [f.tolist() for f in flags] == [[False] * 2, [False] * 2, [True] * 2, [False] * 2]


# --- seeding ------------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [42, None, [5, None, 9, 11]])
def test_np_random_seed_as_sync_reports_it(seed):
    native = gym.make_vec("fishenv/SCurve-v0", num_envs=4)
    sync = _sync("fishenv/SCurve-v0", 4)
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


def test_fresh_vector_env_seeds_unseeded_sub_envs_apart():
    envs = gym.make_vec("fishenv/RandomTrack-v0", num_envs=3)
    obs, _ = envs.reset(seed=[None, None, 5])
    assert not np.array_equal(obs[0], obs[1])
    single = gym.make("fishenv/RandomTrack-v0")
    np.testing.assert_array_equal(obs[2], single.reset(seed=5)[0])


def test_threads_do_not_change_the_numbers():
    outputs = []
    for threads in (1, 2):
        envs = gym.make_vec("fishenv/RandomTrack-v0", num_envs=300, num_threads=threads)
        envs.reset(seed=1)
        rng = np.random.default_rng(0)
        trace = []
        for _ in range(60):
            actions = rng.uniform(-1.2, 1.2, (300, 2)).astype(np.float32)
            obs, rewards, terms, truncs, _ = envs.step(actions)
            trace.append((obs, rewards, terms, truncs))
        outputs.append(trace)
    for a, b in zip(*outputs, strict=True):
        for x, y in zip(a, b, strict=True):
            np.testing.assert_array_equal(x, y)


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


# --- rendering ----------------------------------------------------------------------------------


@pytest.mark.parametrize("num_envs", [2, 6])
def test_render_gives_one_frame_per_sub_env_equal_to_sync(num_envs):
    env_id = "fishenv/CircleObstacles-v0"
    native = gym.make_vec(env_id, num_envs=num_envs, render_mode="rgb_array")
    sync = _sync(env_id, num_envs, render_mode="rgb_array")
    native.reset(seed=0)
    sync.reset(seed=0)
    actions = np.zeros((num_envs, 2), np.float32)
    for _ in range(5):
        native.step(actions)
        sync.step(actions)
    frames, frames_sync = native.render(), sync.render()
    # What RecordVideo._capture_frame asserts, and what it then reads of each frame.
    assert isinstance(frames, Sequence) and len(frames) == len(frames_sync) == num_envs
    for a, b in zip(frames, frames_sync, strict=True):
        assert a.shape == (480, 480, 3) and a.dtype == b.dtype == np.uint8
        np.testing.assert_array_equal(a, b)


def test_render_envs_draws_the_first_k_sub_envs():
    few = gym.make_vec(
        "fishenv/CircleObstacles-v0", num_envs=6, render_mode="rgb_array", render_envs=4
    )
    few.reset(seed=0)
    frames = few.render()
    assert len(frames) == 4 and all(f.shape == (480, 480, 3) for f in frames)


def test_render_without_mode_warns():
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=2)
    envs.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert envs.render() is None


@pytest.mark.skipif(not HAS_MOVIEPY, reason="RecordVideo needs moviepy (not installed)")
def test_vector_record_video(tmp_path):
    from gymnasium.wrappers.vector import RecordVideo

    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=3, render_mode="rgb_array", **SHORT)
    folder = tmp_path / "videos"  # a new folder: an existing one is a warning (an error here)
    envs = RecordVideo(envs, str(folder), episode_trigger=lambda ep: ep == 0, video_length=5)
    envs.reset(seed=0)
    for _ in range(6):
        envs.step(np.zeros((3, 2), np.float32))
    envs.close()
    assert list(folder.glob("*.mp4"))


# --- bad input ----------------------------------------------------------------------------------


def test_bad_actions_raise_what_sync_vector_env_raises():
    native, sync = gym.make_vec("fishenv/SCurve-v0", num_envs=2), _sync("fishenv/SCurve-v0", 2)
    native.reset(seed=0)
    sync.reset(seed=0)
    for actions in [
        0,
        0.5,
        None,
        np.zeros((3, 2), np.float32),
        np.zeros((2, 3), np.float32),
        [[0.0, 0.0]] * 3,
    ]:
        with pytest.raises(Exception) as want:
            sync.step(actions)
        with pytest.raises(type(want.value), match="`actions`"):
            native.step(actions)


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
    cases = [
        (bad, "`actions`: must be finite; env 2"),
        (np.zeros((3, 2), np.float32), r"`actions`: must have shape \(4, 2\)"),
        (np.zeros((4, 2), bool), "`actions`: must have a floating-point or integer dtype"),
        (np.zeros(8, np.float32), "actions"),
    ]
    # float64 actions are clipped before narrowing to float32; ±inf must not become ±1.
    for wide in (np.inf, -np.inf, np.nan):
        actions = np.full((4, 2), 0.5)
        actions[1, 0] = wide
        cases.append((actions, "`actions`: must be finite"))
    for actions, match in cases:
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
    with pytest.raises(ValueError, match="`num_threads`"):
        gym.make_vec("fishenv/SCurve-v0", num_envs=1, num_threads=2**70)
    with pytest.raises(ValueError, match="`bogus`: unknown keyword; accepted: waypoints"):
        gym.make_vec("fishenv/SCurve-v0", num_envs=2, bogus=1)


def test_integer_and_wide_float_actions_are_read_as_the_single_env_reads_them():
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=2)
    reference = gym.make_vec("fishenv/SCurve-v0", num_envs=2)
    envs.reset(seed=0)
    reference.reset(seed=0)
    for ints in [
        np.array([[1, -1], [0, 3]]),
        np.array([[1, -1], [0, 3]], np.int32),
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
    # Finite float64 beyond float32's range is clipped, as the single env clips it.
    one = gym.make_vec("fishenv/SCurve-v0", num_envs=1)
    one.reset(seed=0)
    obs, *_ = one.step(np.array([[1e300, -1e300]]))
    single = gym.make("fishenv/SCurve-v0")
    single.reset(seed=0)
    expected, *_ = single.step(np.array([1.0, -1.0], np.float32))
    np.testing.assert_array_equal(obs[0], expected)


def test_the_vector_env_refuses_pickling_with_a_clear_error():
    envs = gym.make_vec("fishenv/SCurve-v0", num_envs=2, vectorization_mode="vector_entry_point")
    with pytest.raises(TypeError, match="FishVectorEnv cannot be pickled"):
        pickle.dumps(envs)
    envs.close()


# --- the spec -----------------------------------------------------------------------------------

MAKE_VEC_KWARGS = {
    "num_envs": {"num_envs": 3},
    "sync": {"vectorization_mode": "sync"},
    "render_mode": {"render_mode": "rgb_array"},
    "keyword": {"speed": 0.3},
    "max_episode_steps": {"max_episode_steps": 5},
    "sync_max_episode_steps": {"vectorization_mode": "sync", "max_episode_steps": 5},
}
# Every id with make_vec's defaults; the keywords (read the same for every id) on one.
SPEC_CASES = [(env_id, "default") for env_id in ENV_IDS] + [
    ("fishenv/RandomTrack-v0", kwargs) for kwargs in MAKE_VEC_KWARGS
]


@pytest.mark.parametrize(("env_id", "kwargs"), SPEC_CASES)
def test_make_vec_spec_remakes_the_same_vector_env(env_id, kwargs):
    envs = gym.make_vec(env_id, **MAKE_VEC_KWARGS.get(kwargs, {}))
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


# --- vector wrappers ----------------------------------------------------------------------------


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
    for _ in range(100):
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
