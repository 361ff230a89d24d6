"""Shift wrappers for PettingZoo parallel environments.

Examples:
    >>> import mcgd_envs
    >>> env = AgentDropout(mcgd_envs.make_parallel("mcgd/Spread-v0"), dropout_step=(5, 15))
    >>> observations, infos = env.reset(seed=0)  # infos[agent]["shift"]: who drops when
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from pettingzoo.utils import BaseParallelWrapper

from mcgd_envs.wrappers.rules import AttributeShiftRule, DropoutRule, ShiftPlan, ShiftRule


def shift_report(rule: ShiftRule, plan: ShiftPlan) -> dict:
    """What ``infos[agent]["shift"]`` holds for an episode run under ``plan``."""
    return {"name": rule.name, "from_step": plan.step, **plan.info}


class ShiftWrapper(BaseParallelWrapper):
    """Carries out a :class:`~mcgd_envs.wrappers.rules.ShiftRule` in a parallel env: at every
    reset the rule plans the episode from the env's own generator, and the planned attributes
    are put in force for the planned step (at reset for step 0, else right after the step
    before), so ``attributes`` read between steps are always those of the coming step."""

    def __init__(self, env, rule: ShiftRule):
        super().__init__(env)
        rule.check(list(env.unwrapped.attributes), getattr(env.unwrapped, "max_cycles", None))
        self.rule = rule
        self._plan: ShiftPlan | None = None
        self._report: dict = {}
        self._step = 0

    def reset(self, seed: int | None = None, options: dict | None = None):
        observations, infos = self.env.reset(seed=seed, options=options)
        world = self.env.unwrapped
        self._plan = self.rule.plan(
            world.np_random,
            world.attributes,
            world.possible_agents,
            getattr(world, "agent_joints", None),
        )
        self._report = shift_report(self.rule, self._plan)
        self._step = 0
        self._apply_if_due()
        return observations, self._annotate(infos)

    def step(self, actions):
        if self._plan is None:
            raise RuntimeError("call reset() before step().")
        observations, rewards, terminations, truncations, infos = self.env.step(actions)
        self._step += 1
        self._apply_if_due()
        return observations, rewards, terminations, truncations, self._annotate(infos)

    def _apply_if_due(self) -> None:
        plan = self._plan
        if self._step == plan.step and plan.values:  # severity 0: nothing to set
            self.env.unwrapped.set_attributes(**plan.values)
        if self._step == plan.later_step:
            self.env.unwrapped.set_attributes(**plan.later_values)

    def _annotate(self, infos: dict) -> dict:
        attributes = self.env.unwrapped.attributes
        return {
            agent: {**info, "shift": self._report, "attributes": attributes}
            for agent, info in infos.items()
        }


class AttributeShift(ShiftWrapper):
    """Redraws agent or world attributes every episode (paper Table 5 ranges by default).

    MPE: one random agent's speed from U[0.3, 1.0], the others keep the standard U[0.8, 1.0].
    MuJoCo: every agent's power from U[0.8, 1.2], density and friction from Table 5's ranges
    as multipliers (see :data:`~mcgd_envs.wrappers.rules.TABLE5_RANGES`). ``severity`` grades
    the shift from the standard world (0) through these draws (1) and beyond
    (:class:`~mcgd_envs.wrappers.rules.AttributeShiftRule`).
    """

    def __init__(
        self,
        env,
        ranges: Mapping[str, tuple[float, float]] | None = None,
        agents: str | Sequence[str] | None = None,
        resample: bool = True,
        severity: float = 1.0,
    ):
        super().__init__(env, AttributeShiftRule(ranges, agents, resample, severity))


class AgentDropout(ShiftWrapper):
    """One agent, or in MuJoCo one joint (``unit``, see
    :class:`~mcgd_envs.wrappers.rules.DropoutRule`), random or of ``agent``, stops acting on
    the world from ``dropout_step`` (``0``: from the start; ``(low, high)``: a step drawn from
    that range); ``severity`` grades it: 0 nothing, below 1 one unit late, ``k`` units at once
    (:class:`~mcgd_envs.wrappers.rules.DropoutRule`)."""

    def __init__(
        self,
        env,
        agent: str | None = None,
        dropout_step: int | tuple[int, int] = 0,
        unit: str | None = None,
        severity: float = 1.0,
    ):
        super().__init__(env, DropoutRule(agent, dropout_step, unit, severity))
