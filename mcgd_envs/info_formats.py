"""How per-agent infos are laid out: ``info_format="flat"`` (the default) or ``"nested"``.

Every face takes the keyword (``make_parallel``, ``make_aec``, ``gymnasium.make``, the task
modules' ``parallel_env`` and ``env``):

* ``"flat"``: every agent's infos is a flat dict of numpy arrays with the same keys, dtypes
  and shapes at reset and after every step, in every id of a task whatever its shift (so
  libraries that turn infos into tensors or stack them, such as TorchRL, take them as they
  are);
* ``"nested"``: the readable report each family documents, e.g.
  ``infos[agent]["attributes"]["speed"]`` and, in shifted worlds, ``infos[agent]["shift"]``
  (with strings such as the name of the agent that drops out).

The flat keys:

===============================  ==============  ============================================
key                              dtype, shape    value
===============================  ==============  ============================================
``attributes/<name>``            float64, as     the attribute in force for the coming step
                                 the attribute   (``speed (N,)``; ``power (N,)``,
                                                 ``joint_power (N, act_dim)``, ``density ()``,
                                                 ``friction ()``)
``prey_reward`` (Tag, World)     float64 ``()``  the prey's reward of the step; 0 at reset
``shift/name_index``             int64 ``()``    index into :data:`SHIFT_NAMES`: 0 unshifted,
                                                 1 attribute shift, 2 dropout
``shift/from_step``              int64 ``()``    step from which the shift holds; -1 unshifted
``shift/<name>_agents``          bool ``(N,)``   for each per-agent attribute: the agents whose
                                                 value the attribute shift redrew this episode
                                                 (all False under other shifts or none)
``shift/dropout_agent_index``    int64 ``()``    index in ``possible_agents`` of the agent that
                                                 drops out (or whose joint drops); -1 if none
``shift/dropout_joint_index``    int64 ``()``    worlds with joints (MuJoCo) only: index of the
                                                 dropped joint among that agent's action
                                                 entries (``env.agent_joints[agent][index]``);
                                                 -1 if no joint drops
``shift/dropout_step``           int64 ``()``    step from which the agent or joint is
                                                 dropped; -1 if none
``shift/late_dropout_step``      int64 ``()``    step at which a dropout severity with a
                                                 fraction drops its last unit; -1 if none
``shift/dropout_agents``         bool ``(N,)``   every agent that drops out (or one of whose
                                                 joints drops): one, or ``k`` at a dropout
                                                 severity ``k >= 2``
``shift/dropout_joints``         bool ``(N, J)`` worlds with joints only: every dropped joint,
                                                 by agent and action entry
===============================  ==============  ============================================

Examples:
    >>> import mcgd_envs
    >>> env = mcgd_envs.make_parallel("mcgd/Spread-Dropout-v0")
    >>> _, infos = env.reset(seed=0)
    >>> int(infos["agent_0"]["shift/dropout_agent_index"])
    2
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from pettingzoo import ParallelEnv
from pettingzoo.utils import BaseParallelWrapper

INFO_FORMATS = ("flat", "nested")
"""The values ``info_format=`` takes; the first is the default."""

SHIFT_NAMES = ("none", "attribute", "dropout")
"""``shift/name_index`` indexes this tuple."""

NO_INDEX = -1
"""The integer of a step, agent or joint that does not exist (no shift, nothing drops)."""


def checked_info_format(info_format: Any) -> str:
    """``info_format`` itself, or a ValueError naming the values allowed."""
    if not isinstance(info_format, str) or info_format not in INFO_FORMATS:
        allowed = ", ".join(repr(name) for name in INFO_FORMATS)
        raise ValueError(f"info_format must be one of {allowed}, got {info_format!r}.")
    return info_format


@dataclass(frozen=True)
class FlatInfoLayout:
    """The flat keys of one environment and how nested infos map onto them.

    Attributes:
        agents: the ``N`` agent names, in ``possible_agents`` order.
        attribute_shapes: attribute name -> shape of its value in one world.
        agent_joints: per agent, its joint names in action order; ``None`` in worlds without
            joints (MPE).
        step_defaults: numeric infos that only steps report -> the value they take at reset.
    """

    agents: tuple[str, ...]
    attribute_shapes: Mapping[str, tuple[int, ...]]
    agent_joints: Mapping[str, Sequence[str]] | None
    step_defaults: Mapping[str, float]

    @classmethod
    def of(cls, env: ParallelEnv) -> FlatInfoLayout:
        """The layout of a parallel env of this suite (shift wrappers included).

        The env's world tells its attributes, its ``agent_joints`` where it has joints, and
        its ``step_info_defaults`` where steps add infos that resets lack.
        """
        world = env.unwrapped
        return cls(
            agents=tuple(env.possible_agents),
            attribute_shapes={name: np.shape(value) for name, value in world.attributes.items()},
            agent_joints=getattr(world, "agent_joints", None),
            step_defaults=step_info_defaults(env),
        )

    def flatten(self, info: Mapping[str, Any]) -> dict[str, np.ndarray]:
        """One agent's flat infos (the table in the module docstring) from its nested infos."""
        unknown = set(info) - {"attributes", "shift", *self.step_defaults}
        if unknown:
            raise ValueError(f"infos {sorted(unknown)} have no flat form.")
        flat = {
            f"attributes/{name}": np.array(info["attributes"][name], dtype=np.float64)
            for name in self.attribute_shapes
        }
        for name, default in self.step_defaults.items():
            flat[name] = np.array(info.get(name, default), dtype=np.float64)
        flat.update(self.flat_shift(info.get("shift")))
        return flat

    def flat_shift(self, report: Mapping[str, Any] | None) -> dict[str, np.ndarray]:
        """The ``shift/...`` entries of an episode's shift report (``None``: unshifted)."""
        report = {"name": SHIFT_NAMES[0]} if report is None else report
        masks = [f"{name}_agents" for name in self._per_agent_attributes]
        known = {
            "name",
            "from_step",
            "dropout_step",
            "dropout_agent",
            "dropout_joint",
            "dropout_agents",
            "dropout_joints",
            "late_dropout_step",
            *masks,
        }
        unknown = set(report) - known
        if unknown:
            raise ValueError(f"shift report entries {sorted(unknown)} have no flat form.")
        agent = report.get("dropout_agent")
        flat = {
            "shift/name_index": _integer(SHIFT_NAMES.index(report["name"])),
            "shift/from_step": _integer(report.get("from_step", NO_INDEX)),
            "shift/dropout_agent_index": _integer(
                NO_INDEX if agent is None else self.agents.index(agent)
            ),
            "shift/dropout_step": _integer(report.get("dropout_step", NO_INDEX)),
            "shift/late_dropout_step": _integer(report.get("late_dropout_step", NO_INDEX)),
        }
        for mask in masks:
            flat[f"shift/{mask}"] = np.isin(self.agents, report.get(mask, ()))
        dropped_joints = report.get("dropout_joints")
        if dropped_joints is None and report.get("dropout_joint") is not None:
            dropped_joints = [[agent, report["dropout_joint"]]]
        dropped = report.get("dropout_agents", [] if agent is None else [agent])
        dropped = [*dropped, *(owner for owner, _ in dropped_joints or ())]
        flat["shift/dropout_agents"] = np.isin(self.agents, dropped)
        if self.agent_joints is not None:
            joint = report.get("dropout_joint")
            flat["shift/dropout_joint_index"] = _integer(
                NO_INDEX if joint is None else list(self.agent_joints[agent]).index(joint)
            )
            flat["shift/dropout_joints"] = self._joint_mask(dropped_joints or ())
        return flat

    def _joint_mask(self, dropped: Sequence[Sequence[str]]) -> np.ndarray:
        """bool ``(N, J)``: the ``[agent, joint]`` pairs of ``dropped``."""
        width = max(len(names) for names in self.agent_joints.values())
        mask = np.zeros((len(self.agents), width), dtype=bool)
        for owner, joint in dropped:
            mask[self.agents.index(owner), list(self.agent_joints[owner]).index(joint)] = True
        return mask

    @property
    def _per_agent_attributes(self) -> list[str]:
        return [name for name, shape in self.attribute_shapes.items() if len(shape) >= 1]


def step_info_defaults(env: ParallelEnv) -> Mapping[str, float]:
    """The numeric per-agent infos that ``env``'s steps add and its resets lack, with their
    reset value (``{"prey_reward": 0.0}`` in Tag and World; worlds without such infos do not
    define ``step_info_defaults``)."""
    return getattr(env.unwrapped, "step_info_defaults", {})


def _integer(value: int) -> np.ndarray:
    return np.array(value, dtype=np.int64)


class FlatInfos(BaseParallelWrapper):
    """A parallel env whose per-agent infos are flat (see the module docstring)."""

    def __init__(self, env: ParallelEnv):
        super().__init__(env)
        self.layout = FlatInfoLayout.of(env)

    def reset(self, seed: int | None = None, options: dict | None = None):
        observations, infos = self.env.reset(seed=seed, options=options)
        return observations, self._flat(infos)

    def step(self, actions: dict[str, np.ndarray]):
        observations, rewards, terminations, truncations, infos = self.env.step(actions)
        return observations, rewards, terminations, truncations, self._flat(infos)

    def _flat(self, infos: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, np.ndarray]]:
        return {agent: self.layout.flatten(info) for agent, info in infos.items()}
