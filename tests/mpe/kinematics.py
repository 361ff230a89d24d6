"""Building the engine's kinematics buffer by hand for tests."""

from __future__ import annotations

import numpy as np


def kinematics_of(positions: np.ndarray, velocities: np.ndarray | None = None) -> np.ndarray:
    """The ``(B, 2E + 1, 2)`` buffer of worlds with these ``(B, E, 2)`` positions and
    velocities (zero when omitted); a single world ``(E, 2)`` becomes a batch of one."""
    positions = np.asarray(positions, dtype=np.float64)
    if positions.ndim == 2:
        positions = positions[None]
    batch, entities = positions.shape[:2]
    buffer = np.zeros((batch, 2 * entities + 1, 2))
    buffer[:, :entities] = positions
    if velocities is not None:
        buffer[:, entities:-1] = np.asarray(velocities, dtype=np.float64).reshape(positions.shape)
    return buffer
