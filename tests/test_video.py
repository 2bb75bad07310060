"""Videos and overlays: each agent's plan drawn by the Rust renderer where its points project,
frames without an overlay unchanged byte for byte, bad overlays refused naming the key,
`render()` and RecordVideo drawing an agent's plan, `--video` writing the files it lists in
metrics.json, the writers' fallback and the one-line message without one, and the README's
GIF."""

from __future__ import annotations

import copy
import hashlib
import json
import pickle
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import fishenv
from baselines import evaluate
from baselines.harness import video
from fishenv.agents import DWA, MLP, NMPC, PurePursuit
from tests._harness import read_metrics

# The renderer's colours (rust/src/env/render.rs).
PLAN = (150, 20, 200)
CANDIDATE = (234, 216, 244)
FISH = (220, 40, 40)
OBSTACLE = (60, 60, 60)
REFERENCE = (40, 170, 80)


def _drive(env, agent, steps):
    """`steps` acts and steps of `agent` on `env` (after a reset with seed 3)."""
    env.reset(seed=3)
    agent.reset(env)
    for _ in range(steps):
        env.step(agent.act(env))


def _colour(frame, pixels):
    """The colours of `frame` at the fractional pixel coordinates `pixels` ((N, 2): column,
    row)."""
    cols, rows = np.floor(pixels).astype(int).T
    return frame[rows, cols]


# ----------------------------------------------------------------------------- the overlay


def test_nmpc_horizon_pixels_are_where_the_predicted_positions_project():
    env = gym.make("fishenv/CircleObstacles-v0")
    core = env.unwrapped.core
    agent = NMPC()
    env.reset(seed=0)
    agent.reset(env)
    size, checked, near = 1200, 0, 0
    for step in range(160):
        action = agent.act(env)
        if step % 8 == 7:
            overlay = agent.overlay()
            predicted = agent.predicted_trajectory[:, 3:5]
            np.testing.assert_array_equal(overlay["plans"][0], predicted)
            assert len(predicted) == 11  # p_0 … p_Np, Np = 10 among obstacles
            frame = core.render(size, size, overlay)
            plain = core.render(size, size)
            # The transform is the renderer's: the fish's and the obstacles' own pixels.
            fish = core.world_to_pixel(core.state[None, 3:5], size, size)
            assert tuple(_colour(plain, fish)[0]) == FISH
            obstacles = core.obstacles()
            centres = core.world_to_pixel(obstacles[:, :2], size, size)
            assert all(tuple(c) == OBSTACLE for c in _colour(frame, centres))
            # Each predicted position clear of the fish's disc and the reference point is
            # the plan's colour in the frame, and was not in the plain one.
            pixels = core.world_to_pixel(predicted, size, size)
            t = core.time
            ref = core.world_to_pixel(np.array([core.reference(t)[:2]]), size, size)
            clear = (np.hypot(*(pixels - fish).T) > 8.0) & (np.hypot(*(pixels - ref).T) > 6.0)
            drawn = _colour(frame, pixels[clear])
            assert np.all(drawn == PLAN), drawn
            assert not np.any(np.all(_colour(plain, pixels[clear]) == PLAN, axis=-1))
            checked += int(clear.sum())
            # Every pixel the overlay changed is on the plan (2 px line, 2.5 px dots), on a
            # constrained obstacle's ring (3 px outside its circle, 2 px wide) or the fish's
            # body drawn again over it; none elsewhere.
            rows, cols = np.nonzero(np.any(frame != plain, axis=-1))
            centre = np.stack([cols + 0.5, rows + 0.5], axis=1)
            scale = core.world_to_pixel(np.array([[1.0, 0.0]]), size, size)[0, 0]
            scale -= core.world_to_pixel(np.array([[0.0, 0.0]]), size, size)[0, 0]
            on = np.min(_distance_to_polyline(centre, pixels), axis=1) <= 2.6
            for x, y, r in overlay["highlighted"]:
                c = core.world_to_pixel(np.array([[x, y]]), size, size)[0]
                on |= np.abs(np.hypot(*(centre - c).T) - (r * scale + 3.0)) <= 1.01
            assert on.all(), f"{(~on).sum()} overlay pixels off the plan and rings"
            near += int(len(overlay["highlighted"]) == 3)
        env.step(action)
    assert checked > 80 and near > 0


def _distance_to_polyline(points, vertices):
    """Distances (len(points), segments) from each point to each segment of `vertices`."""
    a, b = vertices[:-1], vertices[1:]
    d = b - a
    along = np.einsum("psk,sk->ps", points[:, None, :] - a[None], d)
    t = np.clip(along / np.maximum((d * d).sum(1), 1e-12), 0.0, 1.0)
    closest = a[None] + t[..., None] * d[None]
    return np.linalg.norm(points[:, None, :] - closest, axis=-1)


def test_dwa_pp_and_mlp_overlays():
    env = gym.make("fishenv/CircleObstacles-v0")
    core = env.unwrapped.core
    dwa = DWA()
    _drive(env, dwa, 100)
    action = dwa.act(env)
    full, lean = dwa.overlay(candidates=True), dwa.overlay()
    assert len(full["candidates"]) == dwa.last_solve["admissible"] > 0
    assert lean["candidates"] == [] and len(lean["plans"]) == 1
    np.testing.assert_array_equal(full["plans"][0], lean["plans"][0])
    plan = lean["plans"][0]
    assert plan.shape == (11, 2)  # 1 s of 0.1 s steps
    np.testing.assert_array_equal(plan[0], core.state[3:5])
    frame = core.render(480, 480, full)
    assert np.all(frame == CANDIDATE, axis=-1).sum() > 100
    assert tuple(_colour(frame, core.world_to_pixel(plan[-1:]))[0]) == PLAN
    env.step(action)

    pp = PurePursuit()
    _drive(env, pp, 20)
    pp.act(env)
    marker = pp.overlay()["markers"]
    np.testing.assert_array_equal(marker, [pp.last_solve["lookahead_point"]])
    frame = core.render(480, 480, pp.overlay())
    assert tuple(_colour(frame, core.world_to_pixel(marker))[0]) == PLAN

    mlp = MLP()
    _drive(env, mlp, 5)
    empty = mlp.overlay()
    assert empty["plans"] == [] and empty["markers"].shape == (0, 2)
    assert np.array_equal(core.render(480, 480, empty), core.render(480, 480))


# Frames of the build before overlays existed (sha256 of the bytes): seed 3, the agent's
# steps, then core.render at each size.
BEFORE = [
    ("fishenv/CircleObstacles-v0", NMPC, 60, {}, (
        "0cc81f9752519bb6e884c9930470f4b324155f7e7ec76f312ac409440f8bde3b",
        "348f68fd34e6a565bec11e3b6666b334e4e483b9012d726b23ef9fedff335a49",
    )),
    ("fishenv/SCurve-v0", PurePursuit, 80, {}, (
        "fc398bfe375bc56350244a4ef5ed2386b87cb23d3a5d5675c46a1e12ebaaf9b4",
        "c250d663086208dd4752ddd8285c7b1b97ffa2f9979ab508a715fd190f25900a",
    )),
    ("fishenv/MovingObstacles-v0", DWA, 40, {}, (
        "cc502ee724e4460e0d1141270f20c9098737b5b1e373093dd961d98057296b08",
        "bc2f0ebba6d4ae409b8b22f5bf8811f4a628eee08b372fb26431502328c29904",
    )),
    (
        "fishenv/CircleObstacles-v0", DWA, 30,
        {"current": [{"kind": "uniform", "speed": 0.1, "direction": 0.5}], "sensing_range": 1.0},
        (
            "b2a8f33888841420a27eb93d5a6d7e9ba9459c4208642606c1cf5055748438e0",
            "87384ba4838d241a4db05ae943f2e5b2e9732885ef65f2cb3d5af7eec1b1c298",
        ),
    ),
]  # fmt: skip


@pytest.mark.parametrize(("env_id", "cls", "steps", "kwargs", "hashes"), BEFORE)
def test_frames_without_an_overlay_are_unchanged_byte_for_byte(env_id, cls, steps, kwargs, hashes):
    env = gym.make(env_id, render_mode="rgb_array", **kwargs)
    agent = cls()
    _drive(env, agent, steps)
    core = env.unwrapped.core
    sha = lambda frame: hashlib.sha256(frame.tobytes()).hexdigest()  # noqa: E731
    for (width, height), expected in zip(((480, 480), (320, 200)), hashes, strict=True):
        assert sha(core.render(width, height)) == expected
        assert sha(core.render(width, height, None)) == expected
        assert sha(core.render(width, height, {})) == expected
        assert sha(core.render(width, height, {"plans": [], "markers": []})) == expected
    assert sha(env.render()) == hashes[0]  # env.overlay is None
    # With the agent's plan the frame differs.
    assert sha(core.render(480, 480, agent.overlay())) != hashes[0]


# ----------------------------------------------------------------------------- bad input


@pytest.mark.parametrize(
    ("overlay", "error", "match"),
    [
        (5, TypeError, r"`overlay`: must be None or a dict"),
        ([[0.0, 0.0]], TypeError, r"`overlay`: must be None or a dict"),
        ({"plan": []}, ValueError, r'unknown key "plan"; accepted: plans, candidates'),
        ({1: []}, TypeError, r"keys must be strings"),
        ({"plans": 5}, TypeError, r"overlay\[\"plans\"\]`: must be a list of \(N, 2\)"),
        ({"plans": "ab"}, TypeError, r"overlay\[\"plans\"\]`: must be a list"),
        ({"plans": [np.zeros((4, 3))]}, ValueError, r"plans\"\]\[0\]`: must be an \(N, 2\)"),
        ({"plans": [[["a", "b"]]]}, TypeError, r"plans\"\]\[0\]`: must be an \(N, 2\) array"),
        ({"candidates": [np.zeros((2, 2)), [[0, np.nan]]]}, ValueError,
         r"overlay\[\"candidates\"\]\[1\]`: must hold finite"),
        ({"markers": np.zeros(2)}, ValueError, r"markers\"\]`: must be an \(N, 2\)"),
        ({"markers": np.zeros((0, 3))}, ValueError, r"an \(N, 2\) array.*got shape \[0, 3\]"),
        ({"markers": np.zeros((100_001, 2))}, ValueError, r"at most 100000"),
        ({"markers": np.zeros((60_000, 2)), "plans": [np.zeros((60_000, 2))]}, ValueError,
         r"`overlay`: must hold at most 100000 points in all, got 120000"),
        ({"highlighted": [[0.0, 0.0, -1.0]]}, ValueError,
         r"highlighted\"\]\[0\]`: must be \(x, y, radius\).*radius in \[0, inf\)"),
        ({"highlighted": np.zeros((1, 2))}, ValueError, r"highlighted\"\]`: must be an \(N, 3\)"),
    ],
)  # fmt: skip
def test_bad_overlays_raise_naming_the_key_and_change_nothing(overlay, error, match):
    env = gym.make("fishenv/CircleObstacles-v0", render_mode="rgb_array")
    agent = NMPC()
    _drive(env, agent, 10)
    core = env.unwrapped.core
    before = core.render(), core.state, core.time
    with pytest.raises(error, match=match):
        core.render(480, 480, overlay)
    after = core.render(), core.state, core.time
    assert all(np.array_equal(a, b) for a, b in zip(before, after, strict=True))
    # A bad dict set on the env fails the same way at render().
    env.unwrapped.overlay = overlay if isinstance(overlay, dict) else None
    if isinstance(overlay, dict):
        with pytest.raises(error, match=match):
            env.render()


def test_bad_sizes_points_and_env_overlays_are_refused():
    env = gym.make("fishenv/SCurve-v0")
    core = env.unwrapped.core
    with pytest.raises(gym.error.ResetNeeded):
        core.render(64, 64, {"markers": [[0.0, 0.0]]})
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"`width`/`height`: must be in \[16, 4096\] pixels"):
        core.render(8, 480, {})
    with pytest.raises(ValueError, match=r"`width`/`height`"):
        core.world_to_pixel([[0.0, 0.0]], 480, 5000)
    with pytest.raises(ValueError, match=r"`points`: must be an \(N, 2\) array"):
        core.world_to_pixel([0.0, 1.0, 2.0])
    with pytest.raises(TypeError, match=r"`points`: must be an \(N, 2\) array"):
        core.world_to_pixel("xy")
    assert core.world_to_pixel(np.zeros((0, 2))).shape == (0, 2)
    with pytest.raises(TypeError, match=r"invalid `overlay`: must be None, a dict"):
        env.unwrapped.overlay = 3.0
    assert env.unwrapped.overlay is None


# ----------------------------------------------------------------------------- the env


def test_env_render_draws_the_agents_plan_for_record_video(tmp_path):
    pytest.importorskip("moviepy")
    env = gym.make("fishenv/CircleObstacles-v0", render_mode="rgb_array", episode_steps=12)
    agent = NMPC()
    env.unwrapped.overlay = agent
    folder = tmp_path / "videos"
    recorder = gym.wrappers.RecordVideo(
        env, str(folder), episode_trigger=lambda _: True, disable_logger=True
    )
    recorder.reset(seed=0)
    agent.reset(recorder)
    core = env.unwrapped.core
    frames = []
    while True:
        action = agent.act(recorder)
        _, _, terminated, truncated, _ = recorder.step(action)
        # What RecordVideo just captured: the frame with the plan that chose the action.
        frames.append(recorder.unwrapped.render())
        assert np.array_equal(frames[-1], core.render(480, 480, agent.overlay()))
        assert not np.array_equal(frames[-1], core.render(480, 480))
        if terminated or truncated:
            break
    recorder.close()
    files = list(folder.glob("*.mp4"))
    assert len(files) == 1 and files[0].stat().st_size > 1000
    # A dict or a callable works the same; a copy of the env draws none.
    plan = agent.overlay()
    env.unwrapped.overlay = plan
    assert np.array_equal(env.render(), core.render(480, 480, plan))
    env.unwrapped.overlay = lambda: plan
    assert np.array_equal(env.render(), core.render(480, 480, plan))
    assert copy.deepcopy(env.unwrapped).overlay is None
    assert pickle.loads(pickle.dumps(env.unwrapped)).overlay is None


# ----------------------------------------------------------------------------- the harness


@pytest.fixture
def short_course(tmp_path):
    path = tmp_path / "course.json"
    path.write_text(json.dumps({"id": "fishenv/CircleObstacles-v0", "episode_steps": 30}))
    return path


def test_evaluate_video_writes_the_files_it_lists(tmp_path, short_course, monkeypatch):
    pytest.importorskip("moviepy")
    out = tmp_path / "mp4"
    args = ["--scenarios", str(short_course), "--agents", "nmpc", "pp", "--no-plots"]
    assert evaluate.main([*args, "--out", str(out), "--video"]) == 0
    entry = read_metrics(out)["scenarios"]["course"]
    names = [Path(f).name for f in entry["videos"]]
    assert names == ["course_nmpc.mp4", "course_pp.mp4", "course_side_by_side.mp4"]
    for f in entry["videos"]:
        head = Path(f).read_bytes()[:12]
        assert head[4:8] == b"ftyp", f  # an MP4 container
    # Without moviepy: GIFs through Pillow, a frame every 2nd step of the 30 (dt 0.05 s,
    # 12.5 frames per simulated second asked: 10 taken) and the last state, 16, played twice
    # as fast: 50 ms each (Pillow merges a frame equal to the one before into it: the total
    # holds); side by side, two 400 px frames and a 4 px gap.
    real = video._importable
    monkeypatch.setattr(video, "_importable", lambda m: m != "moviepy" and real(m))
    out = tmp_path / "gif"
    assert evaluate.main([*args, "--out", str(out), "--video"]) == 0
    entry = read_metrics(out)["scenarios"]["course"]
    from PIL import Image

    assert [Path(f).suffix for f in entry["videos"]] == [".gif"] * 3
    sizes = []
    for f in entry["videos"]:
        with Image.open(f) as gif:
            sizes.append(gif.size)
    assert sizes == [(400, 400), (400, 400), (804, 400)]
    assert video.frame_step(0.05) == 2 and video.frame_step(0.02) == 4
    assert [_gif_milliseconds(f) for f in entry["videos"]] == [16 * 50] * 3
    # The metrics do not change with --video.
    plain = tmp_path / "plain"
    assert evaluate.main([*args, "--out", str(plain)]) == 0
    without = read_metrics(plain)["scenarios"]["course"]
    assert "videos" not in without
    for name in ("nmpc", "pp"):  # every number but the wall-clock times
        rows = [without["agents"][name]["episodes"][0], entry["agents"][name]["episodes"][0]]
        a, b = ({k: v for k, v in r.items() if "time" not in k} for r in rows)
        assert a == b and len(a) > 10


def _gif_milliseconds(path):
    from PIL import Image

    with Image.open(path) as gif:
        total = 0
        for k in range(gif.n_frames):
            gif.seek(k)
            total += gif.info["duration"]
    return total


def test_a_missing_writer_is_one_line_naming_what_to_install(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(video, "_importable", lambda module: False)
    with pytest.raises(SystemExit) as exit_:
        evaluate.main(["--agents", "pp", "--video", "--out", str(tmp_path)])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "pip install moviepy" in err and "pip install pillow" in err
    assert not (tmp_path / "metrics.json").exists()
    with pytest.raises(RuntimeError, match=r"pip install moviepy.*pip install pillow"):
        video.write_video(tmp_path / "x", [np.zeros((16, 16, 3), np.uint8)], 10)


def test_side_by_side_pads_the_shorter_episode_with_its_last_frame():
    a = [np.full((20, 30, 3), k, np.uint8) for k in (1, 2, 3)]
    b = [np.full((20, 10, 3), 100 + k, np.uint8) for k in range(5)]
    tiled = video.side_by_side([a, b], gap=2)
    assert len(tiled) == 5 and tiled[0].shape == (20, 42, 3)
    assert [int(f[0, 0, 0]) for f in tiled] == [1, 2, 3, 3, 3]
    assert [int(f[0, -1, 0]) for f in tiled] == [100, 101, 102, 103, 104]
    assert np.all(tiled[4][:, 30:32] == 255)
    with pytest.raises(ValueError, match="share one height"):
        video.side_by_side([a, [np.zeros((10, 10, 3), np.uint8)]])
    with pytest.raises(ValueError, match="non-empty"):
        video.side_by_side([a, []])
    with pytest.raises(ValueError, match=r"`size`: must be in \[16, 4096\]"):
        video.record_frames(gym.make("fishenv/SCurve-v0"), lambda o, e: [0, 0], 0, size=8)


@pytest.mark.slow  # two closed-loop episodes drawn into 194 frames
def test_the_readme_gif_is_small_and_what_its_command_writes(tmp_path):
    pytest.importorskip("PIL")
    from PIL import Image

    shipped = Path(__file__).parent.parent / "docs" / "obstacle_course.gif"
    assert shipped.stat().st_size < 400_000
    readme = (Path(__file__).parent.parent / "README.md").read_text()
    assert "docs/obstacle_course.gif" in readme.splitlines()[2]
    assert (
        "python -m baselines.harness.video"
        in (Path(__file__).parent.parent / "docs" / "results.md").read_text()
    )
    fresh = video.readme_gif(tmp_path / "course.gif")
    with Image.open(shipped) as old, Image.open(fresh) as new:
        assert (old.size, old.n_frames) == (new.size, new.n_frames) == ((364, 180), 194)
        # The NMPC half shows its plan in some frame.
        new.seek(100)
        assert np.all(np.asarray(new.convert("RGB")) == PLAN, axis=-1).sum() > 10


def test_fishenv_import_does_not_need_a_writer():
    # The core install: `import fishenv` pulls in neither moviepy nor Pillow.
    import subprocess
    import sys

    code = "import sys, fishenv; print('moviepy' in sys.modules, 'PIL' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.stdout.split() == ["False", "False"], result.stderr
    assert fishenv.__file__
