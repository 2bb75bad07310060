"""A short scripted rollout on each paper scenario, printing what happened.

    python -m baselines.rollout [--seed 0]

The script accelerates straight ahead to the reference speed and then holds it (no steering),
which shows the env's episode ends and metrics; the reference agents (NMPC, PP, DWA) and the
evaluation harness replace it as the project's main job.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
import numpy as np

import fishenv

PAPER_IDS = ["fishenv/SCurve-v0", "fishenv/Cloverleaf-v0", "fishenv/CircleObstacles-v0"]


def scripted_rollout(env_id: str, seed: int) -> dict[str, float | int | str]:
    env = gym.make(env_id)
    env.reset(seed=seed)
    core = env.unwrapped.core
    speed = core.config_dict()["speed"]
    max_error = 0.0
    steps = 0
    info: dict = {}
    while True:
        u = env.unwrapped.state[0]
        # Surge towards the reference speed; no sway, so no turning.
        action = np.array([np.clip(2.0 * (speed - u), -1.0, 1.0), 0.0], dtype=np.float32)
        _, _, terminated, truncated, info = env.step(action)
        steps += 1
        max_error = max(max_error, abs(info["cross_track_error"]))
        if terminated or truncated:
            break
    x, y = env.unwrapped.state[3:5]
    env.close()
    return {
        "steps": steps,
        "time_s": steps * core.dt,
        "end_reason": info["end_reason"],
        "max_cross_track_m": max_error,
        "final_x_m": float(x),
        "final_y_m": float(y),
    }


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    print(f"fishenv {fishenv.__version__}: straight-ahead scripted rollout (no steering)")
    print(f"{'scenario':30s} {'steps':>6s} {'time s':>7s} {'end':>11s} {'max |e_ct| m':>13s}")
    for env_id in PAPER_IDS:
        r = scripted_rollout(env_id, args.seed)
        print(
            f"{env_id:30s} {r['steps']:6d} {r['time_s']:7.2f} {r['end_reason']:>11s} "
            f"{r['max_cross_track_m']:13.3f}"
        )


if __name__ == "__main__":
    main()
