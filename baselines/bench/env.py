"""Steps per second of one fishenv env through `gymnasium.make`, with random actions.

    python -m baselines.bench.env [--steps 200000] [--ids fishenv/SCurve-v0 ...]

Actions are drawn up front (uniform in the action box, seeded) so the timing measures the
env, not the sampler; an episode end triggers a reset, counted in the time.
"""

from __future__ import annotations

import argparse
import platform
import time

import gymnasium as gym
import numpy as np

import fishenv


def steps_per_second(env_id: str, steps: int, seed: int = 0) -> float:
    env = gym.make(env_id)
    env.reset(seed=seed)
    actions = np.random.default_rng(seed).uniform(-1, 1, (steps, 2)).astype(np.float32)
    step = env.step
    start = time.perf_counter()
    for action in actions:
        _, _, terminated, truncated, _ = step(action)
        if terminated or truncated:
            env.reset()
    elapsed = time.perf_counter() - start
    env.close()
    return steps / elapsed


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.bench.env", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--steps", type=int, default=200_000, help="steps per id")
    parser.add_argument("--ids", nargs="*", default=list(fishenv.ENV_IDS), help="env ids")
    parser.add_argument("--repeats", type=int, default=3, help="best of this many runs")
    args = parser.parse_args(argv)
    if args.steps <= 0 or args.repeats <= 0:
        parser.error("--steps and --repeats must be positive")
    print(
        f"fishenv {fishenv.__version__}, Python {platform.python_version()}, {platform.machine()}"
    )
    print(f"{'env id':32s} {'steps/s (best of ' + str(args.repeats) + ')':>24s}")
    for env_id in args.ids:
        best = max(steps_per_second(env_id, args.steps) for _ in range(args.repeats))
        print(f"{env_id:32s} {best:24,.0f}")


if __name__ == "__main__":
    main()
