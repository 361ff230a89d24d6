"""The engine shared by the PettingZoo and the vector environments: ``B`` worlds of one task.

Each world owns an ``MjModel`` (its physical attributes may differ) copied from one compiled
model, and an ``MjData``. A step writes the controls, calls ``mujoco.mj_step(model, data,
frame_skip)`` (and ``mj_rnePostConstraint`` where contact forces are used, as Gymnasium does),
and copies ``qpos``, ``qvel`` and the clipped contact forces into one row of the physics matrix;
observations and states are then single gathers (:mod:`mcgd_envs.mamujoco.index_maps`).
Resets draw the same noise as Gymnasium's ``MujocoEnv``: ``qpos0 + U(-0.1, 0.1)`` and
``0.1 * N(0, 1)`` velocities, from the world's generator.
"""

from __future__ import annotations

import copy
import weakref
from collections.abc import Iterable, Sequence

import mujoco
import numpy as np

from mcgd_envs.mamujoco.attributes import ATTRIBUTE_NAMES, PhysicalAttributes
from mcgd_envs.mamujoco.index_maps import PhysicsLayout, build_index_maps
from mcgd_envs.mamujoco.models import load_model
from mcgd_envs.mamujoco.tasks import Task
from mcgd_envs.mamujoco.world_process import WorldProcess

RESET_NOISE_SCALE = 0.1  # Gymnasium's default for HalfCheetah-v5 and Ant-v5
CONTACT_FORCE_RANGE = (-1.0, 1.0)  # Ant-v5's default, also MaMuJoCo's observation clip


class MujocoWorlds:
    """``num_worlds`` copies of ``task``'s robot, stepped with arrays.

    Args:
        task: the task.
        num_worlds: ``B``.
        processes: 1 steps every world in this process; 2 steps the second half of the worlds
            (``B // 2``: none of a single world) in a child process at the same time
            (:mod:`mcgd_envs.mamujoco.world_process`), which gives the same numbers.

    Attributes:
        models: one ``MjModel`` per world (for worlds in the child process, a copy with the
            same attributes).
        datas: one ``MjData`` per world stepped in this process.
        layout, maps: the physics-vector layout and the index maps.
        physics: ``float64 (B, layout.size)``, each world's physics vector after its last
            reset or step.
        forward_positions: ``float64 (B,)``, each world's forward coordinate then (see
            ``LocomotionRules.forward_coordinate``).
        agent_ctrl_slots: per agent, where its action goes in ``data.ctrl``: a slice or an
            index array.
        first_ctrl: world 0's ``data.ctrl``, where :meth:`step_one` finds its actions.
        attributes: the physical attributes of every world (change them with
            :meth:`set_attributes`).
        agent_joint_names: per agent, the MuJoCo names of the joints its actuators drive, in
            the order of its action entries.
        dt: seconds per step (``timestep * frame_skip``).
    """

    def __init__(self, task: Task, num_worlds: int, processes: int = 1):
        if processes not in (1, 2):
            raise ValueError(f"processes must be 1 or 2, got {processes}.")
        robot = task.robot
        model = load_model(robot.xml_file)
        self.task = task
        self.models = [model] + [copy.copy(model) for _ in range(num_worlds - 1)]
        self._local = num_worlds - num_worlds // 2 if processes == 2 else num_worlds
        self.datas = [mujoco.MjData(world_model) for world_model in self.models[: self._local]]
        self.layout = PhysicsLayout(model.nq, model.nv, model.nbody, robot.contact_forces)
        self.maps = build_index_maps(task, self.layout, model.nu)
        self.attributes = PhysicalAttributes(self.models, self.maps.actuators)
        self.agent_joint_names = tuple(
            tuple(_actuated_joint_name(model, actuator) for actuator in actuators)
            for actuators in self.maps.actuators
        )
        self.dt = model.opt.timestep * robot.frame_skip
        self.physics = np.zeros((num_worlds, self.layout.size))
        self.forward_positions = np.zeros(num_worlds)
        # Gathers from the flat matrix: one 1-D fancy index is much cheaper than physics[:, index].
        self._flat_physics = self.physics.reshape(-1)
        row_offsets = np.arange(num_worlds) * self.layout.size
        self._flat_observation_index = row_offsets[:, None, None] + self.maps.observation
        self._flat_state_index = row_offsets[:, None] + self.maps.state
        self._ctrl_order = _unless_identity(self.maps.ctrl_order)
        self.agent_ctrl_slots = [_as_slice(actuators) for actuators in self.maps.actuators]
        self._ctrl_scale = ctrl_scale(model)
        self._init_qpos = model.qpos0.copy()
        self._init_qvel = np.zeros(model.nv)
        self._rules = robot.rules
        self._frame_skip = robot.frame_skip
        self._contact_forces = robot.contact_forces
        joint_state = self.physics[:, : self.layout.joint_state_size]
        contact = self.physics[:, self.layout.joint_state_size :]
        self._joint_state, self._contact = joint_state, contact
        self._first_world_rows = (joint_state[0], contact[0])
        nq = model.nq
        # Per world of this process: model, data, its arrays ctrl, qpos, qvel, cfrc_ext and
        # forward coordinate, and its rows of physics: qpos, qvel, contact forces; looked up
        # once (MjData's arrays keep their memory) to keep attribute access out of the loop.
        self._world_views = [
            (
                self.models[b],
                data,
                data.ctrl,
                data.qpos,
                data.qvel,
                data.cfrc_ext.reshape(-1),
                robot.rules.forward_coordinate(data),
                joint_state[b, :nq],
                joint_state[b, nq:],
                contact[b],
            )
            for b, data in enumerate(self.datas)
        ]
        self.first_ctrl = self.datas[0].ctrl
        self._first_world_views = self._world_views[:1]
        self._child = None
        if self._local < num_worlds:
            self._child = WorldProcess(
                task, num_worlds - self._local, model.nu, self.layout.size, type(self)
            )
            weakref.finalize(self, self._child.close)

    def __getstate__(self) -> dict:
        """What a copy is rebuilt from (:mod:`mcgd_envs.copying`): the constructor's arguments,
        the attributes, a copy of every world's ``MjData`` and the recorded physics."""
        return {
            "arguments": (self.task, len(self.models), 1 if self._child is None else 2),
            "attributes": {name: getattr(self.attributes, name).copy() for name in ATTRIBUTE_NAMES},
            "datas": self.data_copies(),
            "physics": self.physics.copy(),
            "forward_positions": self.forward_positions.copy(),
        }

    def __setstate__(self, state: dict) -> None:
        """Builds the worlds anew (a child process of their own included) and puts them where
        the original's stood."""
        self.__init__(*state["arguments"])
        for world in range(len(self.models)):
            changed = {
                name: values[world : world + 1]
                for name, values in state["attributes"].items()
                if (values[world] != 1.0).any()
            }
            if changed:
                self.set_attributes(np.array([world]), **changed)
        self.load_datas(state["datas"])
        self.physics[:] = state["physics"]
        self.forward_positions[:] = state["forward_positions"]

    def data_copies(self) -> list[mujoco.MjData]:
        """A copy of every world's ``MjData`` (the child's worlds' too), in world order."""
        copies = [copy.copy(data) for data in self.datas]
        if self._child is not None:
            copies += self._child.data_copies()
        return copies

    def load_datas(self, datas: Sequence[mujoco.MjData]) -> None:
        """Copies ``datas`` (one per world, of models of the same robot) into the worlds'
        own ``MjData`` (``mj_copyData``, which keeps their arrays, so every view stays)."""
        for world, data in enumerate(self.datas):
            mujoco.mj_copyData(data, self.models[world], datas[world])
        if self._child is not None:
            self._child.load_datas(list(datas[self._local :]))

    def reset(self, worlds: Iterable[int], generators: Sequence[np.random.Generator]) -> None:
        """Resets ``worlds``, world ``b`` drawing its noise from ``generators[b]``; their
        attributes go back to the standard 1.0 first (attributes hold for one episode)."""
        worlds = list(worlds)
        nq, nv, noise = self.layout.nq, self.layout.nv, RESET_NOISE_SCALE
        qpos, qvel = np.empty((len(worlds), nq)), np.empty((len(worlds), nv))
        for index, world in enumerate(worlds):
            rng = generators[world]
            qpos[index] = self._init_qpos + rng.uniform(low=-noise, high=noise, size=nq)
            qvel[index] = self._init_qvel + noise * rng.standard_normal(nv)
        self.reset_to(worlds, qpos, qvel)

    def reset_to(self, worlds: Sequence[int], qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Resets ``worlds (W,)`` to joint positions ``qpos (W, nq)`` and velocities
        ``qvel (W, nv)``, with the standard attributes."""
        self.attributes.restore_standard(worlds)
        child_worlds = []
        for index, world in enumerate(worlds):
            if world >= self._local:
                child_worlds.append(index)
                continue
            model, data = self.models[world], self.datas[world]
            mujoco.mj_resetData(model, data)
            data.qpos[:], data.qvel[:] = qpos[index], qvel[index]
            mujoco.mj_forward(model, data)
            self._record(world, self._world_views[world])
        if child_worlds:
            child_world_ids = [worlds[index] - self._local for index in child_worlds]
            self._child.reset_to(child_world_ids, qpos[child_worlds], qvel[child_worlds])
            self._collect_child()

    def set_attributes(self, worlds: np.ndarray, **values: np.ndarray) -> None:
        """:meth:`PhysicalAttributes.set` of ``worlds (W,)``, in the child process too."""
        self.attributes.set(worlds, **values)
        worlds = np.asarray(worlds).reshape(-1)
        in_child = worlds >= self._local
        if in_child.any():
            child_values = {name: np.asarray(value)[in_child] for name, value in values.items()}
            self._child.set_attributes(worlds[in_child] - self._local, child_values)

    def step(
        self,
        agent_actions: np.ndarray,
        next_step_soon: bool = False,
        moving: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Steps every world, or the worlds of ``moving``.

        Args:
            agent_actions: validated actions in ``[-1, 1]``, ``float64 (B, N, act_dim)``.
            next_step_soon: the caller will step again right away, with no work of its own in
                between: the child process stays ready for it instead of sleeping.
            moving: ``bool (B,)``, the worlds to step (``None``: all); the others stay as they
                are (their rewards and terminations carry no meaning).

        Returns:
            Team rewards ``float64 (B,)`` and terminations ``bool (B,)`` (new arrays).
        """
        ctrl = self._controls(agent_actions.reshape(len(self.models), -1))
        x_before = self.forward_positions.copy()
        if self._child is not None:
            child_moving = None if moving is None else moving[self._local :]
            self._child.start_advance(ctrl[self._local :], next_step_soon, child_moving)
        self.advance(ctrl[: self._local], None if moving is None else moving[: self._local])
        if self._child is not None:
            self._collect_child()
        x_velocity = (self.forward_positions - x_before) / self.dt
        return self._rules.outcome(x_velocity, ctrl, self._joint_state, self._contact)

    def advance(self, ctrl: np.ndarray, moving: np.ndarray | None = None) -> None:
        """Steps the worlds of this process with controls ``ctrl (B_here, nu)`` (only those
        of ``moving``, ``bool (B_here,)``, where given) and records their physics, without
        scoring the step."""
        worlds = range(len(self._world_views)) if moving is None else np.flatnonzero(moving)
        for world in worlds:
            self._world_views[world][2][:] = ctrl[world]  # data.ctrl
        self._physics([self._world_views[world] for world in worlds])
        for world in worlds:
            self._record(world, self._world_views[world])

    def step_one(self) -> tuple[float, bool]:
        """Steps the only world of a one-world engine with the actions already written to
        :attr:`first_ctrl`: :meth:`step` with Python scalars, for the PettingZoo env, whose
        step would otherwise spend more time in numpy calls on one-row arrays than in the
        physics.

        Returns:
            The team reward and whether the episode terminated.
        """
        views = self._world_views[0]
        ctrl = views[2]
        if self._ctrl_scale is not None:
            ctrl[:] = self._scaled(ctrl)
        x_before = self.forward_positions[0]
        self._physics(self._first_world_views)
        self._record(0, views)
        x_velocity = (self.forward_positions[0] - x_before) / self.dt
        return self._rules.outcome_of_one(x_velocity, ctrl, *self._first_world_rows)

    def _controls(self, ctrl: np.ndarray) -> np.ndarray:
        """``data.ctrl`` of every world, ``(B, nu)``, from the actions of each world's agents
        one after the other, ``(B, N * act_dim)``."""
        if self._ctrl_order is not None:
            # take returns C order, so each row's dot product is the one step_one takes of
            # the contiguous data.ctrl (a strided row can sum in another order).
            ctrl = ctrl.take(self._ctrl_order, axis=1)
        return self._scaled(ctrl)

    def _scaled(self, ctrl: np.ndarray) -> np.ndarray:
        """Actions in ``[-1, 1]`` (``(..., nu)``) mapped onto each actuator's ``ctrlrange``."""
        if self._ctrl_scale is None:
            return ctrl
        center, half_range = self._ctrl_scale
        return center + half_range * ctrl

    def observations(self) -> np.ndarray:
        """Every agent's observation, ``float64 (B, N, obs_dim)`` (a new array)."""
        return self._flat_physics[self._flat_observation_index]

    def states(self) -> np.ndarray:
        """Global states, ``float64 (B, state_dim)`` (a new array)."""
        return self._flat_physics[self._flat_state_index]

    def close(self) -> None:
        """Ends the child process, if any."""
        if self._child is not None:
            self._child.close()

    def _collect_child(self) -> None:
        """Waits for the child's last job and copies its physics rows into ours."""
        child_rows = slice(self._local, None)
        self._child.wait(self.physics[child_rows], self.forward_positions[child_rows])

    def _physics(self, world_views: list[tuple]) -> None:
        """``mj_step`` (and ``mj_rnePostConstraint``) of the worlds of ``world_views``."""
        frame_skip, contact_forces = self._frame_skip, self._contact_forces
        for views in world_views:
            mujoco.mj_step(views[0], views[1], frame_skip)  # model, data
            if contact_forces:
                mujoco.mj_rnePostConstraint(views[0], views[1])

    def _record(self, world: int, views: tuple) -> None:
        """Copies world ``world``'s joint state and clipped contact forces into ``physics``
        (``views``: its entry of ``_world_views``)."""
        _, _, _, data_qpos, data_qvel, data_contact, forward, qpos, qvel, contact = views
        qpos[:] = data_qpos
        qvel[:] = data_qvel
        if self._contact_forces:
            low, high = CONTACT_FORCE_RANGE  # np.minimum/np.maximum: np.clip, but faster
            np.maximum(np.minimum(data_contact, high, out=contact), low, out=contact)
        self.forward_positions[world] = forward[0]


def _actuated_joint_name(model: mujoco.MjModel, actuator: int) -> str:
    """The MuJoCo name of the joint ``actuator`` drives."""
    return mujoco.mj_id2name(
        model, mujoco.mjtObj.mjOBJ_JOINT, int(model.actuator_trnid[actuator, 0])
    )


def _as_slice(indices: np.ndarray) -> slice | np.ndarray:
    """``indices`` as a slice where they are consecutive (assigning to a slice is cheaper)."""
    first = int(indices[0])
    if np.array_equal(indices, np.arange(first, first + len(indices))):
        return slice(first, first + len(indices))
    return indices


def _unless_identity(order: np.ndarray) -> np.ndarray | None:
    """``order``, or ``None`` where it is ``0, 1, ..., n - 1`` (nothing to reorder)."""
    return None if np.array_equal(order, np.arange(len(order))) else order


def ctrl_scale(model: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray] | None:
    """``(center, half_range)`` mapping ``[-1, 1]`` onto each actuator's ``ctrlrange``.

    ``None`` where every range is ``[-1, 1]`` (HalfCheetah, Ant): the map is the identity.
    """
    low, high = model.actuator_ctrlrange.T
    center, half_range = (high + low) / 2.0, (high - low) / 2.0
    if np.all(center == 0.0) and np.all(half_range == 1.0):
        return None
    return center, half_range
