"""The particle physics shared by every MPE task, vectorised over a batch of worlds.

The rules are those of OMAR's fork of the multi-agent particle environments
(``multiagent/core.py``), applied to arrays shaped ``(B, n_entities, 2)``:

* every entity is a disc of mass 1; agents (the movable entities) come first in the entity
  table, landmarks after them and never move;
* two colliding entities, at least one of them movable, push each other with the soft contact
  force ``CONTACT_FORCE * (delta / dist) * logaddexp(0, -(dist - dist_min) / k) * k``, where
  ``k = CONTACT_MARGIN`` and ``dist_min`` is the sum of their radii;
* one step, velocity first: ``v *= 1 - DAMPING``; ``v += force * DT``; clip ``|v|`` to the
  agent's maximum speed (where it has one); ``p += v * DT``.

The state of B worlds is one *kinematics* buffer, float64 ``(B, 2E + 1, 2)``: rows ``0..E-1``
hold the entities' positions, rows ``E..2E-1`` their velocities (zero for landmarks), and the
last row is always zero. Everything that reads the state gathers fixed rows of it with
:class:`Offsets`, so one step is a fixed, short sequence of whole-batch array operations.

Units: positions in arena units (the arena spans about ``[-1, 1]^2``), velocities in units per
second, ``DT`` in seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

DT = 0.1
"""Time step, seconds."""
DAMPING = 0.25
"""Fraction of the velocity lost every step."""
CONTACT_FORCE = 1e2
"""Stiffness of the soft contact force."""
CONTACT_MARGIN = 1e-3
"""Softness ``k`` of the contact penetration, arena units."""


class Offsets:
    """The 2-vectors ``buffer[targets] - buffer[origins]`` for fixed row index arrays.

    Args:
        targets, origins: int arrays of one shape ``S``: rows of a ``(B, R, 2)`` buffer.
    """

    def __init__(self, targets: np.ndarray, origins: np.ndarray) -> None:
        targets, origins = np.asarray(targets, np.intp), np.asarray(origins, np.intp)
        if targets.shape != origins.shape:
            raise ValueError(f"targets {targets.shape} and origins {origins.shape} differ")
        self.shape = targets.shape
        # Columns of the buffer flattened to (B, 2R): row r holds x at 2r and y at 2r + 1.
        self._target_columns = (2 * targets.reshape(-1, 1) + [0, 1]).ravel()
        self._origin_columns = (2 * origins.reshape(-1, 1) + [0, 1]).ravel()

    def __call__(self, buffer: np.ndarray) -> np.ndarray:
        """float64 ``(B, *S, 2)`` offsets in the worlds of ``buffer`` (contiguous ``(B, R, 2)``)."""
        flat = buffer.reshape(len(buffer), -1)
        offsets = np.take(flat, self._target_columns, axis=1)
        offsets -= np.take(flat, self._origin_columns, axis=1)
        return offsets.reshape(len(buffer), *self.shape, 2)

    def lengths(self, buffer: np.ndarray) -> np.ndarray:
        """float64 ``(B, *S)`` Euclidean lengths of the offsets."""
        return np.sqrt(np.sum(np.square(self(buffer)), axis=-1))


@dataclass(frozen=True)
class Bodies:
    """The static entity table of one task.

    Attributes:
        sizes: float64 ``(E,)`` radii, arena units; the first ``num_agents`` entities are the
            agents (movable), the rest landmarks.
        colliding: bool ``(E,)`` whether each entity takes part in contacts.
        num_agents: ``A``, the number of movable entities (learners, then scripted ones).
        force_scale: float64 ``(A,)`` net force per unit action (5, 9 or 16).
        max_speed: float64 ``(A,)`` maximum speed of each agent, units per second, or ``None``
            when no agent of the task has one.
        contacts: the entity pairs that can push each other (derived).
    """

    sizes: np.ndarray
    colliding: np.ndarray
    num_agents: int
    force_scale: np.ndarray
    max_speed: np.ndarray | None
    contacts: ContactPairs = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "contacts", ContactPairs.of(self))

    @property
    def num_entities(self) -> int:
        return len(self.sizes)


@dataclass(frozen=True)
class ContactPairs:
    """The entity pairs that can push each other: both collide, at least one is an agent.

    Attributes:
        offsets: gathers ``p_first - p_second`` of every pair, ``(B, P, 2)``.
        min_dist: float64 ``(P,)`` sum of the two radii.
        incidence: float64 ``(2P, 2A)``: maps the flattened pair forces (acting on ``first``)
            to the summed force on every agent, ``+1`` for ``first`` and ``-1`` for a movable
            ``second``, per coordinate.
    """

    offsets: Offsets
    min_dist: np.ndarray
    incidence: np.ndarray

    @classmethod
    def of(cls, bodies: Bodies) -> ContactPairs:
        first, second = np.triu_indices(bodies.num_entities, k=1)
        keep = bodies.colliding[first] & bodies.colliding[second] & (first < bodies.num_agents)
        first, second = first[keep], second[keep]
        pairs = np.arange(len(first))
        signs = np.zeros((len(first), bodies.num_agents))
        signs[pairs, first] = 1.0
        movable = second < bodies.num_agents
        signs[pairs[movable], second[movable]] = -1.0
        incidence = np.kron(signs, np.eye(2))
        return cls(Offsets(first, second), bodies.sizes[first] + bodies.sizes[second], incidence)

    def forces(self, kinematics: np.ndarray) -> np.ndarray:
        """The summed soft contact force on every agent, float64 ``(B, A, 2)``."""
        delta = self.offsets(kinematics)
        dist = np.sqrt(np.sum(np.square(delta), axis=-1))[..., None]
        penetration = np.logaddexp(0.0, (self.min_dist[:, None] - dist) / CONTACT_MARGIN)
        pair_force = CONTACT_FORCE * delta / dist * (penetration * CONTACT_MARGIN)
        batch = len(kinematics)
        return (pair_force.reshape(batch, -1) @ self.incidence).reshape(batch, -1, 2)


def advance(
    kinematics: np.ndarray,
    action_force: np.ndarray,
    bodies: Bodies,
    max_speed: np.ndarray | None,
    mobile: np.ndarray | None,
) -> None:
    """Moves every world one step, in place.

    Args:
        kinematics: float64 ``(B, 2E + 1, 2)`` state buffer, updated in place.
        action_force: float64 ``(B, A, 2)`` force the agents' actions apply.
        bodies: the entity table.
        max_speed: float64 ``(B, A)`` speed limit of every agent, or ``None`` for no limit.
        mobile: float64 ``(B, A, 1)`` 1 for agents that may move and 0 for immobile ones, whose
            velocity is held at zero whatever pushes them; ``None`` when every agent may move.
    """
    agents, entities = bodies.num_agents, bodies.num_entities
    force = action_force
    if bodies.contacts.min_dist.size:
        force = force + bodies.contacts.forces(kinematics)
    velocity = kinematics[:, entities : entities + agents] * (1.0 - DAMPING) + force * DT
    if max_speed is not None:
        speed = np.sqrt(np.square(velocity[..., 0]) + np.square(velocity[..., 1]))
        too_fast = speed > max_speed
        if too_fast.any():
            velocity[too_fast] = (
                velocity[too_fast] / speed[too_fast][:, None] * max_speed[too_fast][:, None]
            )
    if mobile is not None:
        velocity *= mobile
    kinematics[:, entities : entities + agents] = velocity
    kinematics[:, :agents] += velocity * DT
