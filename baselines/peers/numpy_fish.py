"""The fishenv model and observation in plain Python + NumPy, for comparison with the Rust core.

What a user would write without the Rust core: the same fish model (forward Euler,
ψ̇ = a_y g(u) − a_x g(v), g(b) = b / (b² + ε²)), the same 29-entry observation, reward and
termination as `rust/src/env/mod.rs`, for a scenario with a fixed path (every id but
RandomTrack-v0). The path samples, obstacles and settings are read once from a fishenv env's
core; every step is NumPy (and `math` for the single env's scalars).

- `NumpyFishEnv(env_id)`: one fish; scalar state, NumPy for the path window and obstacles.
- `NumpyFishBatch(env_id, num_envs)`: N fish as arrays of shape (N,), with Gymnasium's
  next-step autoreset (the step after an end resets that fish, ignores its action and returns
  its reset observation with reward 0).

Both return `(obs, reward, terminated, truncated)` from `step` and `obs` from `reset`; there
is no info dict. Differences from Rust, none of which shows at the 1e-3 level on the paper's
scenarios: the path heading at a sample comes from central differences of the sample
positions (Rust stores the analytic one), and the projection is a window search of ±2
segments around where the previous segment's tangent line puts the fish (moved on while the
minimum sits on its edge) where Rust walks segment by segment from the previous arc length;
NaN observation entries are not mapped to 0 (the regularised model stays finite). Only the
Euler integrator is implemented.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np

import fishenv  # noqa: F401  (registers the ids)

OBS_DIM = 29
N_LOOKAHEAD = 5
LOOKAHEAD_STEP = 0.4
N_OBSTACLES = 3
SPEED_BOUND = 5.0
ERROR_BOUND = 5.0
POSITION_BOUND = 10.0
RADIUS_BOUND = 5.0
LOOKAHEAD_OFFSET = 6
OBSTACLE_OFFSET = LOOKAHEAD_OFFSET + 2 * N_LOOKAHEAD
PROGRESS_INDEX = OBSTACLE_OFFSET + 4 * N_OBSTACLES

#: The reward weights, read from the env's complete configuration.
REWARD_KEYS = (
    "reward_tracking",
    "reward_effort",
    "reward_obstacle",
    "obstacle_gain",
    "obstacle_zeta",
    "reward_progress",
    "collision_penalty",
    "lost_track_penalty",
    "goal_bonus",
)

PI = math.pi
TAU = 2.0 * math.pi
_LOOKAHEAD_TIMES = LOOKAHEAD_STEP * np.arange(1, N_LOOKAHEAD + 1)


def _wrap(a: float) -> float:
    """Wraps an angle to (−π, π] as Rust's `wrap_angle` does."""
    if -PI < a <= PI:
        return a
    w = (a + PI) % TAU - PI
    return w + TAU if w <= -PI else w


def _wrap_array(a: np.ndarray) -> np.ndarray:
    out = np.mod(a + PI, TAU) - PI
    out = np.where(out <= -PI, out + TAU, out)
    return np.where((a > -PI) & (a <= PI), a, out)


def _clip(x: float, bound: float) -> float:
    return -bound if x < -bound else (bound if x > bound else x)


class Scenario:
    """Everything the NumPy envs need, read once from a fishenv env of `env_id`."""

    def __init__(self, env_id: str = "fishenv/CircleObstacles-v0", **config: Any):
        env = gym.make(env_id, **config)
        env.reset(seed=0)
        core = env.unwrapped.core
        if core.random_track:
            raise ValueError(
                f"{env_id} draws a new path per reset; the NumPy envs need a fixed one"
            )
        cfg = core.config()
        if cfg["integrator"] != "euler":
            raise ValueError("only the Euler integrator is implemented")
        self.positions = np.ascontiguousarray(core.path_positions(), dtype=np.float64)
        self.length, self.closed = core.path_info()
        self.n = len(self.positions) - 1
        self.ds = self.length / self.n
        self.inv_ds = 1.0 / self.ds
        self.obstacles = np.asarray(core.obstacles(), dtype=np.float64).reshape(-1, 3)
        self.dt = float(cfg["dt"])
        self.speed = float(cfg["speed"])
        self.ramp_acc = float(cfg["speed_ramp"])
        self.ramp_time = self.speed / self.ramp_acc
        self.ramp_length = 0.5 * self.speed * self.speed / self.ramp_acc
        self.a_max = float(cfg["max_acceleration"])
        self.eps2 = float(cfg["yaw_regularisation"]) ** 2
        self.safety_distance = float(cfg["safety_distance"])
        self.body_radius = float(cfg["body_radius"])
        self.lose_track = float(cfg["lose_track_distance"])
        self.goal_tolerance = float(cfg["goal_tolerance"])
        self.max_episode_steps = int(core.max_episode_steps)
        self.start = np.asarray(core.state, dtype=np.float64).copy()
        self.w = {k: float(cfg[k]) for k in REWARD_KEYS}
        env.close()

        p = self.positions
        # Tangent headings at the samples from central differences (exact on a circle).
        if self.closed:
            ring = p[:-1]
            d = np.roll(ring, -1, axis=0) - np.roll(ring, 1, axis=0)
            heading = np.arctan2(d[:, 1], d[:, 0])
            heading = np.append(heading, heading[0])
        else:
            gx = np.gradient(p[:, 0], edge_order=2)
            gy = np.gradient(p[:, 1], edge_order=2)
            heading = np.arctan2(gy, gx)
        self.heading = heading
        self.dheading = _wrap_array(heading[1:] - heading[:-1])
        chord = p[1:] - p[:-1]
        c2 = (chord**2).sum(axis=1)
        inv_c2 = np.divide(1.0, c2, out=np.zeros_like(c2), where=c2 > 0)
        # One row per segment: ax, ay, ex, ey, 1/|e|², heading, dheading.
        self.segments = np.column_stack(
            [p[:-1, 0], p[:-1, 1], chord[:, 0], chord[:, 1], inv_c2, heading[:-1], self.dheading]
        )
        self.seg_cols = [np.ascontiguousarray(col) for col in self.segments.T]
        self.px = p[:, 0].copy()
        self.py = p[:, 1].copy()
        self.obs_cx = self.obstacles[:, 0].copy()
        self.obs_cy = self.obstacles[:, 1].copy()
        self.obs_r = self.obstacles[:, 2].copy()
        self.collide_r = self.obs_r + self.body_radius

    # --- path lookups (vectorised) ---
    def locate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        s = np.where(np.isfinite(s), s, 0.0)
        s = np.mod(s, self.length) if self.closed else np.clip(s, 0.0, self.length)
        x = s * self.inv_ds
        i = np.minimum(x.astype(np.int64), self.n - 1)
        return i, np.clip(x - i, 0.0, 1.0)

    def at_position(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        i, f = self.locate(s)
        ax, ay = self.px[i], self.py[i]
        return ax + f * (self.px[i + 1] - ax), ay + f * (self.py[i + 1] - ay)

    def reference_arc_length(self, t: np.ndarray) -> np.ndarray:
        t = np.asarray(t, dtype=np.float64)
        s = np.where(
            t < self.ramp_time,
            0.5 * self.ramp_acc * t * t,
            self.ramp_length + self.speed * (t - self.ramp_time),
        )
        s = np.where(t > 0.0, s, 0.0)
        return s if self.closed else np.minimum(s, self.length)

    def project_global(self, x: float, y: float) -> float:
        """Arc length of the nearest point over all segments (Rust's `project`, for reset)."""
        seg = self.segments
        px, py = x - seg[:, 0], y - seg[:, 1]
        t = np.clip((px * seg[:, 2] + py * seg[:, 3]) * seg[:, 4], 0.0, 1.0)
        d2 = (px - t * seg[:, 2]) ** 2 + (py - t * seg[:, 3]) ** 2
        i = int(np.argmin(d2))
        s = min((i + t[i]) * self.ds, self.length)
        return 0.0 if self.closed and s >= self.length else s

    def project_window(
        self, x: np.ndarray, y: np.ndarray, s_hint: np.ndarray, half: int = 2
    ) -> tuple[np.ndarray, ...]:
        """Nearest point of the polyline near each hint: the hint's segment's tangent line
        predicts the new segment, then a window of `half` segments either side of it is
        searched, moved on while the minimum lies on its edge. Returns (s, heading, distance,
        signed distance)."""
        sc = self.seg_cols
        i0, _ = self.locate(s_hint)
        t0 = ((x - sc[0][i0]) * sc[2][i0] + (y - sc[1][i0]) * sc[3][i0]) * sc[4][i0]
        jump = np.clip(np.floor(t0), -self.n, self.n).astype(np.int64)
        centre = i0 + jump
        centre = np.mod(centre, self.n) if self.closed else np.clip(centre, 0, self.n - 1)
        rows = None  # all rows
        best_i = best_t = best_d2 = None
        offsets = np.arange(-half, half + 1)
        width = 2 * half + 1
        while True:
            j = centre[:, None] + offsets
            j = np.mod(j, self.n) if self.closed else np.clip(j, 0, self.n - 1)
            xr = x if rows is None else x[rows]
            yr = y if rows is None else y[rows]
            px = xr[:, None] - sc[0][j]
            py = yr[:, None] - sc[1][j]
            ex, ey = sc[2][j], sc[3][j]
            t = (px * ex + py * ey) * sc[4][j]
            np.clip(t, 0.0, 1.0, out=t)
            px -= t * ex
            py -= t * ey
            d2 = px * px + py * py
            k = np.argmin(d2, axis=1)
            r = np.arange(len(k))
            jk, tk, dk = j[r, k], t[r, k], d2[r, k]
            if rows is None:
                best_i, best_t, best_d2 = jk, tk, dk
                rows = np.arange(len(x))
            else:
                best_i[rows], best_t[rows], best_d2[rows] = jk, tk, dk
            edge = (k == 0) | (k == width - 1)
            if not self.closed:
                edge &= (jk != 0) & (jk != self.n - 1)
            if width >= self.n or not edge.any():
                break
            rows = rows[edge]
            centre = jk[edge]
        i, f = best_i, best_t
        hx = sc[0][i] + f * sc[2][i]
        hy = sc[1][i] + f * sc[3][i]
        heading = _wrap_once_array(sc[5][i] + f * sc[6][i])
        cross = sc[2][i] * (y - hy) - sc[3][i] * (x - hx)
        distance = np.sqrt(best_d2)
        s = np.minimum((i + f) * self.ds, self.length)
        if self.closed:
            s = np.where(s >= self.length, 0.0, s)
        return s, heading, distance, np.where(cross < 0.0, -distance, distance)


def _wrap_once_array(a: np.ndarray) -> np.ndarray:
    return np.where(a > PI, a - TAU, np.where(a <= -PI, a + TAU, a))


class NumpyFishEnv:
    """One fish, in Python scalars (`math`) with NumPy for the path window and obstacles."""

    WINDOW = 2  # half-width (segments) of the projection search window

    def __init__(self, env_id: str = "fishenv/CircleObstacles-v0", **config: Any):
        self.sc = Scenario(env_id, **config)
        self.reset()

    def reset(self, seed: int | None = None) -> np.ndarray:
        del seed  # the scenario is fixed: every episode starts from the same state
        sc = self.sc
        self.u, self.v, self.psi, self.x, self.y = (float(c) for c in sc.start)
        self.time = 0.0
        self.steps = 0
        self.s_proj = sc.project_global(self.x, self.y)
        if sc.closed and self.s_proj > 0.5 * sc.length:
            self.s_trav = self.s_proj - sc.length
        else:
            self.s_trav = self.s_proj
        obs, *_ = self._evaluate(0.0, 0.0, 0.0)
        return obs

    def _project(self) -> tuple[float, float, float, float]:
        sc = self.sc
        s, h, d, sd = sc.project_window(
            np.array([self.x]), np.array([self.y]), np.array([self.s_proj]), self.WINDOW
        )
        return float(s[0]), float(h[0]), float(d[0]), float(sd[0])

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool]:
        sc = self.sc
        a = np.asarray(action, dtype=np.float64)
        a_max = sc.a_max
        ax = min(max(float(a[0]), -1.0), 1.0) * a_max
        ay = min(max(float(a[1]), -1.0), 1.0) * a_max
        u, v, psi = self.u, self.v, self.psi
        s, c = math.sin(psi), math.cos(psi)
        yaw = ay * (u / (u * u + sc.eps2)) - ax * (v / (v * v + sc.eps2))
        dt = sc.dt
        self.u = u + ax * dt
        self.v = v + ay * dt
        self.psi = _wrap(psi + yaw * dt)
        self.x = self.x + (u * c - v * s) * dt
        self.y = self.y + (u * s + v * c) * dt
        self.time += dt
        self.steps += 1
        previous = self.s_proj
        projection = self._project()
        delta = projection[0] - previous
        if sc.closed:
            delta -= sc.length * round(delta / sc.length)
        self.s_proj = projection[0]
        self.s_trav += delta
        obs, reward, terminated, truncated = self._evaluate(ax, ay, delta, projection)
        return obs, reward, terminated, truncated

    def _evaluate(
        self,
        ax: float,
        ay: float,
        delta: float,
        projection: tuple[float, float, float, float] | None = None,
    ) -> tuple[np.ndarray, float, bool, bool]:
        sc = self.sc
        if projection is None:
            projection = self._project()
        _, path_heading, distance, signed = projection
        u, v, psi, x, y = self.u, self.v, self.psi, self.x, self.y
        sin, cos = math.sin(psi), math.cos(psi)
        s_ref = sc.reference_arc_length(self.time + np.concatenate(([0.0], _LOOKAHEAD_TIMES)))
        rx, ry = sc.at_position(s_ref)
        ex, ey = x - float(rx[0]), y - float(ry[0])
        tracking_error = math.sqrt(ex * ex + ey * ey)
        along = self.s_trav - float(s_ref[0])
        he = _wrap(psi - path_heading)
        obs = [
            _clip(u, SPEED_BOUND),
            _clip(v, SPEED_BOUND),
            math.sin(he),
            math.cos(he),
            _clip(signed, ERROR_BOUND),
            _clip(along, ERROR_BOUND),
        ]
        dx, dy = rx[1:] - x, ry[1:] - y
        bx = np.clip(cos * dx + sin * dy, -POSITION_BOUND, POSITION_BOUND)
        by = np.clip(-sin * dx + cos * dy, -POSITION_BOUND, POSITION_BOUND)
        obs.extend(np.column_stack([bx, by]).ravel().tolist())

        ox, oy = sc.obs_cx - x, sc.obs_cy - y
        d = np.sqrt(ox * ox + oy * oy)
        speed_sq = u * u + v * v
        w = sc.w
        obstacle_penalty = float(
            np.sum(w["obstacle_gain"] * speed_sq / (d * d + w["obstacle_zeta"]))
        )
        collision = bool(np.any(d < sc.collide_r))
        min_distance = float(d.min()) if len(d) else math.inf
        order = np.argsort(d, kind="stable")[:N_OBSTACLES]
        for i in order.tolist():
            obs.extend(
                [
                    _clip(cos * ox[i] + sin * oy[i], POSITION_BOUND),
                    _clip(-sin * ox[i] + cos * oy[i], POSITION_BOUND),
                    min(sc.obs_r[i], RADIUS_BOUND),
                    1.0,
                ]
            )
        for _ in range(N_OBSTACLES - len(order)):
            obs.extend([POSITION_BOUND, 0.0, 0.0, 0.0])
        obs.append(min(max(self.s_trav / sc.length, 0.0), 1.0))
        self.safety_violation = min_distance < sc.safety_distance

        state_finite = all(math.isfinite(q) for q in (u, v, psi, x, y))
        terminal = 0.0
        terminated = truncated = False
        if not state_finite:
            terminated, terminal = True, -w["lost_track_penalty"]
        elif collision:
            terminated, terminal = True, -w["collision_penalty"]
        elif distance > sc.lose_track:
            terminated, terminal = True, -w["lost_track_penalty"]
        elif self.s_trav >= sc.length - sc.goal_tolerance:
            terminated, terminal = True, w["goal_bonus"]
        elif self.steps >= sc.max_episode_steps:
            truncated = True
        a_max = sc.a_max
        effort = (ax / a_max) ** 2 + (ay / a_max) ** 2
        reward = (
            -w["reward_tracking"] * tracking_error * tracking_error
            - w["reward_effort"] * effort
            - w["reward_obstacle"] * obstacle_penalty
            + w["reward_progress"] * delta
            + terminal
        )
        if not math.isfinite(reward):
            reward = -w["lost_track_penalty"]
        return np.array(obs, dtype=np.float32), reward, terminated, truncated


class NumpyFishBatch:
    """N fish as NumPy arrays of shape (N,), with next-step autoreset."""

    WINDOW = 2

    def __init__(self, env_id: str = "fishenv/CircleObstacles-v0", num_envs: int = 1, **config):
        if num_envs < 1:
            raise ValueError(f"num_envs must be >= 1, got {num_envs}")
        self.sc = Scenario(env_id, **config)
        self.num_envs = n = int(num_envs)
        self.obs = np.zeros((n, OBS_DIM), dtype=np.float32)
        self.reset()

    def reset(self, seed: int | None = None) -> np.ndarray:
        del seed
        sc, n = self.sc, self.num_envs
        self.u, self.v, self.psi, self.x, self.y = (np.full(n, c) for c in sc.start)
        self.time = np.zeros(n)
        self.steps = np.zeros(n, dtype=np.int64)
        s0 = sc.project_global(float(sc.start[3]), float(sc.start[4]))
        self.s_proj = np.full(n, s0)
        s_trav0 = s0 - sc.length if sc.closed and s0 > 0.5 * sc.length else s0
        self.s_trav = np.full(n, s_trav0)
        self._start = (*(float(c) for c in sc.start), s0, s_trav0)
        self._pending = np.zeros(n, dtype=bool)
        zeros = np.zeros(n)
        projection = sc.project_window(self.x, self.y, self.s_proj, self.WINDOW)
        self._evaluate(zeros, zeros, zeros, projection)
        self._reset_obs = self.obs[0].copy()
        return self.obs

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        sc = self.sc
        a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0) * sc.a_max
        ax, ay = a[:, 0], a[:, 1]
        u, v, psi = self.u, self.v, self.psi
        s, c = np.sin(psi), np.cos(psi)
        yaw = ay * (u / (u * u + sc.eps2)) - ax * (v / (v * v + sc.eps2))
        dt = sc.dt
        self.u = u + ax * dt
        self.v = v + ay * dt
        self.psi = _wrap_array(psi + yaw * dt)
        self.x = self.x + (u * c - v * s) * dt
        self.y = self.y + (u * s + v * c) * dt
        self.time += dt
        self.steps += 1
        projection = sc.project_window(self.x, self.y, self.s_proj, self.WINDOW)
        delta = projection[0] - self.s_proj
        if sc.closed:
            delta -= sc.length * np.round(delta / sc.length)
        self.s_proj = projection[0]
        self.s_trav = self.s_trav + delta
        rewards, terminated, truncated = self._evaluate(ax, ay, delta, projection)
        pending = self._pending
        if pending.any():
            # Next-step autoreset: these fish ended last step; reset them, ignore their action.
            u0, v0, psi0, x0, y0, s0, st0 = self._start
            for arr, value in (
                (self.u, u0),
                (self.v, v0),
                (self.psi, psi0),
                (self.x, x0),
                (self.y, y0),
                (self.time, 0.0),
                (self.steps, 0),
                (self.s_proj, s0),
                (self.s_trav, st0),
            ):
                arr[pending] = value
            self.obs[pending] = self._reset_obs
            rewards[pending] = 0.0
            terminated[pending] = False
            truncated[pending] = False
        self._pending = terminated | truncated
        return self.obs, rewards, terminated, truncated

    def _evaluate(self, ax, ay, delta, projection):
        sc, obs, w = self.sc, self.obs, self.sc.w
        _, path_heading, distance, signed = projection
        u, v, psi, x, y = self.u, self.v, self.psi, self.x, self.y
        sin, cos = np.sin(psi), np.cos(psi)
        t = self.time[:, None] + np.concatenate(([0.0], _LOOKAHEAD_TIMES))
        s_ref = sc.reference_arc_length(t)  # (N, 6): now and the 5 lookahead times
        rx, ry = sc.at_position(s_ref)
        ex, ey = x - rx[:, 0], y - ry[:, 0]
        tracking_error = np.sqrt(ex * ex + ey * ey)
        he = _wrap_array(psi - path_heading)
        np.clip(u, -SPEED_BOUND, SPEED_BOUND, out=obs[:, 0], casting="unsafe")
        np.clip(v, -SPEED_BOUND, SPEED_BOUND, out=obs[:, 1], casting="unsafe")
        obs[:, 2] = np.sin(he)
        obs[:, 3] = np.cos(he)
        np.clip(signed, -ERROR_BOUND, ERROR_BOUND, out=obs[:, 4], casting="unsafe")
        along = self.s_trav - s_ref[:, 0]
        np.clip(along, -ERROR_BOUND, ERROR_BOUND, out=obs[:, 5], casting="unsafe")
        dx, dy = rx[:, 1:] - x[:, None], ry[:, 1:] - y[:, None]
        cs, sn = cos[:, None], sin[:, None]
        look = obs[:, LOOKAHEAD_OFFSET:OBSTACLE_OFFSET]
        np.clip(
            cs * dx + sn * dy, -POSITION_BOUND, POSITION_BOUND, out=look[:, 0::2], casting="unsafe"
        )
        np.clip(
            -sn * dx + cs * dy, -POSITION_BOUND, POSITION_BOUND, out=look[:, 1::2], casting="unsafe"
        )

        m = len(sc.obs_r)
        speed_sq = u * u + v * v
        if m:
            ox = sc.obs_cx - x[:, None]  # (N, M)
            oy = sc.obs_cy - y[:, None]
            d = np.sqrt(ox * ox + oy * oy)
            obstacle_penalty = (
                w["obstacle_gain"] * speed_sq[:, None] / (d * d + w["obstacle_zeta"])
            ).sum(axis=1)
            collision = (d < sc.collide_r).any(axis=1)
            min_distance = d.min(axis=1)
            k = min(m, N_OBSTACLES)
            order = np.argsort(d, axis=1, kind="stable")[:, :k]
            nox = np.take_along_axis(ox, order, axis=1)
            noy = np.take_along_axis(oy, order, axis=1)
            block = obs[:, OBSTACLE_OFFSET : OBSTACLE_OFFSET + 4 * k]
            np.clip(
                cs * nox + sn * noy,
                -POSITION_BOUND,
                POSITION_BOUND,
                out=block[:, 0::4],
                casting="unsafe",
            )
            np.clip(
                -sn * nox + cs * noy,
                -POSITION_BOUND,
                POSITION_BOUND,
                out=block[:, 1::4],
                casting="unsafe",
            )
            block[:, 2::4] = np.minimum(sc.obs_r, RADIUS_BOUND)[order]
            block[:, 3::4] = 1.0
        else:
            k = 0
            obstacle_penalty = np.zeros_like(u)
            collision = np.zeros(len(u), dtype=bool)
            min_distance = np.full(len(u), np.inf)
        pad = obs[:, OBSTACLE_OFFSET + 4 * k : PROGRESS_INDEX]
        pad[:] = np.tile(
            np.array([POSITION_BOUND, 0.0, 0.0, 0.0], dtype=np.float32), N_OBSTACLES - k
        )
        np.clip(self.s_trav / sc.length, 0.0, 1.0, out=obs[:, PROGRESS_INDEX], casting="unsafe")
        self.safety_violation = min_distance < sc.safety_distance

        finite = (
            np.isfinite(u) & np.isfinite(v) & np.isfinite(psi) & np.isfinite(x) & np.isfinite(y)
        )
        diverged = ~finite
        collided = finite & collision
        lost = finite & ~collision & (distance > sc.lose_track)
        goal = finite & ~collision & ~lost & (self.s_trav >= sc.length - sc.goal_tolerance)
        terminated = diverged | collided | lost | goal
        truncated = ~terminated & (self.steps >= sc.max_episode_steps)
        terminal = (
            -w["lost_track_penalty"] * (diverged | lost)
            - w["collision_penalty"] * collided
            + w["goal_bonus"] * goal
        )
        a_max = sc.a_max
        effort = (ax / a_max) ** 2 + (ay / a_max) ** 2
        rewards = (
            -w["reward_tracking"] * tracking_error * tracking_error
            - w["reward_effort"] * effort
            - w["reward_obstacle"] * obstacle_penalty
            + w["reward_progress"] * delta
            + terminal
        )
        rewards = np.where(np.isfinite(rewards), rewards, -w["lost_track_penalty"])
        return rewards, terminated, truncated
