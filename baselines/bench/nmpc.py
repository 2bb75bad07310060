"""NMPC control-step time and accuracy on the paper's scenarios, beside CasADi + IPOPT and OpEn.

    python -m baselines.bench.nmpc [--scenarios fishenv/SCurve-v0 ...] [--no-casadi] [--no-open]

For each scenario, one closed-loop episode (seed 0) of each Rust NMPC solver (run in Rust:
every `act` is timed in Rust, solver included):

* `sqp-clarabel`: the default, at most 3 SQP iterations with clarabel's interior point;
* `sqp-active-set`: the same SQP with the dense active-set QP (`qp_solver="active_set"`);
* `sqp-active-set-15`: that QP with the SQP run to convergence (at most 15 iterations,
  `sqp_tolerance=1e-3`);

and of the same problem solved by IPOPT through CasADi (`baselines.peers.casadi_nmpc`, if
casadi is installed, timed around the solver call only) and by OpEn's PANOC
(`baselines.peers.open_panoc`, a Rust example run through cargo: the clearance as a penalty
alone, and with OpEn's augmented Lagrangian). Prints the control-step time distribution
(median, p95, p99, µs), the ratio of medians to the default's, the largest cross-track and
time-indexed tracking errors, and the smallest fish-to-obstacle centre distance; then the
issue's goals (median ≤ 10 µs tracking, ≤ 50 µs with obstacles, p99 ≤ 200 µs there).
"""

from __future__ import annotations

import argparse
import platform

import gymnasium as gym
import numpy as np

import fishenv
from baselines.harness.contestants import SOLVER_VARIANTS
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


#: The Rust solvers: label and NMPC keywords.
RUST_SOLVERS = {
    "sqp-clarabel": {},
    "sqp-active-set": {"qp_solver": "active_set"},
    "sqp-active-set-15": SOLVER_VARIANTS["nmpc-active-set"][1],
}

#: The issue's goals for the fast solver: median µs without / with obstacles, p99 µs with them.
GOAL_MEDIAN_US = {False: 10.0, True: 50.0}
GOAL_P99_US = 200.0


def rust_nmpc(env_id: str, seed: int, **config) -> dict:
    episode = NMPC(**config).run_episode(gym.make(env_id), seed=seed)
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
    parser.add_argument("--no-open", action="store_true", help="skip the OpEn PANOC peer")
    args = parser.parse_args(argv)
    print(
        f"fishenv {fishenv.__version__}, Python {platform.python_version()}, {platform.machine()}"
    )
    header = (
        f"{'scenario':28s} {'solver':17s} {'median µs':>7s} {'p95 µs':>9s} {'p99 µs':>9s} "
        f"{'max|e_ct| m':>11s} {'max e_ref m':>11s} {'min d_obs m':>11s} {'steps':>6s} "
        f"{'end':>6s} {'fails':>5s}"
    )
    print(header + f" {'× default':>9s}")
    goals = []
    for env_id in args.scenarios:
        rows = [(name, rust_nmpc(env_id, args.seed, **kw)) for name, kw in RUST_SOLVERS.items()]
        if not args.no_casadi:
            try:
                rows.append(("casadi-ipopt", casadi_nmpc(env_id, args.seed)))
            except ImportError as exc:
                print(f"  ({exc})")
        if not args.no_open:
            from baselines.peers import open_panoc

            for mode in open_panoc.MODES:
                result = open_panoc.run(env_id, mode, args.seed)
                if result is not None:
                    rows.append((f"open-{mode}", result))
        default = rows[0][1]["median_us"]
        for name, r in rows:
            print(
                f"{env_id:28s} {name:17s} {r['median_us']:7.1f} {r['p95_us']:9.1f} "
                f"{r['p99_us']:9.1f} {r['max_cross_track_m']:11.4f} {r['max_tracking_m']:11.4f} "
                f"{r['min_obstacle_m']:11.4f} {r['steps']:6d} {r['end']:>6s} {r['fallbacks']:5d} "
                f"{r['median_us'] / default:9.3f}"
            )
        fast = dict(rows)["sqp-active-set-15"]
        obstacles = bool(np.isfinite(fast["min_obstacle_m"]))
        goals.append(
            (
                f"{env_id} median {fast['median_us']:.1f} µs",
                fast["median_us"] <= GOAL_MEDIAN_US[obstacles],
            )
        )
        if obstacles:
            goals.append((f"{env_id} p99 {fast['p99_us']:.1f} µs", fast["p99_us"] <= GOAL_P99_US))
    print("goals (sqp-active-set-15):")
    for text, ok in goals:
        print(f"  {'pass' if ok else 'FAIL'}  {text}")


if __name__ == "__main__":
    main()
