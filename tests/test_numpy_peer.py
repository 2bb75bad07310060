"""The NumPy peer (`baselines.peers.numpy_fish`) computes the same observations as the Rust env."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import fishenv  # noqa: F401
from baselines.peers.numpy_fish import NumpyFishBatch, NumpyFishEnv

ENV_ID = "fishenv/CircleObstacles-v0"
STEPS = 300


def actions(seed: int, shape: tuple[int, ...], scale: float) -> np.ndarray:
    return (np.random.default_rng(seed).uniform(-1, 1, shape) * scale).astype(np.float32)


@pytest.mark.parametrize(
    ("env_id", "seed", "scale"), [(ENV_ID, 0, 0.3), (ENV_ID, 1, 1.0), ("fishenv/SCurve-v0", 2, 0.3)]
)
def test_single_matches_rust(env_id: str, seed: int, scale: float) -> None:
    rust = gym.make(env_id)
    peer = NumpyFishEnv(env_id)
    obs_r, _ = rust.reset(seed=seed)
    obs_n = peer.reset(seed=seed)
    assert obs_n.dtype == np.float32 and obs_n.shape == (29,)
    np.testing.assert_allclose(obs_n, obs_r, rtol=0, atol=1e-3)
    for k, action in enumerate(actions(seed, (STEPS, 2), scale)):
        obs_r, rew_r, term_r, trunc_r, _ = rust.step(action)
        obs_n, rew_n, term_n, trunc_n = peer.step(action)
        np.testing.assert_allclose(obs_n, obs_r, rtol=0, atol=1e-3, err_msg=f"step {k}")
        assert rew_n == pytest.approx(rew_r, abs=1e-6), k
        assert (term_n, trunc_n) == (term_r, trunc_r), k
        if term_r or trunc_r:
            obs_r, _ = rust.reset()
            obs_n = peer.reset()
            np.testing.assert_allclose(obs_n, obs_r, rtol=0, atol=1e-3)
    rust.close()


def test_batch_matches_single_per_row() -> None:
    n = 6
    batch = NumpyFishBatch(ENV_ID, n)
    singles = [NumpyFishEnv(ENV_ID) for _ in range(n)]
    obs_b = batch.reset(seed=0)
    assert obs_b.shape == (n, 29) and obs_b.dtype == np.float32
    for i, single in enumerate(singles):
        np.testing.assert_array_equal(obs_b[i], single.reset())
    pending = [False] * n
    ends = 0
    # Full-scale actions end some episodes, which exercises the next-step autoreset.
    for k, acts in enumerate(actions(3, (STEPS, n, 2), 1.0)):
        obs_b, rew_b, term_b, trunc_b = batch.step(acts)
        for i, single in enumerate(singles):
            if pending[i]:
                obs, rew, term, trunc = single.reset(), 0.0, False, False
            else:
                obs, rew, term, trunc = single.step(acts[i])
            np.testing.assert_allclose(obs_b[i], obs, rtol=0, atol=1e-6, err_msg=f"{k}, {i}")
            assert rew_b[i] == pytest.approx(rew, abs=1e-9), (k, i)
            assert (term_b[i], trunc_b[i]) == (term, trunc), (k, i)
            pending[i] = term or trunc
            ends += pending[i]
    assert ends > 0, "no episode ended: the autoreset went untested"


def test_batch_matches_native_vector_env() -> None:
    n = 4
    native = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", copy=False)
    batch = NumpyFishBatch(ENV_ID, n)
    obs_v, _ = native.reset(seed=0)
    np.testing.assert_allclose(batch.reset(), obs_v, rtol=0, atol=1e-3)
    for acts in actions(4, (STEPS, n, 2), 1.0):
        obs_v, rew_v, term_v, trunc_v, _ = native.step(acts)
        obs_b, rew_b, term_b, trunc_b = batch.step(acts)
        np.testing.assert_allclose(obs_b, obs_v, rtol=0, atol=1e-3)
        np.testing.assert_allclose(rew_b, rew_v, rtol=0, atol=1e-6)
        np.testing.assert_array_equal(term_b, term_v)
        np.testing.assert_array_equal(trunc_b, trunc_v)
    native.close()
