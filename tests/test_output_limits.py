"""What the outputs are bounded by: a large overlay drawn where it projects and nowhere else
(its drawing bounded by the pixels it covers: the Rust unit tests count them; the timings are
`python -m baselines.bench.overlay`'s), `--video` files that distinct labels never share, and
every count option of `python -m baselines.evaluate` bounded (exit 2, one line)."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from baselines import evaluate
from baselines.harness import video
from baselines.harness.policies import AgentPolicy
from baselines.harness.suites.currents import MAX_UNIFORM_CASES
from fishenv.agents import PurePursuit

PLAN = (150, 20, 200)
CANDIDATE = (234, 216, 244)


# ----------------------------------------------------------------------------- overlays


def _scene(size):
    env = gym.make("fishenv/CircleObstacles-v0")
    env.reset(seed=0)
    core = env.unwrapped.core
    origin, unit = core.world_to_pixel(np.array([[0.0, 0.0], [1.0, 1.0]]), size, size)
    to_world = lambda px: (px - origin) / (unit - origin)  # noqa: E731
    return core, to_world


def _changed(frame, plain):
    rows, cols = np.nonzero(np.any(frame != plain, axis=-1))
    return np.stack([cols + 0.5, rows + 0.5], axis=1)


def test_a_100000_point_plan_is_drawn_on_its_polyline_and_nowhere_else():
    size = 480
    core, to_world = _scene(size)
    # A circle of radius 150 px round the frame's centre, then a line on from its end out of
    # the frame, far beyond it: 100,000 points, the overlay's cap.
    angles = np.linspace(0.0, 2 * np.pi, 90_000)
    circle = 240.0 + 150.0 * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    out = np.linspace([390.0, 240.0], [390.0, 5240.0], 10_000)
    pixels = np.concatenate([circle, out])
    plan = to_world(pixels)
    frame, plain = core.render(size, size, {"plans": [plan]}), core.render(size, size)
    # Each vertex in the frame is the plan's colour, except under the fish and the reference
    # point drawn again on top.
    fish = core.world_to_pixel(core.state[None, 3:5], size, size)[0]
    ref = core.world_to_pixel(np.array([core.reference(core.time)[:2]]), size, size)[0]
    inside = np.all((pixels >= 0) & (pixels < size), axis=1)
    clear = (np.hypot(*(pixels - fish).T) > 8) & (np.hypot(*(pixels - ref).T) > 6) & inside
    cols, rows = np.floor(pixels[clear]).astype(int).T
    assert np.all(frame[rows, cols] == PLAN)
    # Every pixel the overlay changed lies within a dot's radius (2.5 px) of the circle or of
    # the line out; the line's pixels up to the frame's edge are drawn.
    centre = _changed(frame, plain)
    to_circle = np.abs(np.hypot(*(centre - 240.0).T) - 150.0)
    to_line = np.where(centre[:, 1] >= 240.0, np.abs(centre[:, 0] - 390.0), np.inf)
    near_fish = np.hypot(*(centre - fish).T) <= 8
    assert np.all((np.minimum(to_circle, to_line) <= 2.6) | near_fish)
    assert np.all(frame[245:480, 389:391] == PLAN)


def test_long_candidate_chords_across_the_frame_stay_inside_their_circle():
    size = 480
    core, to_world = _scene(size)
    # 20,000 chords of a circle of radius 200 px: each segment crosses much of the frame.
    k = np.arange(20_000)
    angles = k * 2.399963  # the golden angle: every chord long, in every direction
    pixels = 240.0 + 200.0 * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    overlay = {"candidates": [to_world(pixels)]}
    frame, plain = core.render(size, size, overlay), core.render(size, size)
    centre = _changed(frame, plain)
    fish = core.world_to_pixel(core.state[None, 3:5], size, size)[0]
    # Each chord spans 137.5°, so all are tangent to a circle of radius 200 cos(68.75°) =
    # 72.4 px: they cover the band between it and their own circle, and nothing else.
    radius = np.hypot(*(centre - 240.0).T)
    off = (radius > 200.0 + 0.51) | (radius < 72.4 - 0.51)
    assert not np.any(off & (np.hypot(*(centre - fish).T) > 8))
    rows, cols = np.mgrid[0:size, 0:size]
    band = (np.hypot(cols + 0.5 - 240, rows + 0.5 - 240) - 136.0) ** 2 < 60.0**2
    assert np.mean(np.all(frame[band] == CANDIDATE, axis=-1)) > 0.95


# ----------------------------------------------------------------------------- video names


def test_video_file_stems_keep_distinct_labels_apart():
    taken: set[str] = set()
    labels = ["scurve/uniform-0.1@0.00", "scurve/uniform-0.1@0.10", "a b", "a_b", "a.b", "A_B"]
    stems = [video.file_stem(label, taken) for label in labels]
    assert stems == [
        "scurve_uniform-0_1_0_00",
        "scurve_uniform-0_1_0_10",
        "a_b",
        "a_b-2",
        "a_b-3",
        "A_B-4",
    ]
    assert video.file_stem("", taken) == "_" and len(video.file_stem("x" * 999, taken)) == 120


def test_write_video_keeps_every_dot_of_its_name(tmp_path):
    pytest.importorskip("PIL")
    frames = [np.zeros((16, 16, 3), np.uint8)] * 2
    assert video.write_video(tmp_path / "u-0.1@0.00", frames, 10, "gif").name == "u-0.1@0.00.gif"
    assert video.write_video(tmp_path / "x.gif", frames, 10, "gif").name == "x.gif"
    assert video.write_video(tmp_path / "y.MP4", frames, 10, "gif").name == "y.gif"


def test_episode_videos_of_labels_with_dots_slashes_and_spaces_never_collide(tmp_path):
    pytest.importorskip("PIL")
    make = lambda: gym.make("fishenv/CircleObstacles-v0", episode_steps=4)  # noqa: E731
    policies = {n: AgentPolicy(PurePursuit(), n) for n in ("pp", "p.p", "p p")}
    taken: set[str] = set()
    written = []
    for label in ["c/uniform-0.1@0.00", "c/uniform-0.1@0.10", "c uniform-0.1@0.00"]:
        written += video.episode_videos(tmp_path, label, make, policies, 0, "gif", 32, taken)
    assert len(written) == 12 and len(set(written)) == 12
    assert all(f.parent == tmp_path and f.is_file() and f.suffix == ".gif" for f in written)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(f.name for f in written)


def test_evaluate_currents_video_writes_one_file_per_agent_and_case(tmp_path, monkeypatch):
    pytest.importorskip("PIL")
    real = video._importable
    monkeypatch.setattr(video, "_importable", lambda m: m != "moviepy" and real(m))
    course = tmp_path / "course.json"
    course.write_text(json.dumps({"id": "fishenv/CircleObstacles-v0", "episode_steps": 6}))
    out = tmp_path / "out"
    args = ["--suite", "currents", "--scenarios", str(course), "--agents", "pp", "dwa"]
    args += ["--directions", "2", "--current-speeds", "0.1", "--no-plots", "--video"]
    assert evaluate.main([*args, "--out", str(out)]) == 0
    report = json.loads((out / "metrics.json").read_text())
    labels = list(report["scenarios"])
    assert "course/uniform-0.1@0.00" in labels and len(labels) == 4
    files = [f for entry in report["scenarios"].values() for f in entry["videos"]]
    assert len(files) == 3 * len(labels) and len(set(files)) == len(files)
    assert all(Path(f).is_file() and Path(f).parent == out for f in files)
    assert sorted(p.name for p in out.glob("*.gif")) == sorted(Path(f).name for f in files)


# ----------------------------------------------------------------------------- count options


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--suite", "currents", "--directions", "100000000"],
         "argument --directions: must be an integer in [1, 360], got '100000000'"),
        (["--suite", "currents", "--directions", "361"], "[1, 360], got '361'"),
        (["--suite", "currents", "--directions", "360", "--current-speeds", "0.1", "0.2", "0.3"],
         f"--directions x --current-speeds: at most {MAX_UNIFORM_CASES} uniform currents per "
         "scenario, got 1080"),
        (["--seeds", *map(str, range(1001))], "--seeds: at most 1000 values, got 1001"),
        (["--agents", *["pp"] * 33], "--agents: at most 32 values, got 33"),
        (["--scenarios", *["scurve"] * 33], "--scenarios: at most 32 values, got 33"),
        (["--suite", "moving", "--cases", *["head-on"] * 17], "--cases: at most 16 values, got 17"),
        (["--suite", "currents", "--current-speeds", *["0.1"] * 17],
         "--current-speeds: at most 16 values, got 17"),
        (["--policy", *["m:f"] * 17], "--policy: at most 16 values, got 17"),
        (["--sb3", *["x.zip"] * 17], "--sb3: at most 16 values, got 17"),
    ],
)  # fmt: skip
def test_every_count_option_is_bounded_and_refused_beyond_in_one_line(
    argv, message, tmp_path, capsys
):
    if argv[0] in ("--policy", "--sb3"):  # each value its own flag
        argv = [a for v in argv[1:] for a in (argv[0], v)]
    with pytest.raises(SystemExit) as exit_info:
        evaluate.main([*argv, "--out", str(tmp_path)])
    assert exit_info.value.code == 2
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert last.startswith("python -m baselines.evaluate: error: ") and last.endswith(message)
    assert not (tmp_path / "metrics.json").exists()
