"""OpEn's PANOC (the `optimization_engine` crate) on the NMPC's problem, as a bench peer.

A peer for comparison only (`python -m baselines.bench.nmpc`): the solver runs in Rust, in
the example `examples/open_panoc/main.rs` (its module doc gives the formulation), built and run
by cargo from the repository root; this module runs one episode and reads its JSON line.
Modes: "penalty" (PANOC, the clearance violations as a quadratic penalty in the cost),
"alm" (OpEn's augmented Lagrangian, the clearance as F1(u) ∈ C) and "pm" (OpEn's penalty
method, F2(u) = max(0, d_req − d) = 0). Times are of the solver call only, in Rust.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MODES = ("penalty", "alm", "pm")


def command(scenario: str, mode: str, seed: int, *extra: str) -> list[str]:
    """The cargo command line of one episode (`extra`: the example's tuning flags)."""
    return [
        "cargo",
        "run",
        "--release",
        "--quiet",
        "--example",
        "open_panoc",
        "--",
        "--scenario",
        scenario,
        "--mode",
        mode,
        "--seed",
        str(seed),
        *extra,
    ]


def run_raw(scenario: str, mode: str, seed: int, *extra: str) -> dict | None:
    """The example's JSON record of one episode; None (with a hint) without cargo."""
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if shutil.which("cargo") is None:
        print("  (the OpEn peer needs cargo: https://rustup.rs)")
        return None
    done = subprocess.run(
        command(scenario, mode, seed, *extra),
        cwd=ROOT,
        capture_output=True,
        text=True,
        check=False,
    )
    if done.returncode != 0:
        raise RuntimeError(f"open_panoc failed ({done.returncode}): {done.stderr.strip()}")
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    return json.loads(lines[-1])


def run(scenario: str, mode: str, seed: int) -> dict | None:
    """One closed-loop episode of the OpEn peer, as `baselines.bench.nmpc.summarise` reports.

    `scenario` is a gymnasium id (fishenv/SCurve-v0) or a preset name. `fallbacks` counts
    the solves that did not report convergence (errors, whose step keeps the shifted plan,
    and iteration limits), as the CasADi peer counts IPOPT's non-successes; the example's
    other fields (iterations, clearance, ...) are kept beside the table's keys.
    """
    record = run_raw(scenario, mode, seed)
    if record is None:
        return None
    nan = float("nan")
    table = {
        "median_us": float(record["median_us"]),
        "p95_us": float(record["p95_us"]),
        "p99_us": float(record["p99_us"]),
        "max_cross_track_m": float(record["max_cross_track_m"]),
        "max_tracking_m": float(record["max_tracking_m"]),
        "min_obstacle_m": nan if record["min_obstacle_m"] is None else record["min_obstacle_m"],
        "steps": int(record["steps"]),
        "end": str(record["end"]),
        "fallbacks": int(record["failures"]) + int(record["not_converged"]),
    }
    return {**{k: v for k, v in record.items() if k not in table}, **table}
