"""What Tag and World share: 3 learning predators chase 1 scripted prey among landmarks.

Entities: predators 0-2 (radius 0.075, force 9 per unit action, max speed 1.0), the prey 3
(force 16, max speed 1.3; radius 0.05 in Tag, 0.045 in World), then the task's landmarks.
Reset: agents ``U(-1, 1)``, landmarks ``U(-0.9, 0.9)``, in entity order.

Observations (OMAR's order): own velocity, own position, offsets to every landmark, offsets to
the other agents in index order (a predator sees the two other predators, then the prey), then
the prey's velocity (predators only), then whatever the task appends.

Rewards (OMAR's, with distance shaping on): every predator gets the team reward
``-0.1 * sum_i |p_i - p_prey| + catch_reward * (number of predators touching the prey)``; the
prey gets ``+0.1 * sum_i |p_i - p_prey| - catch_reward * touches - bound_weight * sum_axis
bound(|x|)`` with ``bound(x) = 0`` below 0.9, ``10 (x - 0.9)`` below 1, else
``min(exp(2x - 2), 10)``. Two discs touch when their centres are closer than the sum of radii.
"""

from __future__ import annotations

from collections.abc import Sequence
from os import PathLike

import numpy as np

from mcgd_envs.mpe.physics import Bodies, Offsets
from mcgd_envs.mpe.prey import PreyPolicy, ScriptedEvader, resolve_prey_policy
from mcgd_envs.mpe.scenario import ObservationLayout, Scenario, Slot

NUM_PREDATORS = 3
PREY = NUM_PREDATORS
PREDATOR_SIZE = 0.075
PREDATOR_FORCE, PREY_FORCE = 9.0, 16.0
PREDATOR_MAX_SPEED, PREY_MAX_SPEED = 1.0, 1.3
DISTANCE_WEIGHT = 0.1
AGENT_SPAWN, LANDMARK_SPAWN = 1.0, 0.9
BOUND_START, BOUND_CAP = 0.9, 10.0
OWN_STATE_COLUMNS = 4
"""Every observation starts with the observer's own velocity and position."""


def bound_penalty(coordinates: np.ndarray) -> np.ndarray:
    """OMAR's out-of-arena penalty of each coordinate (same shape as ``coordinates``)."""
    x = np.abs(coordinates)
    # exp(min(2x - 2, 3)) equals exp(2x - 2) wherever that stays below the cap of 10 (e^3 > 10).
    outside = np.minimum(np.exp(np.minimum(2.0 * x - 2.0, 3.0)), BOUND_CAP)
    return np.where(x < BOUND_START, 0.0, np.where(x < 1.0, (x - BOUND_START) * 10.0, outside))


class PredatorPreyScenario(Scenario):
    """Tag and World: the entity table, observations and chase rewards they share.

    Args:
        prey_size: radius of the prey.
        landmark_sizes: radius of every landmark, in entity order.
        landmark_colliding: whether each landmark is an obstacle agents bump into.
        landmark_colors: RGB of every landmark.
        agent_colors: RGB of the predators and of the prey.
        catch_reward: the predators' reward (and the prey's penalty) per touching predator.
        bound_weight: weight of the prey's out-of-arena penalty.
        prey_policy: ``None`` for the scripted evader, a path to an OMAR checkpoint, or a
            callable (see :mod:`mcgd_envs.mpe.prey`).
        extra_obs: entries a subclass appends to every observation (predators and prey).
    """

    learner_names = tuple(f"predator_{i}" for i in range(NUM_PREDATORS))

    def __init__(
        self,
        prey_size: float,
        landmark_sizes: Sequence[float],
        landmark_colliding: Sequence[bool],
        landmark_colors: Sequence[Sequence[float]],
        agent_colors: tuple[Sequence[float], Sequence[float]],
        catch_reward: float,
        bound_weight: float,
        prey_policy: PreyPolicy | str | PathLike | None = None,
        extra_obs: int = 0,
    ) -> None:
        num_agents = NUM_PREDATORS + 1
        num_landmarks = len(landmark_sizes)
        self.landmarks = list(range(num_agents, num_agents + num_landmarks))
        self.bodies = Bodies(
            sizes=np.array([PREDATOR_SIZE] * NUM_PREDATORS + [prey_size, *landmark_sizes]),
            colliding=np.array([True] * num_agents + list(landmark_colliding)),
            num_agents=num_agents,
            force_scale=np.array([PREDATOR_FORCE] * NUM_PREDATORS + [PREY_FORCE]),
            max_speed=np.array([PREDATOR_MAX_SPEED] * NUM_PREDATORS + [PREY_MAX_SPEED]),
        )
        spawn = np.array([AGENT_SPAWN] * num_agents + [LANDMARK_SPAWN] * num_landmarks)
        self.spawn_high = np.repeat(spawn[:, None], 2, axis=1)
        self.spawn_low = -self.spawn_high
        predator_color, prey_color = agent_colors
        self.colors = np.array(
            [predator_color] * NUM_PREDATORS + [prey_color] + [tuple(c) for c in landmark_colors]
        )
        self.catch_reward = catch_reward
        self.bound_weight = bound_weight
        self.catch_distance = PREDATOR_SIZE + prey_size

        rows = self.rows
        agents = range(num_agents)
        views = [
            rows.standard_view(i, self.landmarks, [j for j in agents if j != i]) for i in agents
        ]
        prey_velocity: list[Slot] = [rows.absolute(rows.velocity(PREY))]
        self.predator_layout = ObservationLayout(
            [view + prey_velocity for view in views[:NUM_PREDATORS]]
        )
        self.prey_layout = ObservationLayout([views[PREY]])
        self.obs_dim = self.predator_layout.dim + extra_obs
        self.prey_obs_dim = self.prey_layout.dim + extra_obs
        self._chase_pairs = Offsets(np.arange(NUM_PREDATORS), np.full(NUM_PREDATORS, PREY))
        self.prey_policy = resolve_prey_policy(
            prey_policy, self.scripted_evader, NUM_PREDATORS, self.prey_obs_dim
        )

    def scripted_evader(self) -> ScriptedEvader:
        """The scripted evader, told where the prey's observation holds what."""
        obstacles = [lm for lm in self.landmarks if self.bodies.colliding[lm]]
        landmark_start = OWN_STATE_COLUMNS
        predator_start = landmark_start + 2 * len(self.landmarks)
        return ScriptedEvader(
            predator_columns=slice(predator_start, predator_start + 2 * NUM_PREDATORS),
            obstacle_columns=[
                landmark_start + 2 * self.landmarks.index(lm) + k
                for lm in obstacles
                for k in (0, 1)
            ],
            obstacle_reach=self.bodies.sizes[obstacles] + self.bodies.sizes[PREY],
        )

    def observe(self, kinematics: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self.predator_layout.gather(kinematics), self.prey_layout.gather(kinematics)[0]

    def rewards(self, kinematics: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        distances = self._chase_pairs.lengths(kinematics)
        shaping = DISTANCE_WEIGHT * distances.sum(axis=0)
        catches = self.catch_reward * (distances < self.catch_distance).sum(axis=0)
        predator = np.repeat((catches - shaping)[None], NUM_PREDATORS, axis=0)
        bound = bound_penalty(kinematics[PREY]).sum(axis=0)
        return predator, shaping - catches - self.bound_weight * bound
