"""Processes and threads: Gymnasium's AsyncVectorEnv (fork and spawn) agrees bit for bit with
SyncVectorEnv and the native vector env (which agree with each other on every id in
test_conformance_vector.py), worker errors reach the parent cleanly, and Python threads
stepping envs give the serial numbers and never corrupt an env."""

from __future__ import annotations

import contextlib
import functools
import math
import multiprocessing
import signal
import sys
import threading
from concurrent.futures import ThreadPoolExecutor

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AsyncVectorEnv, SyncVectorEnv

import fishenv  # noqa: F401  (registers the ids)

ENV_ID = "fishenv/RandomTrack-v0"
NUM_ENVS = 4
N_STEPS = 300
#: The thread tests' steps per env (cheap: no processes).
THREAD_STEPS = 2000
# Short episodes of both kinds (the step limit, lost tracks), so 300 steps hold many resets.
CONFIG = {"episode_steps": 40, "lose_track_distance": 0.5}

# Python >= 3.12 warns on fork() in a process with threads (the Rust thread pools of earlier
# tests); the workers here only run single envs, which use no thread pool.
FORK_WARNING = "ignore:This process .* is multi-threaded, use of fork:DeprecationWarning"


@contextlib.contextmanager
def _deadline(seconds: int, what: str):
    """Raise TimeoutError in the main thread if the block runs longer than `seconds`."""

    def expire(signum, frame):
        raise TimeoutError(f"{what} did not finish within {seconds} s (hang?)")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def _env_fns(n: int = NUM_ENVS) -> list:
    # A spec (not the id) so a spawned worker, which has not imported fishenv, can make it:
    # the spec's entry point imports fishenv.envs.
    spec = gym.spec(ENV_ID)
    return [functools.partial(gym.make, spec, **CONFIG) for _ in range(n)]


def _actions() -> np.ndarray:
    rng = np.random.default_rng(1)
    return rng.uniform(-1.0, 1.0, (N_STEPS, NUM_ENVS, 2)).astype(np.float32)


def _vector_rollout(envs, actions: np.ndarray) -> dict:
    obs, _ = envs.reset(seed=0)
    out = {"obs": [obs], "rewards": [], "terminations": [], "truncations": [], "infos": []}
    for action in actions:
        obs, rewards, terminations, truncations, info = envs.step(action)
        out["obs"].append(obs)
        out["rewards"].append(rewards)
        out["terminations"].append(terminations)
        out["truncations"].append(truncations)
        out["infos"].append(info)
    for key in ("obs", "rewards", "terminations", "truncations"):
        out[key] = np.stack(out[key])
    return out


def _assert_same_arrays(a: dict, b: dict, label: str) -> None:
    assert a["obs"].dtype == b["obs"].dtype == np.float32, label
    for key in ("obs", "rewards", "terminations", "truncations"):
        assert a[key].shape == b[key].shape, (label, key)
        if not np.array_equal(a[key], b[key]):
            bad = np.argwhere(a[key] != b[key])[0]
            pytest.fail(f"{label}: `{key}` differs, first at index {tuple(bad)}")


def _assert_same_infos(a: list, b: list, label: str) -> None:
    for step, (ia, ib) in enumerate(zip(a, b, strict=True)):
        assert ia.keys() == ib.keys(), (label, step)
        for key in ia:
            assert np.array_equal(ia[key], ib[key]), (label, step, key)


@pytest.fixture(scope="module")
def reference():
    """The SyncVectorEnv and native vector env runs, shared by the fork and spawn tests."""
    actions = _actions()
    sync = SyncVectorEnv(_env_fns())
    try:
        sync_run = _vector_rollout(sync, actions)
    finally:
        sync.close()
    native = gym.make_vec(
        ENV_ID, num_envs=NUM_ENVS, vectorization_mode="vector_entry_point", **CONFIG
    )
    try:
        native_run = _vector_rollout(native, actions)
    finally:
        native.close()
    # The runs go through autoresets of both kinds (else the comparison would miss
    # next-step autoreset).
    assert sync_run["terminations"].sum() > NUM_ENVS and sync_run["truncations"].sum() > 0
    return actions, sync_run, native_run


@pytest.mark.parametrize(
    "context",
    [
        pytest.param("fork", marks=pytest.mark.filterwarnings(FORK_WARNING)),
        # Each worker a fresh interpreter importing numpy, Gymnasium and fishenv: seconds.
        pytest.param("spawn", marks=pytest.mark.slow),
    ],
)
def test_async_vector_env_equals_sync_and_native(reference, context):
    if context not in multiprocessing.get_all_start_methods():
        pytest.skip(f"start method {context!r} not available")
    actions, sync_run, native_run = reference
    with _deadline(120, f"AsyncVectorEnv({context!r}) start"):
        envs = AsyncVectorEnv(_env_fns(), context=context)
    try:
        with _deadline(120, f"AsyncVectorEnv({context!r}) rollout"):
            async_run = _vector_rollout(envs, actions)
    finally:
        with _deadline(60, f"AsyncVectorEnv({context!r}).close()"):
            envs.close()
    assert all(p.exitcode is not None for p in envs.processes)
    _assert_same_arrays(async_run, sync_run, f"AsyncVectorEnv({context}) vs SyncVectorEnv")
    _assert_same_infos(async_run["infos"], sync_run["infos"], f"AsyncVectorEnv({context})")
    _assert_same_arrays(async_run, native_run, f"AsyncVectorEnv({context}) vs native")


@pytest.mark.filterwarnings(FORK_WARNING)
def test_worker_error_reaches_the_parent_and_close_does_not_hang():
    context = "fork" if "fork" in multiprocessing.get_all_start_methods() else "spawn"
    n = 4
    with _deadline(120, "AsyncVectorEnv start"):
        envs = AsyncVectorEnv(_env_fns(n), context=context)
    try:
        with _deadline(60, "AsyncVectorEnv step with a NaN action"):
            envs.reset(seed=0)
            actions = np.zeros((n, 2), dtype=np.float32)
            envs.step(actions)
            actions[2, 0] = np.nan
            # Gymnasium logs the worker's traceback through warnings before re-raising.
            with (
                pytest.raises(ValueError, match="action") as raised,
                pytest.warns(UserWarning) as logged,
            ):
                envs.step(actions)
    finally:
        with _deadline(60, "AsyncVectorEnv.close() after a worker error"):
            envs.close()
    assert "finite" in str(raised.value) and "NaN" in str(raised.value)
    messages = [str(w.message) for w in logged]
    assert any("Worker-2" in m for m in messages), messages
    assert any("ValueError" in m and "action" in m for m in messages), messages
    assert all(p.exitcode is not None for p in envs.processes)


def _thread_rollout(seed: int, barrier: threading.Barrier | None = None) -> dict:
    env = gym.make(ENV_ID)
    actions = np.random.default_rng(100 + seed).uniform(-1.0, 1.0, (THREAD_STEPS, 2))
    actions = actions.astype(np.float32)
    if barrier is not None:
        barrier.wait(timeout=60)
    obs, _ = env.reset(seed=seed)
    out = {"obs": [obs], "rewards": [], "flags": [], "time": []}
    for action in actions:
        obs, reward, terminated, truncated, info = env.step(action)
        out["obs"].append(obs)
        out["rewards"].append(reward)
        out["flags"].append((terminated, truncated))
        out["time"].append(info["time"])
        if terminated or truncated:
            obs, _ = env.reset()
            out["obs"].append(obs)
    env.close()
    return {key: np.array(value) for key, value in out.items()}


def test_threads_each_stepping_their_own_env_give_the_serial_results():
    serial = [_thread_rollout(seed) for seed in range(NUM_ENVS)]
    barrier = threading.Barrier(NUM_ENVS)
    with ThreadPoolExecutor(max_workers=NUM_ENVS) as pool:
        futures = [pool.submit(_thread_rollout, seed, barrier) for seed in range(NUM_ENVS)]
        threaded = [future.result(timeout=120) for future in futures]
    for seed, (a, b) in enumerate(zip(serial, threaded, strict=True)):
        for key in a:
            assert a[key].shape == b[key].shape, (seed, key)
            assert np.array_equal(a[key], b[key]), (seed, key)
    assert sum(r["flags"].any(axis=1).sum() for r in serial) > 0  # through resets
    # Different seeds, different rollouts (the comparison can fail).
    assert not np.array_equal(serial[0]["rewards"], serial[1]["rewards"])


def test_one_env_stepped_from_two_threads_never_corrupts():
    # Gymnasium's PassiveEnvChecker is itself not thread-safe (its first two steps share
    # `_previous_data` unlocked, so a racing step can fail after the env stepped): disabled
    # here, the rest of gym.make's stack (OrderEnforcing) is kept.
    env = gym.make("fishenv/Cloverleaf-v0", disable_env_checker=True)
    env.reset(seed=0)
    dt = env.unwrapped.dt
    per_thread = THREAD_STEPS // 2
    barrier = threading.Barrier(2)

    def hammer(seed: int) -> tuple[int, list[BaseException]]:
        # No lock: both threads call step() on the same env as fast as they can.
        actions = np.random.default_rng(seed).uniform(-0.3, 0.3, (per_thread, 2))
        actions = actions.astype(np.float32)
        ok, errors = 0, []
        barrier.wait(timeout=60)
        for action in actions:
            try:
                obs, reward, _, _, _ = env.step(action)
            except Exception as error:  # a clean Python exception is acceptable
                errors.append(error)
                continue
            assert obs.shape == (29,) and obs.dtype == np.float32
            assert np.isfinite(obs).all() and math.isfinite(reward)
            ok += 1
        return ok, errors

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)  # switch threads as often as possible
    try:
        with ThreadPoolExecutor(max_workers=2) as pool:
            results = [f.result(timeout=120) for f in [pool.submit(hammer, s) for s in (1, 2)]]
    finally:
        sys.setswitchinterval(interval)
    successes = sum(ok for ok, _ in results)
    errors = [e for _, errs in results for e in errs]
    assert successes + len(errors) == THREAD_STEPS
    for error in errors:
        # e.g. a borrow conflict; never a panic surfacing as a bare Rust error.
        assert type(error).__module__ in ("builtins", "fishenv._core"), repr(error)
        assert str(error), repr(error)
    assert successes > 0
    state = env.unwrapped.state
    assert state.shape == (5,) and np.isfinite(state).all()
    assert env.unwrapped.core.steps == successes
    assert abs(env.unwrapped.time - dt * successes) <= 1e-9
