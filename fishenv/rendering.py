"""On-screen rendering for `render_mode="human"` (matplotlib, an optional extra)."""

from __future__ import annotations

import os
import sys
from typing import Any

import numpy as np


def no_window_reason() -> str | None:
    """Why `render_mode="human"` can show no window here (None if it can): no display on
    Linux, or a non-interactive matplotlib backend (Agg, ...), which draws nothing on screen."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        return "neither DISPLAY nor WAYLAND_DISPLAY is set"
    import matplotlib
    from matplotlib.backends import BackendFilter, backend_registry

    backend = matplotlib.get_backend()
    if backend.lower() in backend_registry.list_builtin(BackendFilter.NON_INTERACTIVE):
        return f"matplotlib's backend is {backend!r}, which draws no window"
    return None


def no_window_message(reason: str) -> str:
    return (
        f'render_mode="human" shows nothing: {reason}, so no window opens and no frame is '
        'drawn. Use render_mode="rgb_array" (env.render() returns the frame) or None, or '
        "run with a display and an interactive matplotlib backend (e.g. MPLBACKEND=TkAgg)."
    )


class HumanViewer:
    """Shows frames in a matplotlib window; imported only when `render_mode="human"`."""

    def __init__(self, fps: int):
        try:
            import matplotlib.pyplot as plt
        except ImportError as exc:  # pragma: no cover - depends on the extra
            raise ImportError(
                'render_mode="human" needs matplotlib: pip install "fishenv[plot]"'
            ) from exc
        self._plt = plt
        #: Why no window can show (see `no_window_reason`), or None.
        self.no_window = no_window_reason()
        self._pause = 1.0 / fps
        self._image: Any = None
        self._figure: Any = None

    def show(self, frame: np.ndarray) -> None:
        if self.no_window:  # nothing would show: neither draw nor pause (FishEnv warns)
            return
        if self._image is None:
            self._figure, axes = self._plt.subplots()
            axes.set_axis_off()
            self._image = axes.imshow(frame)
            self._plt.ion()
            self._plt.show()
        else:
            self._image.set_data(frame)
        self._plt.pause(self._pause)

    def close(self) -> None:
        if self._figure is not None:
            self._plt.close(self._figure)
            self._figure = None
            self._image = None


def present(viewer: HumanViewer | None, frame: np.ndarray, fps: int) -> HumanViewer:
    """Shows `frame` in `viewer`, made at the first frame; returns the viewer to keep (the
    human mode of `fishenv.FishEnv` and of the school)."""
    if viewer is None:
        viewer = HumanViewer(fps)
    viewer.show(frame)
    return viewer


def warn_once_without_window(viewer: HumanViewer | None, warned: bool) -> bool:
    """Warns (gym.logger) that `viewer` shows nothing, unless `warned` already; returns
    whether it has warned. Called at a human-mode env's steps, not at make or reset:
    Gymnasium's check_env makes and resets a human-mode env to test it, and expects that to
    be silent."""
    if viewer is not None and viewer.no_window and not warned:
        import gymnasium as gym

        gym.logger.warn(no_window_message(viewer.no_window))
        return True
    return warned
