"""`--suite school`: distributed NMPC and DWA on schools of 3, 5 and 8 fish in a wedge, round
the circle course with its obstacles and on random tracks (its own cases, `--cases`, and
agents); a table, `metrics.json` (its own: the cases' entries, by case) and a trajectory
figure per case. `--scenarios`, `--directions`, `--current-speeds`, `--policy`, `--sb3` and
`--video` are refused."""

from __future__ import annotations

import argparse
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from baselines.harness.contestants import Contestant
from baselines.harness.suites.base import Run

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


@dataclass
class SchoolCase:
    """One case of `CASES`: a fixed course runs the first seed only."""

    label: str
    env_id: str
    kwargs: dict[str, Any]

    @property
    def first_seed_only(self) -> bool:
        return self.env_id != "fishenv/RandomTrack-v0"


class SchoolSuite:
    """The school suite (see the module): every case × agent × seed."""

    name = "school"
    agents = list(AGENTS)

    def check(self, parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
        for flag, value in (
            ("--scenarios", args.scenarios),
            ("--directions", args.directions),
            ("--current-speeds", args.current_speeds),
            ("--policy", args.policy or None),
            ("--sb3", args.sb3 or None),
            ("--video", args.video or None),
        ):
            if value is not None:
                parser.error(f"{flag}: not with --suite school")
        wrong = [c for c in args.cases or [] if c not in CASES]
        if wrong:
            parser.error(
                f"--cases {' '.join(wrong)}: not cases of --suite school ({' '.join(CASES)})"
            )
        unknown = [a for a in args.agents or [] if a not in AGENTS]
        if unknown:
            parser.error(f"--agents {' '.join(unknown)}: the school suite runs {' '.join(AGENTS)}")
        if not args.seeds:
            parser.error("--seeds: nothing to evaluate")

    def contestants(self, run: Run) -> list[Contestant]:
        return [Contestant(agent) for agent in run.args.agents or self.agents]

    def cases(self, run: Run) -> list[SchoolCase]:
        """The cases of `--cases` (default: all); prints the table's header, its rows follow
        case by case."""
        scored = f"formation scored {ENCOUNTER} m clear of obstacles"
        print(f"\nschool suite (distributed agents; {scored})")
        print(f"{'case':10s} {'agent':6s} " + " ".join(f"{h:>13s}" for h, _, _ in COLUMNS))
        return [SchoolCase(case, *CASES[case]) for case in run.args.cases or CASES]

    def entry(self, case: SchoolCase, seeds: list[int]) -> dict[str, Any]:
        return {"id": case.env_id, "kwargs": case.kwargs, "agents": {}}

    def episode(
        self, case: SchoolCase, contestant: Contestant, seed: int
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        return run_episode(case.label, contestant.name, seed)

    def aggregate(self, rows: list[dict[str, Any]]) -> dict[str, Any]:
        return aggregate(rows)

    def case_done(
        self, run: Run, case: SchoolCase, entry: dict[str, Any], first: dict[str, dict[str, Any]]
    ) -> None:
        """Its rows of the table and its figure (`school_<case>_trajectories.png`)."""
        for agent, results in entry["agents"].items():
            table = results["aggregate"]
            shown = [
                f"{table[k]}/{table['fish']}" if k == "goals" else fmt.format(table[k])
                for _, k, fmt in COLUMNS
            ]
            cells = " ".join(f"{c:>13s}" for c in shown)
            print(f"{case.label:10s} {agent:6s} {cells}")
        if first and run.plots:
            with run.reporting(f"figures of {case.label}"):
                name = f"school_{case.label}_trajectories.png"
                figure(run.out / name, case.label, first)
                entry["figure"] = name

    def finish(self, run: Run, cases: list[SchoolCase], entries: dict[str, dict[str, Any]]) -> int:
        """Writes `metrics.json`: the suite, the seeds and each case's entry; 1 if anything
        failed."""
        report = {"suite": self.name, "seeds": run.seeds, "cases": entries}
        (run.out / "metrics.json").write_text(json.dumps(report, indent=2, allow_nan=True))
        print(f"wrote {run.out / 'metrics.json'}")
        return 1 if run.errors or not entries else 0
