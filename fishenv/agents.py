"""Reference agents, written in Rust, acting through the env's normalised action space.

Every agent has the same API, so the evaluation harness treats it like a learned policy:

* `agent.reset(env)`: size the work memory for `env` (after `env.reset()`), adopt defaults;
* `agent.act(env)`: the action (float32, shape (2,)) for the env's current situation;
* `agent.run_episode(env, seed=None)`: reset `env` and the agent and run one closed-loop
  episode entirely in Rust (no Python per step); returns a dict of numpy arrays.

`env` is what `gymnasium.make` returned, or its `unwrapped`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from fishenv import _core
from fishenv.envs import FishEnv


def _env_core(env: Any) -> Any:
    unwrapped = getattr(env, "unwrapped", env)
    if not isinstance(unwrapped, FishEnv):
        raise TypeError(
            f"`env` must be a fishenv environment (from gymnasium.make('fishenv/...')), "
            f"got {type(env).__name__}"
        )
    return unwrapped.core


def nmpc_keys() -> dict[str, str]:
    """Every NMPC keyword with its unit and range."""
    return dict(_core.nmpc_keys())


class NMPC:
    """Nonlinear MPC of the paper (Eq. 19–22), solved by SQP with clarabel for each QP.

    Minimises Σ_k Q‖p_k − p_ref‖² + W‖ṗ_k − ṗ_ref‖² + R‖a_k‖² + J_obs,k (Eq. 19–20) over Nc
    inputs held after Nc, predicted Np steps with the env's own model, subject to the
    acceleration bounds (Eq. 22) and a softened clearance constraint (fish centre to obstacle
    centre ≥ safety distance + margin). With no keywords, `reset` adopts the paper's settings
    for the scenario: Np = 5, Nc = 3 without obstacles, Np = 10, Nc = 3 with them, and the env's
    dt. `nmpc_keys()` lists every keyword with its unit.

    After each `act`, `last_solve` says what happened: `status` ("solved", "partial",
    "fallback_shifted_plan", "fallback_safe_action"), `qp_status` (clarabel's), SQP and QP
    iterations, `solve_time` (s), `max_slack` (m) and `fallback`. A failed QP never becomes the
    action: the agent falls back to the shifted previous plan, then to braking.

    >>> import gymnasium as gym
    >>> import fishenv
    >>> from fishenv.agents import NMPC
    >>> env = gym.make("fishenv/SCurve-v0")
    >>> _ = env.reset(seed=0)
    >>> agent = NMPC()
    >>> agent.reset(env)
    >>> agent.horizons
    (5, 3, 0.02)
    >>> action = agent.act(env)
    >>> agent.last_solve["status"]
    'solved'
    """

    def __init__(self, **config: Any):
        self._core = _core.NmpcCore(config)

    def reset(self, env: Any) -> None:
        self._core.reset(_env_core(env))

    def act(self, env: Any) -> np.ndarray:
        return self._core.act(_env_core(env))

    def run_episode(
        self, env: Any, seed: int | None = None, max_steps: int | None = None
    ) -> dict[str, Any]:
        return self._core.run_episode(_env_core(env), seed, max_steps)

    @property
    def last_solve(self) -> dict[str, Any]:
        """Status, iterations, solve time (s), largest slack (m) and fallback of the last act."""
        return self._core.last_solve

    @property
    def predicted_trajectory(self) -> np.ndarray:
        """Predicted states [u, v, ψ, X, Y] of the last plan, shape (Np + 1, 5)."""
        return self._core.predicted_trajectory

    @property
    def horizons(self) -> tuple[int, int, float] | None:
        """(Np, Nc, T in s) in use, after `reset`."""
        return self._core.horizons
