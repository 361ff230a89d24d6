"""Index maps computed once per task: observations and state as gathers from one physics vector.

Every step the environment writes one *physics vector* per world,
``[qpos (nq) | qvel (nv) | clip(cfrc_ext, -1, 1) (nbody * 6, robots with contact forces only)]``,
and each agent's observation is ``physics[observation_index[agent]]``. The maps reproduce
MaMuJoCo's ``obsk.build_obs`` with ``agent_obsk=1``: first the agent's own joints, then the
joints one hyperedge away, each group sorted by joint name, each joint contributing its local
categories (a body's contact force only once per agent); then the global categories: all
global ``qpos`` entries, then all global ``qvel`` entries.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mcgd_envs.mamujoco.tasks import Task

CONTACT_FORCE_SIZE = 6  # cfrc_ext per body: torque (3) and force (3)


@dataclass(frozen=True)
class PhysicsLayout:
    """Where ``qpos``, ``qvel`` and the clipped contact forces sit in the physics vector.

    Attributes:
        nq, nv, nbody: the model's position, velocity and body counts.
        contact_forces: whether the vector holds the clipped ``cfrc_ext`` of every body.
    """

    nq: int
    nv: int
    nbody: int
    contact_forces: bool

    @property
    def joint_state_size(self) -> int:
        """Length of ``[qpos | qvel]``, the start of the contact forces."""
        return self.nq + self.nv

    @property
    def size(self) -> int:
        contact = self.nbody * CONTACT_FORCE_SIZE if self.contact_forces else 0
        return self.joint_state_size + contact

    def qvel_index(self, qvel: int) -> int:
        return self.nq + qvel

    def contact_index(self, body: int) -> np.ndarray:
        start = self.joint_state_size + CONTACT_FORCE_SIZE * body
        return np.arange(start, start + CONTACT_FORCE_SIZE)


@dataclass(frozen=True)
class IndexMaps:
    """Gathers that turn a physics vector into observations and state, and actions into controls.

    Attributes:
        observation: ``int (N, obs_dim)``; agent ``i`` observes ``physics[observation[i]]``.
        state: ``int (state_dim,)``; the global state is ``physics[state]`` (Gymnasium's
            single-agent observation).
        actuators: ``int (N, act_dim)``; actuator driven by each component of each agent's action.
        ctrl_order: ``int (nu,)``; ``ctrl = agent_actions.reshape(-1)[ctrl_order]``.
    """

    observation: np.ndarray
    state: np.ndarray
    actuators: np.ndarray
    ctrl_order: np.ndarray


def joints_by_distance(task: Task, agent: int, depth: int) -> list[list[str]]:
    """Joint names at graph distance ``0..depth`` from ``agent``'s joints, each list sorted.

    Distance 0 is the agent's own joints; distance ``d`` holds the joints sharing a hyperedge
    with a joint at distance ``d - 1`` that are not nearer.
    """
    edges = [set(edge) for edge in task.robot.edges]
    frontier = set(task.partition[agent])
    explored = set(frontier)
    by_distance = [sorted(frontier)]
    for _ in range(depth):
        neighbours = set()
        for name in frontier:
            neighbours.update(*(edge - {name} for edge in edges if name in edge))
        frontier = neighbours - explored
        explored |= frontier
        by_distance.append(sorted(frontier))
    return by_distance


def agent_observation_index(task: Task, agent: int, layout: PhysicsLayout) -> np.ndarray:
    """``int (obs_dim,)``: the physics-vector entries ``agent`` observes, in MaMuJoCo's order."""
    robot = task.robot
    depth = len(robot.local_categories) - 1
    index: list[int] = []
    seen_bodies: set[int] = set()
    for distance, names in enumerate(joints_by_distance(task, agent, depth)):
        categories = robot.local_categories[distance]
        for joint in map(robot.joint, names):
            for category in categories:
                if category == "qpos":
                    index.append(joint.qpos)
                elif category == "qvel":
                    index.append(layout.qvel_index(joint.qvel))
                elif category == "cfrc_ext":
                    for body in joint.contact_bodies:
                        if body not in seen_bodies:
                            index.extend(layout.contact_index(body).tolist())
                            seen_bodies.add(body)
                else:
                    raise ValueError(f"unknown observation category {category!r}.")
    index.extend(robot.global_qpos)
    index.extend(layout.qvel_index(qvel) for qvel in robot.global_qvel)
    return np.asarray(index, dtype=np.intp)


def state_index(task: Task, layout: PhysicsLayout) -> np.ndarray:
    """``int (state_dim,)``: Gymnasium's observation, ``[qpos[skipped:], qvel, contact[1:]]``."""
    parts = [np.arange(task.robot.state_skipped_qpos, layout.joint_state_size)]
    if task.robot.contact_forces:
        parts.append(np.arange(layout.contact_index(1)[0], layout.size))
    return np.concatenate(parts).astype(np.intp)


def build_index_maps(task: Task, layout: PhysicsLayout, num_actuators: int) -> IndexMaps:
    """All maps of ``task``; checks that the partition drives every actuator exactly once."""
    if len({len(part) for part in task.partition}) != 1:
        raise ValueError(
            f"task {task.name!r}: agents drive {[len(part) for part in task.partition]} joints; "
            "batched actions need every agent to drive the same number."
        )
    actuators = np.asarray(
        [[task.robot.joint(name).actuator for name in part] for part in task.partition],
        dtype=np.intp,
    )
    if sorted(actuators.reshape(-1).tolist()) != list(range(num_actuators)):
        raise ValueError(
            f"task {task.name!r}: the partition drives actuators {sorted(actuators.ravel())}, "
            f"but the model has {num_actuators}; every actuator needs exactly one agent."
        )
    observations = [agent_observation_index(task, i, layout) for i in range(task.num_agents)]
    if len({len(index) for index in observations}) != 1:
        raise ValueError(
            f"task {task.name!r}: agents observe {[len(i) for i in observations]} values; "
            "batched observations need every agent to observe the same number."
        )
    return IndexMaps(
        observation=np.stack(observations),
        state=state_index(task, layout),
        actuators=actuators,
        ctrl_order=np.argsort(actuators.reshape(-1)).astype(np.intp),
    )
