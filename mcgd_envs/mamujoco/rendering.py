"""Off-screen RGB pictures of a world through ``mujoco.Renderer``, the camera following the torso.

MuJoCo needs an OpenGL backend, chosen by the ``MUJOCO_GL`` environment variable *before*
``mujoco`` is imported: ``egl`` on machines with a GPU, ``osmesa`` (software) elsewhere. On
Debian/Ubuntu: ``apt-get install -y libosmesa6`` and ``MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa``.
"""

from __future__ import annotations

import os

import mujoco
import numpy as np

RENDERING_FIX = (
    "install an OpenGL backend and choose it before importing mujoco: on a machine without a "
    "display, 'apt-get install -y libosmesa6' and set MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa "
    "(or MUJOCO_GL=egl where a GPU driver is present)"
)


class RenderingUnavailableError(RuntimeError):
    """Raised when MuJoCo cannot open an OpenGL context for off-screen rendering."""


class TrackingRenderer:
    """Renders ``(height, width, 3)`` uint8 pictures of one model from a tracking camera.

    Args:
        model: the world's model (its off-screen buffer is grown to fit, if needed).
        width, height: picture size in pixels.
        body: the body the camera follows (the torso).
        distance: camera distance from the body, m.

    Raises:
        RenderingUnavailableError: when no OpenGL backend works; the message names the fix.
    """

    def __init__(
        self, model: mujoco.MjModel, width: int, height: int, body: int = 1, distance: float = 4.0
    ):
        model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
        model.vis.global_.offheight = max(model.vis.global_.offheight, height)
        try:
            self._renderer = mujoco.Renderer(model, height, width)
        except Exception as error:  # each backend fails with its own exception type
            backend = os.environ.get("MUJOCO_GL", "<unset>")
            raise RenderingUnavailableError(
                f"MuJoCo could not open an OpenGL context (MUJOCO_GL={backend}: {error}); "
                f"{RENDERING_FIX}."
            ) from error
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self._camera.trackbodyid = body
        self._camera.distance = distance
        self._camera.elevation = -20.0
        self._camera.azimuth = 90.0

    def render(self, data: mujoco.MjData) -> np.ndarray:
        """The picture of ``data``'s current state, ``uint8 (height, width, 3)``."""
        self._renderer.update_scene(data, camera=self._camera)
        return self._renderer.render()

    def close(self) -> None:
        """Frees the OpenGL context."""
        self._renderer.close()
