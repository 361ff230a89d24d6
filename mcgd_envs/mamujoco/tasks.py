"""The robots and their agent partitions: MaMuJoCo's joint graphs, written as data.

A robot is one of Gymnasium's MuJoCo models (``half_cheetah.xml``, ``ant.xml``) seen as a graph
whose nodes are actuated joints and whose hyperedges connect joints that touch. A task splits
the joints among agents. Joint and body numbers follow Gymnasium-Robotics ``mamujoco_v1``
(``obsk.get_parts_and_edges``) with the indices written as non-negative positions in
``qpos`` / ``qvel``.
"""

from __future__ import annotations

from dataclasses import dataclass

from mcgd_envs.mamujoco.locomotion import AntRules, HalfCheetahRules, LocomotionRules


@dataclass(frozen=True)
class Joint:
    """One actuated hinge joint, a node of the robot's graph.

    Attributes:
        name: the joint's label; observations list joints sorted by it.
        qpos: index of the joint angle in ``data.qpos``.
        qvel: index of the joint velocity in ``data.qvel``.
        actuator: index of its motor in ``data.ctrl`` (the global action vector).
        contact_bodies: bodies whose clipped external contact force (``cfrc_ext``, 6 values
            each) the joint's agent observes.
    """

    name: str
    qpos: int
    qvel: int
    actuator: int
    contact_bodies: tuple[int, ...] = ()


@dataclass(frozen=True)
class Robot:
    """A Gymnasium MuJoCo model with its joint graph and observation categories.

    Attributes:
        xml_file: model file name in Gymnasium's ``envs/mujoco/assets`` folder.
        frame_skip: physics steps (``model.opt.timestep`` each) per environment step.
        joints: the actuated joints.
        edges: hyperedges of joint names; joints in one hyperedge are neighbours.
        local_categories: what an agent observes of the joints at graph distance 0, 1, ...:
            any of ``"qpos"``, ``"qvel"``, ``"cfrc_ext"``.
        global_qpos: ``qpos`` indices every agent observes (the root's position).
        global_qvel: ``qvel`` indices every agent observes (the root's velocity).
        state_skipped_qpos: leading ``qpos`` entries left out of the global state (the root's
            absolute x, and y for the Ant).
        contact_forces: whether the state holds the clipped ``cfrc_ext`` of every body but
            the world (and the physics vector holds them for every body).
        rules: reward and termination.
    """

    xml_file: str
    frame_skip: int
    joints: tuple[Joint, ...]
    edges: tuple[tuple[str, ...], ...]
    local_categories: tuple[tuple[str, ...], ...]
    global_qpos: tuple[int, ...]
    global_qvel: tuple[int, ...]
    state_skipped_qpos: int
    contact_forces: bool
    rules: LocomotionRules

    def joint(self, name: str) -> Joint:
        """The joint called ``name``."""
        for joint in self.joints:
            if joint.name == name:
                return joint
        raise KeyError(f"{self.xml_file} has no joint {name!r}; joints: {self.joint_names}.")

    @property
    def joint_names(self) -> list[str]:
        return [joint.name for joint in self.joints]


@dataclass(frozen=True)
class Task:
    """A robot whose joints are split among agents.

    Attributes:
        name: PettingZoo name, e.g. ``"halfcheetah_2x3_v0"``.
        robot: the robot.
        partition: per agent, its joint names in the order of its action vector.
    """

    name: str
    robot: Robot
    partition: tuple[tuple[str, ...], ...]

    @property
    def num_agents(self) -> int:
        return len(self.partition)

    @property
    def agents(self) -> tuple[str, ...]:
        return tuple(f"agent_{index}" for index in range(self.num_agents))


HALFCHEETAH = Robot(
    xml_file="half_cheetah.xml",
    frame_skip=5,
    joints=(
        Joint("bthigh", 3, 3, 0),
        Joint("bshin", 4, 4, 1),
        Joint("bfoot", 5, 5, 2),
        Joint("fthigh", 6, 6, 3),
        Joint("fshin", 7, 7, 4),
        Joint("ffoot", 8, 8, 5),
    ),
    edges=(
        ("bfoot", "bshin"),
        ("bshin", "bthigh"),
        ("bthigh", "fthigh"),
        ("fthigh", "fshin"),
        ("fshin", "ffoot"),
    ),
    local_categories=(("qpos", "qvel"), ("qpos",)),
    global_qpos=(1, 2),  # root z and pitch; the root x is not observed
    global_qvel=(0, 1, 2),
    state_skipped_qpos=1,
    contact_forces=False,
    rules=HalfCheetahRules(),
)

# Ant bodies: 1 torso; legs (thigh, aux, ankle) 2-4 front left, 5-7 front right, 8-10 back,
# 11-13 right back.
ANT = Robot(
    xml_file="ant.xml",
    frame_skip=5,
    joints=(
        Joint("hip1", 7, 6, 2, contact_bodies=(1, 2)),
        Joint("ankle1", 8, 7, 3, contact_bodies=(2, 3, 4)),
        Joint("hip2", 9, 8, 4, contact_bodies=(1, 5)),
        Joint("ankle2", 10, 9, 5, contact_bodies=(5, 6, 7)),
        Joint("hip3", 11, 10, 6, contact_bodies=(1, 8)),
        Joint("ankle3", 12, 11, 7, contact_bodies=(8, 9, 10)),
        Joint("hip4", 13, 12, 0, contact_bodies=(1, 11)),
        Joint("ankle4", 14, 13, 1, contact_bodies=(11, 12, 13)),
    ),
    edges=(
        ("ankle4", "hip4"),
        ("ankle1", "hip1"),
        ("ankle2", "hip2"),
        ("ankle3", "hip3"),
        ("hip4", "hip1", "hip2", "hip3"),
    ),
    local_categories=(("qpos", "qvel", "cfrc_ext"), ("qpos",)),
    global_qpos=(2, 3, 4, 5, 6),  # torso height and orientation quaternion
    global_qvel=(0, 1, 2, 3, 4, 5),
    state_skipped_qpos=2,
    contact_forces=True,
    rules=AntRules(),
)

HALFCHEETAH_2X3 = Task(
    "halfcheetah_2x3_v0", HALFCHEETAH, (("bthigh", "bshin", "bfoot"), ("fthigh", "fshin", "ffoot"))
)
ANT_2X4 = Task(
    "ant_2x4_v0",
    ANT,
    (("hip1", "ankle1", "hip2", "ankle2"), ("hip3", "ankle3", "hip4", "ankle4")),
)
ANT_4X2 = Task(
    "ant_4x2_v0",
    ANT,
    (("hip1", "ankle1"), ("hip2", "ankle2"), ("hip3", "ankle3"), ("hip4", "ankle4")),
)
