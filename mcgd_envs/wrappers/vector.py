"""A shift carried out on every world of a :class:`~mcgd_envs.vector.VectorEnv`.

Same semantics as the PettingZoo wrappers: world ``b``'s plan is drawn from
``env.np_random[b]`` right after the world's own reset draws, so world ``b`` under a shift
follows exactly the parallel env reset with ``seed + b`` under the same shift.

Planned attributes are put in force for their step (at reset for step 0, else right after the
step before), so ``attributes`` read between steps are those of the coming step.

``infos["shift"]`` is a list of ``B`` reports (one per world, for the episode the returned
observation belongs to); ``infos["final_shift"]`` holds the report of the episode that just
ended, where a world ended.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np

from mcgd_envs.copying import WritableWhenUnpickled
from mcgd_envs.vector import VectorEnv, checked_hold
from mcgd_envs.wrappers.parallel import shift_report
from mcgd_envs.wrappers.rules import ShiftPlan, ShiftRule


class ShiftedVectorEnv(WritableWhenUnpickled):
    """``env`` with ``rule`` planned for every episode of every world.

    Every world plans with a copy of ``rule`` of its own, so a rule that keeps state across
    episodes (``AttributeShiftRule(resample=False)`` keeps its first plan) keeps it per world,
    and world ``b`` behaves as the parallel env seeded ``seed + b``.
    """

    def __init__(self, env: VectorEnv, rule: ShiftRule):
        rule.check(list(env.attributes), getattr(env, "max_cycles", None))
        self.env = env
        self.rule = rule
        self._world_rules = [copy.deepcopy(rule) for _ in range(env.num_envs)]
        self._plans: list[ShiftPlan | None] = [None] * env.num_envs
        self._reports: list[dict] = [{} for _ in range(env.num_envs)]
        self._plan_steps = np.zeros(env.num_envs, dtype=np.int64)
        self._later_steps = np.full(env.num_envs, -1, dtype=np.int64)  # -1: no second change
        self._steps = np.zeros(env.num_envs, dtype=np.int64)

    def __getattr__(self, name: str) -> Any:
        if name.startswith("_") or "env" not in self.__dict__:  # e.g. while being unpickled
            raise AttributeError(name)
        return getattr(self.env, name)

    def reset(self, seed: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        observations, infos = self.env.reset(seed=seed)
        self._begin_episodes(np.arange(self.env.num_envs))
        return observations, {
            **infos,
            "attributes": self.env.attributes,
            "shift": list(self._reports),
        }

    def step(self, actions: np.ndarray, hold: np.ndarray | None = None):
        """:meth:`mcgd_envs.vector.VectorEnv.step`; a held world's plan waits with it."""
        if self._plans[0] is None:
            raise RuntimeError("call reset() before step().")
        moved = ~checked_hold(hold, self.env.num_envs)
        observations, rewards, terminated, truncated, infos = self.env.step(actions, hold)
        self._steps += moved
        ended_mask = terminated | truncated
        changing = moved & ~ended_mask
        self._apply(np.flatnonzero((self._steps == self._plan_steps) & changing))
        self._apply(np.flatnonzero((self._steps == self._later_steps) & changing), later=True)
        ended = np.flatnonzero(ended_mask)
        final_reports = [
            self._reports[b] if b in set(ended) else None for b in range(self.env.num_envs)
        ]
        if len(ended):
            self._begin_episodes(ended)
        infos = {
            **infos,
            "attributes": self.env.attributes,
            "shift": list(self._reports),
            "final_shift": final_reports,
        }
        return observations, rewards, terminated, truncated, infos

    def _begin_episodes(self, worlds: np.ndarray) -> None:
        attributes = self.env.attributes
        joints = getattr(self.env, "agent_joints", None)
        for b in worlds:
            world_attributes = {name: values[b] for name, values in attributes.items()}
            plan = self._world_rules[b].plan(
                self.env.np_random[b], world_attributes, self.env.possible_agents, joints
            )
            self._plans[b] = plan
            self._reports[b] = shift_report(self.rule, plan)
            self._plan_steps[b] = plan.step
            self._later_steps[b] = -1 if plan.later_step is None else plan.later_step
        self._steps[worlds] = 0
        self._apply(worlds[self._plan_steps[worlds] == 0])
        self._apply(worlds[self._later_steps[worlds] == 0], later=True)

    def _apply(self, worlds: np.ndarray, later: bool = False) -> None:
        """Puts the plans' values (their ``later_values`` with ``later``) of ``worlds`` in
        force."""
        stage = [self._plans[b].later_values if later else self._plans[b].values for b in worlds]
        if len(worlds) == 0 or not stage[0]:  # severity 0: nothing to set
            return
        self.env.set_attributes(
            worlds, **{name: np.stack([values[name] for values in stage]) for name in stage[0]}
        )
