"""The rows of the evaluation's tables: reference agents (`--agents`: an `AGENTS` name or one
of the variants built with keywords, `AGENT_VARIANTS`), `module:callable` policies
(`--policy`) and Stable-Baselines3 model files (`--sb3`), each a `Contestant`."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from baselines.harness.cli import EvaluationError, cause
from baselines.harness.policies import AgentPolicy, Policy, load_policy, sb3_policy
from fishenv.agents import AGENTS


@dataclass
class Contestant:
    """A row of the tables: its name and what builds the policy of each of its episodes (None
    where the suite plays the name itself: the school's distributed agents)."""

    name: str
    policy: Callable[[], Policy] | None = None


#: The agent variants of the currents suite: name → (agent, keywords).
CURRENT_VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "nmpc-offset-free": ("nmpc", {"current_model": "estimated"}),
    "nmpc-oracle": ("nmpc", {"current_model": "oracle"}),
    "dwa-offset-free": ("dwa", {"current_model": "estimated"}),
}
#: The agent variants of the moving suite: the static assumption (obstacles stay where they
#: are seen) instead of predicting each at its current velocity.
MOVING_VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "nmpc-static": ("nmpc", {"predict_obstacles": False}),
    "dwa-static": ("dwa", {"predict_obstacles": False}),
}
#: NMPC with the dense active-set QP and the SQP run to convergence (at most 15 iterations
#: to a step of 1e-3): the obstacle course tracked as IPOPT's converged solution tracks it.
SOLVER_VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    "nmpc-active-set": (
        "nmpc",
        {"qp_solver": "active_set", "sqp_iterations": 15, "sqp_tolerance": 1e-3},
    ),
}
#: Reference agents built with keywords (`--agents` names): name → (agent, keywords).
AGENT_VARIANTS: dict[str, tuple[str, dict[str, Any]]] = {
    **CURRENT_VARIANTS,
    **MOVING_VARIANTS,
    **SOLVER_VARIANTS,
}
#: Every `--agents` name.
AGENT_NAMES = {**{name: (name, {}) for name in AGENTS}, **AGENT_VARIANTS}


def agent_contestant(name: str) -> Contestant:
    """A reference agent (`--agents`: an `AGENTS` name or an `AGENT_VARIANTS` one): a fresh
    agent for every episode, so that an episode does not depend on the ones before it (an
    NMPC keeps its solver's first scaling)."""
    if name not in AGENT_NAMES:
        raise EvaluationError(f"unknown agent {name!r}; use one of {', '.join(AGENT_NAMES)}")
    kind, keywords = AGENT_NAMES[name]
    cls = AGENTS[kind]
    try:  # once now: a keyword this build's agent lacks is one error, not one per episode
        cls(**keywords)
    except (ValueError, TypeError) as exc:
        raise EvaluationError(f"agent {name!r}: {cause(exc)}") from None
    return Contestant(name, lambda: AgentPolicy(cls(**keywords), name))


def policy_contestant(spec: str) -> Contestant:
    """`module:callable` (`--policy`), a callable obs -> action, loaded once."""
    # Any failure importing the user's module is reported, naming it (an exit too).
    policy = load_policy(spec, "--policy", EvaluationError, (Exception, SystemExit))
    return Contestant(policy.name, lambda: policy)


def sb3_contestant(path: str) -> Contestant:
    """An SB3 model file (`--sb3`), loaded once."""
    policy = sb3_policy(path, EvaluationError)
    return Contestant(policy.name, lambda: policy)


def from_arguments(
    agents: list[str], policies: list[str], models: list[str], fail: Callable[[str], None]
) -> list[Contestant]:
    """The contestants of `--agents`, `--policy` and `--sb3`, in that order; each name, spec
    or file that cannot be used is one `fail` (its message) and no contestant."""
    out = []
    for make, specs in (
        (agent_contestant, agents),
        (policy_contestant, policies),
        (sb3_contestant, models),
    ):
        for spec in specs:
            try:
                out.append(make(spec))
            except EvaluationError as exc:
                fail(str(exc))
    return out
