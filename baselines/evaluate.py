"""Evaluate the reference agents and learned policies on the paper's scenarios (the main job).

    python -m baselines.evaluate [--agents nmpc pp dwa] [--scenarios scurve cloverleaf circle]
                                 [--seeds 0 1 ...] [--policy module:callable] [--sb3 PATH]
                                 [--out results] [--no-plots] [--video]
                                 [--suite paper|currents|moving|school] [--directions 4]
                                 [--current-speeds 0 0.1 0.2 0.3]
                                 [--cases circle-moving random-moving head-on crossing]

Each suite is one module of `baselines.harness.suites`, which says what it accepts, its
cases, and what it prints and writes: `--suite paper` (the default) runs the scenarios as
they are, a table per scenario; `--suite currents` runs each of them under water
disturbances (uniform currents of each `--current-speeds` from `--directions` directions, a
vortex, turbulence), one pivot per scenario, `currents.md`; `--suite moving` runs its own
cases among moving obstacles (`--cases`), a table per case, `moving.md`; `--suite school`
runs schools of fish under distributed NMPC and DWA (its own `--cases` and agents). An option
of one suite is refused by the others.

`--agents` takes the reference agents and their variants built with keywords
(`baselines.harness.contestants.AGENT_VARIANTS`: the currents suite's offset-free and oracle
ones, the moving suite's `-static` ones, `nmpc-active-set`: NMPC with the dense active-set QP
and its SQP run to convergence, beside the default `nmpc`: clarabel, at most 3 iterations).

Every agent, `module:callable` and SB3 model becomes one kind of policy
(`baselines.harness.policies`) and runs on the same seeded scenarios through the same env;
every episode becomes the same record (`baselines.harness.episodes`), so the metrics
(`baselines.harness.metrics`) and figures (`baselines.harness.plots`) treat reference agents
and learned policies alike. The Rust agents run their episodes in Rust (bit-identical to
stepping them through `gymnasium.make`), each from a freshly built agent.
Writes `metrics.json` (config, seeds, package version) and PNG figures into `--out`.
With `--video`, also one video per agent and scenario of its first seed's episode, its plan
drawn (`baselines.harness.video`: MP4 where moviepy is installed, else a GIF through Pillow),
and one of all the agents side by side, beside the figures and listed under each scenario's
`videos` in `metrics.json`.
Every count has an upper bound (`MAX_DIRECTIONS` for `--directions`, `MAX_VALUES` for the
number of values of each list option: `--seeds` 1000, `--agents`, `--scenarios` 32, `--cases`,
`--current-speeds`, `--policy`, `--sb3` 16; and the currents suite's uniform currents, speeds ×
directions, `currents.MAX_UNIFORM_CASES` = 1000 per scenario); beyond it the command exits 2
at once, one line naming the option and its bound.
Exits 1 if any name, file, episode or figure failed (each error is one line on stderr and in
`metrics.json`, naming the file, keyword, id, agent or policy); whatever finished is still
written. Bad arguments, and an `--out` that cannot be written,
exit 2 before anything runs.
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from baselines.harness.cli import cause, int_in
from baselines.harness.contestants import AGENT_NAMES
from baselines.harness.scenarios import SCENARIOS
from baselines.harness.suites import SUITES
from baselines.harness.suites.base import Run
from baselines.harness.suites.currents import CURRENT_SPEEDS, DIRECTIONS
from baselines.harness.suites.moving import MOVING_CASES
from baselines.harness.suites.school import CASES as SCHOOL_CASES

#: The most directions of each uniform current (`--directions`): a case per direction and
#: speed.
MAX_DIRECTIONS = 360
#: The most values each list option takes (a case, contestant or seed each; the suite's
#: cases are their product).
MAX_VALUES = {
    "--seeds": 1000,
    "--agents": 32,
    "--scenarios": 32,
    "--cases": 16,
    "--current-speeds": 16,
    "--policy": 16,
    "--sb3": 16,
}


def _check_counts(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Exits 2 (one line naming the option and its bound) where a list option holds more
    values than `MAX_VALUES` allows."""
    for flag, most in MAX_VALUES.items():
        values = getattr(args, flag[2:].replace("-", "_"))
        if values is not None and len(values) > most:
            parser.error(f"{flag}: at most {most} values, got {len(values)}")


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value < 2**64:
        raise argparse.ArgumentTypeError(f"seeds must be integers in [0, 2**64), got {text!r}")
    return value


def _non_negative_speed(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0 <= value < math.inf:
        raise argparse.ArgumentTypeError(f"must be finite numbers >= 0 (m/s), got {text!r}")
    return value


def _unwritable(out: Path) -> str | None:
    """Why `metrics.json` cannot be written into the folder `out` (made if missing), or None."""
    metrics = out / "metrics.json"
    try:
        out.mkdir(parents=True, exist_ok=True)
        # Appending nothing leaves an existing file as it is; a new one is tried as a temp file.
        with open(metrics, "a") if metrics.exists() else tempfile.TemporaryFile(dir=out):
            pass
    except FileExistsError:  # mkdir's answer for a path that is not a folder
        return "not a folder"
    except OSError as exc:
        return exc.strerror or str(exc)
    return None


def _progress(total: int) -> Any:
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc="episodes", unit="ep", file=sys.stderr, leave=False)


def parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.evaluate", description=__doc__.splitlines()[0]
    )
    parser.add_argument(
        "--agents", nargs="*", default=None, help=f"{', '.join(AGENT_NAMES)} (default: "
        + "; ".join(f"{name}: {' '.join(suite.agents)}" for name, suite in SUITES.items())
        + ")",
    )  # fmt: skip
    parser.add_argument(
        "--scenarios", nargs="*", default=None,
        help=f"paper and currents suites (default: {' '.join(SCENARIOS)})",
    )  # fmt: skip
    parser.add_argument("--seeds", nargs="*", type=_seed, default=[0])
    parser.add_argument("--policy", action="append", default=[], help="module:callable")
    parser.add_argument("--sb3", action="append", default=[], help="SB3 model .zip")
    parser.add_argument("--out", default="results", help="folder for metrics.json and figures")
    parser.add_argument("--no-plots", action="store_true")
    parser.add_argument(
        "--video", action="store_true",
        help="also a video per agent and scenario, plans drawn, and all agents side by side "
        "(MP4 with moviepy, else GIF with Pillow)",
    )  # fmt: skip
    parser.add_argument(
        "--suite", choices=list(SUITES), default="paper",
        help="paper: the scenarios as they are; currents: under currents, a vortex, turbulence; "
        "moving: moving obstacles (its own cases); school: 3, 5 and 8 fish in formation "
        "under distributed NMPC and DWA (its own cases)",
    )  # fmt: skip
    parser.add_argument(
        "--cases", nargs="+", choices=[*MOVING_CASES, *SCHOOL_CASES], default=None,
        metavar="CASE", help=f"moving suite: which cases (default: "
        f"{' '.join(MOVING_CASES)}); school suite: {' '.join(SCHOOL_CASES)}",
    )  # fmt: skip
    parser.add_argument(
        "--directions", type=int_in(1, MAX_DIRECTIONS), default=None,
        help=f"currents suite: directions of each uniform current (default {DIRECTIONS}, "
        f"at most {MAX_DIRECTIONS})",
    )  # fmt: skip
    parser.add_argument(
        "--current-speeds", nargs="+", type=_non_negative_speed, default=None,
        help="currents suite: uniform current speeds in m/s (default "
        f"{' '.join(f'{s:g}' for s in CURRENT_SPEEDS)})",
    )  # fmt: skip
    return parser


def main(argv: list[str] | None = None) -> int:
    arguments = parser()
    args = arguments.parse_args(argv)
    _check_counts(arguments, args)
    suite = SUITES[args.suite]()
    suite.check(arguments, args)
    if args.video:
        from baselines.harness import video

        if video.available_format() is None:  # now, one line, before anything runs
            arguments.exit(2, f"{arguments.prog}: error: {video.missing_writer()}\n")
    out = Path(args.out)
    if problem := _unwritable(out):  # now, not after an evaluation it would lose
        message = f"--out {args.out}: cannot write metrics.json there ({problem})"
        arguments.exit(2, f"{arguments.prog}: error: {message}\n")  # one line, argparse's code

    run = Run(args, out)
    run.contestants = suite.contestants(run)
    cases = suite.cases(run)
    if not run.contestants and not run.errors:
        run.fail("nothing to evaluate: --agents, --policy and --sb3 are all empty")
    if not args.seeds:
        run.fail("nothing to evaluate: --seeds is empty")
        cases = []

    entries: dict[str, dict[str, Any]] = {}
    progress = _progress(sum(len(run.seeds_of(c)) for c in cases) * len(run.contestants))
    run.started = time.perf_counter()
    for case in cases:
        seeds = run.seeds_of(case)
        entry = suite.entry(case, seeds)
        first: dict[str, Any] = {}  # each contestant's first seed's record, for the figures
        for contestant in run.contestants:
            rows = []
            for seed in seeds:
                try:
                    row, record = suite.episode(case, contestant, seed)
                    rows.append(row)
                    if seed == seeds[0]:
                        first.setdefault(contestant.name, record)
                # SystemExit too: a user's policy must not end the evaluation, nor exit 0.
                except (Exception, SystemExit) as exc:  # noqa: BLE001 - report, go on
                    run.fail(f"{contestant.name} on {case.label} (seed {seed}): {cause(exc)}")
                if progress is not None:
                    progress.update(1)
            if rows:
                aggregate = suite.aggregate(rows)
                entry["agents"][contestant.name] = {"aggregate": aggregate, "episodes": rows}
        entries[case.label] = entry
        suite.case_done(run, case, entry, first)
    if progress is not None:
        progress.close()
    return suite.finish(run, cases, entries)


if __name__ == "__main__":
    sys.exit(main())
