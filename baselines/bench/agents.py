"""Control-step time of Pure Pursuit, DWA and the learned MLP (Rust) beside a plain-Python DWA.

    python -m baselines.bench.agents [--scenarios fishenv/SCurve-v0 ...] [--steps N] [--seed S]

For each scenario, one closed-loop episode (seed 0) of each Rust agent, run in Rust by
`run_episode` (every `act` timed in Rust), and up to `--steps` steps (default 300) of the
NumPy DWA (`baselines.peers.python_dwa.PythonDWA`: the same samples, model, admissibility and
cost, without the Rust agent's escape), timed around its `act` while it steps the env.
The shipped MLP policy (`fishenv.agents.MLP`) runs twice: in Rust (`rust-mlp`, timed inside
`act`) and called from Python once per step as a policy loop calls it (`python-call-mlp`,
timed around `agent.act(env)`, the pyo3 call included). Prints the control-step time
distribution (median, p95, p99, µs) against the targets (PP ≤ 2 µs, DWA ≤ 200 µs, MLP ≤ 10 µs
median) and the ratio of DWA medians, Python ÷ Rust, the Rust
median taken over the same first steps (the two agents choose the same actions there unless
the Rust one escapes, so they visit the same states).
"""

from __future__ import annotations

import argparse
import itertools
import platform
import time

import gymnasium as gym
import numpy as np

import fishenv
from baselines.peers.python_dwa import PythonDWA
from fishenv.agents import DWA, MLP, PurePursuit

PAPER_IDS = ["fishenv/SCurve-v0", "fishenv/Cloverleaf-v0", "fishenv/CircleObstacles-v0"]

#: Median control-step targets (µs).
TARGETS_US = {"rust-pp": 2.0, "rust-dwa": 200.0, "rust-mlp": 10.0, "python-call-mlp": 10.0}


def summarise(times: np.ndarray) -> dict:
    return {
        "median_us": float(np.median(times) * 1e6),
        "p95_us": float(np.percentile(times, 95) * 1e6),
        "p99_us": float(np.percentile(times, 99) * 1e6),
        "steps": int(times.size),
    }


def rust_agent(agent, env_id: str, seed: int) -> tuple[dict, np.ndarray]:
    episode = agent.run_episode(gym.make(env_id), seed=seed)
    times = np.asarray(episode["act_times"])
    row = summarise(times)
    row["end"] = episode["end_reason"]
    return row, times


def timed_loop(env, act, max_steps: int | None = None) -> dict:
    """Steps `env` (just reset) with `act(env)`, each call timed from Python, until the episode
    ends or `max_steps`; the time distribution and how it ended ("cap": `max_steps`)."""
    times = []
    end = "cap"
    steps = itertools.count() if max_steps is None else range(max_steps)
    for _ in steps:
        start = time.perf_counter()
        action = act(env)
        times.append(time.perf_counter() - start)
        _, _, terminated, truncated, info = env.step(action)
        if terminated or truncated:
            end = info["end_reason"]
            break
    row = summarise(np.array(times))
    row["end"] = end
    return row


def python_call(agent, env_id: str, seed: int) -> dict:
    """`agent.act(env)` timed from Python over one episode of a `gymnasium.make` env."""
    env = gym.make(env_id)
    env.reset(seed=seed)
    agent.reset(env)
    return timed_loop(env, agent.act)


def python_dwa(env_id: str, seed: int, max_steps: int) -> dict:
    env = gym.make(env_id)
    env.reset(seed=seed)
    return timed_loop(env, PythonDWA(env).act, max_steps)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.bench.agents", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--scenarios", nargs="*", default=PAPER_IDS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--steps", type=int, default=300, help="cap on the Python DWA's steps (default 300)"
    )
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error("--steps must be at least 1")
    print(
        f"fishenv {fishenv.__version__}, Python {platform.python_version()}, "
        f"NumPy {np.__version__}, {platform.machine()}"
    )
    print(
        f"{'scenario':28s} {'agent':11s} {'median µs':>10s} {'p95 µs':>9s} {'p99 µs':>9s} "
        f"{'steps':>6s} {'end':>9s} {'target':>12s} {'py/rust':>8s}"
    )
    for env_id in args.scenarios:
        pp, _ = rust_agent(PurePursuit(), env_id, args.seed)
        dwa, dwa_times = rust_agent(DWA(), env_id, args.seed)
        py = python_dwa(env_id, args.seed, args.steps)
        mlp, _ = rust_agent(MLP(), env_id, args.seed)
        mlp_call = python_call(MLP(), env_id, args.seed)
        rust_same_steps = float(np.median(dwa_times[: py["steps"]]) * 1e6)
        ratio = py["median_us"] / rust_same_steps
        rows = [("rust-pp", pp), ("rust-dwa", dwa), ("python-dwa", py), ("rust-mlp", mlp)]
        for name, r in [*rows, ("python-call-mlp", mlp_call)]:
            target = TARGETS_US.get(name)
            verdict = ""
            if target is not None:
                verdict = f"≤{target:g} {'ok' if r['median_us'] <= target else 'MISS'}"
            extra = f"{ratio:7.1f}x" if name == "python-dwa" else ""
            print(
                f"{env_id:28s} {name:11s} {r['median_us']:10.1f} {r['p95_us']:9.1f} "
                f"{r['p99_us']:9.1f} {r['steps']:6d} {r['end']:>9s} {verdict:>12s} {extra:>8s}"
            )
    print(
        "py/rust: median Python DWA ÷ median Rust DWA over the same first steps "
        "(Rust timed inside act, Python around act)."
    )


if __name__ == "__main__":
    main()
