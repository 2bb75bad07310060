"""Record expert demonstrations as a Minari dataset (optional extra: pip install "fishenv[minari]").

    python -m baselines.learning.demos [--agent nmpc] [--env-id fishenv/RandomTrack-v0]
                                       [--episodes N] [--seeds 0] [--env-kwargs JSON]
                                       [--agent-kwargs JSON]
                                       [--dataset-id fishenv/RandomTrack/nmpc-v0]
                                       [--out DIR] [--overwrite] [--author NAME]

`--agent` is a reference agent (nmpc, pp, dwa: it acts on the env, `fishenv.agents`) or a
`module:callable` policy (obs -> action); either becomes a policy of
`baselines.harness.policies` (one agent, or one loaded callable, for every episode).
`--seeds` with one value starts a range of `--episodes` seeds; several values are the
episodes' seeds themselves. Episodes are recorded with `minari.DataCollector` over
`gymnasium.make(--env-id, **env_kwargs)`, so the dataset's `recover_environment()` rebuilds
the same env (id and keywords). Each step's info is the env's info plus the agent's
`last_solve` for the action that led to it, as `solver_<key>` (NMPC: status, qp_status,
sqp_iterations, qp_iterations, max_slack, fallback); the reset info holds a fresh agent's
values (status "not_run"), so every info has the same keys, as Minari requires. The solve
time is left out: it is wall-clock time, and the dataset is a pure function of the seeds and
settings. Datasets go to `MINARI_DATASETS_PATH` (default ~/.minari/datasets); `--out` sets
it.
"""

from __future__ import annotations

import argparse
import contextlib
import functools
import gc
import importlib.metadata
import json
import operator
import os
import subprocess
import sys
import traceback
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import fishenv
from baselines.harness.cli import json_object
from baselines.harness.episodes import record_policy_episode
from baselines.harness.policies import AgentPolicy, Policy, load_policy, reset_policy
from fishenv.agents import AGENTS
from fishenv.envs import checked_seed

#: The line printed or raised when Minari (with its collection and HDF5 parts) is missing.
INSTALL_HINT = 'baselines.learning.demos needs Minari: pip install "fishenv[minari]"'

#: Keys of an agent's `last_solve` left out of the step infos (wall-clock, not reproducible).
NON_DETERMINISTIC_KEYS = ("solve_time",)

#: Prefix of the agent's solver keys in the step infos.
SOLVER_PREFIX = "solver_"


def require_minari() -> Any:
    """The `minari` module, or ImportError with the one-line install hint. DataCollector
    needs jax (minari[create]) and the default storage h5py (minari[hdf5])."""
    try:
        import h5py  # noqa: F401
        import jax  # noqa: F401
        import minari
    except ImportError:
        raise ImportError(INSTALL_HINT) from None
    return minari


def solver_info(last_solve: dict[str, Any]) -> dict[str, Any]:
    """An agent's `last_solve` as Minari-storable step-info entries: `solver_<key>` with
    str, bool, int and float values kept, tuples as float64 arrays, the solve time left out."""
    info: dict[str, Any] = {}
    for key, value in last_solve.items():
        if key in NON_DETERMINISTIC_KEYS:
            continue
        if isinstance(value, tuple):
            value = np.asarray(value, dtype=np.float64)
        elif not isinstance(value, (str, bool, int, float)):
            raise TypeError(f"last_solve[{key!r}]: cannot store a {type(value).__name__}")
        info[SOLVER_PREFIX + key] = value
    return info


def as_text(value: Any) -> str:
    """A string read back from a dataset (HDF5 returns UTF-8 bytes) as `str`."""
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


class Expert:
    """What records the episodes: the policy of a reference agent (`AgentPolicy`, one agent
    for every episode) or of a `module:callable` (obs -> action). `act` returns the float32
    action in the box (what the env applies)."""

    def __init__(self, spec: str, agent_kwargs: dict[str, Any] | None = None):
        self.name = spec
        self.policy: Policy
        self._blank: dict[str, Any] = {}
        if spec in AGENTS:
            self.policy = AgentPolicy(AGENTS[spec](**(agent_kwargs or {})), spec)
            # A fresh agent's report: the same keys as after an act, status "not_run".
            self._blank = solver_info(AGENTS[spec]().last_solve)
        elif ":" in spec:
            if agent_kwargs:
                raise ValueError(f"--agent-kwargs apply to {', '.join(AGENTS)} only, not {spec}")
            self.policy = load_policy(spec, "--agent", catch=(ImportError, AttributeError))
        else:
            raise ValueError(
                f"unknown --agent {spec!r}; use one of {', '.join(AGENTS)} or module:callable"
            )

    def blank_info(self) -> dict[str, Any]:
        """The solver entries of the reset info: a fresh agent's (status "not_run")."""
        return dict(self._blank)

    def info(self) -> dict[str, Any]:
        """The solver entries describing the last action."""
        if isinstance(self.policy, AgentPolicy):
            return solver_info(self.policy.agent.last_solve)
        return {}

    def reset(self, env: gym.Env) -> None:
        reset_policy(self.policy, env)

    def act(self, env: gym.Env, obs: np.ndarray) -> np.ndarray:
        action = np.asarray(self.policy(obs, env), dtype=np.float32)
        if action.shape != (2,) or not np.all(np.isfinite(action)):
            raise ValueError(f"--agent {self.name}: returned {action!r}, not 2 finite numbers")
        # The env clips to the box itself; the dataset stores what it applied.
        return np.clip(action, -1.0, 1.0)

    def describe(self) -> str:
        if isinstance(self.policy, AgentPolicy):
            return f"fishenv.agents.{type(self.policy.agent).__name__}"
        return f"policy {self.name}"


def _step_callback(minari: Any, expert: Expert) -> type:
    """A StepDataCallback class (DataCollector instantiates it itself) that adds the
    expert's solver status to each info."""

    class SolverStatusCallback(minari.StepDataCallback):
        def __call__(self, env: gym.Env, obs: Any, info: dict[str, Any], action: Any = None,
                     **kwargs: Any) -> dict[str, Any]:  # fmt: skip
            step_data = super().__call__(env=env, obs=obs, info=info, action=action, **kwargs)
            extra = expert.blank_info() if action is None else expert.info()
            step_data["info"] = {**info, **extra}
            return step_data

    return SolverStatusCallback


def episode_seeds(seeds: Sequence[int], episodes: int | None) -> list[int]:
    """One seed: a range of `episodes` seeds from it; several: exactly those."""
    seeds = [checked_seed(s) for s in seeds]
    if not seeds:
        raise ValueError("--seeds: give at least one seed")
    if len(seeds) == 1:
        count = 1 if episodes is None else episodes
        if count < 1:
            raise ValueError(f"--episodes must be >= 1, got {count}")
        return [checked_seed(seeds[0] + i) for i in range(count)]
    if episodes is not None and episodes != len(seeds):
        raise ValueError(
            f"--episodes {episodes} does not match the {len(seeds)} seeds given; give one "
            f"seed to start a range, or leave --episodes out"
        )
    return seeds


def _code_permalink() -> str:
    """The code that recorded the dataset: the git commit of this checkout, where known."""
    root = Path(__file__).resolve().parents[2]  # the repository root
    try:
        commit = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, check=True
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return f"baselines/learning/demos.py (fishenv {fishenv.__version__})"
    return f"baselines/learning/demos.py at git commit {commit} (fishenv {fishenv.__version__})"


def _requirements() -> list[str] | None:
    """`fishenv==<version>` where fishenv is installed as a distribution (Minari checks the
    requirements on `recover_environment` and warns about a package it cannot find)."""
    try:
        version = importlib.metadata.version("fishenv")
    except importlib.metadata.PackageNotFoundError:
        return None
    return [f"fishenv=={version}"]


def _random_return(env_id: str, env_kwargs: dict[str, Any], seeds: Sequence[int]) -> float:
    """Mean return of uniform random actions on the same seeds (the action space seeded with
    each episode's seed): Minari's `ref_min_score`, computed here so it is reproducible."""
    env = gym.make(env_id, **env_kwargs)
    returns = []
    for seed in seeds:
        env.action_space.seed(seed)  # reset leaves the action space's generator alone
        episode = record_policy_episode(env, lambda _obs, e: e.action_space.sample(), seed)
        # Summed in step order from 0.0, as the recording loop of `record` sums.
        returns.append(functools.reduce(operator.add, episode["rewards"].tolist(), 0.0))
    env.close()
    return float(np.mean(returns))


def record(
    dataset_id: str,
    *,
    agent: str = "nmpc",
    env_id: str = "fishenv/RandomTrack-v0",
    seeds: Sequence[int] = (0,),
    env_kwargs: dict[str, Any] | None = None,
    agent_kwargs: dict[str, Any] | None = None,
    author: str = "fishenv baselines.learning.demos",
    author_email: str = "not given",
    overwrite: bool = False,
    description: str | None = None,
) -> Any:
    """Record one episode per seed with `agent` on `env_id` and save it as the Minari
    dataset `dataset_id` under `MINARI_DATASETS_PATH`; returns the `MinariDataset`."""
    minari = require_minari()
    env_kwargs = dict(env_kwargs or {})
    if env_id not in fishenv.ENV_IDS:
        raise ValueError(f"unknown --env-id {env_id!r}; use one of {', '.join(fishenv.ENV_IDS)}")
    seeds = [checked_seed(s) for s in seeds]
    if not seeds:
        raise ValueError("`seeds` is empty: nothing to record")
    expert = Expert(agent, agent_kwargs)
    if dataset_id in minari.list_local_datasets():
        if not overwrite:
            raise ValueError(
                f"dataset {dataset_id!r} exists in {datasets_path()}; use --overwrite or "
                f"another version"
            )
        minari.delete_dataset(dataset_id)

    env = gym.make(env_id, **env_kwargs)
    collector = minari.DataCollector(
        env, step_data_callback=_step_callback(minari, expert), record_infos=True
    )
    returns = []
    try:
        for seed in seeds:
            obs, _ = collector.reset(seed=seed)
            expert.reset(collector)
            total, done = 0.0, False
            while not done:
                obs, reward, terminated, truncated, _ = collector.step(expert.act(collector, obs))
                total += float(reward)
                done = terminated or truncated
            returns.append(total)
        settings = {
            "agent": agent,
            "agent_kwargs": agent_kwargs or {},
            "env_id": env_id,
            "env_kwargs": env_kwargs,
            "seeds": seeds,
        }
        text = description or (
            f"{expert.describe()} on {env_id}, one episode per seed. Step infos: the env's "
            f"info plus the agent's last_solve for the action that led to the step "
            f"('{SOLVER_PREFIX}<key>'; the reset info has a fresh agent's values). "
            f"Settings: {json.dumps(settings)}"
        )
        with _quiet_minari_tempdirs():
            dataset = collector.create_dataset(
                dataset_id=dataset_id,
                eval_env=env.spec,
                algorithm_name=expert.describe(),
                author=author,
                author_email=author_email,
                code_permalink=_code_permalink(),
                ref_max_score=float(np.mean(returns)),
                ref_min_score=_random_return(env_id, env_kwargs, seeds),
                description=text,
                requirements=_requirements(),
            )
    except BaseException as exc:
        # The traceback's frames hold the collector (as `env`); free them so that it is
        # closed and collected below, inside the warning filter, not whenever they go.
        traceback.clear_frames(exc.__traceback__)
        raise
    finally:
        with _quiet_minari_tempdirs():
            collector.close()
            del collector
            gc.collect()
    return dataset


@contextlib.contextmanager
def _quiet_minari_tempdirs() -> Iterator[None]:
    """Minari 0.5's DataCollector replaces its TemporaryDirectory after saving, and `close`
    removes the folder but not the object, so both objects warn "Implicitly cleaning up" when
    they are collected (a ResourceWarning, shown only in dev mode or under pytest's
    `filterwarnings = error`). The folders are gone either way; silence exactly that."""
    with warnings.catch_warnings():
        warnings.filterwarnings(
            "ignore", message="Implicitly cleaning up <TemporaryDirectory", category=ResourceWarning
        )
        yield


def datasets_path() -> str:
    """Where Minari reads and writes datasets: `MINARI_DATASETS_PATH`, or its default."""
    return os.environ.get("MINARI_DATASETS_PATH", str(Path.home() / ".minari" / "datasets"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.learning.demos", description=__doc__.splitlines()[0]
    )
    parser.add_argument("--agent", default="nmpc", help="nmpc, pp, dwa or module:callable")
    parser.add_argument("--env-id", default="fishenv/RandomTrack-v0")
    parser.add_argument("--episodes", type=int, default=None, help="with one seed: how many")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--env-kwargs", type=json_object, default={}, help="JSON keywords")
    parser.add_argument("--agent-kwargs", type=json_object, default={}, help="JSON keywords")
    parser.add_argument("--dataset-id", default="fishenv/RandomTrack/nmpc-v0")
    parser.add_argument("--out", default=None, help="sets MINARI_DATASETS_PATH")
    parser.add_argument("--overwrite", action="store_true", help="replace an existing dataset")
    parser.add_argument("--author", default="fishenv baselines.learning.demos")
    parser.add_argument("--author-email", default="not given")
    args = parser.parse_args(argv)

    if args.out is not None:
        os.environ["MINARI_DATASETS_PATH"] = str(Path(args.out).resolve())
    try:
        seeds = episode_seeds(args.seeds, args.episodes)
        dataset = record(
            args.dataset_id,
            agent=args.agent,
            env_id=args.env_id,
            seeds=seeds,
            env_kwargs=args.env_kwargs,
            agent_kwargs=args.agent_kwargs,
            author=args.author,
            author_email=args.author_email,
            overwrite=args.overwrite,
        )
    except (ImportError, ValueError, TypeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    episodes = list(dataset.iterate_episodes())
    ends = [as_text(e.infos["end_reason"][-1]) for e in episodes]
    summary = {reason: ends.count(reason) for reason in sorted(set(ends))}
    print(
        f"wrote {args.dataset_id}: {dataset.total_episodes} episodes, {dataset.total_steps} "
        f"steps, ends {summary}, into {datasets_path()}"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
