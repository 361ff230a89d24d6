"""Spread (OMAR's ``simple_spread``): 3 agents cover 3 landmarks without bumping into each other.

Entities: agents 0-2 (radius 0.15, colliding, force 5 per unit action, no speed limit), then
landmarks 3-5 (radius 0.05, not colliding). Reset: every position ``U(-1, 1)``, agents first.

Observation of agent i (18): own velocity (2), own position (2), offsets to landmarks 0-2 (6),
offsets to the other two agents in index order (4), and 4 zeros (OMAR's silent communication
channel of the two others).

Reward of agent i: ``sum_l min(1 / d_l, 10) - 5 * (number of other agents touching i)``, where
``d_l`` is the distance from landmark l to its nearest agent and two agents touch when their
centres are closer than 0.3.
"""

from __future__ import annotations

import numpy as np

from mcgd_envs.mpe.physics import Bodies, Offsets
from mcgd_envs.mpe.scenario import ObservationLayout, Scenario

NUM_AGENTS = 3
AGENT_SIZE = 0.15
LANDMARK_SIZE = 0.05
FORCE_SCALE = 5.0
MAX_LANDMARK_REWARD = 10.0
COLLISION_PENALTY = 5.0
AGENT_COLOR = (0.35, 0.35, 0.85)
LANDMARK_COLOR = (0.25, 0.25, 0.25)


class SpreadScenario(Scenario):
    """OMAR's cooperative navigation task (see the module docstring)."""

    learner_names = tuple(f"agent_{i}" for i in range(NUM_AGENTS))

    def __init__(self) -> None:
        agents = list(range(NUM_AGENTS))
        landmarks = list(range(NUM_AGENTS, 2 * NUM_AGENTS))
        self.bodies = Bodies(
            sizes=np.array([AGENT_SIZE] * NUM_AGENTS + [LANDMARK_SIZE] * NUM_AGENTS),
            colliding=np.array([True] * NUM_AGENTS + [False] * NUM_AGENTS),
            num_agents=NUM_AGENTS,
            force_scale=np.full(NUM_AGENTS, FORCE_SCALE),
            max_speed=None,
        )
        self.spawn_low = np.full((2 * NUM_AGENTS, 2), -1.0)
        self.spawn_high = np.full((2 * NUM_AGENTS, 2), 1.0)
        self.colors = np.array([AGENT_COLOR] * NUM_AGENTS + [LANDMARK_COLOR] * NUM_AGENTS)
        rows = self.rows
        silent_channel = [(rows.zero, rows.zero)] * 2
        self._layout = ObservationLayout(
            [
                rows.standard_view(i, landmarks, [j for j in agents if j != i]) + silent_channel
                for i in agents
            ]
        )
        self.obs_dim = self._layout.dim
        # Distances the reward needs: every agent to every landmark, then every agent pair.
        first, second = np.triu_indices(NUM_AGENTS, k=1)
        self._reward_pairs = Offsets(
            np.concatenate([np.repeat(agents, NUM_AGENTS), first]),
            np.concatenate([np.tile(landmarks, NUM_AGENTS), second]),
        )
        self._touch_distance = 2 * AGENT_SIZE
        # (agents, pairs) 0/1: which agent pairs each agent belongs to.
        self._pair_members = np.zeros((NUM_AGENTS, len(first)))
        self._pair_members[first, np.arange(len(first))] = 1.0
        self._pair_members[second, np.arange(len(first))] = 1.0

    def observe(self, kinematics: np.ndarray) -> tuple[np.ndarray, None]:
        return self._layout.gather(kinematics), None

    def rewards(self, kinematics: np.ndarray) -> tuple[np.ndarray, None]:
        distances = self._reward_pairs.lengths(kinematics)
        split = NUM_AGENTS * NUM_AGENTS
        to_landmarks = distances[:split].reshape(NUM_AGENTS, NUM_AGENTS, -1)
        nearest = to_landmarks.min(axis=0)
        coverage = np.minimum(1.0 / nearest, MAX_LANDMARK_REWARD).sum(axis=0)
        touching = (distances[split:] < self._touch_distance).astype(np.float64)
        collisions = np.einsum("ap,pb->ab", self._pair_members, touching)
        return coverage - COLLISION_PENALTY * collisions, None
