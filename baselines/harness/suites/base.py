"""What a suite of `python -m baselines.evaluate` is: the `Suite` protocol its one loop runs
(every case × contestant × seed, one episode each), and `EpisodeSuite`, what the single-fish
suites (paper, currents, moving) share: `gymnasium.make` scenarios, the reference agents,
`--policy` and `--sb3` as contestants, the episode record and its metrics, videos, and the
report `metrics.json` (config, seeds, package version, errors)."""

from __future__ import annotations

import argparse
import contextlib
import functools
import json
import math
import platform
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any, ClassVar, Protocol

import numpy as np

import fishenv
from baselines.harness.cli import EvaluationError, cause
from baselines.harness.contestants import Contestant, from_arguments
from baselines.harness.episodes import run_episode
from baselines.harness.metrics import aggregate, episode_metrics
from baselines.harness.scenarios import SCENARIOS, Scenario, resolve_scenario


class Run:
    """One evaluation as its suite sees it: the parsed arguments, the folder `out`, the
    contestants, the errors so far (`fail` adds one: a line on stderr and in the report), when
    it was created and (`started`) when its episodes began."""

    def __init__(self, args: argparse.Namespace, out: Path):
        self.args, self.out = args, out
        self.seeds: list[int] = args.seeds
        self.plots: bool = not args.no_plots
        self.contestants: list[Contestant] = []
        self.errors: list[str] = []
        #: The file names of the videos written so far (`video.file_stem`), lower case.
        self.video_names: set[str] = set()
        self.created = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        self.started = time.perf_counter()

    def fail(self, message: str) -> None:
        self.errors.append(message)
        print(f"error: {message}", file=sys.stderr)

    @contextlib.contextmanager
    def reporting(self, what: str) -> Iterator[None]:
        """Runs the block; an exception in it is one error, "`what`: its cause", and the
        evaluation goes on."""
        try:
            yield
        # No matplotlib, a writer that fails, a file in the way, an env refusing a case.
        except Exception as exc:  # noqa: BLE001
            self.fail(f"{what}: {cause(exc)}")

    def seeds_of(self, case: SuiteCase) -> list[int]:
        return self.seeds[:1] if case.first_seed_only else self.seeds


class SuiteCase(Protocol):
    """What the loop runs a suite's case by: its label (its key in `metrics.json`) and whether
    the seed cannot change its episodes (then only the first seed runs)."""

    label: str
    first_seed_only: bool


class Suite(Protocol):
    """A suite of the evaluation (`--suite name`): what it accepts, its cases and contestants,
    how it plays and pools an episode, and what it prints, draws and writes.

    The main job checks the arguments (`check`), then builds the contestants and the cases,
    then, for each case, makes its `metrics.json` entry, runs every contestant's episodes
    (`episode`, one per seed; a failure is one error), pools them (`aggregate`) and hands the
    entry to `case_done` (its table, figures); last, `finish` summarises and writes the
    report and gives the exit code."""

    name: ClassVar[str]
    #: Its contestants when `--agents` is not given.
    agents: ClassVar[list[str]]

    def check(self, parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
        """Refuses (`parser.error`, exit 2) what this suite does not take."""

    def contestants(self, run: Run) -> list[Contestant]: ...
    def cases(self, run: Run) -> list[Any]: ...
    def entry(self, case: Any, seeds: list[int]) -> dict[str, Any]: ...
    def episode(
        self, case: Any, contestant: Contestant, seed: int
    ) -> tuple[dict[str, Any], Any]: ...
    def aggregate(self, rows: list[dict[str, Any]]) -> dict[str, Any]: ...
    def case_done(
        self, run: Run, case: Any, entry: dict[str, Any], first: dict[str, Any]
    ) -> None: ...
    def finish(self, run: Run, cases: list[Any], entries: dict[str, dict[str, Any]]) -> int: ...


#: The options of one single-fish suite: refused by the others.
OWN_OPTIONS = {"--directions": "currents", "--current-speeds": "currents", "--cases": "moving"}


class EpisodeSuite:
    """The single-fish suites' common part (see the module): a subclass says its `name`,
    default `agents`, its `scenarios`, and what it prints (`print_case`), draws per case
    (`draw`) and adds to the report (`summarise`)."""

    name: ClassVar[str]
    agents: ClassVar[list[str]]

    def check(self, parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
        for flag, suite in OWN_OPTIONS.items():
            if getattr(args, flag[2:].replace("-", "_")) is not None and self.name != suite:
                parser.error(f"{flag}: only with --suite {suite}")

    def contestants(self, run: Run) -> list[Contestant]:
        agents = self.agents if run.args.agents is None else run.args.agents
        return from_arguments(agents, run.args.policy, run.args.sb3, run.fail)

    def scenarios(self, run: Run) -> list[Scenario]:
        raise NotImplementedError

    def cases(self, run: Run) -> list[Scenario]:
        """`scenarios`, their labels made unique: `metrics.json` and the figures are keyed by
        label, two files of one name must not collide."""
        scenarios = self.scenarios(run)
        used: set[str] = set()
        for scenario in scenarios:
            label, count = scenario.label, 1
            while scenario.label in used:
                count += 1
                scenario.label = f"{label}-{count}"
            used.add(scenario.label)
        return scenarios

    def resolved(self, run: Run) -> Iterator[tuple[str, Scenario]]:
        """(spec, its scenario) of each `--scenarios` (default: the paper's), one at a time; a
        name or file that cannot be used is one error."""
        for spec in list(SCENARIOS) if run.args.scenarios is None else run.args.scenarios:
            try:
                yield spec, resolve_scenario(spec)
            except EvaluationError as exc:
                run.fail(str(exc))

    def entry(self, case: Scenario, seeds: list[int]) -> dict[str, Any]:
        # Not reset: a seed whose reset fails (a random track) is that seed's episodes' error.
        core = case.make().unwrapped.core
        entry: dict[str, Any] = {
            "id": case.env_id,
            "preset": core.preset,
            # The complete configuration: `gymnasium.make(id, **config)` rebuilds this env.
            "config": core.config(),
            # The keywords given to gymnasium.make (a suite's case: its water too).
            "kwargs": case.kwargs,
            "agents": {},
        }
        if case.case is not None:
            entry["case"], entry["seeds"] = case.case, seeds
        if case.seed_kwargs:  # each seed's own keywords (its encounter)
            entry["seed_kwargs"] = {seed: case.seed_kwargs[seed] for seed in seeds}
        return entry

    def episode(
        self, case: Scenario, contestant: Contestant, seed: int
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        assert contestant.policy is not None
        env = case.make(seed)
        record = run_episode(env, contestant.policy(), seed)
        core = env.unwrapped.core
        return {"seed": seed, **episode_metrics(record, core.obstacles(), core.max_acceleration,
                                                core.dt)}, record  # fmt: skip

    def aggregate(self, rows: list[dict[str, Any]]) -> dict[str, Any]:
        return aggregate(rows)

    def case_done(
        self, run: Run, case: Scenario, entry: dict[str, Any], first: dict[str, dict[str, Any]]
    ) -> None:
        """Its table (`print_case`), its figures (`draw`) and, with `--video`, one video per
        contestant of its first seed's episode and one of all side by side."""
        seed = run.seeds_of(case)[0]
        if entry["agents"]:
            self.print_case(case, entry)
        if first and run.plots:
            with run.reporting(f"figures of {case.label}"):
                if (figures := self.draw(run, case, entry, first)) is not None:
                    entry["figures"] = [str(f) for f in figures]
        if first and run.args.video:
            with run.reporting(f"videos of {case.label}"):
                from baselines.harness import video

                # The first seed's episode of each that ran, filmed through env.step.
                policies = {
                    c.name: c.policy() for c in run.contestants if c.name in first and c.policy
                }
                make = functools.partial(case.make, seed)
                files = video.episode_videos(
                    run.out, case.label, make, policies, seed, taken=run.video_names
                )
                entry["videos"] = [str(f) for f in files]

    def print_case(self, case: Scenario, entry: dict[str, Any]) -> None:
        """Prints the case's table (a suite that prints one pivot at the end: nothing)."""

    def draw(
        self, run: Run, case: Scenario, entry: dict[str, Any], first: dict[str, dict[str, Any]]
    ) -> list[Path] | None:
        """The case's figures of its first seed's records (None: a suite that draws at the
        end)."""
        return None

    @staticmethod
    def scene(run: Run, case: Scenario) -> tuple[Path, str, np.ndarray, np.ndarray, float]:
        """What a case's figures are drawn over: (out, label, the path, the obstacles, the
        safety distance) of its first seed's env (a case drawn per seed: that seed's)."""
        seed = run.seeds_of(case)[0]
        env = case.make(seed)
        env.reset(seed=seed)
        core = env.unwrapped.core
        return run.out, case.label, core.path_positions(), core.obstacles(), core.safety_distance

    def summarise(self, run: Run, cases: list[Scenario], report: dict[str, Any]) -> None:
        """What the suite adds to the report after its cases (summaries, their files)."""

    def finish(self, run: Run, cases: list[Scenario], entries: dict[str, dict[str, Any]]) -> int:
        """Writes `metrics.json`: the context, every case's entry, the errors, the suite's
        summary; 1 if anything failed."""
        report: dict[str, Any] = {
            "fishenv_version": fishenv.__version__,
            "python": platform.python_version(),
            "machine": platform.machine(),
            "created": run.created,
            "seeds": run.seeds,
            "suite": self.name,
            "scenarios": entries,
            "errors": run.errors,
        }
        self.summarise(run, cases, report)
        report["elapsed_s"] = time.perf_counter() - run.started
        metrics = run.out / "metrics.json"
        metrics.write_text(json.dumps(jsonable(report), indent=2, allow_nan=False))
        print(f"\nwrote {metrics} ({report['elapsed_s']:.1f} s)")
        if run.errors:
            print(f"{len(run.errors)} error(s); see above", file=sys.stderr)
        return 1 if run.errors else 0


def jsonable(value: Any) -> Any:
    """`value` as strict JSON takes it: non-finite floats as None, NumPy scalars as Python's."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return jsonable(value.item())
    return value
