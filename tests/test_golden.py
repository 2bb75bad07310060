"""Golden rollouts: every registered id reproduces the stored hash of a seeded rollout.

The hashes in `golden_rollouts.json` pin the physics, observation, reward and termination of
each released id. A deliberate change to any of them must bump the id's version (v0 -> v1)
and regenerate the file: `python tests/test_golden.py --regenerate`.
"""

from __future__ import annotations

import json
import multiprocessing
import pathlib
import sys

import pytest

import fishenv

GOLDEN_PATH = pathlib.Path(__file__).with_name("golden_rollouts.json")
ENV_IDS = list(fishenv.ENV_IDS)
N_STEPS = 1000
ACTION_SEED = 123
RESET_SEED = 0

# Shared verbatim with the spawned process (which cannot import this test module by name).
GOLDEN_SOURCE = '''
import hashlib

import gymnasium as gym
import numpy as np

import fishenv  # noqa: F401  (registers the ids)


def golden_hash(env_id, n_steps=1000, action_seed=123, reset_seed=0):
    """sha256 over every observation (float32 bytes, reset ones included), each step's reward
    (float64 bytes) and terminated/truncated (one byte each); seed=None resets on episode end."""
    env = gym.make(env_id)
    actions = np.random.default_rng(action_seed).uniform(-1.0, 1.0, (n_steps, 2))
    actions = actions.astype(np.float32)
    digest = hashlib.sha256()
    obs, _ = env.reset(seed=reset_seed)
    digest.update(np.asarray(obs, dtype=np.float32).tobytes())
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        digest.update(np.asarray(obs, dtype=np.float32).tobytes())
        digest.update(np.float64(reward).tobytes())
        digest.update(bytes([bool(terminated), bool(truncated)]))
        if terminated or truncated:
            obs, _ = env.reset(seed=None)
            digest.update(np.asarray(obs, dtype=np.float32).tobytes())
    env.close()
    return digest.hexdigest()


def golden_hashes(env_ids, n_steps, action_seed, reset_seed):
    return {i: golden_hash(i, n_steps, action_seed, reset_seed) for i in env_ids}
'''
_namespace: dict = {}
exec(compile(GOLDEN_SOURCE, "<golden>", "exec"), _namespace)
golden_hash = _namespace["golden_hash"]
golden_hashes = _namespace["golden_hashes"]


def _stored() -> dict:
    return json.loads(GOLDEN_PATH.read_text())


def _mismatch(env_id: str, stored: str, got: str, where: str) -> str:
    return (
        f"{env_id}: the golden rollout changed ({where}): stored {stored}, got {got}.\n"
        "The stored hash pins this id's physics, observation, reward and termination. If the "
        "change is deliberate, bump the env id's version (v0 -> v1, e.g. "
        f"{env_id.replace('-v0', '-v1')}), note it in the env's Version History, and "
        "regenerate tests/golden_rollouts.json (python tests/test_golden.py --regenerate); "
        "otherwise it is a regression."
    )


def _hashes_in_spawned_process() -> dict:
    # `eval` is picklable by reference; the child compiles GOLDEN_SOURCE itself.
    expr = "(exec(source, ns), ns['golden_hashes'](env_ids, n_steps, action_seed, reset_seed))[1]"
    args = {
        "source": GOLDEN_SOURCE,
        "ns": {},
        "env_ids": ENV_IDS,
        "n_steps": N_STEPS,
        "action_seed": ACTION_SEED,
        "reset_seed": RESET_SEED,
    }
    with multiprocessing.get_context("spawn").Pool(1) as pool:
        return pool.apply_async(eval, (expr, args)).get(timeout=120)


def test_golden_file_covers_every_registered_id():
    stored = _stored()
    assert stored["n_steps"] == N_STEPS
    assert stored["action_seed"] == ACTION_SEED
    assert stored["reset_seed"] == RESET_SEED
    missing = sorted(set(ENV_IDS) - set(stored["hashes"]))
    extra = sorted(set(stored["hashes"]) - set(ENV_IDS))
    assert not missing, (
        f"no golden hash for {missing}: add it (python tests/test_golden.py --regenerate)"
    )
    assert not extra, f"golden hashes for ids no longer registered: {extra}"
    assert len(set(stored["hashes"].values())) == len(ENV_IDS)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_rollout_matches_the_golden_hash(env_id):
    stored = _stored()["hashes"][env_id]
    got = golden_hash(env_id, N_STEPS, ACTION_SEED, RESET_SEED)
    assert got == stored, _mismatch(env_id, stored, got, "this process")


def test_rollout_matches_the_golden_hash_in_a_spawned_process():
    stored = _stored()["hashes"]
    fresh = _hashes_in_spawned_process()
    assert fresh.keys() == set(ENV_IDS)
    for env_id in ENV_IDS:
        assert fresh[env_id] == stored[env_id], _mismatch(
            env_id, stored[env_id], fresh[env_id], "fresh spawned process"
        )


def _regenerate() -> None:
    data = {
        "description": (
            "sha256 of a seeded rollout per env id (tests/test_golden.py: GOLDEN_SOURCE). "
            "A change requires bumping the id's version (v0 -> v1) and regenerating."
        ),
        "fishenv_version": fishenv.__version__,
        "n_steps": N_STEPS,
        "action_seed": ACTION_SEED,
        "reset_seed": RESET_SEED,
        "hashes": golden_hashes(ENV_IDS, N_STEPS, ACTION_SEED, RESET_SEED),
    }
    GOLDEN_PATH.write_text(json.dumps(data, indent=2) + "\n")
    print(f"wrote {GOLDEN_PATH}")


if __name__ == "__main__":
    if sys.argv[1:] != ["--regenerate"]:
        sys.exit("usage: python tests/test_golden.py --regenerate")
    _regenerate()
