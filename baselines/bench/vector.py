"""Env-steps per second of fishenv's native vector env beside Gymnasium's and a NumPy peer.

    python -m baselines.bench.vector [--env fishenv/CircleObstacles-v0] [--seconds 2]
    python -m baselines.bench.vector --compare fishenv/RandomTrackPool-v0 fishenv/RandomTrack-v0 \
        --fixed fishenv/CircleObstacles-v0 --action-scale 1 [--compare-n 8192]

One table, one machine, the same observation content everywhere (the NumPy peer,
`baselines.peers.numpy_fish`, matches the Rust observation to 1e-3; see tests/test_numpy_peer.py):

1. one fishenv env through `gymnasium.make` (reset by hand when an episode ends);
2. `gymnasium.vector.SyncVectorEnv` over N fishenv envs (`make_vec(..., "sync")`);
3. the native vector env (`make_vec(..., "vector_entry_point", copy=False)`) at several N,
   with 1 and 2 threads;
4. the NumPy single env and the NumPy batch at several N.

Actions are drawn up front, uniform in [-1, 1] and scaled by `--action-scale` (0.3: full-scale
random accelerations lose the track within ~100 steps; at 0.3 an episode lasts ~170 steps),
float32, a pool of 64 action arrays cycled. Each row runs `--seconds` of wall time (best of
`--repeats`); vector envs autoreset, so episode ends are part of the time. env-steps/s is
N × calls/s. Memory per env: peak-RSS growth (VmHWM, reset to VmRSS first via
/proc/self/clear_refs) over creating + resetting the env, and over 10 steps after it, in a
fresh subprocess per env at `--memory-n` envs.

`--compare ID ...` instead times the native vector env (`--compare-n` envs, 1 and 2 threads) on
each ID beside the `--fixed` id, the runs of a repeat interleaved (so a busy spell of this shared
machine slows all of them), and reports each as a ratio of the fixed id's throughput in the same
run; then one env through `gymnasium.make` on each ID beside the NumPy single env on the fixed id
(the NumPy peer needs a fixed path), and the memory per env of each ID. An ID may carry keywords:
`fishenv/RandomTrackPool-v0:num_tracks=1` (ints, floats, None).
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import time
from collections.abc import Callable

import gymnasium as gym
import numpy as np

import fishenv
from baselines.peers.numpy_fish import NumpyFishBatch, NumpyFishEnv

POOL = 64
SYNC_N = 64
VECTOR_NS = (1, 64, 1024, 8192)
NUMPY_NS = (64, 1024, 8192)
MEMORY_N = 65_536


def draw_actions(n: int | None, scale: float, seed: int = 0) -> np.ndarray:
    shape = (POOL, 2) if n is None else (POOL, n, 2)
    return (np.random.default_rng(seed).uniform(-1, 1, shape) * scale).astype(np.float32)


def timed(step: Callable[[np.ndarray], object], actions: np.ndarray, seconds: float) -> float:
    """Calls per second of `step` over `seconds` (clock read every 16 calls)."""
    calls = 0
    start = time.perf_counter()
    deadline = start + seconds
    while True:
        for k in range(16):
            step(actions[(calls + k) % POOL])
        calls += 16
        now = time.perf_counter()
        if now >= deadline:
            return calls / (now - start)


def parse_id(spec: str) -> tuple[str, dict]:
    """`ID[:key=value,...]` as (id, keywords); values are ints, floats or None."""
    env_id, _, rest = spec.partition(":")
    config: dict = {}
    for item in filter(None, rest.split(",")):
        key, _, text = item.partition("=")
        value: object = None if text == "None" else float(text) if "." in text else int(text)
        config[key] = value
    return env_id, config


def gym_single(env_id: str, scale: float, seconds: float) -> float:
    env_id, config = parse_id(env_id)
    env = gym.make(env_id, **config)
    env.reset(seed=0)

    def step(action: np.ndarray) -> None:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()

    rate = timed(step, draw_actions(None, scale), seconds)
    env.close()
    return rate


def gym_vector(env_id: str, n: int, scale: float, seconds: float, **kwargs) -> float:
    env_id, config = parse_id(env_id)
    envs = gym.make_vec(env_id, num_envs=n, **kwargs, **config)
    envs.reset(seed=0)
    rate = timed(envs.step, draw_actions(n, scale), seconds)
    envs.close()
    return n * rate


def numpy_single(env_id: str, scale: float, seconds: float) -> float:
    env = NumpyFishEnv(env_id)
    env.reset(seed=0)

    def step(action: np.ndarray) -> None:
        _, _, terminated, truncated = env.step(action)
        if terminated or truncated:
            env.reset()

    return timed(step, draw_actions(None, scale), seconds)


def numpy_batch(env_id: str, n: int, scale: float, seconds: float) -> float:
    batch = NumpyFishBatch(env_id, n)
    batch.reset(seed=0)
    return n * timed(batch.step, draw_actions(n, scale), seconds)


def _status_kib(field: str) -> int:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(field + ":"):
                return int(line.split()[1])
    raise KeyError(field)


def _reset_peak() -> bool:
    """Resets VmHWM (the peak RSS) to the current RSS; False where the kernel does not allow it."""
    try:
        with open("/proc/self/clear_refs", "w") as f:
            f.write("5")
        return True
    except OSError:
        return False


def _memory_child(kind: str, env_id: str, n: int, threads: int) -> None:
    """Runs in a fresh interpreter: prints the peak-RSS growth (bytes) over create + reset, and
    over 10 more steps. The peak (VmHWM) is reset to the current RSS first, so the import's
    transient peak does not hide the growth; without that, current-RSS growth is printed."""
    actions = draw_actions(n, 0.3)[:10].copy()
    peak = "VmHWM" if _reset_peak() else "VmRSS"
    base = _status_kib("VmRSS")
    env_id, config = parse_id(env_id)
    if kind == "vector":
        env = gym.make_vec(
            env_id,
            num_envs=n,
            vectorization_mode="vector_entry_point",
            num_threads=threads,
            copy=False,
            **config,
        )
    else:
        env = NumpyFishBatch(env_id, n)
    env.reset(seed=0)
    after_reset = _status_kib(peak)
    for a in actions:
        env.step(a)
    after_steps = _status_kib(peak)
    print(peak, 1024 * (after_reset - base), 1024 * (after_steps - base))


def memory_per_env(kind: str, env_id: str, n: int, threads: int = 2) -> tuple[float, float, str]:
    code = (
        "import sys; from baselines.bench.vector import _memory_child; "
        "_memory_child(sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4]))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code, kind, env_id, str(n), str(threads)],
        check=True,
        capture_output=True,
        text=True,
        cwd=os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__)))),
    ).stdout.split()
    return int(out[-2]) / n, int(out[-1]) / n, out[-3]


def verdict(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def compare(args: argparse.Namespace) -> None:
    """The `--compare` mode: each id's vector throughput as a ratio of the fixed id's."""
    ids, fixed, n, scale, sec = (
        args.compare,
        args.fixed,
        args.compare_n,
        args.action_scale,
        args.seconds,
    )
    print(
        f"fishenv {fishenv.__version__}, Python {platform.python_version()}, {os.cpu_count()} "
        f"CPUs; actions U(-{scale}, {scale}); {sec:g} s per run, best of {args.repeats}, "
        "interleaved"
    )
    everything = [fixed, *ids]
    best: dict[tuple[str, int], float] = {}
    for _ in range(args.repeats):
        for threads in (1, 2):
            for env_id in everything:
                rate = gym_vector(
                    env_id,
                    n,
                    scale,
                    sec,
                    vectorization_mode="vector_entry_point",
                    num_threads=threads,
                    copy=False,
                )
                best[env_id, threads] = max(best.get((env_id, threads), 0.0), rate)
    print()
    print(f"FishVectorEnv, N = {n}:")
    print(f"{'env':48s} {'threads':>7s} {'env-steps/s':>13s} {'× fixed':>8s}")
    for threads in (1, 2):
        for env_id in everything:
            rate = best[env_id, threads]
            ratio = rate / best[fixed, threads]
            print(f"{env_id:48s} {threads:7d} {rate:13,.0f} {ratio:8.2f}")
    singles = {}
    for _ in range(args.repeats):
        for env_id in everything:
            singles[env_id] = max(singles.get(env_id, 0.0), gym_single(env_id, scale, sec))
    np_single = max(numpy_single(parse_id(fixed)[0], scale, sec) for _ in range(args.repeats))
    print()
    print("one env through gymnasium.make (NumPy single env on the fixed id):")
    print(f"{'env':48s} {'steps/s':>13s} {'× NumPy':>8s}")
    for env_id in everything:
        print(f"{env_id:48s} {singles[env_id]:13,.0f} {singles[env_id] / np_single:8.2f}")
    print(f"{'NumPy single env (' + parse_id(fixed)[0] + ')':48s} {np_single:13,.0f}")
    memory = {env_id: memory_per_env("vector", env_id, args.memory_n) for env_id in ids}
    print()
    print(f"RSS growth per env at N = {args.memory_n:,} (2 threads, fresh subprocess each):")
    for env_id, (reset, steps, peak) in memory.items():
        print(f"{env_id:48s} create+reset {reset:9,.0f} B  +10 steps {steps:9,.0f} B  ({peak})")
    print()
    print("goals:")
    for env_id in ids:
        ratio = best[env_id, 2] / best[fixed, 2]
        print(
            f"  {env_id}: N={n}, 2 threads >= 0.5x {fixed}: {ratio:.2f}x  {verdict(ratio >= 0.5)}"
        )
        single = singles[env_id] / np_single
        print(f"  {env_id}: one env >= 2x NumPy single env: {single:.1f}x  {verdict(single >= 2)}")
        worst = max(memory[env_id][:2])
        print(f"  {env_id}: <= 4 KiB per env: {worst:,.0f} B  {verdict(worst <= 4096)}")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.bench.vector", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--env", default="fishenv/CircleObstacles-v0", help="env id")
    parser.add_argument("--seconds", type=float, default=2.0, help="wall time per row (s)")
    parser.add_argument("--repeats", type=int, default=3, help="best of this many runs per row")
    parser.add_argument("--action-scale", type=float, default=0.3, help="actions ~ U(-s, s)")
    parser.add_argument("--memory-n", type=int, default=MEMORY_N, help="envs for the RSS rows")
    parser.add_argument(
        "--compare", nargs="+", metavar="ID", help="time these ids beside --fixed instead"
    )
    parser.add_argument(
        "--fixed", default="fishenv/CircleObstacles-v0", help="the fixed-track id of --compare"
    )
    parser.add_argument("--compare-n", type=int, default=8192, help="envs of --compare")
    args = parser.parse_args(argv)
    if args.seconds <= 0 or args.repeats <= 0 or args.memory_n <= 0 or args.compare_n <= 0:
        parser.error("--seconds, --repeats, --memory-n and --compare-n must be positive")
    if args.compare:
        compare(args)
        return
    env_id, scale, sec = args.env, args.action_scale, args.seconds

    def best(fn: Callable[[], float]) -> float:
        return max(fn() for _ in range(args.repeats))

    print(
        f"fishenv {fishenv.__version__}, Python {platform.python_version()}, "
        f"numpy {np.__version__}, gymnasium {gym.__version__}, {platform.machine()}, "
        f"{os.cpu_count()} CPUs; {env_id}; actions U(-{scale}, {scale}); {sec:g} s per row"
    )
    rows: list[tuple[str, int, str, float]] = []  # (name, N, threads, env-steps/s)
    rows.append(("gym.make (one env)", 1, "-", best(lambda: gym_single(env_id, scale, sec))))
    sync = best(lambda: gym_vector(env_id, SYNC_N, scale, sec, vectorization_mode="sync"))
    rows.append(("SyncVectorEnv", SYNC_N, "-", sync))
    for threads in (1, 2):
        for n in VECTOR_NS:
            rate = best(
                lambda n=n, threads=threads: gym_vector(
                    env_id,
                    n,
                    scale,
                    sec,
                    vectorization_mode="vector_entry_point",
                    num_threads=threads,
                    copy=False,
                )
            )
            rows.append(("FishVectorEnv", n, str(threads), rate))
    np_single = best(lambda: numpy_single(env_id, scale, sec))
    rows.append(("NumPy single env", 1, "-", np_single))
    np_batch = {}
    for n in NUMPY_NS:
        np_batch[n] = best(lambda n=n: numpy_batch(env_id, n, scale, sec))
        rows.append(("NumPy batch", n, "-", np_batch[n]))

    print()
    print(
        f"{'env':20s} {'N':>6s} {'threads':>7s} {'env-steps/s':>13s} {'× Sync':>8s} {'× NumPy':>8s}"
    )
    for name, n, threads, rate in rows:
        peer = np_single if n == 1 else np_batch.get(n)
        vs_numpy = f"{rate / peer:8.2f}" if peer and not name.startswith("NumPy") else f"{'':8s}"
        print(f"{name:20s} {n:6d} {threads:>7s} {rate:13,.0f} {rate / sync:8.2f} {vs_numpy}")
    print("(× NumPy: against the NumPy batch at the same N; N = 1 against the NumPy single env)")

    mem_n = args.memory_n
    vec_mem = memory_per_env("vector", env_id, mem_n)
    np_mem = memory_per_env("numpy", env_id, mem_n)
    print()
    print(f"RSS growth per env at N = {mem_n:,} ({vec_mem[2]}, fresh subprocess each):")
    print(f"{'env':20s} {'create+reset B/env':>19s} {'+10 steps B/env':>16s}")
    print(f"{'FishVectorEnv (2 thr)':20s} {vec_mem[0]:19,.0f} {vec_mem[1]:16,.0f}")
    print(f"{'NumPy batch':20s} {np_mem[0]:19,.0f} {np_mem[1]:16,.0f}")

    single = rows[0][3]
    vec8192 = next(
        r for name, n, t, r in rows if name == "FishVectorEnv" and n == 8192 and t == "2"
    )
    goals = [
        ("FishVectorEnv N=8192, 2 threads >= 10M env-steps/s", f"{vec8192:,.0f}", vec8192 >= 10e6),
        ("  ... >= 20x SyncVectorEnv", f"{vec8192 / sync:.1f}x", vec8192 >= 20 * sync),
        (
            "  ... >= 5x NumPy batch (N=8192)",
            f"{vec8192 / np_batch[8192]:.1f}x",
            vec8192 >= 5 * np_batch[8192],
        ),
        ("single env >= 300,000 steps/s", f"{single:,.0f}", single >= 300_000),
        (
            "single env >= 2x NumPy single env",
            f"{single / np_single:.1f}x",
            single >= 2 * np_single,
        ),
        (
            f"<= 4 KiB per env at N = {mem_n:,}",
            f"{max(vec_mem[:2]):,.0f} B",
            max(vec_mem[:2]) <= 4096,
        ),
    ]
    print()
    print("goals:")
    for text, value, ok in goals:
        print(f"  {text:52s} {value:>14s}  {verdict(ok)}")


if __name__ == "__main__":
    main()
