"""Pictures of an MPE arena drawn with numpy: filled discs on a white background.

The view is fixed, ``[-VIEW_HALF_WIDTH, VIEW_HALF_WIDTH]^2`` in arena units with y pointing
up, a little wider than the ``[-1, 1]^2`` arena so that agents that wander off stay visible.
Landmarks are drawn first, opaque and largest first (so food stays visible on a forest);
agents after them, half transparent like MPE's viewer.
"""

from __future__ import annotations

import numpy as np

VIEW_HALF_WIDTH = 1.2
"""Half the width of the pictured square, arena units."""
IMAGE_SIZE = 400
"""Height and width of the picture, pixels."""
AGENT_ALPHA = 0.5


def draw_arena(
    positions: np.ndarray,
    sizes: np.ndarray,
    colors: np.ndarray,
    num_agents: int,
    image_size: int = IMAGE_SIZE,
) -> np.ndarray:
    """One picture of one world.

    Args:
        positions: float ``(E, 2)`` entity centres, arena units.
        sizes: float ``(E,)`` radii, arena units.
        colors: float ``(E, 3)`` RGB in ``[0, 1]``.
        num_agents: the first ``num_agents`` entities are agents (drawn last, translucent).
        image_size: side of the square picture, pixels.

    Returns:
        uint8 ``(image_size, image_size, 3)``.
    """
    image = np.ones((image_size, image_size, 3))
    scale = image_size / (2 * VIEW_HALF_WIDTH)
    # Pixel centres in arena units: columns run along x, rows along -y.
    coords = (np.arange(image_size) + 0.5) / scale - VIEW_HALF_WIDTH
    landmarks = num_agents + np.argsort(-sizes[num_agents:], kind="stable")
    order = [*landmarks, *range(num_agents)]
    for entity in order:
        (x, y), radius = positions[entity], sizes[entity]
        cols = np.flatnonzero(np.abs(coords - x) <= radius)
        rows = np.flatnonzero(np.abs(-coords - y) <= radius)
        if not (len(cols) and len(rows)):
            continue
        inside = (coords[cols][None, :] - x) ** 2 + (-coords[rows][:, None] - y) ** 2 <= radius**2
        alpha = AGENT_ALPHA if entity < num_agents else 1.0
        patch = image[rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]
        patch[inside] = (1 - alpha) * patch[inside] + alpha * colors[entity]
    return np.round(image * 255).astype(np.uint8)
