"""Evaluate the reference agents and learned policies on the paper's scenarios (the main job).

    python -m baselines.evaluate [--agents nmpc pp dwa] [--scenarios scurve cloverleaf circle]
                                 [--seeds 0 1 ...] [--policy module:callable] [--sb3 PATH]
                                 [--out results] [--no-plots] [--video]
                                 [--suite paper|currents|moving] [--directions 4]
                                 [--current-speeds 0 0.1 0.2 0.3]
                                 [--cases circle-moving random-moving head-on crossing]

`--suite paper` (the default) runs the scenarios as they are; `--suite currents` runs each
of them under water disturbances (`baselines.harness.suites`: uniform currents of each
`--current-speeds` from `--directions` directions, a vortex beside the path, turbulence with
drag and actuator lag; the plant's speed limit at twice the reference speed), by default with
its agent variants of `AGENT_VARIANTS` too (`CURRENT_VARIANTS`), and prints one pivot per
scenario (agent × current → max cross-track error) instead of one table per case.
`--suite moving` runs its own cases among moving obstacles instead of `--scenarios`
(`suites.moving_cases`, a subset with `--cases`): `MovingObstacles-v0` as registered (seed 0
only: the seed does not change it), `RandomTrackMoving-v0` over the seeds, and two
encounters on the S-curve, each seed drawing its own (`suites.encounter`): a 0.2 m obstacle
coming down the path (head-on) or crossing it at right angles, at 0.2-0.3 m/s, timed by the
reference's ramp to meet the reference 40-60 % along the path. Its default agents are nmpc,
nmpc-static, dwa, dwa-static and pp (the `-static` variants: `predict_obstacles=False`,
`MOVING_VARIANTS`); it prints one table per case (episodes, goals, collisions, episodes
with a safety violation, closest approach, mean RMS errors, peak speed) and writes them as
Markdown, `moving.md`, with each case's trajectories over the obstacles' tracks and its
distances to each obstacle over time. `--directions` and `--current-speeds` are refused
there, `--cases` with the other suites.

`--agents nmpc-active-set` adds NMPC with the dense active-set QP and its SQP run to
convergence (`SOLVER_VARIANTS`), beside the default `nmpc` (clarabel, at most 3 iterations).

Every agent, `module:callable` and SB3 model becomes one kind of policy
(`baselines.harness.policies`) and runs on the same seeded scenarios through the same env;
every episode becomes the same record (`baselines.harness.episodes`), so the metrics
(`baselines.harness.metrics`) and figures (`baselines.harness.plots`) treat reference agents
and learned policies alike. The Rust agents run their episodes in Rust (bit-identical to
stepping them through `gymnasium.make`), each from a freshly built agent.
Prints one table per scenario, writes `metrics.json` (config, seeds, package version) and
PNG figures into `--out` (the currents suite: also its pivots as Markdown, `currents.md`;
the moving suite: its tables, `moving.md`).
With `--video`, also one video per agent and scenario of its first seed's episode, its plan
drawn (`baselines.harness.video`: MP4 where moviepy is installed, else a GIF through Pillow),
and one of all the agents side by side, beside the figures and listed under each scenario's
`videos` in `metrics.json`.
Exits 1 if any name, file, episode or figure failed (each error is one line on stderr and in
`metrics.json`, naming the file, keyword, id, agent or policy); whatever finished is still
written. Bad arguments, and an `--out` that cannot be written,
exit 2 before anything runs.
"""

from __future__ import annotations

import argparse
import functools
import json
import math
import platform
import sys
import tempfile
import time
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

import fishenv
from baselines.harness import school, suites
from baselines.harness.cli import positive
from baselines.harness.episodes import run_episode
from baselines.harness.metrics import aggregate, episode_metrics
from baselines.harness.policies import AgentPolicy, Policy, SB3Policy, load_policy
from fishenv.agents import AGENTS

#: Short names of the paper's scenarios.
SCENARIOS = {
    "scurve": "fishenv/SCurve-v0",
    "cloverleaf": "fishenv/Cloverleaf-v0",
    "circle": "fishenv/CircleObstacles-v0",
}

#: The paper's own numbers (section 4), printed beside ours.
PAPER = {
    "fishenv/SCurve-v0": "paper: max tracking error PP 0.2046 m, NMPC < 0.1 m",
    "fishenv/Cloverleaf-v0": "paper: max tracking error PP 0.2633 m, NMPC 0.1088 m",
    "fishenv/CircleObstacles-v0": (
        "paper: max deviation DWA 1.547 m, NMPC 0.9035 m; min obstacle distance "
        "DWA 0.2836/0.5535/0.4932 m, NMPC 0.3729/0.3677/0.3891 m"
    ),
}


#: gymnasium.make's own arguments: in a scenario file they would set Gymnasium's wrappers,
#: not the scenario (a TimeLimit binds the Python policies' episodes, never the Rust ones).
MAKE_ARGUMENTS = {
    "max_episode_steps": "the scenario's step limit is `episode_steps`",
    "disable_env_checker": "the harness sets no wrappers",
    "render_mode": "the harness does not render",
}


def _seed(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = -1
    if not 0 <= value < 2**64:
        raise argparse.ArgumentTypeError(f"seeds must be integers in [0, 2**64), got {text!r}")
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


def _cause(exc: BaseException) -> str:
    """An exception as a line of the report: its type too, since user code may raise anything."""
    return f"{type(exc).__name__}: {exc}"


class EvaluationError(Exception):
    """A name, file or policy the evaluation cannot use."""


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
            raise EvaluationError(f"scenario file {spec}: {_cause(exc)}") from None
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
            raise EvaluationError(f"scenario file {spec}: {_cause(own)}") from None
    known = ", ".join([*SCENARIOS, *fishenv.ENV_IDS])
    raise EvaluationError(f"unknown scenario {spec!r}; use one of {known} or a .json file")


class Contestant:
    """A row of the tables: its name and the policy that plays each of its episodes."""

    def __init__(self, name: str, policy: Callable[[], Policy]):
        self.name, self.policy = name, policy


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
#: Each suite's agents when `--agents` is not given.
SUITE_AGENTS = {
    "paper": list(AGENTS),
    "currents": [*AGENTS, *CURRENT_VARIANTS],
    "moving": ["nmpc", "nmpc-static", "dwa", "dwa-static", "pp"],
}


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
        raise EvaluationError(f"agent {name!r}: {_cause(exc)}") from None
    return Contestant(name, lambda: AgentPolicy(cls(**keywords), name))


def _seed_matters(base: Scenario, seeds: list[int]) -> bool:
    """Whether `base` starts differently from one of `seeds` to another (a random track, random
    obstacles, drawn ranges, observation noise): what the reset shows of it."""

    def start(seed: int) -> list[Any]:
        env = base.make()
        obs, info = env.reset(seed=seed)
        core = env.unwrapped.core
        return [obs, core.state, core.path_positions(), core.obstacles(), info.get("water")]

    first = start(seeds[0])
    return any(
        not all(np.array_equal(a, b) for a, b in zip(first, start(seed), strict=True))
        for seed in seeds[1:]
    )


def currents_scenarios(
    base: Scenario, seeds: list[int], speeds: list[float], n_directions: int
) -> list[Scenario]:
    """The currents suite's cases on `base` (`suites.currents_cases`), its path drawn from the
    first seed (a random track's) for the vortex's placement. A case whose water the seed does
    not change runs the first seed only, unless the base itself depends on the seed."""
    env = base.make()
    env.reset(seed=seeds[0])
    core = env.unwrapped.core
    seeded = _seed_matters(base, seeds)
    cases = suites.currents_cases(
        base.label, core.path_positions(), core.config()["speed"], speeds, n_directions
    )
    return [
        Scenario(
            c.label,
            base.env_id,
            {**base.kwargs, **c.kwargs},
            case={**c.case, **c.extra},
            first_seed_only=not (c.seeded or seeded),
        )
        for c in cases
    ]


def moving_scenarios(seeds: list[int], names: list[str] | None = None) -> list[Scenario]:
    """The moving suite's cases (`suites.moving_cases`, those of `names` or all): an encounter
    drawn per seed runs every seed, and so does a registered id whose start depends on the
    seed (a random track); one that does not (`MovingObstacles-v0`) runs the first only."""
    scenarios = []
    for c in suites.moving_cases(seeds, names):
        scenario = Scenario(
            c.label, c.env_id, dict(c.kwargs), case={**c.case, **c.extra},
            seed_kwargs=c.seed_kwargs,
        )  # fmt: skip
        scenario.first_seed_only = not (c.seeded or _seed_matters(scenario, seeds))
        scenarios.append(scenario)
    return scenarios


def policy_contestant(spec: str) -> Contestant:
    """`module:callable` (`--policy`), a callable obs -> action, loaded once."""
    # Any failure importing the user's module is reported, naming it (an exit too).
    policy = load_policy(spec, "--policy", EvaluationError, (Exception, SystemExit))
    return Contestant(policy.name, lambda: policy)


#: SB3 algorithms `--sb3` loads, and the module of the policy class each one saves.
SB3_POLICY_MODULES = {
    "ppo": "stable_baselines3.common.policies",
    "a2c": "stable_baselines3.common.policies",
    "sac": "stable_baselines3.sac.policies",
    "td3": "stable_baselines3.td3.policies",
    "ddpg": "stable_baselines3.td3.policies",
}


def _sb3_algo(path: Path) -> tuple[str, str]:
    """(algorithm, how it was decided) for an SB3 model file: `config.json` beside it (as
    `baselines.learning.train` writes) if there is one, checked against the policy class in
    the file; otherwise the policy class alone. Raises `EvaluationError` naming what does not
    match."""
    label = f"--sb3 {path}"
    try:
        with zipfile.ZipFile(path) as archive:
            names = set(archive.namelist())
            data = json.loads(archive.read("data")) if "data" in names else None
    # A foreign zip fails in many ways: encrypted (RuntimeError), unknown compression, bad
    # UTF-8 or JSON (ValueError), JSON nested too deeply.
    except Exception as exc:  # noqa: BLE001
        raise EvaluationError(f"{label}: not a Stable-Baselines3 model file ({exc})") from None
    if "policy.pth" not in names or not isinstance(data, dict):
        raise EvaluationError(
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
            raise EvaluationError(
                f"{label}: {config_path} beside it has no readable 'algo' ({exc!r})"
            ) from None
        if not isinstance(algo, str) or algo not in SB3_POLICY_MODULES:
            raise EvaluationError(
                f"{label}: {config_path} says algo {algo!r}; --sb3 loads "
                f"{', '.join(SB3_POLICY_MODULES)}"
            )
        if SB3_POLICY_MODULES[algo] != module:
            holds = [a for a, m in SB3_POLICY_MODULES.items() if m == module] or [module]
            raise EvaluationError(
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
    raise EvaluationError(
        f"{label}: the file holds a policy of {module}; --sb3 loads "
        f"{', '.join(SB3_POLICY_MODULES)} models"
    )


def sb3_policy(path: str) -> SB3Policy:
    """The policy of a Stable-Baselines3 model file (PPO, A2C, SAC, TD3 or DDPG), acting
    deterministically.

    The algorithm comes from `config.json` beside the file (as `baselines.learning.train`
    writes it) or from the policy class saved in it. The model must observe fishenv's
    Box(29,) and act in its Box(-1, 1, (2,)); a mismatch, a file that is not an SB3 model, or
    an algorithm that does not match the file raises `EvaluationError` naming it. Sets torch
    to one thread for the process."""
    try:
        import stable_baselines3 as sb3
        import torch
    except ImportError:
        raise EvaluationError(
            f'--sb3 {path}: needs Stable-Baselines3: pip install "fishenv[sb3]"'
        ) from None
    # One observation per forward pass: torch's intra-op threads cost more than they give
    # (a SAC action took 7.5 ms with 2 threads, 0.5 ms with 1, on this 2-core machine).
    torch.set_num_threads(1)
    file = Path(path)
    if not file.is_file():
        raise EvaluationError(f"--sb3 {path}: no such file")
    algo, source = _sb3_algo(file)
    try:
        model = getattr(sb3, algo.upper()).load(file, device="cpu")
    except Exception as exc:  # noqa: BLE001 - any failure inside SB3's loader
        raise EvaluationError(
            f"--sb3 {path}: cannot load as {algo.upper()} (from {source}): "
            f"{type(exc).__name__}: {exc}"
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
            raise EvaluationError(
                f"--sb3 {path}: the model's {what} space is {theirs} (shape {shape}), "
                f"fishenv's is {ours} (shape {ours.shape})"
            )

    # "model.zip" (as baselines.learning.train names it) says nothing: name it after its
    # folder.
    name = file.parent.name if file.stem == "model" and file.parent.name else file.stem
    return SB3Policy(model, name)


def sb3_contestant(path: str) -> Contestant:
    """An SB3 model file (`--sb3`), loaded once."""
    policy = sb3_policy(path)
    return Contestant(policy.name, lambda: policy)


def _progress(total: int) -> Any:
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc="episodes", unit="ep", file=sys.stderr, leave=False)


def _jsonable(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return _jsonable(value.item())
    return value


def print_table(label: str, env_id: str, rows: dict[str, dict]) -> None:
    print(f"\n{label} ({env_id})")
    width = max([10, *map(len, rows)])
    header = (
        f"{'agent':{width}s} {'success':>7s} {'coll.':>5s} {'max e_ct':>8s} {'rms e_ct':>8s} "
        f"{'max e_ref':>9s} {'rms e_ref':>9s} {'max dev':>7s} {'min d_obs m (× radius)':>30s} "
        f"{'viol.':>5s} {'effort':>7s} {'steps':>6s} {'t med µs':>8s} {'t p99 µs':>8s}"
    )
    print(header)
    for name, a in rows.items():
        obstacles = " ".join(
            f"{d:.3f}({r:.2f})"
            for d, r in zip(
                a["min_obstacle_distance_m"], a["min_obstacle_distance_radii"], strict=True
            )
        )
        print(
            f"{name:{width}s} {a['success_rate']:7.2f} {a['collisions']:5d} "
            f"{a['max_cross_track_m']:8.4f} {a['rms_cross_track_m']:8.4f} "
            f"{a['max_tracking_m']:9.4f} {a['rms_tracking_m']:9.4f} {a['max_deviation_m']:7.4f} "
            f"{obstacles or '-':>30s} {a['safety_violations']:5d} {a['control_effort']:7.2f} "
            f"{a['steps']:6.0f} {a['step_time_median_us']:8.1f} {a['step_time_p99_us']:8.1f}"
        )
    if env_id in PAPER:
        print(PAPER[env_id])


def print_currents_table(summary: dict[str, dict[str, dict[str, Any]]], groups: list[str]) -> None:
    """One pivot per base scenario: agent × current → max cross-track error in m, the mean
    over the group's episodes (directions or seeds) / the worst, and the goals reached out of
    the episodes where not all did."""
    for base, agents in summary.items():
        print(
            f"\n{base} under currents: max e_ct (m), mean/worst over directions (turbulence: "
            "seeds); goals/episodes where not all"
        )
        print(f"{'agent':17s} " + " ".join(f"{g:>17s}" for g in groups))
        for agent, cells in agents.items():
            row = [f"{suites.cell_text(cells.get(g), markdown=False):>17s}" for g in groups]
            print(f"{agent:17s} " + " ".join(row))


def print_moving_table(title: str, agents: dict[str, dict[str, Any]]) -> None:
    """One case of the moving suite (`suites.moving_summary`'s): a row per agent."""
    headers = ["agent", *(h for h, _, _ in suites.MOVING_COLUMNS)]
    rows = suites.moving_rows(agents)
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(headers)]
    print(f"\n{title}")
    for row in [headers, *rows]:
        print(" ".join(c.ljust(w) if i == 0 else c.rjust(w) for i, (c, w) in
                       enumerate(zip(row, widths, strict=True))))  # fmt: skip


def _non_negative_speed(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0 <= value < math.inf:
        raise argparse.ArgumentTypeError(f"must be finite numbers >= 0 (m/s), got {text!r}")
    return value


def run_school_suite(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """`--suite school` (`baselines.harness.school`): its own cases and agents."""
    for flag, value in (
        ("--scenarios", args.scenarios),
        ("--directions", args.directions),
        ("--current-speeds", args.current_speeds),
        ("--policy", args.policy or None),
        ("--sb3", args.sb3 or None),
        ("--video", args.video or None),
    ):
        if value is not None:
            parser.error(f"{flag}: not with --suite school")
    wrong = [c for c in args.cases or [] if c not in school.CASES]
    if wrong:
        parser.error(
            f"--cases {' '.join(wrong)}: not cases of --suite school ({' '.join(school.CASES)})"
        )
    agents = args.agents or list(school.AGENTS)
    unknown = [a for a in agents if a not in school.AGENTS]
    if unknown:
        parser.error(
            f"--agents {' '.join(unknown)}: the school suite runs {' '.join(school.AGENTS)}"
        )
    if not args.seeds:
        parser.error("--seeds: nothing to evaluate")
    out = Path(args.out)
    if problem := _unwritable(out):
        parser.exit(
            2,
            f"{parser.prog}: error: --out {args.out}: cannot write metrics.json there "
            f"({problem})\n",
        )
    report = school.run_suite(out, args.seeds, args.cases, agents, not args.no_plots)
    print(f"wrote {out / 'metrics.json'}")
    return 0 if report["cases"] else 1


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.evaluate", description=__doc__.splitlines()[0]
    )
    parser.add_argument(
        "--agents", nargs="*", default=None, help=f"{', '.join(AGENT_NAMES)} (default: "
        + "; ".join(f"{suite}: {' '.join(names)}" for suite, names in SUITE_AGENTS.items())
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
        "--suite", choices=("paper", "currents", "moving", "school"), default="paper",
        help="paper: the scenarios as they are; currents: under currents, a vortex, turbulence; "
        "moving: moving obstacles (its own cases); school: 3, 5 and 8 fish in formation "
        "under distributed NMPC and DWA (its own cases)",
    )  # fmt: skip
    parser.add_argument(
        "--cases", nargs="+", choices=[*suites.MOVING_CASES, *school.CASES], default=None,
        metavar="CASE", help=f"moving suite: which cases (default: "
        f"{' '.join(suites.MOVING_CASES)}); school suite: {' '.join(school.CASES)}",
    )  # fmt: skip
    parser.add_argument(
        "--directions", type=positive, default=None,
        help=f"currents suite: directions of each uniform current (default {suites.DIRECTIONS})",
    )  # fmt: skip
    parser.add_argument(
        "--current-speeds", nargs="+", type=_non_negative_speed, default=None,
        help="currents suite: uniform current speeds in m/s (default "
        f"{' '.join(f'{s:g}' for s in suites.CURRENT_SPEEDS)})",
    )  # fmt: skip
    args = parser.parse_args(argv)
    if args.suite == "school":
        return run_school_suite(parser, args)
    currents, moving = args.suite == "currents", args.suite == "moving"
    for flag, value, suite in (
        ("--directions", args.directions, "currents"),
        ("--current-speeds", args.current_speeds, "currents"),
        ("--cases", args.cases, "moving"),
    ):
        if value is not None and args.suite != suite:
            parser.error(f"{flag}: only with --suite {suite}")
    if moving and any(c not in suites.MOVING_CASES for c in args.cases or []):
        parser.error(f"--cases: the moving suite's are {' '.join(suites.MOVING_CASES)}")
    if moving and args.scenarios is not None:
        parser.error("--scenarios: not with --suite moving, which has its own cases (--cases)")
    if args.scenarios is None:
        args.scenarios = [] if moving else list(SCENARIOS)
    if args.agents is None:
        args.agents = list(SUITE_AGENTS[args.suite])
    speeds = sorted(set(args.current_speeds or suites.CURRENT_SPEEDS))
    n_directions = args.directions or suites.DIRECTIONS
    if args.video:
        from baselines.harness import video

        if video.available_format() is None:  # now, one line, before anything runs
            parser.exit(2, f"{parser.prog}: error: {video.missing_writer()}\n")
    out = Path(args.out)
    if problem := _unwritable(out):  # now, not after an evaluation it would lose
        message = f"--out {args.out}: cannot write metrics.json there ({problem})"
        parser.exit(2, f"{parser.prog}: error: {message}\n")  # one line, argparse's code

    errors: list[str] = []

    def fail(message: str) -> None:
        errors.append(message)
        print(f"error: {message}", file=sys.stderr)

    contestants: list[Contestant] = []
    for make_contestant, specs in (
        (agent_contestant, args.agents),
        (policy_contestant, args.policy),
        (sb3_contestant, args.sb3),
    ):
        for spec in specs:
            try:
                contestants.append(make_contestant(spec))
            except EvaluationError as exc:
                fail(str(exc))
    scenarios: list[Scenario] = []
    if moving and args.seeds:
        try:
            scenarios += moving_scenarios(args.seeds, args.cases)
        except Exception as exc:  # noqa: BLE001 - an encounter this build's env refuses
            fail(f"the moving suite's cases: {_cause(exc)}")
    for spec in args.scenarios:
        try:
            base = resolve_scenario(spec)
            if currents and args.seeds:
                scenarios += currents_scenarios(base, args.seeds, speeds, n_directions)
            else:
                scenarios.append(base)
        except EvaluationError as exc:
            fail(str(exc))
        except Exception as exc:  # noqa: BLE001 - a base whose keywords the water's contradict
            fail(f"currents on {spec}: {_cause(exc)}")
    # metrics.json and the figures are keyed by label: two files of one name must not collide.
    used: set[str] = set()
    for scenario in scenarios:
        label, count = scenario.label, 1
        while scenario.label in used:
            count += 1
            scenario.label = f"{label}-{count}"
        used.add(scenario.label)
    if not contestants and not errors:
        fail("nothing to evaluate: --agents, --policy and --sb3 are all empty")
    if not args.seeds:
        fail("nothing to evaluate: --seeds is empty")

    report: dict[str, Any] = {
        "fishenv_version": fishenv.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
        "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        "seeds": args.seeds,
        "suite": args.suite,
        "scenarios": {},
        "errors": errors,
    }

    def seeds_of(scenario: Scenario) -> list[int]:
        return args.seeds[:1] if scenario.first_seed_only else args.seeds

    # The currents figures' cases (a trajectory figure each), filled in as they are run.
    shown: dict[str, dict[str, Any]] = {}
    if currents and not args.no_plots:
        cases = [{"label": s.label, **s.case} for s in scenarios if s.case is not None]
        shown = {label: {"records": {}} for label in suites.figure_cases(cases)}

    titles: dict[str, str] = {}  # the moving suite's tables' titles, by label
    progress = _progress(sum(len(seeds_of(s)) for s in scenarios) * len(contestants))
    started = time.perf_counter()
    for scenario in scenarios if args.seeds else []:
        seeds = seeds_of(scenario)
        # Not reset: a seed whose reset fails (a random track) is that seed's episodes' error.
        core = scenario.make().unwrapped.core
        entry: dict[str, Any] = {
            "id": scenario.env_id,
            "preset": core.preset,
            # The complete configuration: `gymnasium.make(id, **config)` rebuilds this env.
            "config": core.config(),
            # The keywords given to gymnasium.make (a suite's case: its water too).
            "kwargs": scenario.kwargs,
            "agents": {},
        }
        if scenario.case is not None:
            entry["case"], entry["seeds"] = scenario.case, seeds
        if scenario.seed_kwargs:  # each seed's own keywords (its encounter)
            entry["seed_kwargs"] = {seed: scenario.seed_kwargs[seed] for seed in seeds}
        first_records: dict[str, dict] = {}
        tables: dict[str, dict] = {}
        for contestant in contestants:
            rows = []
            for seed in seeds:
                try:
                    env = scenario.make(seed)
                    record = run_episode(env, contestant.policy(), seed)
                    obstacles = env.unwrapped.core.obstacles()
                    m = episode_metrics(record, obstacles, core.max_acceleration, core.dt)
                    rows.append({"seed": seed, **m})
                    if seed == seeds[0]:  # the figures show the first seed's track
                        first_records.setdefault(contestant.name, record)
                        if scenario.label in shown:
                            shown[scenario.label]["records"][contestant.name] = record
                # SystemExit too: a user's policy must not end the evaluation, nor exit 0.
                except (Exception, SystemExit) as exc:  # noqa: BLE001 - report, go on
                    fail(f"{contestant.name} on {scenario.label} (seed {seed}): {_cause(exc)}")
                if progress is not None:
                    progress.update(1)
            if rows:
                tables[contestant.name] = aggregate(rows)
                entry["agents"][contestant.name] = {
                    "aggregate": tables[contestant.name],
                    "episodes": rows,
                }
        report["scenarios"][scenario.label] = entry
        if scenario.label in shown:
            env = scenario.make()
            env.reset(seed=seeds[0])
            shown[scenario.label].update(
                path=env.unwrapped.core.path_positions(),
                obstacles=env.unwrapped.core.obstacles(),
                safety=core.safety_distance,
                current=scenario.kwargs["current"],
                title="trajectories over the current",
            )
        if tables and args.suite == "paper":  # the currents suite: one pivot per base, below
            print_table(scenario.label, scenario.env_id, tables)
        if tables and moving:
            titles[scenario.label] = f"{scenario.label} ({scenario.env_id}; seeds " + (
                ", ".join(str(seed) for seed in seeds) + ")"
            )
            cases = suites.moving_summary({scenario.label: entry["agents"]})
            print_moving_table(titles[scenario.label], cases[scenario.label])
        if first_records and not args.no_plots and args.suite in ("paper", "moving"):
            try:
                from baselines.harness import plots

                # The first seed's env: a case drawn per seed shows that seed's obstacles.
                env = scenario.make(seeds[0])
                env.reset(seed=seeds[0])
                scene = out, scenario.label, env.unwrapped.core.path_positions()
                scene += (env.unwrapped.core.obstacles(), core.safety_distance)
                if moving:
                    body = entry["config"]["body_radius"]
                    figures = plots.moving_figures(*scene, body, first_records)
                else:
                    figures = plots.scenario_figures(*scene, first_records)
                entry["figures"] = [str(f) for f in figures]
            except Exception as exc:  # noqa: BLE001 - no matplotlib, a file in the way
                fail(f"figures of {scenario.label}: {_cause(exc)}")
        if first_records and args.video:
            try:
                from baselines.harness import video

                # The first seed's episode of each that ran, filmed through env.step.
                policies = {c.name: c.policy() for c in contestants if c.name in first_records}
                make = functools.partial(scenario.make, seeds[0])
                files = video.episode_videos(out, scenario.label, make, policies, seeds[0])
                entry["videos"] = [str(f) for f in files]
            except Exception as exc:  # noqa: BLE001 - a writer's failure, a file in the way
                fail(f"videos of {scenario.label}: {_cause(exc)}")
    if progress is not None:
        progress.close()
    if currents:
        cases = [{"label": s.label, **s.case} for s in scenarios if s.case is not None]
        results = {label: e["agents"] for label, e in report["scenarios"].items()}
        summary = suites.currents_summary(cases, results)
        groups = [f"uniform-{suites.speed_text(v)}" for v in speeds] + ["vortex", "turbulence"]
        report["currents"] = {"speeds": speeds, "directions": n_directions, "summary": summary}
        print_currents_table(summary, groups)
        if summary:  # the tables docs/results.md shows
            (out / "currents.md").write_text(suites.summary_markdown(summary, groups))
        if summary and not args.no_plots:
            try:
                from baselines.harness.plots import currents_figures

                drawn = {label: item for label, item in shown.items() if item["records"]}
                figures = currents_figures(out, summary, speeds, drawn)
                report["currents"]["figures"] = [str(f) for f in figures]
            except Exception as exc:  # noqa: BLE001 - no matplotlib, a file in the way
                fail(f"figures of the currents suite: {_cause(exc)}")
    if moving:
        results = {label: e["agents"] for label, e in report["scenarios"].items()}
        summary = suites.moving_summary(results)
        report["moving"] = {"summary": summary}
        if summary:  # the tables docs/results.md shows
            (out / "moving.md").write_text(suites.moving_markdown(summary, titles))
    report["elapsed_s"] = time.perf_counter() - started
    (out / "metrics.json").write_text(json.dumps(_jsonable(report), indent=2, allow_nan=False))
    print(f"\nwrote {out / 'metrics.json'} ({report['elapsed_s']:.1f} s)")
    if errors:
        print(f"{len(errors)} error(s); see above", file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
