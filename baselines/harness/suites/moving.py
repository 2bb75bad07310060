"""`--suite moving`: its own cases among moving obstacles instead of `--scenarios` (`--cases`
picks some of `MOVING_CASES`): `MovingObstacles-v0` as registered (seed 0 only: the seed does
not change it), `RandomTrackMoving-v0` over the seeds, and two encounters on the S-curve, each
seed drawing its own (`encounter`): a 0.2 m obstacle coming down the path (head-on) or crossing
it at right angles, at 0.2-0.3 m/s, timed by the reference's ramp to meet the reference 40-60 %
along the path. Its default agents are nmpc, nmpc-static, dwa, dwa-static and pp (the
`-static` variants: `predict_obstacles=False`, `contestants.MOVING_VARIANTS`); it prints one
table per case (episodes, goals, collisions, episodes with a safety violation, closest
approach, mean RMS errors, peak speed) and writes them as Markdown, `moving.md`, with each
case's trajectories over the obstacles' tracks and its distances to each obstacle over time.
`--directions` and `--current-speeds` are refused here, `--cases` by the paper and currents
suites.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from typing import Any

import numpy as np

import fishenv
from baselines.harness.scenarios import Case, Scenario
from baselines.harness.suites.base import EpisodeSuite, Run

#: The moving suite's cases, in the order they run: label → the fishenv id it runs on. The
#: two registered ids run as they are; the encounters put one obstacle on the S-curve.
MOVING_CASES = {
    "circle-moving": "fishenv/MovingObstacles-v0",
    "random-moving": "fishenv/RandomTrackMoving-v0",
    "head-on": "fishenv/SCurve-v0",
    "crossing": "fishenv/SCurve-v0",
}
#: The encounters' obstacle: its radius (m) and nominal speed (m/s, half the reference's).
ENCOUNTER_RADIUS_M, ENCOUNTER_SPEED_MPS = 0.2, 0.25
#: What the seed varies: where along the path the obstacle meets the reference (a fraction of
#: the path's length, so also when) and its speed (the nominal one × 1 ± this).
MEET_FRACTION, SPEED_SPREAD = (0.4, 0.6), 0.2
#: The encounters' speed limit through the water (m/s): twice the reference speed, as the
#: moving ids have it, so a plan steps aside rather than sprinting past.
ENCOUNTER_MAX_SPEED_MPS = 1.0
#: Spacing (m) of the path samples a head-on patrol follows.
PATROL_SPACING_M = 0.1


def _thinned(path: np.ndarray, spacing: float) -> np.ndarray:
    """The indices of `path`'s samples at least `spacing` apart along it (its first and last
    kept)."""
    kept = [0]
    for i in range(1, len(path) - 1):
        if np.linalg.norm(path[i] - path[kept[-1]]) >= spacing:
            kept.append(i)
    return np.array([*kept, len(path) - 1])


def encounter(kind: str, seed: int, env_id: str = MOVING_CASES["head-on"]) -> dict[str, Any]:
    """One obstacle that meets the fish on the path of `env_id` (its own keywords, no
    obstacles): "head-on" patrols the path backwards, "crossing" crosses it at right angles.

    From `seed`: the arc length s_m where it meets the time-indexed reference (a fraction
    `MEET_FRACTION` of the path's length) and its speed (`ENCOUNTER_SPEED_MPS` ×
    1 ± `SPEED_SPREAD`). The reference is at s_m at t_m = `core.time_to_cover(s_m)`; the obstacle
    starts the distance it covers in t_m away, so its centre is on the reference's point
    p_ref(t_m) at t_m. The head-on one starts on the path ahead and patrols the path's samples
    (back to its start, then back and forth); the crossing one starts on the side of the path
    where it stays farthest from it and moves along the path's normal at p_ref(t_m).
    Returns {"obstacle": the `obstacles` entry, "meet_arc_length_m", "meet_time_s",
    "meet_point", "speed_mps"}."""
    if kind not in ("head-on", "crossing"):
        raise ValueError(f"unknown encounter {kind!r}; use head-on or crossing")
    env = fishenv.FishEnv(fishenv.ENV_IDS[env_id])
    env.reset(seed=0)
    core = env.core
    length, _ = core.path_info()
    rng = np.random.default_rng([seed, 0 if kind == "head-on" else 1])
    s_meet = float(rng.uniform(*MEET_FRACTION)) * length
    speed = ENCOUNTER_SPEED_MPS * float(rng.uniform(1 - SPEED_SPREAD, 1 + SPEED_SPREAD))
    t_meet = core.time_to_cover(s_meet)
    x, y, _ = core.reference(t_meet)
    meet, reach = np.array([x, y]), speed * t_meet
    path = core.path_positions()
    if kind == "head-on":
        kept = _thinned(path, PATROL_SPACING_M)
        # Sample i lies at arc length i · length / (n - 1) (the core's `Path::positions`); the
        # meeting point's arc length is its projection onto the path, by the core.
        arcs, path = kept * (length / (len(path) - 1)), path[kept]
        at, _ = core.project(x, y)
        # Walk `reach` forward along the path from the meeting point: the patrol's start.
        ahead, covered = [meet], 0.0
        for p in path[arcs > at]:
            step = float(np.linalg.norm(p - ahead[-1]))
            if covered + step >= reach:
                ahead.append(ahead[-1] + (p - ahead[-1]) * (reach - covered) / step)
                break
            covered += step
            ahead.append(p)
        else:
            raise ValueError(f"{kind} (seed {seed}): the path ends before the patrol's start")
        waypoints = [*ahead[::-1], *path[arcs < at][::-1]]
        obstacle = {
            "waypoints": [[float(a), float(b)] for a, b in waypoints],
            "speed": speed,
            "radius": ENCOUNTER_RADIUS_M,
            "loop": False,
        }
    else:
        (_, _), (vx, vy) = core.reference_state(t_meet)
        normal = np.array([-vy, vx]) / math.hypot(vx, vy)
        starts = [meet + side * reach * normal for side in (1.0, -1.0)]
        clearance = [float(np.min(np.linalg.norm(path - s, axis=1))) for s in starts]
        side = 1.0 if clearance[0] >= clearance[1] else -1.0
        start = starts[0] if side > 0 else starts[1]
        obstacle = {
            "position": [float(start[0]), float(start[1])],
            "velocity": [float(-side * speed * normal[0]), float(-side * speed * normal[1])],
            "radius": ENCOUNTER_RADIUS_M,
        }
    return {
        "obstacle": obstacle,
        "meet_arc_length_m": s_meet,
        "meet_time_s": t_meet,
        "meet_point": [float(x), float(y)],
        "speed_mps": speed,
    }


def moving_cases(seeds: list[int], names: list[str] | None = None) -> list[Case]:
    """The moving suite's cases (`MOVING_CASES`, or those of `names`): the two registered ids
    as they are, and the head-on and crossing encounters, one drawn per seed (`encounter`;
    `seed_kwargs` holds each seed's `obstacles`, `extra["encounters"]` what was drawn)."""
    cases = []
    for name in names if names is not None else list(MOVING_CASES):
        env_id = MOVING_CASES[name]
        case = {"kind": name, "id": env_id}
        if name in ("head-on", "crossing"):
            drawn = {seed: encounter(name, seed, env_id) for seed in seeds}
            cases.append(
                Case(
                    name,
                    {"max_speed": ENCOUNTER_MAX_SPEED_MPS},
                    {**case, "radius_m": ENCOUNTER_RADIUS_M, "speed_mps": ENCOUNTER_SPEED_MPS},
                    seeded=True,
                    extra={"encounters": {s: {k: v for k, v in d.items() if k != "obstacle"}
                                          for s, d in drawn.items()}},
                    env_id=env_id,
                    seed_kwargs={s: {"obstacles": [d["obstacle"]]} for s, d in drawn.items()},
                )
            )  # fmt: skip
        else:
            cases.append(Case(name, {}, case, env_id=env_id))
    return cases


def moving_summary(results: dict[str, dict[str, dict]]) -> dict[str, dict[str, dict[str, Any]]]:
    """case label → agent → the case's episodes pooled: how many, goals, collisions, episodes
    with a safety violation (`unsafe`), the closest any obstacle came (centre to centre, m),
    the mean RMS cross-track and reference-tracking errors, the peak speed through the water.
    `results` label → agent → {"episodes": [episode metrics with "seed"], ...}."""
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for label, agents in results.items():
        for agent, entry in agents.items():
            episodes = entry.get("episodes", [])
            if not episodes:
                continue
            closest = [min(e["min_obstacle_distance_m"], default=math.inf) for e in episodes]
            worst = int(np.argmin(closest))
            mean = lambda key: float(np.mean([e[key] for e in episodes]))  # noqa: E731, B023
            out.setdefault(label, {})[agent] = {
                "episodes": len(episodes),
                "goals": sum(e["success"] for e in episodes),
                "collisions": sum(e["collision"] for e in episodes),
                "unsafe": sum(e["safety_violations"] > 0 for e in episodes),
                "min_obstacle_distance_m": float(closest[worst]),
                "closest_seed": episodes[worst]["seed"],
                "mean_rms_cross_track_m": mean("rms_cross_track_m"),
                "mean_rms_tracking_m": mean("rms_tracking_m"),
                "peak_speed_mps": max(e["peak_speed_mps"] for e in episodes),
            }
    return out


#: The moving suite's columns: header, summary key, format.
MOVING_COLUMNS = (
    ("episodes", "episodes", "d"),
    ("goals", "goals", "d"),
    ("collisions", "collisions", "d"),
    ("unsafe", "unsafe", "d"),
    ("min d_obs (m)", "min_obstacle_distance_m", ".3f"),
    ("RMS e_ct (m)", "mean_rms_cross_track_m", ".4f"),
    ("RMS e_ref (m)", "mean_rms_tracking_m", ".4f"),
    ("peak ‖(u, v)‖ (m/s)", "peak_speed_mps", ".3f"),
)


def moving_rows(agents: dict[str, dict[str, Any]]) -> list[list[str]]:
    """One case's summary as rows of text: the agent, then each of `MOVING_COLUMNS`."""

    def text(value: float, spec: str) -> str:  # no obstacle at all: no distance
        return format(value, spec) if math.isfinite(value) else "–"

    return [
        [agent, *(text(cells[key], spec) for _, key, spec in MOVING_COLUMNS)]
        for agent, cells in agents.items()
    ]


def moving_markdown(summary: dict[str, dict[str, dict[str, Any]]], titles: dict[str, str]) -> str:
    """The moving suite's summary as Markdown tables, one per case (what `docs/results.md`
    shows), each under its title in `titles` (label → text)."""
    lines = []
    for label, agents in summary.items():
        lines += [f"**{titles.get(label, label)}**", ""]
        lines.append("| agent | " + " | ".join(h for h, _, _ in MOVING_COLUMNS) + " |")
        lines.append("|---" * (len(MOVING_COLUMNS) + 1) + "|")
        lines += ["| " + " | ".join(row) + " |" for row in moving_rows(agents)]
        lines.append("")
    return "\n".join(lines)


def moving_scenarios(seeds: list[int], names: list[str] | None = None) -> list[Scenario]:
    """The suite's cases (`moving_cases`, those of `names` or all) as scenarios: an encounter
    drawn per seed runs every seed, and so does a registered id whose start depends on the
    seed (a random track); one that does not (`MovingObstacles-v0`) runs the first only."""
    return [
        c.scenario(c.env_id, dict(c.kwargs),
                   c.seeded or Scenario(c.label, c.env_id, dict(c.kwargs)).seed_matters(seeds))
        for c in moving_cases(seeds, names)
    ]  # fmt: skip


def print_moving_table(title: str, agents: dict[str, dict[str, Any]]) -> None:
    """One case of the suite (`moving_summary`'s): a row per agent."""
    headers = ["agent", *(h for h, _, _ in MOVING_COLUMNS)]
    rows = moving_rows(agents)
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(headers)]
    print(f"\n{title}")
    for row in [headers, *rows]:
        print(" ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in
                       enumerate(zip(row, widths, strict=True))))  # fmt: skip


class MovingSuite(EpisodeSuite):
    name = "moving"
    agents = ["nmpc", "nmpc-static", "dwa", "dwa-static", "pp"]

    def __init__(self) -> None:
        self.titles: dict[str, str] = {}  # the tables' titles, by label

    def check(self, parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
        super().check(parser, args)
        if any(c not in MOVING_CASES for c in args.cases or []):
            parser.error(f"--cases: the moving suite's are {' '.join(MOVING_CASES)}")
        if args.scenarios is not None:
            parser.error("--scenarios: not with --suite moving, which has its own cases (--cases)")

    def scenarios(self, run: Run) -> list[Scenario]:
        if not run.seeds:
            return []
        with run.reporting("the moving suite's cases"):  # an encounter this build's env refuses
            return moving_scenarios(run.seeds, run.args.cases)
        return []

    def print_case(self, case: Scenario, entry: dict[str, Any]) -> None:
        seeds = ", ".join(str(seed) for seed in entry["seeds"])
        self.titles[case.label] = f"{case.label} ({case.env_id}; seeds {seeds})"
        cases = moving_summary({case.label: entry["agents"]})
        print_moving_table(self.titles[case.label], cases[case.label])

    def draw(
        self, run: Run, case: Scenario, entry: dict[str, Any], first: dict[str, dict[str, Any]]
    ) -> list[Path]:
        from baselines.harness import plots

        body = entry["config"]["body_radius"]
        return plots.moving_figures(*self.scene(run, case), body, first)

    def summarise(self, run: Run, cases: list[Scenario], report: dict[str, Any]) -> None:
        """The summary (`moving_summary`): in the report and as `moving.md`."""
        summary = moving_summary({label: e["agents"] for label, e in report["scenarios"].items()})
        report["moving"] = {"summary": summary}
        if summary:  # the tables docs/results.md shows
            (run.out / "moving.md").write_text(moving_markdown(summary, self.titles))
