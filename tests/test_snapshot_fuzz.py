"""Damaged snapshots: each one is either refused with a `ValueError` naming `state`, or it
restores an env or agent that then steps or acts, and answers its getters, raising nothing
but `ValueError` (no `InternalError`, no `PanicException`, no hang). A bounded fuzz runs with
the suite; a long run, not in CI, as the Rust fuzzes are run:

    FISHENV_FUZZ_SECONDS=300 pytest tests/test_snapshot_fuzz.py
"""

from __future__ import annotations

import os
import struct
import time

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import fishenv
from fishenv import _core
from fishenv.agents import DWA, NMPC, PurePursuit

#: Longest a step or act of a restored object may take: a guard against hangs only.
DEADLINE = 10.0
#: Special numbers written over 8 bytes.
SPECIALS = [float("nan"), float("inf"), -1.0, 0.0, 1e300, 1e-300, 2.4e-11, 1e9]


def _snapshot(core) -> bytes:
    _, (data,) = core.__reduce__()
    return data


def _targets() -> tuple[list[bytes], list[tuple[bytes, bytes]]]:
    """Every id's env before its first reset and mid-episode; each agent before its reset,
    after it and after acting, with the env beside it."""
    envs = []
    for env_id in fishenv.ENV_IDS:
        env = gym.make(env_id).unwrapped
        envs.append(_snapshot(env.core))
        env.reset(seed=2)
        for _ in range(30):
            env.step(np.array([0.5, -0.3], dtype=np.float32))
        envs.append(_snapshot(env.core))
    agents = []
    for env_id in [
        "fishenv/CircleObstacles-v0",
        "fishenv/RandomTrack-v0",
        "fishenv/RandomTrackMoving-v0",
    ]:
        for agent_cls in (NMPC, PurePursuit, DWA):
            env, agent = gym.make(env_id).unwrapped, agent_cls()
            env.reset(seed=4)
            agents.append((_snapshot(agent._core), _snapshot(env.core)))
            agent.reset(env)
            agents.append((_snapshot(agent._core), _snapshot(env.core)))
            for _ in range(10):
                env.step(agent.act(env))
            agents.append((_snapshot(agent._core), _snapshot(env.core)))
    return envs, agents


def _numbers(data: bytes) -> np.ndarray:
    """Offsets of 8 bytes that read as a plausible float64 (a magnitude in [1e-6, 1e6]):
    mostly the snapshot's real numbers, where one flipped bit does the most harm."""
    values = np.ndarray((len(data) - 7,), dtype="<f8", buffer=data, strides=(1,))
    return np.flatnonzero((np.abs(values) >= 1e-6) & (np.abs(values) <= 1e6))


def _damaged(rng: np.random.Generator, data: bytes, numbers: np.ndarray) -> bytes:
    """Bit flips, overwritten bytes, a truncation, inserted bytes, a flipped bit or a special
    value in a number, or a small integer over a byte; mostly near the ends, where every
    field but the path's samples lies."""
    b, n = bytearray(data), len(data)

    def at() -> int:
        where = rng.integers(3)
        if where == 0:
            return int(rng.integers(min(n, 1024)))
        if where == 1:
            return int(rng.integers(max(0, n - 1024), n))
        return int(rng.integers(n))

    def number() -> int:
        near = numbers[(numbers < 1024) | (numbers >= n - 1024)]
        pool = near if len(near) and rng.integers(3) else numbers
        return int(pool[rng.integers(len(pool))])

    how = rng.integers(7)
    if how == 0:
        for _ in range(rng.integers(1, 4)):
            b[at()] ^= 1 << int(rng.integers(8))
    elif how == 1:
        i = at()
        run = rng.integers(256, size=int(rng.integers(1, 9)), dtype=np.uint8).tobytes()
        b[i : i + len(run)] = run[: n - i]
    elif how == 2:
        del b[at() :]
    elif how == 3:
        i = at()
        b[i:i] = rng.integers(256, size=int(rng.integers(1, 9)), dtype=np.uint8).tobytes()
    elif how == 4:
        i = number()
        b[i + int(rng.integers(8))] ^= 1 << int(rng.integers(8))
    elif how == 5:
        i = number()
        b[i : i + 8] = struct.pack("<d", SPECIALS[rng.integers(len(SPECIALS))])
    else:
        b[at()] = [0, 1, 2, 0x7F, 0x80, 0xFF][rng.integers(6)]
    return bytes(b)


def _timed(call, *args):
    started = time.perf_counter()
    result = call(*args)
    elapsed = time.perf_counter() - started
    assert elapsed < DEADLINE, f"{call.__name__} took {elapsed:.1f} s"
    return result


def _restored(restore, data: bytes):
    try:
        return restore(data)
    except ValueError as e:
        assert str(e).startswith("invalid `state`: "), e
        return None


def _exercise_env(data: bytes, rng: np.random.Generator) -> None:
    core = _restored(_core._restore_env, data)
    if core is None:
        return
    for _ in range(10):
        action = rng.uniform(-1, 1, 2).astype(np.float32)
        try:
            _, _, terminated, truncated, _ = _timed(core.step, action)
        except ResetNeeded:  # restored before its first reset
            terminated = truncated = True
        if terminated or truncated:
            try:
                _timed(core.reset, int(rng.integers(2**32)))
            except ValueError:  # settings no track satisfies with this seed
                return
    t = core.time
    _ = (core.state, core.steps, core.max_episode_steps, core.path_info(), core.obstacles())
    _ = (core.path_positions(), core.reference(t), core.reference_state(t + 1.0), core.config())
    core.render(32, 32)


def _exercise_agent(data: bytes, env_data: bytes) -> None:
    agent = _restored(_core._restore_agent, data)
    if agent is None:
        return
    env = _core._restore_env(env_data)
    for _ in range(5):
        try:
            action = _timed(agent.act, env)
        except ResetNeeded:  # restored before its reset
            try:
                agent.reset(env)
            except ValueError:  # settings this env cannot take (e.g. Nc beyond its Np)
                return
            continue
        assert np.all(np.abs(action) <= 1.0), action
        _ = (agent.last_solve, agent.predicted_trajectory, agent.horizons, agent.kind)
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break


def _fuzz(rng: np.random.Generator, targets, cases: int | None, seconds: float | None) -> int:
    envs, agents = targets
    numbers = {data: _numbers(data) for data in [*envs, *(a for a, _ in agents)]}
    started, done = time.perf_counter(), 0
    while (cases is None or done < cases) and (
        seconds is None or time.perf_counter() - started < seconds
    ):
        i = int(rng.integers(len(envs) + len(agents)))
        if i < len(envs):
            _exercise_env(_damaged(rng, envs[i], numbers[envs[i]]), rng)
        else:
            data, env_data = agents[i - len(envs)]
            _exercise_agent(_damaged(rng, data, numbers[data]), env_data)
        done += 1
    return done


def test_damaged_snapshots_are_refused_naming_state_or_restore_working_objects():
    _fuzz(np.random.default_rng(13), _targets(), cases=2000, seconds=None)


@pytest.mark.skipif(
    "FISHENV_FUZZ_SECONDS" not in os.environ, reason="a long run: set FISHENV_FUZZ_SECONDS"
)
def test_damaged_snapshots_for_a_bounded_time():
    seconds = float(os.environ["FISHENV_FUZZ_SECONDS"])
    seed = time.time_ns()
    cases = _fuzz(np.random.default_rng(seed), _targets(), cases=None, seconds=seconds)
    print(f"{cases} damaged snapshots in {seconds} s (seed {seed})")
