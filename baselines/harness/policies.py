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
  `model.predict(obs, deterministic=True)[0]` as float32; `sb3_policy("model.zip")` loads
  and checks a model file (`--sb3` of the evaluation).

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

import json
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from baselines.harness.cli import cause, load_callable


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


#: SB3 algorithms `sb3_policy` loads, and the module of the policy class each one saves.
SB3_POLICY_MODULES = {
    "ppo": "stable_baselines3.common.policies",
    "a2c": "stable_baselines3.common.policies",
    "sac": "stable_baselines3.sac.policies",
    "td3": "stable_baselines3.td3.policies",
    "ddpg": "stable_baselines3.td3.policies",
}


def sb3_algo(path: Path, error: type[Exception] = ValueError) -> tuple[str, str]:
    """(algorithm, how it was decided) for an SB3 model file: `config.json` beside it (as
    `baselines.learning.train` writes) if there is one, checked against the policy class in
    the file; otherwise the policy class alone. Raises `error` as "--sb3 path: ...", naming what
    does not match."""
    label = f"--sb3 {path}"
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            data = json.loads(archive.read("data")) if "data" in names else None
    # A foreign zip fails in many ways: encrypted (RuntimeError), unknown compression, bad
    # UTF-8 or JSON (ValueError), JSON nested too deeply.
    except Exception as exc:  # noqa: BLE001
        raise error(f"{label}: not a Stable-Baselines3 model file ({exc})") from None
    if "policy.pth" not in names or not isinstance(data, dict):
        raise error(
            f"{label}: not a Stable-Baselines3 model file (a zip with 'data', a JSON object, "
            f"and 'policy.pth'; this one holds {sorted(names)[:5]})"
        )
    policy_class = data.get("policy_class")
    module = policy_class.get("__module__", "?") if isinstance(policy_class, dict) else "?"
    config_path = path.parent / "config.json"
    if config_path.exists():
        try:
            algo = json.loads(config_path.read_text())["algo"]
        except (OSError, ValueError, RecursionError, LookupError, TypeError) as exc:
            raise error(
                f"{label}: {config_path} beside it has no readable 'algo' ({exc!r})"
            ) from None
        if not isinstance(algo, str) or algo not in SB3_POLICY_MODULES:
            raise error(
                f"{label}: {config_path} says algo {algo!r}; --sb3 loads "
                f"{', '.join(SB3_POLICY_MODULES)}"
            )
        if SB3_POLICY_MODULES[algo] != module:
            holds = [a for a, m in SB3_POLICY_MODULES.items() if m == module] or [module]
            raise error(
                f"{label}: {config_path} says algo {algo!r}, but the file holds a "
                f"{'/'.join(holds)} policy ({module})"
            )
        return algo, str(config_path)
    if module == SB3_POLICY_MODULES["ppo"]:
        return ("ppo" if "n_epochs" in data else "a2c"), "the policy class"
    if module == SB3_POLICY_MODULES["sac"]:
        return "sac", "the policy class"
    if module == SB3_POLICY_MODULES["td3"]:
        return "td3", "the policy class"  # TD3.load also loads DDPG files (DDPG is a TD3)
    raise error(
        f"{label}: the file holds a policy of {module}; --sb3 loads "
        f"{', '.join(SB3_POLICY_MODULES)} models"
    )


def sb3_policy(path: str, error: type[Exception] = ValueError) -> SB3Policy:
    """The `SB3Policy` of a Stable-Baselines3 model file (PPO, A2C, SAC, TD3 or DDPG), acting
    deterministically, named after the file (a `model.zip`: after its folder).

    The algorithm comes from `config.json` beside the file (as `baselines.learning.train`
    writes it) or from the policy class saved in it (`sb3_algo`). The model must observe
    fishenv's Box(29,) and act in its Box(-1, 1, (2,)); a mismatch, a file that is not an SB3
    model, or an algorithm that does not match the file raises `error` as "--sb3 path: ...".
    Sets torch to one thread for the process."""
    label = f"--sb3 {path}"
    try:
        import stable_baselines3 as sb3
        import torch
    except ImportError:
        raise error(f'{label}: needs Stable-Baselines3: pip install "fishenv[sb3]"') from None
    # One observation per forward pass: torch's intra-op threads cost more than they give
    # (a SAC action took 7.5 ms with 2 threads, 0.5 ms with 1, on this 2-core machine).
    torch.set_num_threads(1)
    file = Path(path)
    if not file.is_file():
        raise error(f"{label}: no such file")
    algo, source = sb3_algo(file, error)
    try:
        model = getattr(sb3, algo.upper()).load(file, device="cpu")
    except Exception as exc:  # noqa: BLE001 - any failure inside SB3's loader
        raise error(
            f"{label}: cannot load as {algo.upper()} (from {source}): {cause(exc)}"
        ) from None
    with gym.make("fishenv/SCurve-v0") as env:  # only for its spaces
        pairs = (
            ("observation", model.observation_space, env.observation_space),
            ("action", model.action_space, env.action_space),
        )
    for what, theirs, ours in pairs:
        if not (
            isinstance(theirs, gym.spaces.Box)
            and theirs.shape == ours.shape
            and np.array_equal(theirs.low, ours.low)
            and np.array_equal(theirs.high, ours.high)
        ):
            shape = getattr(theirs, "shape", None)
            raise error(
                f"{label}: the model's {what} space is {theirs} (shape {shape}), "
                f"fishenv's is {ours} (shape {ours.shape})"
            )
    # "model.zip" (as baselines.learning.train names it) says nothing: name it after its
    # folder.
    name = file.parent.name if file.stem == "model" and file.parent.name else file.stem
    return SB3Policy(model, name)
