"""The evaluation's figures (the paper's Fig. 4–12), drawn with matplotlib (Agg, no display).

Plotting stays here; the records come from `baselines.harness.episodes` / `AgentCore.run_episode`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError as exc:
        raise ImportError('the figures need matplotlib: pip install "fishenv[eval]"') from exc
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _obstacles(ax: Any, obstacles: np.ndarray, safety: float) -> None:
    plt = _pyplot()
    for i, (x, y, r) in enumerate(obstacles):
        ax.add_patch(plt.Circle((x, y), r, color="0.25", label="obstacle" if i == 0 else None))
        ax.add_patch(
            plt.Circle(
                (x, y),
                max(safety, r),
                fill=False,
                linestyle="--",
                color="tab:orange",
                label="safety distance" if i == 0 else None,
            )
        )


def scenario_figures(
    out: Path,
    label: str,
    path: np.ndarray,
    obstacles: np.ndarray,
    safety: float,
    records: dict[str, dict[str, Any]],
) -> list[Path]:
    """Writes the trajectory, tracking-error, heading and (with obstacles) obstacle-distance
    figures of one scenario; returns their paths."""
    plt = _pyplot()
    out.mkdir(parents=True, exist_ok=True)
    written = []

    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    ax.plot(path[:, 0], path[:, 1], "k--", lw=1.0, label="reference")
    _obstacles(ax, obstacles, safety)
    for name, rec in records.items():
        ax.plot(rec["states"][:, 3], rec["states"][:, 4], lw=1.4, label=name)
    start = next(iter(records.values()))["states"][0]
    ax.plot(start[3], start[4], "k^", ms=7, label="start")
    ax.set(xlabel="X (m)", ylabel="Y (m)", title=f"{label}: trajectories")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    written.append(out / f"{label}_trajectories.png")
    fig.savefig(written[-1], dpi=120, bbox_inches="tight")
    plt.close(fig)

    for suffix, ylabel, title, series in (
        ("tracking_error", "tracking error |e_ct| (m)", "tracking error",
         lambda rec: np.abs(rec["cross_track_error"])),
        ("heading", "heading ψ (rad)", "heading angle", lambda rec: rec["states"][:, 2]),
    ):  # fmt: skip
        fig, ax = plt.subplots(figsize=(7.0, 3.6))
        for name, rec in records.items():
            ax.plot(series(rec), lw=1.0, label=name)
        ax.set(xlabel="sample", ylabel=ylabel, title=f"{label}: {title}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        written.append(out / f"{label}_{suffix}.png")
        fig.savefig(written[-1], dpi=120, bbox_inches="tight")
        plt.close(fig)

    if len(obstacles):
        n = len(obstacles)
        fig, axes = plt.subplots(n, 1, figsize=(7.0, 2.2 * n), sharex=True, squeeze=False)
        for i, ax in enumerate(axes[:, 0]):
            for name, rec in records.items():
                ax.plot(rec["obstacle_distances"][:, i], lw=1.0, label=name)
            ax.axhline(safety, color="tab:orange", ls="--", lw=1, label="safety distance")
            ax.axhline(obstacles[i, 2], color="0.25", ls=":", lw=1, label="radius")
            ax.set_ylabel(f"d to obstacle {i + 1} (m)")
            ax.set_ylim(0, max(2.0, 3 * safety))
            ax.grid(alpha=0.3)
        axes[0, 0].set_title(f"{label}: distance to each obstacle centre")
        axes[0, 0].legend(fontsize=8, ncol=3)
        axes[-1, 0].set_xlabel("sample")
        written.append(out / f"{label}_obstacle_distance.png")
        fig.savefig(written[-1], dpi=120, bbox_inches="tight")
        plt.close(fig)
    return written


def currents_figures(
    out: Path,
    summary: dict[str, dict[str, dict[str, Any]]],
    speeds: list[float],
    shown: dict[str, dict[str, Any]],
) -> list[Path]:
    """The currents suite's figures: `currents_error_vs_speed.png` (max cross-track error
    against the uniform current's speed, one panel per base scenario, one line per agent: the
    mean over directions, a band up to the worst direction, × where an episode missed the
    goal) and, per entry of `shown`
    (label → {"path", "obstacles", "safety", "current", "records", "title"}),
    `<base>_<kind>_currents.png`: each agent's trajectory over the current's steady field."""
    from matplotlib.colors import ListedColormap

    from baselines.harness.suites.currents import current_field, speed_text

    plt = _pyplot()
    out.mkdir(parents=True, exist_ok=True)
    written = []

    bases = list(summary)
    if bases:
        fig, axes = plt.subplots(
            1, len(bases), figsize=(4.6 * len(bases), 3.8), squeeze=False, sharey=True
        )
        for ax, base in zip(axes[0], bases, strict=True):
            for agent, groups in summary[base].items():
                cells = [
                    (s, groups[g]) for s in speeds if (g := f"uniform-{speed_text(s)}") in groups
                ]
                xs = [s for s, _ in cells]
                mean = [c["mean_max_cross_track_m"] for _, c in cells]
                worst = [c["worst_max_cross_track_m"] for _, c in cells]
                (line,) = ax.plot(xs, mean, "o-", lw=1.4, ms=4, label=agent)
                ax.fill_between(xs, mean, worst, color=line.get_color(), alpha=0.15, lw=0)
                ax.plot(xs, worst, "v", color=line.get_color(), ms=4)
                # A speed under which an episode missed the goal (a collision, say).
                missed = [(s, m) for (s, c), m in zip(cells, mean, strict=True)
                          if c["goals"] < c["episodes"]]  # fmt: skip
                if missed:
                    ax.plot(*zip(*missed, strict=True), "x", color=line.get_color(), ms=9, mew=2)
            ax.set(xlabel="uniform current speed (m/s)", title=base)
            # Symmetric log: millimetres (NMPC) and metres (PP) on one axis.
            ax.set_yscale("symlog", linthresh=0.01)
            ax.grid(alpha=0.3)
        axes[0, 0].set_ylabel(
            "max cross-track error (m)\nmean over directions; ▼ worst, × not all goal"
        )
        axes[0, -1].legend(fontsize=8)
        written.append(out / "currents_error_vs_speed.png")
        fig.savefig(written[-1], dpi=120, bbox_inches="tight")
        plt.close(fig)

    for label, item in shown.items():
        path, records = item["path"], item["records"]
        fig, ax = plt.subplots(figsize=(6.4, 6.0))
        points = [path] + [rec["states"][:, 3:5] for rec in records.values()]
        low = np.min([p.min(axis=0) for p in points], axis=0) - 0.5
        high = np.max([p.max(axis=0) for p in points], axis=0) + 0.5
        x, y = np.meshgrid(np.linspace(low[0], high[0], 21), np.linspace(low[1], high[1], 21))
        u, v = current_field(item["current"], x, y)
        speed = np.hypot(u, v)
        # Blues without its palest third: the weakest arrows must not fade into the background.
        cmap = ListedColormap(plt.get_cmap("Blues")(np.linspace(0.35, 1.0, 256)))
        # The fastest arrow spans one grid cell, so the core of a vortex does not cross the plot.
        cell = min(x[0, 1] - x[0, 0], y[1, 0] - y[0, 0])
        arrows = ax.quiver(
            x, y, u, v, speed, cmap=cmap, alpha=0.8, angles="xy", scale_units="xy",
            scale=max(speed.max(), 1e-9) / cell,
        )  # fmt: skip
        arrows.set_clim(0.0, max(speed.max(), 1e-9))
        fig.colorbar(arrows, ax=ax, shrink=0.7, label="current (m/s)")
        ax.plot(path[:, 0], path[:, 1], "k--", lw=1.0, label="reference")
        _obstacles(ax, item["obstacles"], item["safety"])
        for name, rec in records.items():
            ax.plot(rec["states"][:, 3], rec["states"][:, 4], lw=1.4, label=name)
        ax.set(xlabel="X (m)", ylabel="Y (m)", title=f"{label}: {item['title']}")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=4, fontsize=8)
        base, _, kind = label.partition("/")
        written.append(out / f"{base}_{kind.split('-')[0]}_currents.png")
        fig.savefig(written[-1], dpi=120, bbox_inches="tight")
        plt.close(fig)
    return written


def _obstacle_tracks(record: dict[str, Any], obstacles: np.ndarray) -> np.ndarray:
    """Where each of `obstacles` was at each state of `record`, shape (states, n, 2): the
    record's `obstacle_positions` where they move, else where they are."""
    n = len(obstacles)
    if "obstacle_positions" in record:
        return record["obstacle_positions"][:, :n]
    return np.broadcast_to(obstacles[:, :2], (len(record["states"]), n, 2))


def moving_figures(
    out: Path,
    label: str,
    path: np.ndarray,
    obstacles: np.ndarray,
    safety: float,
    body_radius: float,
    records: dict[str, dict[str, Any]],
) -> list[Path]:
    """The moving suite's figures of one case (`obstacles`: its (x, y, radius) rows at the
    start of the records' episode): `<label>_moving_trajectories.png`, each agent's
    trajectory with the obstacles' tracks (from the records' `obstacle_positions`) and, in the
    agent's colour, the obstacle at the agent's closest approach to any obstacle (the fish
    there marked); `<label>_obstacle_distance.png`, the distance to each obstacle's centre
    over time, with the safety distance and the collision distance (radius + body radius)."""
    plt = _pyplot()
    out.mkdir(parents=True, exist_ok=True)
    written = []
    n = len(obstacles)

    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    ax.plot(path[:, 0], path[:, 1], "k--", lw=1.0, label="reference")
    if n:  # the tracks are the same for every agent: the longest episode's
        longest = max(records.values(), key=lambda rec: len(rec["states"]))
        tracks = _obstacle_tracks(longest, obstacles)
        for i in range(n):
            ax.plot(tracks[:, i, 0], tracks[:, i, 1], color="0.3", lw=2.4, alpha=0.35,
                    zorder=1, label="obstacle tracks (o: start)" if i == 0 else None)  # fmt: skip
            ax.plot(*tracks[0, i], "o", color="0.3", ms=4)
    for name, rec in records.items():
        (line,) = ax.plot(rec["states"][:, 3], rec["states"][:, 4], lw=1.4, label=name)
        if not n:
            continue
        distances = rec["obstacle_distances"][:, :n]
        k, i = np.unravel_index(int(np.argmin(distances)), distances.shape)
        centre = _obstacle_tracks(rec, obstacles)[k, i]
        ax.add_patch(plt.Circle(centre, obstacles[i, 2], color=line.get_color(), alpha=0.35))
        ax.add_patch(plt.Circle(centre, max(safety, obstacles[i, 2]), fill=False, ls="--",
                                lw=0.8, color=line.get_color()))  # fmt: skip
        ax.plot(*rec["states"][k, 3:5], "x", color=line.get_color(), ms=7, mew=2)
    start = next(iter(records.values()))["states"][0]
    ax.plot(start[3], start[4], "k^", ms=7, label="start")
    ax.set(xlabel="X (m)", ylabel="Y (m)",
           title=f"{label}: trajectories; obstacle at each one's closest approach (×)")  # fmt: skip
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=4, fontsize=8)
    written.append(out / f"{label}_moving_trajectories.png")
    fig.savefig(written[-1], dpi=120, bbox_inches="tight")
    plt.close(fig)

    if n:
        fig, axes = plt.subplots(n, 1, figsize=(7.0, 2.2 * n + 0.6), sharex=True, squeeze=False)
        for i, ax in enumerate(axes[:, 0]):
            for name, rec in records.items():
                ax.plot(rec["times"], rec["obstacle_distances"][:, i], lw=1.0, label=name)
            ax.axhline(safety, color="tab:orange", ls="--", lw=1, label="safety distance")
            ax.axhline(obstacles[i, 2] + body_radius, color="0.25", ls=":", lw=1,
                       label="collision distance")  # fmt: skip
            ax.set_ylabel(f"d to obstacle {i + 1} (m)")
            ax.set_ylim(0, max(2.0, 3 * safety))
            ax.grid(alpha=0.3)
        axes[0, 0].set_title(f"{label}: distance to each obstacle's centre")
        axes[0, 0].legend(fontsize=8, ncol=3, loc="upper right")
        axes[-1, 0].set_xlabel("time (s)")
        written.append(out / f"{label}_obstacle_distance.png")
        fig.savefig(written[-1], dpi=120, bbox_inches="tight")
        plt.close(fig)
    return written
