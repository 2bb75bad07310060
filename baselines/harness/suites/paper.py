"""`--suite paper` (the default): the `--scenarios` as they are (the paper's three by default),
one table per scenario with the paper's own numbers beside it, and each scenario's figures
(trajectories, tracking error, heading, obstacle distances: the paper's Fig. 4-12)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from baselines.harness.scenarios import Scenario
from baselines.harness.suites.base import EpisodeSuite, Run
from fishenv.agents import AGENTS

#: The paper's own numbers (section 4), printed beside ours.
PAPER = {
    "fishenv/SCurve-v0": "paper: max tracking error PP 0.2046 m, NMPC < 0.1 m",
    "fishenv/Cloverleaf-v0": "paper: max tracking error PP 0.2633 m, NMPC 0.1088 m",
    "fishenv/CircleObstacles-v0": (
        "paper: max deviation DWA 1.547 m, NMPC 0.9035 m; min obstacle distance "
        "DWA 0.2836/0.5535/0.4932 m, NMPC 0.3729/0.3677/0.3891 m"
    ),
}


class PaperSuite(EpisodeSuite):
    name = "paper"
    agents = list(AGENTS)

    def scenarios(self, run: Run) -> list[Scenario]:
        return [scenario for _, scenario in self.resolved(run)]

    def print_case(self, case: Scenario, entry: dict[str, Any]) -> None:
        tables = {name: agent["aggregate"] for name, agent in entry["agents"].items()}
        print_table(case.label, case.env_id, tables)

    def draw(
        self, run: Run, case: Scenario, entry: dict[str, Any], first: dict[str, dict[str, Any]]
    ) -> list[Path]:
        from baselines.harness import plots

        return plots.scenario_figures(*self.scene(run, case), first)


def print_table(label: str, env_id: str, rows: dict[str, dict]) -> None:
    """One scenario's table: a row per contestant (its aggregate), then the paper's numbers."""
    print(f"\n{label} ({env_id})")
    width = max([10, *map(len, rows)])
    header = (
        f"{'agent':{width}s} {'success':>7s} {'coll.':>5s} {'max e_ct':>8s} {'rms e_ct':>8s} "
        f"{'max e_ref':>9s} {'rms e_ref':>9s} {'max dev':>7s} {'min d_obs m (× radius)':>30s} "
        f"{'viol.':>5s} {'effort':>7s} {'steps':>6s} {'t med µs':>8s} {'t p99 µs':>8s}"
    )
    print(header)
    for name, a in rows.items():
        obstacles = " ".join(
            f"{d:.3f}({r:.2f})"
            for d, r in zip(
                a["min_obstacle_distance_m"], a["min_obstacle_distance_radii"], strict=True
            )
        )
        print(
            f"{name:{width}s} {a['success_rate']:7.2f} {a['collisions']:5d} "
            f"{a['max_cross_track_m']:8.4f} {a['rms_cross_track_m']:8.4f} "
            f"{a['max_tracking_m']:9.4f} {a['rms_tracking_m']:9.4f} {a['max_deviation_m']:7.4f} "
            f"{obstacles or '-':>30s} {a['safety_violations']:5d} {a['control_effort']:7.2f} "
            f"{a['steps']:6.0f} {a['step_time_median_us']:8.1f} {a['step_time_p99_us']:8.1f}"
        )
    if env_id in PAPER:
        print(PAPER[env_id])
