"""The seeded track pool (`num_tracks`, `track_seed`; `fishenv/RandomTrackPool-v0`) from Python:
the pool's tracks are a function of the config, each reset picks one from its seed, every
track is visited, the vector env equals the single envs, pickles continue bit for bit, bad
settings name the keyword with its range."""

from __future__ import annotations

import pickle
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import fishenv

POOL_ID = "fishenv/RandomTrackPool-v0"


def _tracks(env_id: str, seeds, **config) -> list[tuple[int | None, bytes]]:
    env = gym.make(env_id, **config)
    core = env.unwrapped.core
    out = []
    for seed in seeds:
        env.reset(seed=seed)
        out.append((core.track_index, core.path_positions().tobytes()))
    return out


def test_the_pool_id_is_random_track_with_200_tracks():
    config = gym.make(POOL_ID).unwrapped.config
    plain = gym.make("fishenv/RandomTrack-v0").unwrapped.config
    assert (config["num_tracks"], config["track_seed"]) == (200, 0)
    assert (plain["num_tracks"], plain["track_seed"]) == (None, 0)
    assert {k for k in config if config[k] != plain[k]} == {"num_tracks"}
    keys = fishenv.config_keys()
    assert keys["num_tracks"]["low"] == 1 and keys["num_tracks"]["high"] == 10_000
    assert keys["track_seed"]["high"] == 2**32 - 1


def test_reset_picks_come_from_the_seed_and_visit_all_k_distinct_tracks():
    k = 6
    first = _tracks("fishenv/RandomTrack-v0", range(120), num_tracks=k, track_seed=4)
    again = _tracks("fishenv/RandomTrack-v0", range(120), num_tracks=k, track_seed=4)
    assert first == again
    picks = {index for index, _ in first}
    assert picks == set(range(k))
    by_index = {}
    for index, track in first:
        assert by_index.setdefault(index, track) == track, "one track per index"
    assert len(set(by_index.values())) == k, "k distinct tracks"
    # Another track_seed: other tracks; track 0 is RandomTrack's at reset(seed=track_seed).
    other = dict(_tracks("fishenv/RandomTrack-v0", range(60), num_tracks=k, track_seed=5))
    assert not set(other.values()) & set(by_index.values())
    fresh = _tracks("fishenv/RandomTrack-v0", [4])[0]
    assert fresh == (None, by_index[0])


def test_unseeded_resets_continue_the_stream_and_draw_obstacles_per_reset():
    env = gym.make("fishenv/RandomTrack-v0", num_tracks=2)
    core = env.unwrapped.core
    env.reset(seed=1)
    fields = {}
    for _ in range(40):
        env.reset()
        fields.setdefault(core.track_index, set()).add(core.obstacles().tobytes())
    assert set(fields) == {0, 1}
    assert min(len(v) for v in fields.values()) >= 5, "a new obstacle field per reset"
    assert core.pool_info()[:2] == (2, 2)
    assert gym.make("fishenv/RandomTrack-v0").unwrapped.core.pool_info() is None


def test_a_fresh_process_builds_the_same_pool_and_rollout():
    code = (
        "import gymnasium as gym, numpy as np, fishenv, hashlib\n"
        f"env = gym.make({POOL_ID!r}, num_tracks=7, track_seed=3)\n"
        "h = hashlib.sha256(); env.reset(seed=2)\n"
        "for a in np.random.default_rng(0).uniform(-1, 1, (600, 2)).astype(np.float32):\n"
        "    obs, r, te, tr, _ = env.step(a); h.update(obs.tobytes())\n"
        "    if te or tr: env.reset(); h.update(bytes([env.unwrapped.core.track_index]))\n"
        "print(h.hexdigest())\n"
    )
    run = [sys.executable, "-c", code]
    here = subprocess.run(run, capture_output=True, text=True, check=True).stdout
    exec_env = {}
    exec(code.replace("print(h.hexdigest())", "out = h.hexdigest()"), exec_env)
    assert here.strip() == exec_env["out"]


@pytest.mark.parametrize("num_envs", [1, 32])
def test_vector_env_equals_single_envs_bit_for_bit(num_envs):
    envs = gym.make_vec(POOL_ID, num_envs=num_envs, num_tracks=5)
    singles = [gym.make(POOL_ID, num_tracks=5) for _ in range(num_envs)]
    obs, _ = envs.reset(seed=20)
    for i, env in enumerate(singles):
        np.testing.assert_array_equal(obs[i], env.reset(seed=20 + i)[0])
    pending = [False] * num_envs
    rng = np.random.default_rng(1)
    resets = 0
    for _ in range(300):
        actions = rng.uniform(-1, 1, (num_envs, 2)).astype(np.float32)
        obs, rewards, terms, truncs, _ = envs.step(actions)
        for i, env in enumerate(singles):
            if pending[i]:
                single, reward, term, trunc = env.reset()[0], 0.0, False, False
                pending[i] = False
                resets += 1
            else:
                single, reward, term, trunc, _ = env.step(actions[i])
                pending[i] = term or trunc
            np.testing.assert_array_equal(obs[i], single)
            assert (rewards[i], terms[i], truncs[i]) == (reward, term, trunc)
    assert resets >= num_envs
    envs.close()


def test_pickled_env_continues_bit_for_bit_on_the_same_track():
    env = gym.make(POOL_ID, num_tracks=9, track_seed=11)
    core = env.unwrapped
    env.reset(seed=3)
    rng = np.random.default_rng(5)
    for _ in range(25):
        env.step(rng.uniform(-1, 1, 2).astype(np.float32))
    copy = pickle.loads(pickle.dumps(core))
    assert copy.core.track_index == core.core.track_index
    np.testing.assert_array_equal(copy.core.path_positions(), core.core.path_positions())
    actions = rng.uniform(-1, 1, (400, 2)).astype(np.float32)
    for a in actions:
        x, y = core.step(a), copy.step(a)
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1:4] == y[1:4]
        if x[2] or x[3]:
            np.testing.assert_array_equal(core.reset()[0], copy.reset()[0])
            assert copy.core.track_index == core.core.track_index
    # Before any reset, too.
    fresh = pickle.loads(pickle.dumps(gym.make(POOL_ID).unwrapped))
    np.testing.assert_array_equal(fresh.reset(seed=3)[0], gym.make(POOL_ID).reset(seed=3)[0])


@pytest.mark.parametrize(
    "bad, error",
    [(0, ValueError), (-3, ValueError), (10_001, ValueError), (2**70, ValueError)],
)
def test_bad_num_tracks_names_the_keyword_and_its_range(bad, error):
    with pytest.raises(error, match=r"num_tracks.*\[1, 10000\]"):
        gym.make("fishenv/RandomTrack-v0", num_tracks=bad)


@pytest.mark.parametrize("bad", [2.0, True, "8", [8]])
def test_a_num_tracks_of_another_type_is_a_type_error_naming_it(bad):
    with pytest.raises(TypeError, match="num_tracks"):
        gym.make(POOL_ID, num_tracks=bad)


def test_track_seed_needs_a_pool_and_num_tracks_a_random_track():
    with pytest.raises(ValueError, match=r"track_seed.*num_tracks"):
        gym.make("fishenv/RandomTrack-v0", track_seed=3)
    with pytest.raises(ValueError, match=r"track_seed.*\[0, 4294967295\]"):
        gym.make(POOL_ID, track_seed=2**32)
    with pytest.raises(ValueError, match="num_tracks"):
        gym.make("fishenv/CircleObstacles-v0", num_tracks=4)
    # None turns the pool off: today's RandomTrack.
    env = gym.make(POOL_ID, num_tracks=None)
    plain = gym.make("fishenv/RandomTrack-v0")
    np.testing.assert_array_equal(env.reset(seed=9)[0], plain.reset(seed=9)[0])
    assert env.unwrapped.core.track_index is None
