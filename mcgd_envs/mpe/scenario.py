"""What a task adds to the shared engine: its entities, reset bounds, observations, rewards.

A :class:`Scenario` turns arrays of B worlds into observations and rewards; it keeps no state
of the worlds (Tag and World hold their prey policy). The worlds' state lives in the
kinematics buffer of :mod:`mcgd_envs.mpe.physics`, float64 ``(2E + 1, 2, B)``: positions,
velocities and a zero row, the world axis last (as in every array a scenario returns). Every
observation entry of the MPE tasks is either an absolute 2-vector (own velocity, own position,
another agent's velocity) or an offset between two positions, so an observation is
``buffer[targets] - buffer[origins]`` for index arrays fixed once per task
(:class:`ObservationLayout`); absolute entries subtract the zero row.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Sequence

import numpy as np

from mcgd_envs.mpe.physics import Bodies, Offsets
from mcgd_envs.mpe.prey import PreyPolicy

Slot = tuple[int, int]
"""One 2-vector of an observation: (target row, origin row) of the kinematics buffer."""


class Rows:
    """Row numbers of the kinematics buffer of a task with ``num_entities`` entities."""

    def __init__(self, num_entities: int):
        self.num_entities = num_entities

    def position(self, entity: int) -> int:
        return entity

    def velocity(self, entity: int) -> int:
        return self.num_entities + entity

    @property
    def zero(self) -> int:
        return 2 * self.num_entities

    def absolute(self, row: int) -> Slot:
        """The slot holding buffer row ``row`` as it is."""
        return (row, self.zero)

    def standard_view(
        self, observer: int, landmarks: Sequence[int], others: Sequence[int]
    ) -> list[Slot]:
        """MPE's usual observation start: own velocity, own position, then the offsets from
        the observer to every landmark and to every other agent, in the given orders."""
        origin = self.position(observer)
        return [
            self.absolute(self.velocity(observer)),
            self.absolute(origin),
            *[(self.position(entity), origin) for entity in [*landmarks, *others]],
        ]


class ObservationLayout:
    """The observations of a group of observers, gathered from the kinematics buffer.

    Args:
        slots: one list of :data:`Slot` per observer, all of the same length ``K``.
    """

    def __init__(self, slots: Sequence[Sequence[Slot]]):
        table = np.array(slots, dtype=np.intp)
        if table.ndim != 3:
            raise ValueError("every observer needs the same number of slots")
        self.num_observers = table.shape[0]
        self.dim = 2 * table.shape[1]
        self._offsets = Offsets(table[..., 0], table[..., 1])

    def gather(self, kinematics: np.ndarray) -> np.ndarray:
        """float64 ``(n_observers, dim, B)`` observations of the worlds in ``kinematics``."""
        return self._offsets(kinematics).reshape(self.num_observers, self.dim, -1)


class Scenario(ABC):
    """One MPE task on top of the shared engine.

    Attributes:
        learner_names: names of the ``N`` learning agents; they are entities ``0..N-1``.
        bodies: the entity table (learners first, then scripted agents, then landmarks).
        obs_dim: size of one learner's observation.
        prey_obs_dim: size of the scripted prey's observation; 0 for tasks without prey.
        spawn_low, spawn_high: float64 ``(E, 2)`` bounds of the uniform reset draw.
        colors: float64 ``(E, 3)`` RGB colours in ``[0, 1]`` for rendering.
        prey_policy: the scripted prey's policy; ``None`` for tasks without prey.
    """

    learner_names: tuple[str, ...]
    bodies: Bodies
    obs_dim: int
    prey_obs_dim: int = 0
    spawn_low: np.ndarray
    spawn_high: np.ndarray
    colors: np.ndarray
    prey_policy: PreyPolicy | None = None

    @property
    def num_learners(self) -> int:
        return len(self.learner_names)

    @property
    def rows(self) -> Rows:
        return Rows(self.bodies.num_entities)

    @abstractmethod
    def observe(self, kinematics: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Observations of B worlds.

        Args:
            kinematics: float64 ``(2E + 1, 2, B)`` buffer (see the module docstring).

        Returns:
            learner observations float64 ``(N, obs_dim, B)`` and the prey's observations
            float64 ``(prey_obs_dim, B)`` (``None`` for tasks without prey).
        """

    @abstractmethod
    def rewards(self, kinematics: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Rewards after a step.

        Args:
            kinematics: float64 ``(2E + 1, 2, B)`` buffer.

        Returns:
            learner rewards float64 ``(N, B)`` and the prey's reward float64 ``(B,)``
            (``None`` for tasks without prey).
        """
