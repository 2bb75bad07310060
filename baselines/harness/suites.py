"""The evaluation's suites beyond the paper's: the water disturbances each scenario is run under.

`currents_cases` turns one base scenario (a fishenv id plus keywords) into the currents
suite's cases: uniform currents of several speeds from several directions, a vortex beside
the path, and turbulence with drag and actuator lag. Each case is a label (unique within the
suite), the keywords it adds to the base's and what it varies (`case`), which the summary
(`currents_summary`) and the figures (`plots.currents_figures`) group by. The env does every
bit of the physics; this module only writes keywords (and, for a figure, the analytic field
of the keywords it wrote).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import fishenv

#: Uniform current speeds (m/s) of the currents suite.
CURRENT_SPEEDS = (0.0, 0.1, 0.2, 0.3)
#: How many directions each nonzero uniform current comes from (evenly spaced from 0).
DIRECTIONS = 4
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


@dataclass
class Case:
    """One scenario of a suite: `label`, the keywords added to the base's, what it varies."""

    label: str
    kwargs: dict[str, Any]
    case: dict[str, Any]
    #: Whether the env seed changes the water (turbulence): other cases run the first seed
    #: only, since every seed would repeat the same episode.
    seeded: bool = False
    extra: dict[str, Any] = field(default_factory=dict)
    #: The fishenv id a case runs on, where it is not relative to a base (the moving suite).
    env_id: str = ""
    #: Keywords of one seed's episodes on top of `kwargs` (an encounter drawn per seed).
    seed_kwargs: dict[int, dict[str, Any]] = field(default_factory=dict)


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


# The moving-obstacles suite (`--suite moving`).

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


def _project(path: np.ndarray, point: np.ndarray) -> float:
    """The distance along the polyline `path` (m) of its point nearest `point`."""
    start, step = path[:-1], np.diff(path, axis=0)
    lengths = np.linalg.norm(step, axis=1)
    along = np.clip(np.einsum("ij,ij->i", point - start, step) / lengths**2, 0.0, 1.0)
    nearest = np.linalg.norm(start + along[:, None] * step - point, axis=1)
    k = int(np.argmin(nearest))
    return float(np.sum(lengths[:k]) + along[k] * lengths[k])


def _thinned(path: np.ndarray, spacing: float) -> np.ndarray:
    """`path`'s samples at least `spacing` apart along it (its first and last kept)."""
    kept = [path[0]]
    for p in path[1:-1]:
        if np.linalg.norm(p - kept[-1]) >= spacing:
            kept.append(p)
    return np.array([*kept, path[-1]])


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
        path = _thinned(path, PATROL_SPACING_M)
        cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        at = _project(path, meet)
        # Walk `reach` forward along the path from the meeting point: the patrol's start.
        ahead, covered = [meet], 0.0
        for p in path[cum > at]:
            step = float(np.linalg.norm(p - ahead[-1]))
            if covered + step >= reach:
                ahead.append(ahead[-1] + (p - ahead[-1]) * (reach - covered) / step)
                break
            covered += step
            ahead.append(p)
        else:
            raise ValueError(f"{kind} (seed {seed}): the path ends before the patrol's start")
        waypoints = [*ahead[::-1], *path[cum < at][::-1]]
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
