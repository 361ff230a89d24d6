"""Rewards and termination of Gymnasium's ``HalfCheetah-v5`` and ``Ant-v5`` with default arguments.

The rules score the step of every world at once from arrays ``(B, ...)``, in Gymnasium's order
of operations (``gymnasium/envs/mujoco/{half_cheetah,ant}_v5.py``); squared norms are row sums
of squares, which can differ from Gymnasium's ``np.sum(np.square(.))`` of one world in the last
bit. Every agent of a task receives the same (team) reward.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np


class LocomotionRules(Protocol):
    """What a robot's rules compute; one implementation per robot."""

    def forward_position(self, data: mujoco.MjData) -> float:
        """The x coordinate (m) whose change per step is the forward velocity."""

    def outcome(
        self,
        x_before: np.ndarray,
        x_after: np.ndarray,
        dt: float,
        ctrl: np.ndarray,
        joint_state: np.ndarray,
        contact: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """The team rewards ``float64 (B,)`` and terminations ``bool (B,)`` of a step of ``B``
        worlds.

        Args:
            x_before, x_after: ``forward_position`` before and after the step, m, ``(B,)``.
            dt: duration of one environment step, s.
            ctrl: the controls applied, ``(B, nu)``.
            joint_state: ``qpos`` and ``qvel`` after the step, ``(B, nq + nv)``.
            contact: clipped ``cfrc_ext`` after the step, ``(B, nbody * 6)`` (no columns for
                robots that do not use contact forces).
        """


def squared_norms(rows: np.ndarray) -> np.ndarray:
    """``|row|^2`` of every row of ``rows (B, d)``: ``(B,)``."""
    return np.einsum("bi,bi->b", rows, rows)


@dataclass(frozen=True)
class HalfCheetahRules:
    """``HalfCheetah-v5``: reward = forward velocity - 0.1 |ctrl|^2; never terminates."""

    forward_reward_weight: float = 1.0
    ctrl_cost_weight: float = 0.1

    def forward_position(self, data: mujoco.MjData) -> float:
        return data.qpos[0]

    def outcome(self, x_before, x_after, dt, ctrl, joint_state, contact):
        x_velocity = (x_after - x_before) / dt
        ctrl_cost = self.ctrl_cost_weight * squared_norms(ctrl)
        rewards = self.forward_reward_weight * x_velocity - ctrl_cost
        return rewards, np.zeros(len(rewards), dtype=bool)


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

    def forward_position(self, data: mujoco.MjData) -> float:
        return data.xpos[self.main_body, 0]

    def is_healthy(self, joint_state: np.ndarray) -> np.ndarray:
        """``bool (B,)``: finite ``qpos``/``qvel`` ``(B, nq + nv)`` and torso height inside
        ``healthy_z_range``."""
        min_z, max_z = self.healthy_z_range
        height = joint_state[:, 2]
        return np.isfinite(joint_state).all(axis=1) & (min_z <= height) & (height <= max_z)

    def outcome(self, x_before, x_after, dt, ctrl, joint_state, contact):
        healthy = self.is_healthy(joint_state)
        x_velocity = (x_after - x_before) / dt
        forward_reward = x_velocity * self.forward_reward_weight
        healthy_reward = healthy * self.healthy_reward
        ctrl_cost = self.ctrl_cost_weight * squared_norms(ctrl)
        contact_cost = self.contact_cost_weight * squared_norms(contact)
        return (forward_reward + healthy_reward) - (ctrl_cost + contact_cost), ~healthy
