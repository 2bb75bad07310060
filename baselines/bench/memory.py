"""Resident memory over a long run: one env through `gymnasium.make`, 10^7 steps by default.

    python -m baselines.bench.memory [--id fishenv/RandomTrack-v0] [--steps 10000000]

Prints the resident set size (VmRSS, KiB) before the run and after every tenth of it; flat
numbers mean nothing accumulates per step or per episode. Actions are a pool of seeded random
actions, cycled, so the sampler allocates nothing either.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np

import fishenv


def rss_kib() -> int:
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.bench.memory", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--id", default="fishenv/RandomTrack-v0", choices=list(fishenv.ENV_IDS))
    parser.add_argument("--steps", type=int, default=10_000_000)
    args = parser.parse_args(argv)
    if args.steps < 10:
        parser.error("--steps must be at least 10")
    env = gym.make(args.id)
    env.reset(seed=0)
    actions = np.random.default_rng(0).uniform(-0.3, 0.3, (4096, 2)).astype(np.float32)
    step, chunk = env.step, args.steps // 10
    print(f"fishenv {fishenv.__version__}, {args.id}, {args.steps:,} steps")
    print(f"{'steps':>12s} {'episodes':>9s} {'RSS KiB':>9s} {'elapsed s':>10s}")
    start, episodes = time.perf_counter(), 0
    print(f"{0:12,d} {0:9d} {rss_kib():9d} {0.0:10.1f}")
    for k in range(1, 11):
        for i in range(chunk):
            _, _, terminated, truncated, _ = step(actions[i & 4095])
            if terminated or truncated:
                env.reset()
                episodes += 1
        print(f"{k * chunk:12,d} {episodes:9d} {rss_kib():9d} {time.perf_counter() - start:10.1f}")


if __name__ == "__main__":
    main()
