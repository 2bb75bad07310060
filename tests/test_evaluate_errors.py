"""The evaluation CLI on bad input: every bad id, file, argument, policy or episode is one
named error (no traceback), the rest is still evaluated and `metrics.json` written, and the
exit code is non-zero (2 for arguments and `--out`, before anything runs; 1 otherwise).

Kept fast: PP only, on the circle (191 steps), without figures."""

from __future__ import annotations

import contextlib
import io
import json
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import fishenv
from baselines import evaluate

ROOT = Path(__file__).resolve().parents[1]


def run_cli(out: Path, *args: str) -> tuple[int, str, dict | None]:
    """(exit code, stderr, metrics.json or None) of the CLI run in this process; any exception
    other than SystemExit escapes and fails the test."""
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = evaluate.main(["--agents", "pp", "--no-plots", "--out", str(out), *args])
        except SystemExit as exc:
            code = exc.code
    metrics = out / "metrics.json"
    report = json.loads(metrics.read_text()) if metrics.is_file() else None
    return code, err.getvalue(), report


def error_lines(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith("error: ")]


def assert_circle_evaluated(report: dict | None) -> None:
    assert report is not None
    assert report["scenarios"]["circle"]["agents"]["pp"]["aggregate"]["episodes"] >= 1


def test_ids_that_are_not_fishenvs_are_named(tmp_path):
    (tmp_path / "cartpole.json").write_text('{"id": "CartPole-v1"}')
    (tmp_path / "number.json").write_text('{"id": 5, "speed": 0.4}')
    (tmp_path / "listed.json").write_text('{"id": ["fishenv/SCurve-v0"]}')
    files = [str(tmp_path / f) for f in ("cartpole.json", "number.json", "listed.json")]
    code, err, report = run_cli(tmp_path / "out", "--scenarios", "CartPole-v1", "circle", *files)
    assert code == 1 and "Traceback" not in err
    lines = error_lines(err)
    assert len(lines) == 4 and report["errors"] == [line[len("error: ") :] for line in lines]
    assert "error: CartPole-v1 is not a fishenv id; registered: fishenv/SCurve-v0" in err
    for file, shown in zip(files, ("CartPole-v1", "5", "['fishenv/SCurve-v0']"), strict=True):
        assert f"scenario file {file}: {shown} is not a fishenv id; registered: " in err
    assert set(report["scenarios"]) == {"circle"}
    assert_circle_evaluated(report)


def test_a_reset_that_fails_is_that_episodes_error(tmp_path):
    # Hardly any random track meets this turn limit: the core refuses the config at make (the
    # file is named); were a reset to fail instead, that episode would be: one named error.
    rt = tmp_path / "rt.json"
    rt.write_text(
        json.dumps({"id": "fishenv/RandomTrack-v0", "track_waypoints": 10, "track_max_turn": 3.14})
    )
    code, err, report = run_cli(
        tmp_path / "out", "--scenarios", str(rt), "circle", "--seeds", "0", "1"
    )
    assert code == 1 and "Traceback" not in err
    errors = " ".join(report["errors"])
    assert "`track_max_turn`" in errors
    assert "pp on rt (seed 1): ValueError" in errors or f"scenario file {rt}" in errors
    assert report["scenarios"]["circle"]["agents"]["pp"]["aggregate"]["episodes"] == 2


def test_a_scenario_whose_derived_step_limit_is_absurd_is_named_not_an_abort(tmp_path):
    # It used to reserve memory for 1.5e11 steps and die of SIGABRT without metrics.json.
    slow = tmp_path / "slow.json"
    slow.write_text(json.dumps({"waypoints": [[0, 0], [10000, 0]], "speed": 0.001, "dt": 1e-4}))
    code, err, report = run_cli(tmp_path / "out", "--scenarios", str(slow), "circle")
    assert code == 1 and "Traceback" not in err
    errors = " ".join(report["errors"])
    assert str(slow) in errors and "`episode_steps`" in errors and "`speed`" in errors
    assert_circle_evaluated(report)


CONTENTS: dict[str, tuple[bytes | None, str]] = {
    # name: (file content, what the error says besides the file's path)
    "deep.json": (b"[" * 100_000 + b"]" * 100_000, "RecursionError"),
    "deep_keyword.json": (b'{"waypoints": ' + b"[" * 500 + b"]" * 500 + b"}", "`waypoints"),
    "latin1.json": (b'{"speed": 0.4, "note": "caf\xe9"}', "UnicodeDecodeError"),
    "empty.json": (b"", "JSONDecodeError"),
    "broken.json": (b"{not json", "JSONDecodeError"),
    "list.json": (b'[{"speed": 0.4}]', "must hold a JSON object of keywords, not list"),
    "string.json": (b'"speed"', "must hold a JSON object of keywords, not str"),
    "null.json": (b"null", "must hold a JSON object of keywords, not NoneType"),
    "huge_int.json": (b'{"speed": ' + b"9" * 5000 + b"}", "ValueError"),
    "typo.json": (b'{"sped": 0.4}', "`sped`"),
    "wrong_type.json": (b'{"speed": "fast"}', "TypeError: `speed`"),
    "nan.json": (b'{"speed": NaN}', "`speed`"),
    "time_limit.json": (b'{"max_episode_steps": 5}', "`max_episode_steps` is an argument"),
    "render.json": (b'{"render_mode": 3}', "`render_mode` is an argument of gymnasium.make"),
    "missing.json": (None, "No such file"),
    "folder.json": (None, "Is a directory"),
}


def test_every_scenario_file_error_names_the_file(tmp_path):
    for name, (content, _) in CONTENTS.items():
        if content is not None:
            (tmp_path / name).write_bytes(content)
    (tmp_path / "folder.json").mkdir()
    files = [str(tmp_path / name) for name in CONTENTS]
    code, err, report = run_cli(tmp_path / "out", "--scenarios", *files, "circle")
    assert code == 1 and "Traceback" not in err
    lines = error_lines(err)
    assert len(lines) == len(CONTENTS) == len(report["errors"])
    for file, (_, says) in zip(files, CONTENTS.values(), strict=True):
        (line,) = [line for line in lines if line.startswith(f"error: scenario file {file}: ")]
        assert says in line, line
        assert len(line) < 1000, "gym.make's copy of every keyword is left out"
    assert set(report["scenarios"]) == {"circle"}
    assert_circle_evaluated(report)


def _unwritable_out(tmp_path: Path, case: str) -> Path:
    (tmp_path / "a_file").write_text("x")
    if case == "an existing file":
        return tmp_path / "a_file"
    if case == "under a file":
        return tmp_path / "a_file" / "results"
    if case == "metrics.json a folder":
        (tmp_path / "results" / "metrics.json").mkdir(parents=True)
        return tmp_path / "results"
    (tmp_path / "read_only").mkdir(mode=0o555)
    return tmp_path / "read_only"


@pytest.mark.parametrize(
    "case",
    [
        "an existing file",
        "under a file",
        "metrics.json a folder",
        pytest.param(
            "a folder without write permission",
            marks=pytest.mark.skipif(os.geteuid() == 0, reason="root writes anywhere"),
        ),
    ],
)
def test_an_unwritable_out_exits_2_before_anything_runs(tmp_path, case):
    out = _unwritable_out(tmp_path, case)
    code, err, _ = run_cli(out, "--scenarios", "circle")
    assert code == 2
    (line,) = err.splitlines()
    assert line.startswith("python -m baselines.evaluate: error: ")
    assert f"--out {out}: cannot write metrics.json there" in line


@pytest.mark.parametrize("seeds", [["abc"], ["1.5"], ["-1"], [str(2**64)], [""], ["0", "x"]])
def test_bad_seeds_exit_2_naming_the_argument(tmp_path, seeds):
    code, err, report = run_cli(tmp_path / "out", "--scenarios", "circle", "--seeds", *seeds)
    assert code == 2 and report is None
    assert "argument --seeds: seeds must be integers in [0, 2**64), got " in err


POLICIES = """\
import sys
import zipfile
import numpy as np

def boom(obs):
    raise ZeroDivisionError("no speed to divide by")

def silent(obs):
    raise RuntimeError()

def leaves(obs):
    sys.exit(0)

def infinite(obs):
    return np.array([np.inf, 0.0], dtype=np.float32)

def words(obs):
    return "ab"

def forever(obs):
    return forever(obs)

not_callable = 3
"""


def test_policy_failures_are_named_and_the_rest_evaluated(tmp_path, monkeypatch):
    (tmp_path / "user_policies.py").write_text(POLICIES)
    (tmp_path / "exits_on_import.py").write_text("import sys\nsys.exit(0)\n")
    (tmp_path / "bad_syntax.py").write_text("def f(:\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    specs = {
        "user_policies:boom": "boom on circle (seed 0): ZeroDivisionError: no speed",
        "user_policies:silent": "silent on circle (seed 0): RuntimeError",
        "user_policies:leaves": "leaves on circle (seed 0): SystemExit: 0",
        "user_policies:infinite": "infinite on circle (seed 0): ValueError: invalid `action`",
        "user_policies:words": "words on circle (seed 0): ValueError: invalid `action`",
        "user_policies:forever": "forever on circle (seed 0): RecursionError",
        "user_policies:not_callable": "--policy 'user_policies:not_callable': not_callable is",
        "user_policies:missing": "--policy 'user_policies:missing': AttributeError",
        "exits_on_import:f": "--policy 'exits_on_import:f': SystemExit: 0",
        "bad_syntax:f": "--policy 'bad_syntax:f': SyntaxError",
        "no_such_module:f": "--policy 'no_such_module:f': ModuleNotFoundError",
        "no_colon": "--policy 'no_colon': expected module:callable",
    }
    policies = [arg for spec in specs for arg in ("--policy", spec)]
    code, err, report = run_cli(
        tmp_path / "out", "--scenarios", "circle", "--agents", "pp", "nope", *policies
    )
    assert code == 1 and "Traceback" not in err
    assert len(report["errors"]) == len(specs) + 1
    assert "error: unknown agent 'nope'; use one of nmpc, pp, dwa" in err
    for says in specs.values():
        assert f"error: {says}" in err, says
    assert set(report["scenarios"]["circle"]["agents"]) == {"pp"}
    assert_circle_evaluated(report)


def test_the_command_prints_no_traceback(tmp_path):
    """The real command line: stderr as a user sees it."""
    (tmp_path / "cartpole.json").write_text('{"id": "CartPole-v1"}')
    (tmp_path / "deep.json").write_text("[" * 100_000)
    (tmp_path / "a_file").write_text("x")
    command = [sys.executable, "-m", "baselines.evaluate", "--agents", "pp", "--no-plots"]
    bad_files = [str(tmp_path / "cartpole.json"), str(tmp_path / "deep.json")]
    runs = [
        (["--scenarios", "CartPole-v1", *bad_files, "circle", "--out", str(tmp_path)], 1),
        (["--scenarios", "circle", "--out", str(tmp_path / "a_file" / "out")], 2),
    ]
    for args, expected in runs:
        done = subprocess.run(
            [*command, *args], cwd=ROOT, capture_output=True, text=True, timeout=60
        )
        assert done.returncode == expected, done.stderr
        assert "Traceback" not in done.stderr
    assert done.stderr.count("\n") == 1 and "error: --out " in done.stderr
    report = json.loads((tmp_path / "metrics.json").read_text())
    assert len(report["errors"]) == 3
    assert_circle_evaluated(report)


_json = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner),
    max_leaves=12,
)
_file_content = st.one_of(
    _json.map(lambda value: json.dumps(value).encode()),
    # Real keywords, with values that cannot make an episode long (as a `speed` or `dt` could).
    st.dictionaries(
        st.sampled_from(["id", "closed", "integrator", "obstacles"]),
        st.sampled_from(list(fishenv.ENV_IDS)) | _json,
    ).map(lambda value: json.dumps(value).encode()),
    st.binary(max_size=64),
    st.integers(1, 5000).map(lambda depth: b'{"a": ' * depth),
)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(content=_file_content)
def test_any_scenario_file_is_evaluated_or_named(tmp_path, content):
    file = tmp_path / "scenario.json"
    file.write_bytes(content)
    out = tmp_path / "out"
    (out / "metrics.json").unlink(missing_ok=True)
    code, err, report = run_cli(out, "--scenarios", str(file))
    assert report is not None and "Traceback" not in err
    if code == 0:  # a scenario after all ({} is the default track)
        assert report["errors"] == [] and set(report["scenarios"]) == {"scenario"}
    else:  # the file, or its episode (a random track that could not be drawn)
        assert code == 1
        (line,) = error_lines(err)
        named = (f"error: scenario file {file}: ", "error: pp on scenario (seed 0): ")
        assert line.startswith(named), line


def test_malformed_sb3_files_are_named(tmp_path):
    pytest.importorskip("stable_baselines3")
    for folder, data, config in [
        ("list", "[1, 2]", None),
        ("broken", "{bad", None),
        ("odd_algo", json.dumps({"policy_class": 3}), {"algo": ["ppo"]}),
    ]:
        (tmp_path / folder).mkdir()
        with zipfile.ZipFile(tmp_path / folder / "model.zip", "w") as archive:
            archive.writestr("data", data)
            archive.writestr("policy.pth", "")
        if config is not None:
            (tmp_path / folder / "config.json").write_text(json.dumps(config))
    files = [str(tmp_path / folder / "model.zip") for folder in ("list", "broken", "odd_algo")]
    code, err, report = run_cli(
        tmp_path / "out", "--scenarios", "circle", *(a for f in files for a in ("--sb3", f))
    )
    assert code == 1 and len(report["errors"]) == 3
    for file in files:
        assert f"error: --sb3 {file}: " in err
    assert "says algo ['ppo']" in err
    assert_circle_evaluated(report)
