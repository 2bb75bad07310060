"""Seeded reproducibility: same seed -> bit-identical rollouts, in this process and a fresh one."""

from __future__ import annotations

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from _rollout import (
    PRELUDE,
    assert_info_equal,
    assert_records_equal,
    rollout,
    rollout_hash,
)

import fishenv

ENV_IDS = list(fishenv.ENV_IDS)
N_STEPS = 1000


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_same_seed_gives_identical_rollouts(env_id):
    first = rollout(env_id, 7, N_STEPS)
    second = rollout(env_id, 7, N_STEPS)
    assert sum(r[0] == "step" for r in first) == N_STEPS
    assert_records_equal(first, second)
    # A different action stream changes the rollout (the comparison can fail).
    other = rollout(env_id, 8, N_STEPS)
    assert not all(
        np.array_equal(a[1], b[1]) for a, b in zip(first, other, strict=False) if a[0] == b[0]
    )


def test_rollout_hash_matches_a_fresh_process():
    here = {env_id: rollout_hash(env_id, 11, N_STEPS) for env_id in ENV_IDS}
    # The same rollout code, imported by the fresh interpreter.
    script = (
        PRELUDE
        + "import json\nfrom _rollout import rollout_hash\n"
        + f"print(json.dumps({{i: rollout_hash(i, 11, {N_STEPS}) for i in {ENV_IDS!r}}}))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=False
    )
    assert done.returncode == 0, done.stderr
    fresh = json.loads(done.stdout.strip().splitlines()[-1])
    assert fresh == here
    assert len(set(here.values())) == len(ENV_IDS)


def test_random_track_differs_between_seeds_and_repeats_per_seed():
    env = gym.make("fishenv/RandomTrack-v0")
    core = env.unwrapped.core
    tracks, obstacles = [], []
    for seed in range(6):
        env.reset(seed=seed)
        tracks.append(core.path_positions())
        obstacles.append(core.obstacles())
    for i in range(len(tracks)):
        for j in range(i + 1, len(tracks)):
            a, b = tracks[i], tracks[j]
            assert a.shape != b.shape or not np.array_equal(a, b), (i, j)
    twin = gym.make("fishenv/RandomTrack-v0")
    for seed in range(6):
        obs, _ = twin.reset(seed=seed)
        again, _ = env.reset(seed=seed)
        assert np.array_equal(obs, again)
        assert np.array_equal(twin.unwrapped.core.path_positions(), tracks[seed])
        assert np.array_equal(twin.unwrapped.core.obstacles(), obstacles[seed])
        assert np.array_equal(twin.unwrapped.state, env.unwrapped.state)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_seeded_reset_then_unseeded_resets_reproduce(env_id):
    def sequence():
        env = gym.make(env_id)
        core = env.unwrapped.core
        out = []
        for seed in (3, None, None, 5, None):
            obs, info = env.reset(seed=seed)
            out.append((obs, core.path_positions(), core.obstacles(), info))
        return out

    a, b = sequence(), sequence()
    for (oa, pa, xa, ia), (ob, pb, xb, ib) in zip(a, b, strict=True):
        assert np.array_equal(oa, ob)
        assert np.array_equal(pa, pb)
        assert np.array_equal(xa, xb)
        assert_info_equal(ia, ib)
    if env_id.startswith("fishenv/RandomTrack"):
        # The unseeded resets continue the stream: a new track each time.
        assert not np.array_equal(a[0][1], a[1][1])
        assert not np.array_equal(a[1][1], a[2][1])
    else:
        # Only the random tracks draw anything at reset.
        assert all(np.array_equal(a[0][0], r[0]) for r in a)


def test_unseeded_first_reset_draws_fresh_entropy():
    tracks = []
    for _ in range(3):
        env = gym.make("fishenv/RandomTrack-v0")
        env.reset()
        tracks.append(env.unwrapped.core.path_positions())
    assert not (np.array_equal(tracks[0], tracks[1]) and np.array_equal(tracks[1], tracks[2]))


def test_fixed_presets_ignore_the_seed():
    for env_id in ENV_IDS:
        if "RandomTrack" in env_id:
            continue
        env = gym.make(env_id)
        a, ia = env.reset(seed=1)
        b, ib = env.reset(seed=123456789)
        assert np.array_equal(a, b)
        assert_info_equal(ia, ib)


def test_integrators_differ_but_each_is_deterministic():
    def states(integrator):
        env = gym.make("fishenv/Track-v0", integrator=integrator)
        env.reset(seed=0)
        for _ in range(50):
            env.step(np.array([0.7, 0.3], dtype=np.float32))
        return env.unwrapped.state

    assert np.array_equal(states("rk4"), states("rk4"))
    assert np.array_equal(states("euler"), states("euler"))
    assert not np.array_equal(states("rk4"), states("euler"))
