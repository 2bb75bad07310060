"""The school's speed beside the single fish's, in one run (`python -m baselines.bench.school`):
the env step per fish (a 5-fish wedge on the circle course, action (0.2, 0), in Rust through one
`SchoolEnvCore.step` call) over the single-fish `FishEnvCore.step`, and the distributed NMPC's
act per fish over one NMPC's act on the single fish (both on the circle course, the Rust-timed
`solve_time` of each act: median and mean)."""

from __future__ import annotations

import argparse
import time

import numpy as np

from fishenv import _core


def env_steps(n_fish: int, steps: int) -> tuple[float, float]:
    single = _core.FishEnvCore("CircleObstacles")
    school = _core.SchoolEnvCore("CircleObstacles", {"n_fish": n_fish})
    action = np.array([0.2, 0.0])
    actions = np.tile(action, (n_fish, 1))
    single.reset(0)
    school.reset(0)
    # Steps only (resets excluded): each clock read costs the same on both sides.
    one = many = 0.0
    for _ in range(steps):
        t = time.perf_counter()
        done = single.step(action)[2:4]
        one += time.perf_counter() - t
        if any(done):
            single.reset(0)
    for _ in range(steps):
        t = time.perf_counter()
        school.step(actions)
        many += time.perf_counter() - t
        if not any(school.swimming):
            school.reset(0)
    one, many = one / steps, many / steps / n_fish
    return one, many


def nmpc_acts(n_fish: int, steps: int) -> tuple[float, float]:
    single = _core.FishEnvCore("CircleObstacles")
    agent = _core.AgentCore("nmpc")
    single.reset(0)
    agent.reset(single)
    times = []
    for _ in range(steps):
        action = agent.act(single)
        times.append(agent.last_solve["solve_time"])
        single.step(action)
    school = _core.SchoolEnvCore("CircleObstacles", {"n_fish": n_fish})
    controller = _core.SchoolControllerCore("nmpc", n_fish)
    school.reset(0)
    controller.reset(school)
    per_fish = []
    for _ in range(steps):
        actions = controller.act(school)
        per_fish.extend(r[0] for r in controller.reports())
        school.step(actions)
    return (float(np.median(times)), float(np.mean(times))), (
        float(np.median(per_fish)),
        float(np.mean(per_fish)),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fish", type=int, default=5)
    parser.add_argument("--steps", type=int, default=700)
    args = parser.parse_args()
    one, many = env_steps(args.fish, 20 * args.steps)
    print(
        f"env step: single {1e6 * one:.2f} µs, school {1e6 * many:.2f} µs per fish "
        f"({many / one:.2f}x)"
    )
    (one, one_mean), (many, many_mean) = nmpc_acts(args.fish, args.steps)
    print(
        f"NMPC act: single {1e6 * one:.1f} µs median, {1e6 * one_mean:.1f} µs mean; "
        f"distributed {1e6 * many:.1f} µs median, {1e6 * many_mean:.1f} µs mean per fish "
        f"({many / one:.2f}x median, {many_mean / one_mean:.2f}x mean)"
    )


if __name__ == "__main__":
    main()
