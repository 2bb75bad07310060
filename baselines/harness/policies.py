"""The one policy protocol of the harness, and its adapters.

A **policy** is a callable `policy(obs, env) -> action`: `obs` is the observation the env
returned (float32, (29,)), `env` the env being stepped (a `gymnasium.make` env, possibly
wrapped), and the action anything `env.step` accepts (float32 (2,) in [-1, 1] is what it
applies; a finite action outside the box is clipped, a malformed one raises the env's
`ValueError`). It may have a `reset(env)` method, which the harness calls after every
`env.reset` and before the episode's first action (`reset_policy`).

Everything the harness runs is a policy: `baselines.evaluate` (`--agents`, `--policy`,
`--sb3`), `baselines.harness.episodes` (the episode record), `baselines.learning.demos`
(`--agent`) and the NMPC bench. Three adapters make one out of what users bring:

* `AgentPolicy(agent)`: a Rust reference agent (`fishenv.agents.NMPC`, `PurePursuit`, `DWA`);
  `reset(env)` is `agent.reset(env)`, a call is `agent.act(env)` (the observation is not
  needed: the agent reads the env's Rust state). `episodes.run_episode` plays an
  `AgentPolicy`'s whole episode in Rust (`agent.run_episode`, GIL released), bit-identical
  to stepping it through `env.step`.
* `CallablePolicy(fn)`: a callable `fn(obs) -> action`, the contract of a `module:callable`
  (`--policy` of the evaluation, `--agent` of the demos; e.g. `baselines.learning.bc:policy`);
  `load_policy("module:callable")` imports it.
* `SB3Policy(model)`: a Stable-Baselines3 model acting deterministically,
  `model.predict(obs, deterministic=True)[0]` as float32 (`baselines.evaluate` loads and
  checks the model file).

Each adapter has a `name` (the row's name in the evaluation's tables).

>>> import gymnasium as gym
>>> from fishenv.agents import PurePursuit
>>> from baselines.harness.episodes import run_episode
>>> run_episode(gym.make("fishenv/SCurve-v0"), AgentPolicy(PurePursuit()), seed=0)["end_reason"]
'goal'
>>> coast = CallablePolicy(lambda obs: [0.0, 0.0], name="coast")
>>> record = run_episode(gym.make("fishenv/SCurve-v0", episode_steps=5), coast, seed=0)
>>> record["steps"], record["end_reason"]
(5, 'time_limit')
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from baselines.harness.cli import load_callable


class Policy(Protocol):
    """`policy(obs, env) -> action`, with an optional `reset(env)` (see the module)."""

    def __call__(self, obs: np.ndarray, env: gym.Env) -> Any: ...


def reset_policy(policy: Policy, env: gym.Env) -> None:
    """Calls `policy.reset(env)` if the policy has one (after `env.reset`)."""
    reset = getattr(policy, "reset", None)
    if reset is not None:
        reset(env)


class AgentPolicy:
    """A Rust reference agent as a policy: `reset(env)` then `act(env)` per step.

    The agent is used as given, across episodes (an NMPC keeps its clarabel solver, and
    with it the first QP's scaling, from one episode to the next); build a new
    `AgentPolicy` for an episode that must not depend on the ones before it."""

    def __init__(self, agent: Any, name: str | None = None):
        self.agent = agent
        self.name = name or type(agent).__name__

    def reset(self, env: gym.Env) -> None:
        self.agent.reset(env)

    def __call__(self, obs: np.ndarray, env: gym.Env) -> np.ndarray:
        return self.agent.act(env)

    def run_episode(self, env: gym.Env, seed: int | None) -> dict[str, Any]:
        """The whole episode in Rust (`agent.run_episode`): the record of
        `baselines.harness.episodes`, bit-identical to stepping it through `env.step`."""
        return self.agent.run_episode(env, seed=seed)


class CallablePolicy:
    """A callable `fn(obs) -> action` (a `module:callable`) as a policy."""

    def __init__(self, fn: Callable[[np.ndarray], Any], name: str | None = None):
        self.fn = fn
        self.name = name or getattr(fn, "__name__", type(fn).__name__)

    def __call__(self, obs: np.ndarray, env: gym.Env) -> Any:
        return self.fn(obs)


def load_policy(
    spec: str,
    label: str,
    error: type[Exception] = ValueError,
    catch: tuple[type[BaseException], ...] = (Exception,),
) -> CallablePolicy:
    """The `CallablePolicy` of a `module:callable` spec, named after the callable.

    A spec that is not `module:callable`, a failure of type `catch` while importing or
    looking it up, or a value that is not callable raises `error` as "`label` 'spec': ..."."""
    module_name, _, attr = spec.partition(":")
    if not module_name or not attr:
        raise error(f"{label} {spec!r}: expected module:callable")
    return CallablePolicy(load_callable(spec, label, error, catch), name=attr)


class SB3Policy:
    """A Stable-Baselines3 model as a policy: `model.predict(obs, deterministic=True)`."""

    def __init__(self, model: Any, name: str):
        self.model = model
        self.name = name

    def __call__(self, obs: np.ndarray, env: gym.Env) -> np.ndarray:
        return np.asarray(self.model.predict(obs, deterministic=True)[0], dtype=np.float32)
