"""Metrics of one episode record (see `baselines.harness.episodes`), as in the paper's section 4."""

from __future__ import annotations

from typing import Any

import numpy as np


def episode_metrics(record: dict[str, Any], obstacles: np.ndarray, a_max: float, dt: float) -> dict:
    """The numbers of the evaluation table for one episode.

    Tracking errors: cross-track = distance to the path; reference = distance to the
    time-indexed reference point. Maximum deviation is the largest cross-track error (the
    paper's Fig. 11). Control effort = Σ ‖a‖² dt in m²/s³. Compute time per control step in µs.
    Speeds through the water (the states' u, v, over every state of the episode): the peak
    ‖(u, v)‖, which the plant's `max_speed` bounds, and the most negative surge u (swimming
    backwards); the strongest current met at the fish, from the steps' `current_x/_y`.
    """
    cross = np.abs(record["cross_track_error"])
    tracking = record["tracking_error"]
    n_obstacles = len(obstacles)
    closest = record["obstacle_distances"][:, :n_obstacles].min(axis=0) if n_obstacles else []
    accel = record["actions"] * a_max
    times = record["act_times"] * 1e6
    u, v = record["states"][:, 0], record["states"][:, 1]
    current = np.hypot(record["current_x"], record["current_y"])
    rms = (lambda x: float(np.sqrt(np.mean(x**2)))) if len(cross) else (lambda x: float("nan"))
    return {
        "success": record["end_reason"] == "goal",
        "end_reason": record["end_reason"],
        "collision": record["end_reason"] == "collision",
        "max_cross_track_m": float(cross.max()) if len(cross) else float("nan"),
        "rms_cross_track_m": rms(cross),
        "max_tracking_m": float(tracking.max()) if len(tracking) else float("nan"),
        "rms_tracking_m": rms(tracking),
        "max_deviation_m": float(cross.max()) if len(cross) else float("nan"),
        "obstacles": [[float(v) for v in row] for row in obstacles],
        "min_obstacle_distance_m": [float(d) for d in closest],
        "min_obstacle_distance_radii": [
            float(d / r) if r > 0 else float("inf")
            for d, r in zip(closest, obstacles[:, 2], strict=True)
        ],
        "peak_speed_mps": float(np.hypot(u, v).max()),
        "min_surge_mps": float(u.min()),
        "max_current_mps": float(current.max()) if len(current) else 0.0,
        "safety_violations": int(record["safety_violation"].sum()),
        "control_effort": float(np.sum(accel**2) * dt),
        "steps": int(record["steps"]),
        "fallbacks": int(record["fallbacks"].sum()),
        "step_time_median_us": float(np.median(times)) if len(times) else float("nan"),
        "step_time_p99_us": float(np.percentile(times, 99)) if len(times) else float("nan"),
    }


def aggregate(rows: list[dict]) -> dict:
    """Mean over seeds of each number; success as a rate, collisions and violations summed;
    the speeds' and the current's extremes as extremes over the seeds."""
    out: dict[str, Any] = {"episodes": len(rows)}
    out["success_rate"] = float(np.mean([r["success"] for r in rows]))
    out["collisions"] = int(sum(r["collision"] for r in rows))
    out["safety_violations"] = int(sum(r["safety_violations"] for r in rows))
    out["fallbacks"] = int(sum(r["fallbacks"] for r in rows))
    out["peak_speed_mps"] = float(max(r["peak_speed_mps"] for r in rows))
    out["min_surge_mps"] = float(min(r["min_surge_mps"] for r in rows))
    out["max_current_mps"] = float(max(r["max_current_mps"] for r in rows))
    for key in (
        "max_cross_track_m",
        "rms_cross_track_m",
        "max_tracking_m",
        "rms_tracking_m",
        "max_deviation_m",
        "control_effort",
        "steps",
        "step_time_median_us",
        "step_time_p99_us",
    ):
        out[key] = float(np.mean([r[key] for r in rows]))
    for key in ("min_obstacle_distance_m", "min_obstacle_distance_radii"):
        values = [r[key] for r in rows if r[key]]
        same_obstacles = all(r["obstacles"] == rows[0]["obstacles"] for r in rows)
        if values and same_obstacles:
            out[key] = np.min(values, axis=0).tolist()  # per obstacle, over the seeds
        else:
            out[key] = [float(min(min(v) for v in values))] if values else []
    return out
