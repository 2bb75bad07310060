"""The school suite (`python -m baselines.evaluate --suite school`): distributed NMPC and DWA
on schools of 3, 5 and 8 fish in a wedge, round the circle course with its obstacles and on
random tracks; a table, `metrics.json` and a trajectory figure per case."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

#: The suite's cases: label → (scenario id, school and scenario keywords).
TRACK = {"track_max_curvature": 0.5, "track_extent": 8.0, "track_max_turn": 0.8}
CASES: dict[str, tuple[str, dict[str, Any]]] = {
    "circle-3": ("fishenv/CircleObstacles-v0", {"n_fish": 3, "formation": "wedge"}),
    "circle-5": ("fishenv/CircleObstacles-v0", {"n_fish": 5, "formation": "wedge"}),
    # Eight fish's 2 m wings fit inside the 3 m circle only 0.5 m apart.
    "circle-8": ("fishenv/CircleObstacles-v0", {"n_fish": 8, "formation": "wedge", "spacing": 0.5}),
    "random-3": ("fishenv/RandomTrack-v0", {"n_fish": 3, "spacing": 0.35, **TRACK}),
    "random-5": ("fishenv/RandomTrack-v0", {"n_fish": 5, "spacing": 0.35, **TRACK}),
    "random-8": ("fishenv/RandomTrack-v0", {"n_fish": 8, "spacing": 0.35, **TRACK}),
}
AGENTS = ("nmpc", "dwa")
#: A fish is in an obstacle encounter while an obstacle's circle is this close (m); the
#: formation error is scored outside encounters.
ENCOUNTER = 0.6

COLUMNS = [
    ("goals", "goals", "{:d}"),
    ("obst. coll.", "obstacle_collisions", "{:d}"),
    ("fish coll.", "fish_collisions", "{:d}"),
    ("form. RMS (m)", "formation_rms", "{:.4f}"),
    ("form. max (m)", "formation_max", "{:.3f}"),
    ("min fish (m)", "min_fish_distance", "{:.3f}"),
    ("min clear (m)", "min_obstacle_clearance", "{:.3f}"),
    ("act/fish (ms)", "act_ms_per_fish", "{:.3f}"),
]


def run_episode(case: str, agent: str, seed: int) -> tuple[dict[str, Any], dict[str, Any]]:
    """One school episode: its metrics, and (paths, trajectories, obstacles) for figures."""
    from fishenv.multi import DistributedController, parallel_env

    env_id, kwargs = CASES[case]
    school = parallel_env(env_id, **kwargs)
    controller = DistributedController(agent, school)
    school.reset(seed=seed)
    controller.reset(school)
    n = len(school.possible_agents)
    obstacles = school.state()[8 * n :].reshape(-1, 3)
    obstacles = obstacles[np.isfinite(obstacles[:, 0])]
    trajectories = [[school.core.fish_state(i)[3:].copy()] for i in range(n)]
    scored, worst, nearest, clearance, fish_collisions, act_time, acts = (
        [],
        0.0,
        np.inf,
        np.inf,
        0,
        0.0,
        0,
    )
    ends: dict[str, str] = {}
    while school.agents:
        actions = controller.act(school)
        act_time += sum(r[0] for r in controller.reports())
        acts += len(actions)
        _, _, _, _, infos = school.step(actions)
        for agent_name, info in infos.items():
            i = int(agent_name.split("_")[1])
            position = school.core.fish_state(i)[3:]
            trajectories[i].append(position.copy())
            gaps = np.hypot(*(obstacles[:, :2] - position).T) - obstacles[:, 2]
            clearance = min(clearance, float(gaps.min(initial=np.inf)))
            if np.all(gaps > ENCOUNTER):
                scored.append(info["formation_error"])
                worst = max(worst, info["formation_error"])
            nearest = min(nearest, info["nearest_fish_distance"])
            fish_collisions += bool(info["fish_collision"])
            if info["end_reason"]:
                ends[agent_name] = info["end_reason"]
                if info["end_reason"] == "collision" and not info["fish_collision"]:
                    ends[agent_name] = "obstacle_collision"
    metrics = {
        "seed": seed,
        "n_fish": n,
        "end_reasons": ends,
        "goals": sum(e == "goal" for e in ends.values()),
        "obstacle_collisions": sum(e == "obstacle_collision" for e in ends.values()),
        "fish_collisions": fish_collisions,
        "formation_rms": float(np.sqrt(np.mean(np.square(scored)))) if scored else float("nan"),
        "formation_max": worst,
        "min_fish_distance": float(nearest),
        "min_obstacle_clearance": float(clearance),
        "act_ms_per_fish": 1e3 * act_time / max(acts, 1),
    }
    drawing = {
        "trajectories": [np.array(t) for t in trajectories],
        "obstacles": obstacles,
        "frame": school.core.render(480, 480),
    }
    return metrics, drawing


def aggregate(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Sums of the counts, the worst of the distances, means of the rest."""
    out: dict[str, Any] = {"episodes": len(rows)}
    for key in ("goals", "obstacle_collisions", "fish_collisions"):
        out[key] = int(sum(r[key] for r in rows))
    for key in ("min_fish_distance", "min_obstacle_clearance"):
        out[key] = float(min(r[key] for r in rows))
    out["formation_max"] = float(max(r["formation_max"] for r in rows))
    for key in ("formation_rms", "act_ms_per_fish"):
        out[key] = float(np.mean([r[key] for r in rows]))
    out["fish"] = int(sum(r["n_fish"] for r in rows))
    return out


def figure(path: Path, case: str, drawings: dict[str, dict[str, Any]]) -> None:
    """Each agent's school trajectories of the first seed, side by side."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(drawings), figsize=(5 * len(drawings), 5), squeeze=False)
    for ax, (agent, d) in zip(axes[0], drawings.items(), strict=False):
        for i, t in enumerate(d["trajectories"]):
            ax.plot(t[:, 0], t[:, 1], lw=1.0, label=f"fish {i}")
        for x, y, r in d["obstacles"]:
            ax.add_patch(plt.Circle((x, y), r, color="0.3"))
        ax.set_aspect("equal")
        ax.set_title(f"{case}: distributed {agent}")
        ax.set_xlabel("X (m)")
        ax.set_ylabel("Y (m)")
    axes[0][0].legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run_suite(
    out: Path, seeds: list[int], cases: list[str] | None, agents: list[str] | None, plots: bool
) -> dict[str, Any]:
    """Every case × agent × seed (a fixed course: its first seed only); prints the table,
    writes `metrics.json` and the figures into `out`; returns the report."""
    cases = cases or list(CASES)
    agents = agents or list(AGENTS)
    report: dict[str, Any] = {"suite": "school", "seeds": seeds, "cases": {}}
    header = f"{'case':10s} {'agent':6s} " + " ".join(f"{h:>13s}" for h, _, _ in COLUMNS)
    print(f"\nschool suite (distributed agents; formation scored {ENCOUNTER} m clear of obstacles)")
    print(header)
    out.mkdir(parents=True, exist_ok=True)
    for case in cases:
        env_id, kwargs = CASES[case]
        fixed = env_id != "fishenv/RandomTrack-v0"
        entry: dict[str, Any] = {"id": env_id, "kwargs": kwargs, "agents": {}}
        drawings = {}
        for agent in agents:
            rows = []
            for seed in seeds[:1] if fixed else seeds:
                metrics, drawing = run_episode(case, agent, seed)
                rows.append(metrics)
                drawings.setdefault(agent, drawing)
            table = aggregate(rows)
            entry["agents"][agent] = {"aggregate": table, "episodes": rows}
            shown = [
                f"{table[k]}/{table['fish']}" if k == "goals" else fmt.format(table[k])
                for _, k, fmt in COLUMNS
            ]
            cells = " ".join(f"{c:>13s}" for c in shown)
            print(f"{case:10s} {agent:6s} {cells}")
        if plots:
            name = f"school_{case}_trajectories.png"
            figure(out / name, case, drawings)
            entry["figure"] = name
        report["cases"][case] = entry
    (out / "metrics.json").write_text(json.dumps(report, indent=2, allow_nan=True))
    return report
