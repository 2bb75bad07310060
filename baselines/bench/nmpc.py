"""NMPC control-step time and accuracy on the paper's scenarios, beside CasADi + IPOPT.

    python -m baselines.bench.nmpc [--scenarios fishenv/SCurve-v0 ...] [--no-casadi]

For each scenario, one closed-loop episode (seed 0) of the Rust NMPC (run in Rust: every
`act` is timed in Rust, solver included) and, if casadi is installed, of the same problem
solved by IPOPT through CasADi (`baselines.peers.casadi_nmpc`, timed around the solver call only).
Prints the control-step time distribution (median, p95, p99, µs), the ratio of medians,
the largest cross-track and time-indexed tracking errors, and the smallest fish-to-obstacle
centre distance.
"""

from __future__ import annotations

import argparse
import platform

import gymnasium as gym
import numpy as np

import fishenv
from baselines.harness.episodes import record_policy_episode
from fishenv.agents import NMPC

PAPER_IDS = ["fishenv/SCurve-v0", "fishenv/Cloverleaf-v0", "fishenv/CircleObstacles-v0"]


def summarise(record: dict, times: np.ndarray) -> dict:
    """One table row from an episode record and the per-step solver times (s)."""
    dist = record["obstacle_distances"]
    finite = dist[np.isfinite(dist)]
    return {
        "median_us": float(np.median(times) * 1e6),
        "p95_us": float(np.percentile(times, 95) * 1e6),
        "p99_us": float(np.percentile(times, 99) * 1e6),
        "max_cross_track_m": float(np.max(np.abs(record["cross_track_error"]))),
        "max_tracking_m": float(np.max(record["tracking_error"])),
        "min_obstacle_m": float(finite.min()) if finite.size else float("nan"),
        "steps": int(record["steps"]),
        "end": record["end_reason"],
    }


def rust_nmpc(env_id: str, seed: int) -> dict:
    episode = NMPC().run_episode(gym.make(env_id), seed=seed)
    return {
        **summarise(episode, episode["act_times"]),
        "fallbacks": int(episode["fallbacks"].sum()),
    }


def casadi_nmpc(env_id: str, seed: int) -> dict:
    from baselines.peers.casadi_nmpc import CasadiNMPC

    env = gym.make(env_id)
    env.reset(seed=seed)
    agent = CasadiNMPC(env)
    solve_times, failures = [], 0

    def act(_obs: np.ndarray, e: gym.Env) -> np.ndarray:
        nonlocal failures
        action = agent.act(e)
        solve_times.append(agent.last_solve_time)  # the solver call only, as Rust times its act
        failures += agent.last_status != "Solve_Succeeded"
        return action

    record = record_policy_episode(env, act, seed)
    return {**summarise(record, np.array(solve_times)), "fallbacks": failures}


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.bench.nmpc", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--scenarios", nargs="*", default=PAPER_IDS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-casadi", action="store_true", help="skip the CasADi/IPOPT peer")
    args = parser.parse_args(argv)
    print(
        f"fishenv {fishenv.__version__}, Python {platform.python_version()}, {platform.machine()}"
    )
    header = (
        f"{'scenario':28s} {'solver':14s} {'median µs':>10s} {'p95 µs':>9s} {'p99 µs':>9s} "
        f"{'max|e_ct| m':>11s} {'max e_ref m':>11s} {'min d_obs m':>11s} {'steps':>6s} "
        f"{'end':>6s} {'fails':>5s}"
    )
    print(header)
    for env_id in args.scenarios:
        rows = [("rust-nmpc", rust_nmpc(env_id, args.seed))]
        if not args.no_casadi:
            try:
                rows.append(("casadi-ipopt", casadi_nmpc(env_id, args.seed)))
            except ImportError as exc:
                print(f"  ({exc})")
        for name, r in rows:
            print(
                f"{env_id:28s} {name:14s} {r['median_us']:10.1f} {r['p95_us']:9.1f} "
                f"{r['p99_us']:9.1f} {r['max_cross_track_m']:11.4f} {r['max_tracking_m']:11.4f} "
                f"{r['min_obstacle_m']:11.4f} {r['steps']:6d} {r['end']:>6s} {r['fallbacks']:5d}"
            )
        if len(rows) == 2:
            ratio = rows[1][1]["median_us"] / rows[0][1]["median_us"]
            print(f"{'':28s} {'speed-up':14s} {ratio:10.1f}x (median CasADi/IPOPT ÷ median Rust)")


if __name__ == "__main__":
    main()
