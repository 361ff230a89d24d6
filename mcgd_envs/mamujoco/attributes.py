"""Physical attributes of a batch of worlds: power, joint power, density and friction multipliers.

All four are multipliers of the model's own values, 1.0 being the standard model:

* ``power`` ``(B, N)`` and ``joint_power`` ``(B, N, act_dim)``: the actuator ``a`` of agent
  ``i``'s action entry ``j`` gets ``actuator_gear[a, 0] = base_gear[a] * power[i] *
  joint_power[i, j]`` (joint torque scales exactly with it; a joint power of 0 is a joint that
  stopped acting, the MuJoCo unit of the dropout shift);
* ``density`` ``(B,)``: every body gets ``body_mass = base_mass * density`` and
  ``body_inertia = base_inertia * density``, then ``mujoco.mj_setConst`` refreshes the derived
  constants;
* ``friction`` ``(B,)``: every geom, the floor included, gets
  ``geom_friction[:, 0] = base_friction * friction`` (MuJoCo uses the larger coefficient of the two
  geoms in contact, so the floor must change too).

Values are always computed from the stored base values, so setting attributes never compounds.
The paper's absolute values (density 1000, friction 0.4 for HalfCheetah) are multiplier 1.0.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np

ATTRIBUTE_NAMES = ("power", "joint_power", "density", "friction")


_PER = {
    "power": "(worlds, agents)",
    "joint_power": "(worlds, agents, action entries)",
    "density": "(worlds,)",
    "friction": "(worlds,)",
}


class PhysicalAttributes:
    """The attributes in force in ``B`` worlds and their application to each world's model.

    Args:
        models: one ``MjModel`` per world, all compiled from the same file and unmodified.
        actuators: ``int (N, act_dim)``, the actuators of each agent.
    """

    def __init__(self, models: Sequence[mujoco.MjModel], actuators: np.ndarray):
        reference = models[0]
        self._models = list(models)
        self._actuators = actuators
        self._scratch = mujoco.MjData(reference)  # mj_setConst overwrites the data it is given
        self._base_gear = reference.actuator_gear[:, 0].copy()
        self._base_mass = reference.body_mass.copy()
        self._base_inertia = reference.body_inertia.copy()
        self._base_friction = reference.geom_friction[:, 0].copy()
        num_worlds, num_agents = len(models), len(actuators)
        self.power = np.ones((num_worlds, num_agents))
        self.joint_power = np.ones((num_worlds, *actuators.shape))
        self.density = np.ones(num_worlds)
        self.friction = np.ones(num_worlds)
        self.snapshot = self._snapshot()
        """The attributes as last set, read-only: ``power (B, N)``, ``joint_power (B, N,
        act_dim)``, ``density (B,)``, ``friction (B,)``; a new dict after every :meth:`set`."""

    def set(self, worlds: np.ndarray, **values: np.ndarray) -> None:
        """Sets any of ``power (W, N)``, ``joint_power (W, N, act_dim)``, ``density (W,)``,
        ``friction (W,)`` for ``worlds (W,)``.

        Raises:
            ValueError: for an unknown name, a wrong shape, a non-finite value, a negative power
                or friction, or a density that is not positive.
        """
        worlds = self._checked_worlds(worlds)
        unknown = sorted(set(values) - set(ATTRIBUTE_NAMES))
        if unknown:
            raise ValueError(
                f"unknown attribute(s) {unknown}; the attributes are {list(ATTRIBUTE_NAMES)}."
            )
        checked = {name: self._checked(name, value, len(worlds)) for name, value in values.items()}
        for name, value in checked.items():
            getattr(self, name)[worlds] = value
        for world in worlds.tolist():
            self._apply(world, checked)
        self.snapshot = self._snapshot()

    def restore_standard(self, worlds: Sequence[int]) -> None:
        """Puts every attribute of ``worlds`` back to its standard value 1.0 (what a reset
        does: attributes hold for one episode). Worlds already standard are left untouched."""
        for world in worlds:
            changed = {
                name: 1.0 for name in ATTRIBUTE_NAMES if (getattr(self, name)[world] != 1.0).any()
            }
            if changed:
                for name in changed:
                    getattr(self, name)[world] = 1.0
                self._apply(world, changed)
                self.snapshot = self._snapshot()

    def _apply(self, world: int, changed: dict[str, np.ndarray]) -> None:
        model = self._models[world]
        if "power" in changed or "joint_power" in changed:
            multiplier = np.empty_like(self._base_gear)
            multiplier[self._actuators] = self.power[world][:, None] * self.joint_power[world]
            model.actuator_gear[:, 0] = self._base_gear * multiplier
        if "density" in changed:
            model.body_mass[:] = self._base_mass * self.density[world]
            model.body_inertia[:] = self._base_inertia * self.density[world]
            mujoco.mj_setConst(model, self._scratch)
        if "friction" in changed:
            model.geom_friction[:, 0] = self._base_friction * self.friction[world]

    def _snapshot(self) -> dict[str, np.ndarray]:
        """Read-only copies of the attributes, shared by every info dict until the next set."""
        snapshot = {name: getattr(self, name).copy() for name in ATTRIBUTE_NAMES}
        for values in snapshot.values():
            values.flags.writeable = False
        return snapshot

    def _checked_worlds(self, worlds: np.ndarray) -> np.ndarray:
        worlds = np.asarray(worlds)
        num_worlds = len(self._models)
        if worlds.ndim != 1 or worlds.dtype.kind not in "iu":
            raise ValueError(f"worlds must be a 1-D array of int world indices, got {worlds!r}.")
        if ((worlds < 0) | (worlds >= num_worlds)).any() or len(set(worlds.tolist())) < len(worlds):
            raise ValueError(
                f"worlds must be distinct indices in [0, {num_worlds}), got {worlds.tolist()}."
            )
        return worlds

    def _checked(self, name: str, value: np.ndarray, num_worlds: int) -> np.ndarray:
        shape = (num_worlds, *getattr(self, name).shape[1:])
        array = np.asarray(value, dtype=np.float64)
        if array.shape != shape:
            per = _PER[name]
            raise ValueError(f"{name} must have shape {shape} {per}, got {array.shape}.")
        if not np.isfinite(array).all():
            raise ValueError(f"{name} must be finite, got {array.tolist()}.")
        if name == "density" and (array <= 0).any():
            raise ValueError(f"density multipliers must be > 0 (1.0 is standard), got {array}.")
        if name != "density" and (array < 0).any():
            raise ValueError(f"{name} multipliers must be >= 0 (1.0 is standard), got {array}.")
        return array
