"""The particle physics shared by every MPE task, vectorised over a batch of worlds.

The rules are those of OMAR's fork of the multi-agent particle environments
(``multiagent/core.py``), applied to B worlds at once:

* every entity is a disc of mass 1; agents (the movable entities) come first in the entity
  table, landmarks after them and never move;
* two colliding entities, at least one of them movable, push each other with the soft contact
  force ``CONTACT_FORCE * (delta / dist) * logaddexp(0, -(dist - dist_min) / k) * k``, where
  ``k = CONTACT_MARGIN`` and ``dist_min`` is the sum of their radii;
* one step, velocity first: ``v *= 1 - DAMPING``; ``v += force * DT``; clip ``|v|`` to the
  agent's maximum speed (where it has one); ``p += v * DT``.

The state of B worlds is one *kinematics* buffer, float64 ``(2E + 1, 2, B)``: rows ``0..E-1``
hold the entities' positions, rows ``E..2E-1`` their velocities (zero for landmarks), and the
last row is always zero; axis 1 is (x, y). The world axis comes last so that gathering rows
(:class:`Offsets`) copies contiguous blocks of B numbers; ``kinematics[:E].transpose(2, 0, 1)``
is the usual ``(B, n_entities, 2)`` view of the positions. One step is a fixed, short sequence of
whole-batch array operations, with no Python loop over worlds or entity pairs.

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


def norms(vectors: np.ndarray) -> np.ndarray:
    """``sqrt(x^2 + y^2)`` of world-last 2-vectors ``(..., 2, B)`` -> ``(..., B)``; the
    arithmetic of OMAR's ``np.sqrt(np.sum(np.square(v)))``."""
    x, y = vectors[..., 0, :], vectors[..., 1, :]
    return np.sqrt(x * x + y * y)


class Offsets:
    """The 2-vectors ``buffer[targets] - buffer[origins]`` for fixed row index arrays.

    Args:
        targets, origins: int arrays of one shape ``S``: rows of a ``(R, 2, B)`` buffer.
    """

    def __init__(self, targets: np.ndarray, origins: np.ndarray) -> None:
        self.targets = np.asarray(targets, np.intp)
        self.origins = np.asarray(origins, np.intp)
        if self.targets.shape != self.origins.shape:
            shapes = f"targets {self.targets.shape} and origins {self.origins.shape}"
            raise ValueError(f"{shapes} differ; give one origin row per target row.")

    def __call__(self, buffer: np.ndarray) -> np.ndarray:
        """float64 ``(*S, 2, B)`` offsets in the worlds of ``buffer``."""
        offsets = buffer[self.targets]
        offsets -= buffer[self.origins]
        return offsets

    def lengths(self, buffer: np.ndarray) -> np.ndarray:
        """float64 ``(*S, B)`` Euclidean lengths of the offsets."""
        return norms(self(buffer))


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
        offsets: gathers ``p_first - p_second`` of every pair, ``(P, 2, B)``.
        min_dist: float64 ``(P, 1, 1)`` sum of the two radii.
        incidence: float64 ``(A, P)``: +1 where the agent is the pair's first entity, -1 where
            it is the (movable) second one; the force on every agent is ``incidence @ forces``.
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
        incidence = np.zeros((bodies.num_agents, len(first)))
        incidence[first, pairs] = 1.0
        movable = second < bodies.num_agents
        incidence[second[movable], pairs[movable]] = -1.0
        min_dist = (bodies.sizes[first] + bodies.sizes[second])[:, None, None]
        return cls(Offsets(first, second), min_dist, incidence)

    def forces(self, kinematics: np.ndarray) -> np.ndarray:
        """The summed soft contact force on every agent, float64 ``(A, 2, B)``."""
        delta = self.offsets(kinematics)
        dist = norms(delta)[:, None]
        penetration = np.logaddexp(0.0, (self.min_dist - dist) / CONTACT_MARGIN)
        pair_force = CONTACT_FORCE * delta / dist * (penetration * CONTACT_MARGIN)
        # einsum sums without BLAS, whose threads stall on small products shared across cores.
        return np.einsum("ap,pcb->acb", self.incidence, pair_force)


def advance(
    kinematics: np.ndarray,
    action_force: np.ndarray,
    bodies: Bodies,
    max_speed: np.ndarray | None,
    mobile: np.ndarray | None,
) -> None:
    """Moves every world one step, in place.

    Args:
        kinematics: float64 ``(2E + 1, 2, B)`` state buffer, updated in place.
        action_force: float64 ``(A, 2, B)`` force the agents' actions apply.
        bodies: the entity table.
        max_speed: float64 ``(A, B)`` speed limit of every agent, or ``None`` for no limit.
        mobile: float64 ``(A, 1, B)`` 1 for agents that may move and 0 for immobile ones, whose
            velocity is held at zero whatever pushes them; ``None`` when every agent may move.
    """
    agents, entities = bodies.num_agents, bodies.num_entities
    force = action_force
    if bodies.contacts.min_dist.size:
        force = force + bodies.contacts.forces(kinematics)
    velocity = kinematics[entities : entities + agents] * (1.0 - DAMPING) + force * DT
    if max_speed is not None:
        speed = norms(velocity)
        too_fast = speed > max_speed
        if too_fast.any():
            over = too_fast[:, None]
            np.divide(velocity, speed[:, None], out=velocity, where=over)
            np.multiply(velocity, max_speed[:, None], out=velocity, where=over)
    if mobile is not None:
        velocity *= mobile
    kinematics[entities : entities + agents] = velocity
    kinematics[:agents] += velocity * DT
