"""Seeded reproducibility beyond the env's contract (test_conformance_env.py: same seed, same
rollout, on every id): the same rollout in a fresh process, the random tracks' draws, fresh
entropy without a seed, the integrators."""

from __future__ import annotations

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
from _rollout import (
    PRELUDE,
    rollout_hash,
)

import fishenv

ENV_IDS = list(fishenv.ENV_IDS)
N_STEPS = 1000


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


def test_unseeded_first_reset_draws_fresh_entropy():
    tracks = []
    for _ in range(3):
        env = gym.make("fishenv/RandomTrack-v0")
        env.reset()
        tracks.append(env.unwrapped.core.path_positions())
    assert not (np.array_equal(tracks[0], tracks[1]) and np.array_equal(tracks[1], tracks[2]))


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
