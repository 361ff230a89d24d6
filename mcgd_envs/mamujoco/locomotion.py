"""Rewards and termination of Gymnasium's ``HalfCheetah-v5`` and ``Ant-v5`` with default arguments.

The rules score the step of every world at once from arrays ``(B, ...)`` (``outcome``), or of one
world from its rows (``outcome_of_one``, for the PettingZoo env, where numpy's per-call cost
would dominate), in Gymnasium's order of operations
(``gymnasium/envs/mujoco/{half_cheetah,ant}_v5.py``). Both write each reward through one
formula and take squared norms as dot products, so they give the same bits; a dot product can
differ from Gymnasium's ``np.sum(np.square(.))`` in the last bit. Every agent of a task receives
the same (team) reward.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np


class LocomotionRules(Protocol):
    """What a robot's rules compute; one implementation per robot."""

    def forward_coordinate(self, data: mujoco.MjData) -> np.ndarray:
        """A view ``(1,)`` into ``data`` of the x coordinate (m) whose change per step is the
        forward velocity."""

    def outcome(
        self,
        x_velocity: np.ndarray,
        ctrl: np.ndarray,
        joint_state: np.ndarray,
        contact: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The team rewards ``float64 (B,)`` and terminations ``bool (B,)`` of a step of ``B``
        worlds.

        Args:
            x_velocity: change of the forward coordinate over the step / its duration, m/s,
                ``(B,)``.
            ctrl: the controls applied, ``(B, nu)``.
            joint_state: ``qpos`` and ``qvel`` after the step, ``(B, nq + nv)``.
            contact: clipped ``cfrc_ext`` after the step, ``(B, nbody * 6)`` (no columns for
                robots that do not use contact forces).
        """

    def outcome_of_one(
        self, x_velocity: float, ctrl: np.ndarray, joint_state: np.ndarray, contact: np.ndarray
    ) -> tuple[float, bool]:
        """:meth:`outcome` of one world, with its rows ``(nu,)``, ``(nq + nv,)`` and
        ``(nbody * 6,)``; the same numbers as :meth:`outcome`'s row, in a fraction of its time."""


def squared_norms(rows: np.ndarray) -> np.ndarray:
    """``|row|^2`` of every row of ``rows (B, d)``: ``(B,)``, each equal to ``row.dot(row)``."""
    return np.vecdot(rows, rows)


@dataclass(frozen=True)
class HalfCheetahRules:
    """``HalfCheetah-v5``: reward = forward velocity - 0.1 |ctrl|^2; never terminates."""

    forward_reward_weight: float = 1.0
    ctrl_cost_weight: float = 0.1

    def forward_coordinate(self, data: mujoco.MjData) -> np.ndarray:
        return data.qpos[0:1]

    def reward(self, x_velocity, ctrl_squared_norm):
        """The reward from its terms: floats for one world or ``(B,)`` arrays."""
        return self.forward_reward_weight * x_velocity - self.ctrl_cost_weight * ctrl_squared_norm

    def outcome(self, x_velocity, ctrl, joint_state, contact):
        rewards = self.reward(x_velocity, squared_norms(ctrl))
        return rewards, np.zeros(len(rewards), dtype=bool)

    def outcome_of_one(self, x_velocity, ctrl, joint_state, contact):
        return float(self.reward(x_velocity, ctrl.dot(ctrl))), False


@dataclass(frozen=True)
class AntRules:
    """``Ant-v5``: reward = 1 (healthy) + forward velocity - 0.5 |ctrl|^2 - 5e-4 |contact|^2.

    The forward velocity is the torso's (``main_body`` 1) ``xpos`` change; the episode
    terminates when ``qpos``/``qvel`` hold a non-finite value or the torso height ``qpos[2]``
    leaves ``healthy_z_range``.
    """

    forward_reward_weight: float = 1.0
    ctrl_cost_weight: float = 0.5
    contact_cost_weight: float = 5e-4
    healthy_reward: float = 1.0
    healthy_z_range: tuple[float, float] = (0.2, 1.0)
    main_body: int = 1

    def forward_coordinate(self, data: mujoco.MjData) -> np.ndarray:
        return data.xpos[self.main_body, 0:1]

    def is_healthy(self, joint_state: np.ndarray) -> np.ndarray:
        """``bool (B,)``: finite ``qpos``/``qvel`` ``(B, nq + nv)`` and torso height inside
        ``healthy_z_range``."""
        min_z, max_z = self.healthy_z_range
        height = joint_state[:, 2]
        return np.isfinite(joint_state).all(axis=1) & (min_z <= height) & (height <= max_z)

    def reward(self, x_velocity, healthy, ctrl_squared_norm, contact_squared_norm):
        """The reward from its terms: floats and a bool for one world or ``(B,)`` arrays."""
        forward_reward = x_velocity * self.forward_reward_weight
        healthy_reward = healthy * self.healthy_reward
        ctrl_cost = self.ctrl_cost_weight * ctrl_squared_norm
        contact_cost = self.contact_cost_weight * contact_squared_norm
        return (forward_reward + healthy_reward) - (ctrl_cost + contact_cost)

    def outcome(self, x_velocity, ctrl, joint_state, contact):
        healthy = self.is_healthy(joint_state)
        rewards = self.reward(x_velocity, healthy, squared_norms(ctrl), squared_norms(contact))
        return rewards, ~healthy

    def outcome_of_one(self, x_velocity, ctrl, joint_state, contact):
        min_z, max_z = self.healthy_z_range
        healthy = bool(
            _all_finite(joint_state) and min_z <= joint_state[2] and joint_state[2] <= max_z
        )
        reward = self.reward(x_velocity, healthy, ctrl.dot(ctrl), contact.dot(contact))
        return float(reward), not healthy


def _all_finite(values: np.ndarray) -> bool:
    """``np.isfinite(values).all()`` of a vector, through one dot product where it can: the
    squared norm is finite exactly when every value is, unless it overflows."""
    squared_norm = values.dot(values)
    return squared_norm < np.inf or bool(np.isfinite(values).all())
