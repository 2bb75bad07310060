"""The rollout, its hash and the record comparison shared by test_determinism and
test_pickling, in the test process and in the fresh interpreters those tests start.

pytest puts tests/ on `sys.path` (`pythonpath` in pyproject.toml); a fresh interpreter runs
`PRELUDE` first to do the same."""

from __future__ import annotations

import hashlib
from pathlib import Path

import gymnasium as gym
import numpy as np

import fishenv  # noqa: F401  (registers the ids)

TESTS_DIR = Path(__file__).resolve().parent
#: The first lines of a fresh interpreter's script, so that it can import this module.
PRELUDE = f"import sys\nsys.path.insert(0, {str(TESTS_DIR)!r})\n"


#: The ids whose obstacles move: their observation adds the 6 obstacle-velocity entries
#: after the 29, and their info the obstacles' positions and velocities.
MOVING_IDS = {"fishenv/MovingObstacles-v0", "fishenv/RandomTrackMoving-v0"}
MOVING_INFO_KEYS = {"obstacle_positions", "obstacle_velocities"}


def obs_dim(env_id: str) -> int:
    """The observation length of a registered id."""
    return 35 if env_id in MOVING_IDS else 29


def actions(n_steps: int, seed: int = 0) -> np.ndarray:
    """`n_steps` seeded actions, some beyond the action bounds (the env clips them)."""
    return np.random.default_rng(seed).uniform(-1.2, 1.2, (n_steps, 2)).astype(np.float32)


def continue_rollout(env: gym.Env, steps: np.ndarray) -> list:
    """Step `env` with `steps`, resetting it with seed=None on episode ends (continuing the
    env's stream): one ("step", obs, reward, terminated, truncated, info) record per action,
    each episode end followed by a ("reset", obs, info) record."""
    records = []
    for action in steps:
        obs, reward, terminated, truncated, info = env.step(action)
        records.append(("step", obs, reward, terminated, truncated, info))
        if terminated or truncated:
            obs, info = env.reset()
            records.append(("reset", obs, info))
    return records


def rollout(env_id: str, seed: int, n_steps: int) -> list:
    """A fresh `env_id` reset with `seed`, then `n_steps` actions drawn from `seed`."""
    env = gym.make(env_id)
    obs, info = env.reset(seed=seed)
    records = [("reset", obs, info), *continue_rollout(env, actions(n_steps, seed))]
    env.close()
    return records


def rollout_hash(env_id: str, seed: int, n_steps: int) -> str:
    digest = hashlib.sha256()
    for record in rollout(env_id, seed, n_steps):
        digest.update(record[1].tobytes())
        if record[0] == "step":
            digest.update(np.float64(record[2]).tobytes())
            digest.update(bytes([record[3], record[4]]))
    return digest.hexdigest()


def episodes_ended(records: list) -> int:
    """How many step records end an episode (terminated or truncated)."""
    return sum(r[0] == "step" and bool(r[3] or r[4]) for r in records)


def assert_info_equal(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        if isinstance(a[key], np.ndarray):
            assert a[key].dtype == b[key].dtype, key
            assert np.array_equal(a[key], b[key]), key
        else:
            assert type(a[key]) is type(b[key]), key
            assert a[key] == b[key], key


def assert_records_equal(ra: list, rb: list) -> None:
    """Bit-identical records: same kinds, observations, rewards, flags and infos, same types."""
    assert len(ra) == len(rb)
    for k, (a, b) in enumerate(zip(ra, rb, strict=True)):
        assert a[0] == b[0], k
        assert a[1].dtype == b[1].dtype == np.float32, k
        assert np.array_equal(a[1], b[1]), f"observation {k}"
        if a[0] == "step":
            assert type(a[2]) is type(b[2]) and a[2] == b[2], f"reward {k}: {a[2]!r} != {b[2]!r}"
            assert a[3] is b[3] and a[4] is b[4], f"flags {k}"
            assert_info_equal(a[5], b[5])
        else:
            assert_info_equal(a[2], b[2])
