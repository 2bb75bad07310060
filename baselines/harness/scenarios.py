"""What the single-fish suites' episodes run on: a `Scenario` (a registered fishenv id plus
keywords, made through `gymnasium.make`), from a short name, an id or a JSON file of keywords
(`resolve_scenario`, the `--scenarios` of the evaluation), or from a suite's `Case`."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import fishenv
from baselines.harness.cli import EvaluationError, cause

#: Short names of the paper's scenarios.
SCENARIOS = {
    "scurve": "fishenv/SCurve-v0",
    "cloverleaf": "fishenv/Cloverleaf-v0",
    "circle": "fishenv/CircleObstacles-v0",
}

#: gymnasium.make's own arguments: in a scenario file they would set Gymnasium's wrappers,
#: not the scenario (a TimeLimit binds the Python policies' episodes, never the Rust ones).
MAKE_ARGUMENTS = {
    "max_episode_steps": "the scenario's step limit is `episode_steps`",
    "disable_env_checker": "the harness sets no wrappers",
    "render_mode": "the harness does not render",
}


class Scenario:
    """A scenario to evaluate on: a registered fishenv id plus keyword overrides; a suite's
    case also says what it varies (`case`), if the seed cannot change its episodes, runs
    only the first seed (`first_seed_only`), and, if it is drawn per seed (an encounter),
    the keywords each seed adds (`seed_kwargs`, seed → keywords)."""

    def __init__(
        self,
        label: str,
        env_id: Any,
        kwargs: dict[str, Any],
        case: dict[str, Any] | None = None,
        first_seed_only: bool = False,
        seed_kwargs: dict[int, dict[str, Any]] | None = None,
    ):
        # Other ids build envs without fishenv's core, which the metrics read.
        if not isinstance(env_id, str) or env_id not in fishenv.ENV_IDS:
            raise EvaluationError(
                f"{env_id} is not a fishenv id; registered: {', '.join(fishenv.ENV_IDS)}"
            )
        self.label, self.env_id, self.kwargs = label, env_id, kwargs
        self.case, self.first_seed_only = case, first_seed_only
        self.seed_kwargs = seed_kwargs or {}
        for seed in self.seed_kwargs or [None]:
            self.make(seed)  # fail now, naming the problem, rather than per episode

    def make(self, seed: int | None = None) -> gym.Env:
        """The env of `seed`'s episodes (of the first seed's, without one)."""
        extra: dict[str, Any] = {}
        if self.seed_kwargs:
            extra = self.seed_kwargs[next(iter(self.seed_kwargs)) if seed is None else seed]
        return gym.make(self.env_id, **self.kwargs, **extra)

    def seed_matters(self, seeds: list[int]) -> bool:
        """Whether the scenario starts differently from one of `seeds` to another (a random
        track, random obstacles, drawn ranges, observation noise): what the reset shows of it."""

        def start(seed: int) -> list[Any]:
            env = self.make()
            obs, info = env.reset(seed=seed)
            core = env.unwrapped.core
            return [obs, core.state, core.path_positions(), core.obstacles(), info.get("water")]

        first = start(seeds[0])
        return any(
            not all(np.array_equal(a, b) for a, b in zip(first, start(seed), strict=True))
            for seed in seeds[1:]
        )


@dataclass
class Case:
    """One scenario of a suite: `label`, the keywords added to the base's, what it varies."""

    label: str
    kwargs: dict[str, Any]
    case: dict[str, Any]
    #: Whether the env seed changes the water (turbulence) or the obstacles (an encounter):
    #: other cases run the first seed only, since every seed would repeat the same episode.
    seeded: bool = False
    extra: dict[str, Any] = field(default_factory=dict)
    #: The fishenv id a case runs on, where it is not relative to a base (the moving suite).
    env_id: str = ""
    #: Keywords of one seed's episodes on top of `kwargs` (an encounter drawn per seed).
    seed_kwargs: dict[int, dict[str, Any]] = field(default_factory=dict)

    def scenario(self, env_id: str, kwargs: dict[str, Any], seeded: bool) -> Scenario:
        """The case as a `Scenario` of `env_id` with `kwargs` (its own on top of a base's),
        recording what it varies and what was drawn (`case`): it runs the first seed only
        unless its water or obstacles change with the seed or `seeded` (its start does)."""
        return Scenario(
            self.label, env_id, kwargs, case={**self.case, **self.extra},
            first_seed_only=not (self.seeded or seeded), seed_kwargs=self.seed_kwargs,
        )  # fmt: skip


def resolve_scenario(spec: str) -> Scenario:
    """A short name, a registered id, or a JSON file of `fishenv/Track-v0` keywords (an
    optional "id" entry picks another base id)."""
    if spec in SCENARIOS:
        return Scenario(spec, SCENARIOS[spec], {})
    if spec in gym.registry:
        return Scenario(spec.split("/")[-1], spec, {})
    path = Path(spec)
    if path.suffix == ".json" or path.exists():
        try:
            kwargs = json.loads(path.read_text(encoding="utf-8"))
        # ValueError: bad UTF-8, bad JSON, an integer too long to convert.
        except (OSError, ValueError, RecursionError) as exc:
            raise EvaluationError(f"scenario file {spec}: {cause(exc)}") from None
        if not isinstance(kwargs, dict):
            raise EvaluationError(
                f"scenario file {spec}: must hold a JSON object of keywords, "
                f"not {type(kwargs).__name__}"
            )
        env_id = kwargs.pop("id", "fishenv/Track-v0")
        for key, why in MAKE_ARGUMENTS.items():
            if key in kwargs:
                raise EvaluationError(
                    f"scenario file {spec}: `{key}` is an argument of gymnasium.make, not a "
                    f"scenario keyword ({why})"
                )
        try:
            return Scenario(path.stem, env_id, kwargs)
        except EvaluationError as exc:
            raise EvaluationError(f"scenario file {spec}: {exc}") from None
        except Exception as exc:  # noqa: BLE001 - gym.make may raise anything on bad keywords
            # gym.make re-raises the env's TypeError with every keyword appended (a file's
            # worth): the env's own names the keyword.
            own = exc.__cause__ if type(exc.__cause__) is type(exc) else exc
            raise EvaluationError(f"scenario file {spec}: {cause(own)}") from None
    known = ", ".join([*SCENARIOS, *fishenv.ENV_IDS])
    raise EvaluationError(f"unknown scenario {spec!r}; use one of {known} or a .json file")
