"""The same NMPC problem as `fishenv.agents.NMPC`, written with CasADi and solved by IPOPT.

A peer for comparison only (`python -m baselines.bench.nmpc`): CasADi is an optional extra
(`pip install casadi`), imported when this module is used. The problem is the Rust agent's:
Euler model with the regularised yaw law, Np-step prediction, Nc inputs held after Nc,
cost Q‖p − p_ref‖² + W‖ṗ − ṗ_ref‖² + R‖a‖² + S_obs (u² + v²)/(d² + ζ) per stage, bounds
|a| ≤ a_max, and the softened clearance ‖p − c‖ ≥ d_safe + margin − σ, σ ≥ 0, with the
same slack penalty. IPOPT solves the full nonlinear program to convergence every step,
warm-started from the previous solution.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from fishenv.agents import NMPC


def _casadi() -> Any:
    try:
        import casadi
    except ImportError as exc:
        raise ImportError(
            "the CasADi comparison needs casadi: pip install casadi (or fishenv[casadi])"
        ) from exc
    return casadi


class CasadiNMPC:
    """NMPC with CasADi/IPOPT, acting through a fishenv env like the Rust agents do."""

    def __init__(
        self,
        env: Any,
        *,
        prediction_horizon: int | None = None,
        control_horizon: int = 3,
        position_weight: float = 100.0,
        velocity_weight: float = 1.0,
        control_weight: float = 1e-3,
        obstacle_weight: float = 0.05,
        obstacle_zeta: float = 0.01,
        clearance_margin: float = 0.02,
        slack_weight: float = 1e4,
        slack_weight_quadratic: float = 1e6,
    ):
        ca = _casadi()
        core = env.unwrapped.core
        config = core.config()
        obstacles = core.obstacles()
        # The Rust NMPC's horizons for this scenario (the paper's), unless given.
        probe = NMPC(prediction_horizon=prediction_horizon, control_horizon=control_horizon)
        probe.reset(env)
        np_, nc, _ = probe.horizons
        self.np, self.nc, self.dt = np_, nc, core.dt
        self.a_max = core.max_acceleration
        self.last_solve_time = 0.0
        self.last_status = ""
        eps2 = config["yaw_regularisation"] ** 2
        required = core.safety_distance + clearance_margin

        x0 = ca.SX.sym("x0", 5)
        refs = ca.SX.sym("refs", 4, np_)  # px, py, vx, vy per stage
        z = ca.SX.sym("z", 2 * nc)  # normalised inputs
        m = len(obstacles)
        sigma = ca.SX.sym("sigma", m)
        cost = 0
        g = []
        x = x0
        for k in range(np_):
            j = min(k, nc - 1)
            ax, ay = self.a_max * z[2 * j], self.a_max * z[2 * j + 1]
            u, v, psi = x[0], x[1], x[2]
            yaw = ay * u / (u * u + eps2) - ax * v / (v * v + eps2)
            x = ca.vertcat(
                u + self.dt * ax,
                v + self.dt * ay,
                psi + self.dt * yaw,
                x[3] + self.dt * (u * ca.cos(psi) - v * ca.sin(psi)),
                x[4] + self.dt * (u * ca.sin(psi) + v * ca.cos(psi)),
            )
            vx = x[0] * ca.cos(x[2]) - x[1] * ca.sin(x[2])
            vy = x[0] * ca.sin(x[2]) + x[1] * ca.cos(x[2])
            cost += position_weight * ((x[3] - refs[0, k]) ** 2 + (x[4] - refs[1, k]) ** 2)
            cost += velocity_weight * ((vx - refs[2, k]) ** 2 + (vy - refs[3, k]) ** 2)
            cost += control_weight * (ax**2 + ay**2)
            for o, (cx, cy, _r) in enumerate(obstacles):
                d2 = (x[3] - cx) ** 2 + (x[4] - cy) ** 2
                cost += obstacle_weight * (x[0] ** 2 + x[1] ** 2) / (d2 + obstacle_zeta)
                g.append(ca.sqrt(d2 + 1e-12) - required + sigma[o])
        for o in range(m):
            cost += slack_weight * sigma[o] + slack_weight_quadratic * sigma[o] ** 2
        variables = ca.vertcat(z, sigma)
        problem = {"x": variables, "p": ca.vertcat(x0, ca.vec(refs)), "f": cost}
        if g:
            problem["g"] = ca.vertcat(*g)
        options = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}
        self._solver = ca.nlpsol("nmpc", "ipopt", problem, options)
        self._lbx = np.concatenate([-np.ones(2 * nc), np.zeros(m)])
        self._ubx = np.concatenate([np.ones(2 * nc), np.full(m, np.inf)])
        self._lbg = np.zeros(len(g))
        self._warm = np.zeros(2 * nc + m)
        self._core = core

    def act(self, env: Any) -> np.ndarray:
        core = env.unwrapped.core
        refs = np.empty((4, self.np))
        for k in range(self.np):
            (px, py), (vx, vy) = core.reference_state(core.time + (k + 1) * self.dt)
            refs[:, k] = (px, py, vx, vy)
        params = np.concatenate([core.state, refs.ravel(order="F")])
        start = time.perf_counter()
        kwargs: dict[str, Any] = {"x0": self._warm, "p": params, "lbx": self._lbx, "ubx": self._ubx}
        if len(self._lbg):
            kwargs["lbg"] = self._lbg
            kwargs["ubg"] = np.inf
        solution = self._solver(**kwargs)
        self.last_solve_time = time.perf_counter() - start
        self.last_status = self._solver.stats()["return_status"]
        x = np.asarray(solution["x"]).ravel()
        nu = 2 * self.nc
        # Warm start: the plan shifted by one step, slacks kept.
        self._warm = np.concatenate([x[2:nu], x[nu - 2 : nu], x[nu:]])
        return np.clip(x[:2], -1.0, 1.0).astype(np.float32)
