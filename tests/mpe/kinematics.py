"""Hand-made states for tests: the engine's world-last buffer, and batch-first results."""

from __future__ import annotations

import numpy as np

from mcgd_envs.mpe.scenario import Scenario


def kinematics_of(positions: np.ndarray, velocities: np.ndarray | None = None) -> np.ndarray:
    """The ``(2E + 1, 2, B)`` buffer of worlds with these ``(B, E, 2)`` positions and
    velocities (zero when omitted); a single world ``(E, 2)`` becomes a batch of one."""
    positions = np.asarray(positions, dtype=np.float64)
    if positions.ndim == 2:
        positions = positions[None]
    batch, entities = positions.shape[:2]
    buffer = np.zeros((2 * entities + 1, 2, batch))
    buffer[:entities] = positions.transpose(1, 2, 0)
    if velocities is not None:
        velocities = np.asarray(velocities, dtype=np.float64).reshape(positions.shape)
        buffer[entities:-1] = velocities.transpose(1, 2, 0)
    return buffer


def rows_of(buffer: np.ndarray, world: int = 0) -> np.ndarray:
    """World ``world`` of a buffer as ``(2E + 1, 2)`` rows (positions, velocities, zero)."""
    return buffer[:, :, world]


def world_last(array: np.ndarray) -> np.ndarray:
    """A batch-first array ``(B, ...)`` as the engine's world-last ``(..., B)``."""
    return np.moveaxis(array, 0, -1)


def batch_first(array: np.ndarray | None) -> np.ndarray | None:
    """A world-last result ``(..., B)`` as ``(B, ...)``."""
    return None if array is None else np.moveaxis(array, -1, 0)


def observe(scenario: Scenario, buffer: np.ndarray):
    """Learner ``(B, N, obs_dim)`` and prey ``(B, prey_obs_dim)`` (or ``None``) observations."""
    learners, prey = scenario.observe(buffer)
    return batch_first(learners), batch_first(prey)


def rewards(scenario: Scenario, buffer: np.ndarray):
    """Learner ``(B, N)`` and prey ``(B,)`` (or ``None``) rewards."""
    learners, prey = scenario.rewards(buffer)
    return batch_first(learners), prey
