"""The window of ``render_mode="human"``: an environment's pictures shown as they are drawn.

Both families draw their pictures off-screen (MPE with numpy, MuJoCo through
``mujoco.Renderer``); in ``"human"`` mode the environment shows each new picture, after every
reset and step, in a matplotlib window and waits out the rest of its frame, so that an episode
plays at ``metadata["render_fps"]``, the speed of its simulated time. matplotlib chooses the
window system (its backend: TkAgg, QtAgg, macosx, ...; ``MPLBACKEND`` picks one). Where there
is no display it falls back to a non-interactive backend: the pictures are then drawn into a
figure that no window shows.

The window is opened by the first picture and closed by the environment's ``close()``; closed
by hand, it opens again with the next picture. A copy of an environment (``copy.deepcopy``,
pickling) opens a window of its own.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

DOTS_PER_INCH = 100


class HumanWindow:
    """A matplotlib figure showing RGB pictures one after another, at most ``fps`` a second.

    Args:
        title: the window's title.
        fps: pictures per second; :meth:`show` returns no sooner than ``1 / fps`` seconds
            after it last returned.
    """

    def __init__(self, title: str, fps: float):
        self.title = title
        self.fps = fps
        self.figure: Any = None
        self._image: Any = None
        self._last_shown = -np.inf

    def __getstate__(self) -> dict[str, Any]:
        """Only the title and the rate: a copy opens a window of its own."""
        return {"title": self.title, "fps": self.fps}

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__init__(state["title"], state["fps"])

    def show(self, picture: np.ndarray) -> None:
        """Shows ``picture`` (``uint8 (height, width, 3)``) pixel for pixel, then waits out the
        rest of the frame while the window handles its events."""
        import matplotlib.pyplot as plt

        if self.figure is None or not plt.fignum_exists(self.figure.number):
            self._open(picture)
        else:
            self._image.set_data(picture)
        canvas = self.figure.canvas
        canvas.draw_idle()
        remaining = self._last_shown + 1.0 / self.fps - time.perf_counter()
        if remaining > 0:
            canvas.start_event_loop(remaining)
        else:
            canvas.flush_events()
        self._last_shown = time.perf_counter()

    def close(self) -> None:
        """Closes the window, if it is open."""
        if self.figure is not None:
            import matplotlib.pyplot as plt

            plt.close(self.figure)
            self.figure = self._image = None

    def _open(self, picture: np.ndarray) -> None:
        """A figure of the picture's size in pixels, the picture filling it."""
        import matplotlib.pyplot as plt

        height, width = picture.shape[:2]
        self.figure = plt.figure(
            figsize=(width / DOTS_PER_INCH, height / DOTS_PER_INCH), dpi=DOTS_PER_INCH
        )
        self.figure.canvas.manager.set_window_title(self.title)
        axes = self.figure.add_axes((0.0, 0.0, 1.0, 1.0))
        axes.set_axis_off()
        self._image = axes.imshow(picture, interpolation="nearest")
        plt.show(block=False)
