"""`--suite currents`: each `--scenarios` base (the paper's three by default) under water
disturbances: uniform currents of each `--current-speeds` from `--directions` directions, a
vortex beside the path, turbulence with drag and actuator lag; the plant's speed limit at
twice the reference speed. Its default agents add the variants that model the current
(`CURRENT_VARIANTS`: offset-free estimation, the oracle). It prints one pivot per base (agent
× current → max cross-track error) instead of one table per case, writes them as Markdown,
`currents.md`, and draws the error against the current's speed and, per base, the
trajectories over the fastest uniform current across the start and over the vortex.

`currents_cases` turns one base scenario (a fishenv id plus keywords) into the suite's
cases. Each case is a label (unique within the suite), the keywords it adds to the base's and
what it varies (`case`), which the summary (`currents_summary`) and the figures
(`plots.currents_figures`) group by. The env does every bit of the physics; this module only
writes keywords (and, for a figure, the analytic field of the keywords it wrote).
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

import fishenv
from baselines.harness.contestants import CURRENT_VARIANTS
from baselines.harness.scenarios import Case, Scenario
from baselines.harness.suites.base import EpisodeSuite, Run
from fishenv.agents import AGENTS

#: Uniform current speeds (m/s) of the currents suite.
CURRENT_SPEEDS = (0.0, 0.1, 0.2, 0.3)
#: How many directions each nonzero uniform current comes from (evenly spaced from 0).
DIRECTIONS = 4
#: The most uniform currents (speeds × directions, calm water once) per base scenario: each
#: is a case, built (its env made) before the first episode runs.
MAX_UNIFORM_CASES = 1000
#: The vortex: its centre this far (m) from the path, its swirl this fast (m/s) where the
#: path comes closest to it; a core (m) well inside that distance.
VORTEX_OFFSET_M, VORTEX_SPEED_MPS, VORTEX_CORE_M = 1.0, 0.2, 0.3
#: Turbulence (first-order Gauss-Markov per axis, seeded by the env seed) and what comes with
#: it: drag [d1 1/s, d2 1/m] and a first-order actuator lag (s).
TURBULENCE = {"kind": "gauss_markov", "intensity": 0.1, "time_constant": 2.0}
TURBULENCE_DAMPING, TURBULENCE_LAG = [0.1, 0.2], 0.05
#: The plant's speed limit through the water, as a multiple of the reference speed: an agent
#: that fights a current by sprinting hits it.
MAX_SPEED_FACTOR = 2.0


def speed_text(speed: float) -> str:
    """A speed as labels and groups show it: short (`0.2`), yet one text per speed."""
    short = f"{speed:g}"
    return short if float(short) == speed else repr(float(speed))


def group_of(case: dict[str, Any]) -> str:
    """The summary's group of a case: "uniform-<speed>" over its directions, or its kind."""
    return f"uniform-{speed_text(case['speed'])}" if case["kind"] == "uniform" else case["kind"]


def directions(n: int) -> list[float]:
    """`n` directions (rad) evenly spaced over the circle, from 0."""
    return [2 * math.pi * k / n for k in range(n)]


def place_vortex(path: np.ndarray) -> dict[str, Any]:
    """A vortex `VORTEX_OFFSET_M` off the path's middle sample, on the side where the path
    stays farthest from it (an S-curve or a circle must not bend back into the core), with
    the circulation that makes the swirl `VORTEX_SPEED_MPS` where the path comes closest."""
    mid = len(path) // 2
    tangent = path[min(mid + 1, len(path) - 1)] - path[max(mid - 1, 0)]
    normal = np.array([-tangent[1], tangent[0]]) / np.linalg.norm(tangent)
    best = None
    for side in (1.0, -1.0):
        centre = path[mid] + side * VORTEX_OFFSET_M * normal
        closest = float(np.min(np.linalg.norm(path - centre, axis=1)))
        if best is None or closest > best[1]:
            best = (centre, closest)
    assert best is not None
    centre, closest = best
    # The swirl of a unit-circulation vortex at that distance, from the env's own field.
    unit_vortex = {"kind": "vortex", "center": [float(c) for c in centre], "circulation": 1.0,
                   "core_radius": VORTEX_CORE_M}  # fmt: skip
    at = np.array([centre[0] + closest]), np.array([centre[1]])
    unit = float(np.hypot(*current_field([unit_vortex], *at))[0])
    return {
        "kind": "vortex",
        "center": [float(centre[0]), float(centre[1])],
        "circulation": VORTEX_SPEED_MPS / unit,
        "core_radius": VORTEX_CORE_M,
    }


def currents_cases(
    base: str,
    path: np.ndarray,
    reference_speed: float,
    speeds: list[float],
    n_directions: int,
) -> list[Case]:
    """The currents suite on the base scenario labelled `base` (its path samples `path`, its
    reference speed in m/s): uniform currents (speed 0 once, every other speed from each of
    `n_directions` directions), a vortex beside the path, turbulence. Every case sets
    `max_speed` = `MAX_SPEED_FACTOR` × the reference speed."""
    limit = {"max_speed": MAX_SPEED_FACTOR * reference_speed}
    # Enough decimals that neighbouring directions never share a label.
    decimals = max(2, math.ceil(math.log10(n_directions / math.pi)) + 1)
    cases = []
    for speed in speeds:
        # Calm water is the speed-0 case: one episode, no direction.
        for direction in directions(n_directions) if speed > 0 else [None]:
            if direction is None:
                label, current = f"{base}/uniform-0", []
            else:
                label = f"{base}/uniform-{speed_text(speed)}@{direction:.{decimals}f}"
                current = [{"kind": "uniform", "speed": speed, "direction": direction}]
            cases.append(
                Case(
                    label,
                    {"current": current, **limit},
                    {"base": base, "kind": "uniform", "speed": speed, "direction": direction},
                )
            )
    vortex = place_vortex(path)
    closest = float(np.min(np.linalg.norm(path - np.array(vortex["center"]), axis=1)))
    cases.append(
        Case(
            f"{base}/vortex",
            {"current": [vortex], **limit},
            {"base": base, "kind": "vortex", "speed": VORTEX_SPEED_MPS, "direction": None},
            extra={"path_distance_m": closest},
        )
    )
    cases.append(
        Case(
            f"{base}/turbulence",
            {
                "current": [dict(TURBULENCE)],
                "damping": list(TURBULENCE_DAMPING),
                "actuator_lag": TURBULENCE_LAG,
                **limit,
            },
            {"base": base, "kind": "turbulence", "speed": TURBULENCE["intensity"],
             "direction": None},
            seeded=True,
        )
    )  # fmt: skip
    return cases


def current_field(current: list[dict[str, Any]], x: np.ndarray, y: np.ndarray) -> tuple:
    """(u, v) (m/s) of the steady components of a `current` keyword at the positions x, y (m),
    evaluated by the env's own field (`FishEnvCore.current_at`), for a figure or to size a
    case; turbulence has no steady field and is left out (ranges take a seed-0 draw)."""
    steady = [c for c in current if c["kind"] != "gauss_markov"]
    env = fishenv.FishEnv("SCurve", current=steady)
    env.reset(seed=0)
    points = np.column_stack([np.ravel(x), np.ravel(y)]).astype(float)
    field = env.core.current_at(points)
    return field[:, 0].reshape(np.shape(x)), field[:, 1].reshape(np.shape(y))


def figure_cases(cases: list[dict[str, Any]]) -> list[str]:
    """The labels of the cases drawn over their current field: per base, the fastest uniform
    current from the direction nearest π/2 (across an S-curve's start), and the vortex.
    `cases` are the `case` dicts with "label"."""
    picked = []
    for base in dict.fromkeys(c["base"] for c in cases):
        mine = [c for c in cases if c["base"] == base]
        uniform = [c for c in mine if c["kind"] == "uniform" and c["direction"] is not None]
        if uniform:
            fastest = max(c["speed"] for c in uniform)
            across = [c for c in uniform if c["speed"] == fastest]
            off = [abs(math.remainder(c["direction"] - math.pi / 2, 2 * math.pi)) for c in across]
            picked.append(across[int(np.argmin(off))]["label"])
        picked += [c["label"] for c in mine if c["kind"] == "vortex"]
    return picked


def currents_summary(
    cases: list[dict[str, Any]], results: dict[str, dict[str, dict]]
) -> dict[str, dict[str, dict[str, Any]]]:
    """base → agent → group ("uniform-0.2", "vortex", "turbulence") → the maximum
    cross-track error of the group's episodes (one per direction, or per seed) averaged and
    at its worst, with the worst one's label and seed, how many reached the goal, and the
    peak speed through the water. `cases` are the `case` dicts with "label", `results` label
    → agent → {"episodes": [episode metrics with "seed"], ...}."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    groups: dict[tuple[str, str], list[str]] = {}
    for case in cases:
        groups.setdefault((case["base"], group_of(case)), []).append(case["label"])
    for (base, group), labels in groups.items():
        # In the order they ran (the contestants' order).
        agents = dict.fromkeys(a for label in labels for a in results.get(label, {}))
        for agent in agents:
            episodes = [
                (label, e)
                for label in labels
                for e in results.get(label, {}).get(agent, {}).get("episodes", [])
            ]
            errors = [e["max_cross_track_m"] for _, e in episodes]
            worst = int(np.argmax(errors))
            out.setdefault(base, {}).setdefault(agent, {})[group] = {
                "mean_max_cross_track_m": float(np.mean(errors)),
                "worst_max_cross_track_m": float(errors[worst]),
                "worst_case": episodes[worst][0],
                "worst_seed": episodes[worst][1]["seed"],
                "episodes": len(episodes),
                "goals": sum(e["success"] for _, e in episodes),
                "collisions": sum(e["collision"] for _, e in episodes),
                "peak_speed_mps": max(e["peak_speed_mps"] for _, e in episodes),
                "min_surge_mps": min(e["min_surge_mps"] for _, e in episodes),
            }
    return out


def cell_text(cell: dict[str, Any] | None, markdown: bool) -> str:
    """One summary cell: mean / worst max cross-track error (m) and, where not every episode
    reached the goal, the goals; a dash for a cell without episodes."""
    if not cell:
        return "–" if markdown else "-"
    sep = " / " if markdown else "/"
    text = f"{cell['mean_max_cross_track_m']:.3f}{sep}{cell['worst_max_cross_track_m']:.3f}"
    if cell["goals"] < cell["episodes"]:
        goals = f"{cell['goals']}/{cell['episodes']}"
        text += f" ({goals} goal)" if markdown else f" {goals}"
    return text


def summary_markdown(summary: dict[str, dict[str, dict[str, Any]]], groups: list[str]) -> str:
    """The summary as Markdown tables, one per base (what `docs/results.md` shows): max
    cross-track error in m, mean / worst over the group's episodes, goals out of episodes
    where not all reached it; then the peak speed through the water and the most negative
    surge over the whole suite, per agent."""
    lines = []
    for base, agents in summary.items():
        lines += [f"**{base}**", "", "| agent | " + " | ".join(groups) + " |"]
        lines.append("|---" * (len(groups) + 1) + "|")
        for agent, cells in agents.items():
            row = [cell_text(cells.get(g), markdown=True) for g in groups]
            lines.append(f"| {agent} | " + " | ".join(row) + " |")
        lines.append("")
    names = list(dict.fromkeys(a for per_base in summary.values() for a in per_base))
    lines += ["| agent | peak ‖(u, v)‖ (m/s) | min u (m/s) |", "|---|---|---|"]
    for agent in names:
        every = [c for per_base in summary.values() for c in per_base.get(agent, {}).values()]
        peak = max(c["peak_speed_mps"] for c in every)
        surge = min(c["min_surge_mps"] for c in every)
        lines.append(f"| {agent} | {peak:.3f} | {surge:.3f} |")
    return "\n".join(lines) + "\n"


def currents_scenarios(
    base: Scenario, seeds: list[int], speeds: list[float], n_directions: int
) -> list[Scenario]:
    """The suite's cases on `base` (`currents_cases`), its path drawn from the first seed (a
    random track's) for the vortex's placement. A case whose water the seed does not change
    runs the first seed only, unless the base itself depends on the seed."""
    env = base.make()
    env.reset(seed=seeds[0])
    core = env.unwrapped.core
    seeded = base.seed_matters(seeds)
    cases = currents_cases(
        base.label, core.path_positions(), core.config()["speed"], speeds, n_directions
    )
    return [c.scenario(base.env_id, {**base.kwargs, **c.kwargs}, seeded) for c in cases]


def print_currents_table(summary: dict[str, dict[str, dict[str, Any]]], groups: list[str]) -> None:
    """One pivot per base scenario: agent × current → max cross-track error in m, the mean
    over the group's episodes (directions or seeds) / the worst, and the goals reached out of
    the episodes where not all did."""
    for base, agents in summary.items():
        print(
            f"\n{base} under currents: max e_ct (m), mean/worst over directions (turbulence: "
            "seeds); goals/episodes where not all"
        )
        print(f"{'agent':17s} " + " ".join(f"{g:>17s}" for g in groups))
        for agent, cells in agents.items():
            row = [f"{cell_text(cells.get(g), markdown=False):>17s}" for g in groups]
            print(f"{agent:17s} " + " ".join(row))


class CurrentsSuite(EpisodeSuite):
    name = "currents"
    agents = [*AGENTS, *CURRENT_VARIANTS]

    def __init__(self) -> None:
        #: The cases drawn over their current (`figure_cases`): label → what the figure
        #: shows, filled in as they run.
        self.shown: dict[str, dict[str, Any]] = {}

    def check(self, parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
        super().check(parser, args)
        speeds = set(args.current_speeds or CURRENT_SPEEDS)
        n = sum(1 for v in speeds if v > 0) * (args.directions or DIRECTIONS) + (0.0 in speeds)
        if n > MAX_UNIFORM_CASES:
            parser.error(
                f"--directions x --current-speeds: at most {MAX_UNIFORM_CASES} uniform currents "
                f"per scenario, got {n}"
            )

    @staticmethod
    def speeds(run: Run) -> list[float]:
        return sorted(set(run.args.current_speeds or CURRENT_SPEEDS))

    @staticmethod
    def n_directions(run: Run) -> int:
        return run.args.directions or DIRECTIONS

    @staticmethod
    def described(scenarios: list[Scenario]) -> list[dict[str, Any]]:
        """The cases' `case` dicts with their labels, as the summary and figures take them."""
        return [{"label": s.label, **s.case} for s in scenarios if s.case is not None]

    def scenarios(self, run: Run) -> list[Scenario]:
        speeds, n_directions = self.speeds(run), self.n_directions(run)
        scenarios: list[Scenario] = []
        for spec, base in self.resolved(run):
            if not run.seeds:
                scenarios.append(base)
                continue
            # A base whose keywords the water's contradict.
            with run.reporting(f"currents on {spec}"):
                scenarios += currents_scenarios(base, run.seeds, speeds, n_directions)
        return scenarios

    def cases(self, run: Run) -> list[Scenario]:
        scenarios = super().cases(run)
        if run.plots:
            self.shown = {label: {} for label in figure_cases(self.described(scenarios))}
        return scenarios

    def case_done(
        self, run: Run, case: Scenario, entry: dict[str, Any], first: dict[str, dict[str, Any]]
    ) -> None:
        super().case_done(run, case, entry, first)
        if case.label in self.shown:
            _, _, path, obstacles, safety = self.scene(run, case)
            self.shown[case.label].update(
                records=first, path=path, obstacles=obstacles, safety=safety,
                current=case.kwargs["current"], title="trajectories over the current",
            )  # fmt: skip

    def summarise(self, run: Run, cases: list[Scenario], report: dict[str, Any]) -> None:
        """The pivots (`currents_summary`): printed, in the report, as `currents.md`, and
        drawn (`plots.currents_figures`)."""
        speeds = self.speeds(run)
        results = {label: e["agents"] for label, e in report["scenarios"].items()}
        summary = currents_summary(self.described(cases), results)
        groups = [f"uniform-{speed_text(v)}" for v in speeds] + ["vortex", "turbulence"]
        report["currents"] = {
            "speeds": speeds, "directions": self.n_directions(run), "summary": summary
        }  # fmt: skip
        print_currents_table(summary, groups)
        if summary:  # the tables docs/results.md shows
            (run.out / "currents.md").write_text(summary_markdown(summary, groups))
        if summary and run.plots:
            with run.reporting("figures of the currents suite"):
                from baselines.harness.plots import currents_figures

                drawn = {label: item for label, item in self.shown.items() if item.get("records")}
                figures = currents_figures(run.out, summary, speeds, drawn)
                report["currents"]["figures"] = [str(f) for f in figures]
