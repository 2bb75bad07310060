"""Episode videos with each controller's plan drawn (`python -m baselines.evaluate --video`),
and the README's animation (`python -m baselines.harness.video`).

A frame is the env's own rendering (`FishEnvCore.render`) with the overlay of the agent's
`overlay()` drawn by the Rust renderer: NMPC's predicted positions over the horizon and the
obstacles it constrained, DWA's applied rollout, Pure Pursuit's lookahead point. Each frame
is taken after the agent's `act` and before the env's `step`, so the plan starts where the
fish is. Policies without an `overlay()` (the MLP draws none; `--policy`, `--sb3`) are
filmed without one.

Writers: MP4 through Gymnasium's `gymnasium.utils.save_video` (moviepy, with the ffmpeg of
`imageio-ffmpeg`) where moviepy is installed, else an animated GIF through Pillow (which
matplotlib, of the `eval` extra, brings); with neither, `missing_writer()` is the one line
saying what to install. Neither is a dependency of `fishenv` itself.

    python -m baselines.harness.video [docs/obstacle_course.gif]

writes the README's GIF: NMPC and DWA side by side on the paper's obstacle course
(`fishenv/CircleObstacles-v0`, seed 0), every 4th step at 180 × 180 pixels, a 48-colour
palette (see `docs/results.md#videos-and-overlays`).
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from baselines.harness.policies import AgentPolicy, Policy, reset_policy

#: The video formats and what writes them.
FORMATS = {"mp4": "moviepy", "gif": "PIL"}


def missing_writer() -> str:
    """The one line that says what to install for videos."""
    return "--video needs moviepy (MP4: pip install moviepy) or Pillow (GIF: pip install pillow)"


def available_format(preferred: str = "auto") -> str | None:
    """The format a video is written in: "mp4" where moviepy is installed, else "gif" where
    Pillow is (`preferred` "mp4" or "gif" asks for that one), None if it cannot be written."""
    if preferred not in ("auto", *FORMATS):
        raise ValueError(f"invalid `preferred`: must be auto, mp4 or gif, got {preferred!r}")
    for name in FORMATS if preferred == "auto" else [preferred]:
        if _importable(FORMATS[name]):
            return name
    return None


def _importable(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is not None
    except (ImportError, ValueError):
        return False


def overlay_source(policy: Policy) -> Any:
    """What draws `policy`'s plan: a reference agent's `overlay()`, a policy's own, or None."""
    if isinstance(policy, AgentPolicy):
        policy = policy.agent
    method = getattr(policy, "overlay", None)
    return method if callable(method) else None


def record_frames(
    env: gym.Env,
    policy: Policy,
    seed: int | None,
    size: int = 400,
    every: int = 1,
    label: str | None = None,
) -> list[np.ndarray]:
    """One episode of `policy` on `env` from `seed`, filmed: a frame of `size` × `size` pixels
    at the reset and after every `every`-th action (each with the plan that chose it), and
    the last state. `label` (with the time) is written in the corner where Pillow is
    installed. Turns on the env's trail. The episode is the one
    `baselines.harness.episodes.run_episode` records (the same actions, through `env.step`)."""
    if not (16 <= size <= 4096):
        raise ValueError(f"invalid `size`: must be in [16, 4096] pixels, got {size}")
    if every < 1:
        raise ValueError(f"invalid `every`: must be >= 1 step, got {every}")
    core = env.unwrapped.core
    core.record_trail(True)
    obs, _ = env.reset(seed=seed)
    reset_policy(policy, env)
    overlay = overlay_source(policy)
    frames = []
    step = 0
    while True:
        action = policy(obs, env)
        if step % every == 0:
            plan = overlay() if overlay is not None else None
            frames.append(_labelled(core.render(size, size, plan), label, core.time))
        obs, _, terminated, truncated, _ = env.step(action)
        step += 1
        if terminated or truncated:
            break
    frames.append(_labelled(core.render(size, size), label, core.time))
    return frames


def _labelled(frame: np.ndarray, label: str | None, time: float) -> np.ndarray:
    if label is None or not _importable("PIL"):
        return frame
    from PIL import Image, ImageDraw

    image = Image.fromarray(frame)
    ImageDraw.Draw(image).text((6, 4), f"{label}  t = {time:4.1f} s", fill=(40, 40, 40))
    return np.asarray(image)


def side_by_side(episodes: Sequence[Sequence[np.ndarray]], gap: int = 4) -> list[np.ndarray]:
    """The frames of several episodes tiled left to right (`gap` pixels of white between),
    a shorter episode held on its last frame until the longest ends."""
    if not episodes or any(len(frames) == 0 for frames in episodes):
        raise ValueError("invalid `episodes`: must be one or more non-empty lists of frames")
    heights = {frames[0].shape[0] for frames in episodes}
    if len(heights) != 1:
        raise ValueError(f"invalid `episodes`: frames must share one height, got {heights}")
    spacer = np.full((heights.pop(), gap, 3), 255, dtype=np.uint8)
    tiled = []
    for i in range(max(len(frames) for frames in episodes)):
        row: list[np.ndarray] = []
        for frames in episodes:
            row += [spacer] if row else []
            row.append(frames[min(i, len(frames) - 1)])
        tiled.append(np.concatenate(row, axis=1))
    return tiled


def write_video(
    path: str | os.PathLike[str],
    frames: Sequence[np.ndarray],
    fps: float,
    video_format: str = "auto",
    colours: int = 64,
) -> Path:
    """Writes `frames` (uint8 (H, W, 3)) at `fps` to `path` with the extension of the format
    (`available_format(video_format)`; one `path` already ends in, .mp4 or .gif, is replaced,
    anything else in its name kept, dots included): MP4 through `gymnasium.utils.save_video`,
    or a GIF through Pillow with one palette of `colours` colours shared by every frame.
    Returns the file written; raises `RuntimeError` with `missing_writer()` if neither is
    installed."""
    if not frames:
        raise ValueError("invalid `frames`: must hold at least one frame")
    if not (0 < fps <= 1000):
        raise ValueError(f"invalid `fps`: must be in (0, 1000] frames per second, got {fps}")
    chosen = available_format(video_format)
    if chosen is None:
        raise RuntimeError(missing_writer())
    path = Path(path)
    stem = path.stem if path.suffix.lower() in {f".{f}" for f in FORMATS} else path.name
    target = path.with_name(f"{stem}.{chosen}")
    target.parent.mkdir(parents=True, exist_ok=True)
    if chosen == "mp4":
        _write_mp4(target, frames, fps)
    else:
        _write_gif(target, frames, fps, colours)
    return target


def _write_mp4(target: Path, frames: Sequence[np.ndarray], fps: float) -> None:
    from gymnasium.utils.save_video import save_video

    # H.264 in yuv420p wants even sizes.
    even = [f[: f.shape[0] // 2 * 2, : f.shape[1] // 2 * 2] for f in frames]
    with tempfile.TemporaryDirectory(dir=target.parent) as folder:
        save_video(list(even), folder, episode_trigger=lambda _: True, name_prefix="video", fps=fps)
        os.replace(Path(folder) / "video-episode-0.mp4", target)


def _write_gif(target: Path, frames: Sequence[np.ndarray], fps: float, colours: int) -> None:
    from PIL import Image

    # One palette for all, from up to 16 frames across the episode (each colour it shows).
    sample = frames[:: max(1, len(frames) // 16)]
    palette = Image.fromarray(np.concatenate(sample, axis=0)).quantize(
        colours, method=Image.Quantize.MEDIANCUT
    )
    images = [
        Image.fromarray(f).quantize(palette=palette, dither=Image.Dither.NONE) for f in frames
    ]
    images[0].save(
        target,
        save_all=True,
        append_images=images[1:],
        duration=round(1000 / fps),
        loop=0,
        optimize=True,
    )


#: Frames per simulated second the harness's videos take, and how much faster than the
#: simulation they play (a frame every 0.1 s at dt 0.05 s, every 0.08 s at dt 0.02 s).
SAMPLE_RATE = 12.5
SPEED = 2.0


def frame_step(dt: float, rate: float = SAMPLE_RATE) -> int:
    """Every how many steps of `dt` s a frame is taken for about `rate` frames per simulated
    second."""
    return max(1, round(1.0 / (dt * rate)))


def episode_videos(
    out: Path,
    label: str,
    make_env: Any,
    policies: dict[str, Policy],
    seed: int | None,
    video_format: str = "auto",
    size: int = 400,
    taken: set[str] | None = None,
) -> list[Path]:
    """One video per policy of `label`'s first-seed episode (`{label}_{name}`), and one of all
    of them side by side (`{label}_side_by_side`), into `out`; the files written. A frame
    every `frame_step(dt)` steps, played `SPEED` times as fast as simulated. File names are
    `file_stem`s: `taken` (the names of an evaluation's earlier videos, added to) keeps
    distinct labels and names in distinct files."""
    taken = set() if taken is None else taken
    episodes, written = [], []
    fps = 0.0
    for name, policy in policies.items():
        env = make_env()
        every = frame_step(env.unwrapped.dt)
        fps = SPEED / (env.unwrapped.dt * every)
        frames = record_frames(env, policy, seed, size=size, every=every, label=name)
        stem = file_stem(f"{_safe(label)}_{_safe(name)}", taken)
        written.append(write_video(out / stem, frames, fps, video_format))
        episodes.append(frames)
    if len(episodes) > 1:
        tiled = side_by_side(episodes)
        stem = file_stem(f"{_safe(label)}_side_by_side", taken)
        written.append(write_video(out / stem, tiled, fps, video_format))
    return written


#: The longest file stem `file_stem` makes (characters; a file name may hold 255 bytes).
MAX_STEM = 120


def _safe(text: str) -> str:
    """`text` with every character but ASCII letters, digits, "-" and "_" as "_": no folder,
    no suffix, no space."""
    return "".join(c if (c.isascii() and c.isalnum()) or c in "-_" else "_" for c in text)


def file_stem(text: str, taken: set[str]) -> str:
    """A file name (without its extension) for `text`: `text` made safe (`_safe`, at most
    `MAX_STEM` characters), with "-2", "-3", ... where that name (in any case: some file
    systems ignore it) is in `taken` already; the name returned is added to `taken`."""
    stem = _safe(text)[:MAX_STEM] or "_"
    name, count = stem, 1
    while name.lower() in taken:
        count += 1
        name = f"{stem}-{count}"
    taken.add(name.lower())
    return name


def readme_gif(path: Path, size: int = 180, every: int = 4, colours: int = 48) -> Path:
    """The README's animation: NMPC and DWA side by side on `fishenv/CircleObstacles-v0` from
    seed 0, with their plans, as a GIF of every `every`-th step."""
    from fishenv.agents import DWA, NMPC

    episodes = []
    for name, agent in (("NMPC", NMPC()), ("DWA", DWA())):
        env = gym.make("fishenv/CircleObstacles-v0")
        frames = record_frames(env, AgentPolicy(agent, name), 0, size, every, label=name)
        episodes.append(frames)
    fps = 1.0 / (env.unwrapped.dt * every)
    return write_video(path, side_by_side(episodes), fps, "gif", colours)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m baselines.harness.video",
        description="Write the README's GIF: NMPC and DWA on the obstacle course, plans drawn.",
    )
    parser.add_argument("path", nargs="?", default="docs/obstacle_course.gif")
    args = parser.parse_args(argv)
    if available_format("gif") is None:
        parser.exit(2, f"{parser.prog}: error: the GIF needs Pillow: pip install pillow\n")
    written = readme_gif(Path(args.path))
    print(f"wrote {written} ({written.stat().st_size / 1024:.0f} KiB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
