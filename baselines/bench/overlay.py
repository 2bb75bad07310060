"""Milliseconds per frame of `FishEnvCore.render` with large overlays.

    python -m baselines.bench.overlay [--size 480] [--points 5000 20000 100000] [--repeats 3]

On `fishenv/CircleObstacles-v0` after a seeded reset, each frame drawn `--repeats` times
(the best kept) with an overlay of N points of one of three shapes:

* `scatter`: one plan of N points drawn uniformly over the frame and a tenth beyond its
  edges, so nearly every segment crosses much of it (the worst case: a long line per point);
* `walk`: one plan of N points, a random walk of steps of about 1 px (a long, dense plan);
* `markers`: N markers at random over the frame.

The plain frame (no overlay) is the baseline every row is compared with.
"""

from __future__ import annotations

import argparse
import platform
import time

import gymnasium as gym
import numpy as np

import fishenv


def _world(core, pixels: np.ndarray, size: int) -> np.ndarray:
    """The world points (m) that `pixels` ((N, 2): column, row) show in a `size` frame."""
    origin, unit = core.world_to_pixel(np.array([[0.0, 0.0], [1.0, 1.0]]), size, size)
    scale = unit - origin  # (+px per m, -px per m)
    return (pixels - origin) / scale


def overlays(core, n: int, size: int, seed: int = 0) -> dict[str, dict]:
    """The three overlays of `n` points (see the module)."""
    rng = np.random.default_rng(seed)
    scatter = _world(core, rng.uniform(-0.1 * size, 1.1 * size, (n, 2)), size)
    steps = rng.normal(0.0, 1.0, (n, 2))
    walk = _world(core, 0.5 * size + np.cumsum(steps, axis=0), size)
    markers = _world(core, rng.uniform(0, size, (n, 2)), size)
    return {
        "scatter": {"plans": [scatter]},
        "walk": {"plans": [walk]},
        "markers": {"markers": markers},
    }


def best_ms(render, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        start = time.perf_counter()
        render()
        best = min(best, time.perf_counter() - start)
    return 1e3 * best


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.bench.overlay", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--size", type=int, default=480, help="frame width and height (px)")
    parser.add_argument("--points", type=int, nargs="+", default=[5_000, 20_000, 100_000])
    parser.add_argument("--repeats", type=int, default=3, help="best of this many frames")
    args = parser.parse_args(argv)
    if not 16 <= args.size <= 4096:
        parser.error(f"--size: must be in [16, 4096] pixels, got {args.size}")
    if args.repeats <= 0 or not all(0 < n <= 100_000 for n in args.points):
        parser.error("--repeats must be positive, --points in [1, 100000] (the overlay's cap)")
    print(
        f"fishenv {fishenv.__version__}, Python {platform.python_version()}, {platform.machine()}"
    )
    env = gym.make("fishenv/CircleObstacles-v0")
    env.reset(seed=0)
    core = env.unwrapped.core
    size = args.size
    plain = best_ms(lambda: core.render(size, size), args.repeats)
    print(f"{size} x {size}, ms per frame (best of {args.repeats}); plain frame {plain:.2f} ms")
    print(f"{'overlay':10s} {'points':>8s} {'ms':>10s} {'x plain':>8s}")
    for n in args.points:
        for name, overlay in overlays(core, n, size).items():
            ms = best_ms(lambda o=overlay: core.render(size, size, o), args.repeats)
            print(f"{name:10s} {n:8d} {ms:10.2f} {ms / plain:8.1f}")


if __name__ == "__main__":
    main()
