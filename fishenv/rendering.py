"""On-screen rendering for `render_mode="human"` (matplotlib, an optional extra)."""

from __future__ import annotations

from typing import Any

import numpy as np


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
        self._pause = 1.0 / fps
        self._image: Any = None
        self._figure: Any = None

    def show(self, frame: np.ndarray) -> None:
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
