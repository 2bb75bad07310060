"""The sampling/scoring step of `fishenv.agents.DWA`, written in plain Python with NumPy.

A peer for comparison only (`python -m baselines.bench.agents`): the same n × n acceleration
samples over the box |a_x|, |a_y| ≤ a_max (default 21 × 21), each held over the horizon T
(1 s) and simulated with the env's model (Euler or RK4, as the scenario says, regularised
yaw law ψ̇ = a_y·g(u) − a_x·g(v), g(b) = b / (b² + ε²)) every `rollout_dt` (0.1 s); the same
admissibility (a sample whose trajectory comes within max(safety distance, obstacle radius +
body radius) + margin of an obstacle centre is discarded; the rollout stops there, as in
Rust) and the same cost (lower is better):

    w_goal ‖p(T) − p_ref(t+T)‖ + w_heading (1 − cos θ)/2
    + w_clearance (1 − min(c_min, c_cap)/c_cap) + w_speed |V(T) − V_ref(t+T)|,

with the same tie-breaking (first minimum with a_x the outer index, a_y the inner) and the
same fallback (no admissible sample: the one with the largest clearance). The samples are
vectorised with NumPy, which is what a user would realistically write in Python.

**No escape.** The Rust agent also moves its goal sideways when the fish stalls in front of
an obstacle; that needs the fish's arc length on the path and its progress, which the env
core does not expose. This peer leaves the escape out, so it agrees with the Rust DWA on
every step where the Rust agent is not escaping (`DWA().last_solve["escaping"]` is False);
the comparison is of the sampling and scoring, which is the cost of a DWA step.

Two small numerical differences, both at the level of rounding: the reference direction at
t + T is taken from the reference velocity (Rust reads the path's heading; the velocity is
that heading's cos/sin times the speed), and once an open path's reference has stopped at
its end (zero velocity) from its velocity at the last instant it moves. sin/cos come from
NumPy rather than Rust's libm. So two samples whose costs tie within ~1e-15 may be ordered
differently; the chosen action then differs but its cost does not.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

#: The settings of the sampling/scoring step, with the Rust defaults
#: (`rust/src/agents/dwa/config.rs`).
DEFAULTS: dict[str, int | float] = {
    "samples_per_axis": 21,
    "horizon": 1.0,
    "rollout_dt": 0.1,
    "goal_weight": 1.0,
    "heading_weight": 0.3,
    "clearance_weight": 0.5,
    "clearance_cap": 1.0,
    "speed_weight": 0.3,
    "clearance_margin": 0.02,
}

#: Settings of the Rust agent's escape, which this peer does not implement.
ESCAPE_KEYS = ("stuck_progress", "stuck_time", "escape_time", "escape_offset")


def _check(name: str, value: Any, low: float, high: float, *, open_low: bool) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"`{name}` must be a number, got {type(value).__name__}")
    value = float(value)
    ok = math.isfinite(value) and (value > low if open_low else value >= low) and value <= high
    if not ok:
        bracket = "(" if open_low else "["
        raise ValueError(f"invalid `{name}`: must be in {bracket}{low}, {high}], got {value}")
    return value


def _settings(settings: dict[str, Any]) -> dict[str, float]:
    for key in settings:
        if key in ESCAPE_KEYS:
            raise ValueError(
                f"`{key}` belongs to the Rust DWA's escape, which PythonDWA does not implement"
            )
        if key not in DEFAULTS:
            raise ValueError(f"unknown PythonDWA keyword `{key}`; expected one of {list(DEFAULTS)}")
    s: dict[str, Any] = {**DEFAULTS, **settings}
    n = s["samples_per_axis"]
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise TypeError(f"`samples_per_axis` must be an integer, got {type(n).__name__}")
    if not 2 <= n <= 101:
        raise ValueError(f"invalid `samples_per_axis`: must be an integer in [2, 101], got {n}")
    out: dict[str, Any] = {"samples_per_axis": int(n)}
    out["horizon"] = _check("horizon", s["horizon"], 0.0, 10.0, open_low=True)
    out["rollout_dt"] = _check("rollout_dt", s["rollout_dt"], 0.0, 1.0, open_low=True)
    if out["horizon"] / out["rollout_dt"] > 1000.0:
        raise ValueError("invalid `rollout_dt`: horizon / rollout_dt must be at most 1000")
    for key in ("goal_weight", "heading_weight", "clearance_weight", "speed_weight"):
        out[key] = _check(key, s[key], 0.0, 1e6, open_low=False)
    out["clearance_cap"] = _check("clearance_cap", s["clearance_cap"], 0.0, 100.0, open_low=True)
    out["clearance_margin"] = _check(
        "clearance_margin", s["clearance_margin"], 0.0, 10.0, open_low=False
    )
    return out


class PythonDWA:
    """DWA's sampling and scoring in NumPy, acting through a fishenv env like the Rust agents.

    `PythonDWA(env, **settings)` takes the keywords of `DEFAULTS` (the Rust DWA's, less the
    escape's) and prepares for `env`'s current episode; call `reset(env)` after each
    `env.reset()`. `act(env)` returns the normalised action (float32, shape (2,));
    `last_solve` says what it did (`samples`, `admissible`, `fallback`, `cost`, `solve_time`)
    and `last_costs` holds every sample's cost (inf where inadmissible), in sample order.
    """

    def __init__(self, env: Any, **settings: Any):
        self.settings = _settings(settings)
        self._ready = False
        self.last_solve: dict[str, Any] = {"status": "not_run"}
        self.last_costs = np.empty(0)
        self.last_solve_time = 0.0
        self.reset(env)

    def reset(self, env: Any) -> None:
        """Read `env`'s scenario (model, limits, obstacles) for its current episode."""
        core = env.unwrapped.core
        config = core.config()
        self._core = core
        self._eps2 = config["yaw_regularisation"] * config["yaw_regularisation"]
        self._rk4 = config["integrator"] == "rk4"
        self._a_max = a_max = float(core.max_acceleration)
        obstacles = np.asarray(core.obstacles(), dtype=np.float64).reshape(-1, 3)
        body = float(config["body_radius"])
        margin = self.settings["clearance_margin"]
        required = np.maximum(core.safety_distance, obstacles[:, 2] + body) + margin
        self._obstacle_x = obstacles[:, 0:1]  # (m, 1), broadcast against the samples
        self._obstacle_y = obstacles[:, 1:2]
        self._required = required
        self._required_sq = (required * required)[:, None]
        n = self.settings["samples_per_axis"]
        span = float(n - 1)
        axis = a_max * (2.0 * np.arange(n, dtype=np.float64) / span - 1.0)
        # a_x the outer index, a_y the inner: the Rust loop order (ties go to the first).
        self._ax = np.repeat(axis, n)
        self._ay = np.tile(axis, n)
        self._steps = max(
            1, int(math.floor(self.settings["horizon"] / self.settings["rollout_dt"] + 0.5))
        )
        self._end_dir = self._end_direction(core)
        self._ready = True
        self.last_solve = {"status": "not_run"}

    @staticmethod
    def _end_direction(core: Any) -> tuple[float, float]:
        """The path's direction at its end, for a reference stopped there (open paths).

        The core gives the reference velocity (the path's heading times the speed) but not the
        heading itself, and the velocity is zero once the reference has stopped. So bisect for
        the last instant at which it still moves: its direction is the heading at s → length.
        """
        length, closed = core.path_info()
        if closed:
            return (1.0, 0.0)  # never used: a closed path's reference never stops
        config = core.config()
        speed, ramp = config["speed"], config["speed_ramp"]
        moving, stopped = 0.0, 2.0 * (speed / ramp + length / speed) + 1.0
        for _ in range(200):
            middle = 0.5 * (moving + stopped)
            if middle in (moving, stopped):
                break
            _, (vx, vy) = core.reference_state(middle)
            if vx != 0.0 or vy != 0.0:
                moving = middle
            else:
                stopped = middle
        _, (vx, vy) = core.reference_state(moving)
        norm = math.hypot(vx, vy)
        return (vx / norm, vy / norm) if norm > 0.0 else (1.0, 0.0)

    def _derivative(self, u, v, psi, ax, ay):
        eps2 = self._eps2
        s, c = np.sin(psi), np.cos(psi)
        yaw = ay * (u / (u * u + eps2)) - ax * (v / (v * v + eps2))
        return ax, ay, yaw, u * c - v * s, u * s + v * c

    def _step(self, x: tuple, dt: float) -> tuple:
        ax, ay = self._ax, self._ay
        if not self._rk4:
            f = self._derivative(*x[:3], ax, ay)
            return tuple(xi + fi * dt for xi, fi in zip(x, f, strict=True))
        k1 = self._derivative(*x[:3], ax, ay)
        x2 = tuple(xi + ki * (0.5 * dt) for xi, ki in zip(x, k1, strict=True))
        k2 = self._derivative(*x2[:3], ax, ay)
        x3 = tuple(xi + ki * (0.5 * dt) for xi, ki in zip(x, k2, strict=True))
        k3 = self._derivative(*x3[:3], ax, ay)
        x4 = tuple(xi + ki * dt for xi, ki in zip(x, k3, strict=True))
        k4 = self._derivative(*x4[:3], ax, ay)
        return tuple(
            xi + (a + (b + c) * 2.0 + d) * (dt / 6.0)
            for xi, a, b, c, d in zip(x, k1, k2, k3, k4, strict=True)
        )

    def act(self, env: Any) -> np.ndarray:
        """The normalised action (float32, shape (2,)) for the env's current situation."""
        start = time.perf_counter()
        if not self._ready:
            raise RuntimeError("call PythonDWA.reset(env) before act(env)")
        core = env.unwrapped.core
        cfg = self.settings
        state = np.asarray(core.state, dtype=np.float64)
        if not np.all(np.isfinite(state)):
            raise ValueError(f"invalid `state`: must be finite, got {state.tolist()}")
        n_samples = self._ax.size
        t_end = core.time + cfg["horizon"]
        (gx, gy), (rvx, rvy) = core.reference_state(t_end)
        ref_speed = math.hypot(rvx, rvy)
        if ref_speed > 0.0:
            rdx, rdy = rvx / ref_speed, rvy / ref_speed
        else:
            rdx, rdy = self._end_dir

        # Roll every sample out; a sample stops where it first violates a clearance.
        x = tuple(np.full(n_samples, value) for value in state)
        m = self._required.size
        closest = np.full((m, n_samples), np.inf)
        alive = np.ones(n_samples, dtype=bool)
        frozen = None
        dt = cfg["rollout_dt"]
        for _ in range(self._steps):
            x = self._step(x, dt)
            if m == 0:
                continue
            d_sq = (x[3] - self._obstacle_x) ** 2 + (x[4] - self._obstacle_y) ** 2
            closest = np.where(alive, np.fmin(closest, d_sq), closest)
            blocked = alive & np.any(d_sq < self._required_sq, axis=0)
            if blocked.any():
                if frozen is None:
                    frozen = np.stack(x)
                else:
                    frozen[:, blocked] = np.stack(x)[:, blocked]
                alive &= ~blocked
        if frozen is not None:
            x = tuple(np.where(alive, x, frozen))
        u, v, psi, px, py = x
        if m:
            clearance = (np.sqrt(closest) - self._required[:, None]).min(axis=0)
        else:
            clearance = np.full(n_samples, np.inf)
        admissible = (clearance >= 0.0) & np.all(np.isfinite(np.stack(x)), axis=0)

        s, c = np.sin(psi), np.cos(psi)
        vx, vy = u * c - v * s, u * s + v * c
        speed = np.sqrt(vx * vx + vy * vy)
        moving = speed > 1e-9
        alignment = np.where(moving, (vx * rdx + vy * rdy) / np.where(moving, speed, 1.0), 1.0)
        dx, dy = px - gx, py - gy
        cap = cfg["clearance_cap"]
        cost = (
            cfg["goal_weight"] * np.sqrt(dx * dx + dy * dy)
            + cfg["heading_weight"] * 0.5 * (1.0 - alignment)
            + cfg["clearance_weight"] * (1.0 - np.minimum(clearance, cap) / cap)
            + cfg["speed_weight"] * np.abs(speed - ref_speed)
        )
        cost = np.where(admissible, cost, np.inf)
        n_admissible = int(admissible.sum())
        fallback = n_admissible == 0
        k = int(np.argmax(clearance)) if fallback else int(np.argmin(cost))
        a = np.array([self._ax[k], self._ay[k]]) / self._a_max
        action = np.clip(a, -1.0, 1.0).astype(np.float32)
        self.last_costs = cost
        self.last_solve_time = time.perf_counter() - start
        self.last_solve = {
            "status": "fallback_safest" if fallback else "solved",
            "samples": n_samples,
            "admissible": n_admissible,
            "fallback": fallback,
            "cost": math.nan if fallback else float(cost[k]),
            "sample": k,
            "solve_time": self.last_solve_time,
        }
        return action

    def sample_index(self, action: np.ndarray) -> int:
        """The index (in `last_costs`) of the sample whose normalised action is `action`."""
        a = np.asarray(action, dtype=np.float32)
        ax = (self._ax / self._a_max).astype(np.float32)
        ay = (self._ay / self._a_max).astype(np.float32)
        hits = np.flatnonzero((ax == a[0]) & (ay == a[1]))
        if hits.size != 1:
            raise ValueError(f"`action` {a.tolist()} is not one of the samples")
        return int(hits[0])

    def __repr__(self) -> str:
        return f"PythonDWA(samples_per_axis={self.settings['samples_per_axis']})"
