"""What a shift does to one world in one episode, independent of how the world is stepped.

A rule looks at the attributes the environment drew for a new episode and returns a
:class:`ShiftPlan`: the attribute values to put in force and the step from which they hold.
The PettingZoo wrappers (:mod:`mcgd_envs.wrappers.parallel`) and the batched wrapper
(:mod:`mcgd_envs.wrappers.vector`) both carry out plans, so a shift means the same in both.

Attribute names: MPE worlds have ``speed (N,)``; MuJoCo worlds ``power (N,)``, ``density ()``
and ``friction ()``. All are multipliers of the standard value (see the family docs).
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

Attributes = Mapping[str, np.ndarray]

TABLE5_RANGES: dict[str, tuple[float, float]] = {
    "speed": (0.3, 1.0),
    "power": (0.8, 1.2),
    "density": (750 / 1000, 1250 / 1000),
    "friction": (0.25 / 0.4, 0.55 / 0.4),
}
"""Paper Table 5's attribute-shifted ranges as multipliers of the standard values: speed
[0.3, 1.0] (standard [0.8, 1.0]); power [0.8, 1.2]; density [750, 1250] around 1000; friction
[0.25, 0.55] around HalfCheetah's 0.4. Ant uses the same relative ranges around its own values."""

DEFAULT_SHIFTED_AGENTS: dict[str, str] = {"speed": "one", "power": "all"}
"""Which agents a per-agent attribute shift touches by default: MPE lowers one random agent's
speed (paper §5.2); MuJoCo redraws every agent's power."""

DROPOUT_ATTRIBUTES = ("speed", "power")
"""The attribute that zeroes a dropped agent, whichever of these the world has."""


@dataclass(frozen=True)
class ShiftPlan:
    """The shift of one episode in one world.

    Attributes:
        step: the environment step (0-based) from which ``values`` hold; 0 is from the start.
        values: attribute name -> new value (``(N,)`` per agent, ``()`` per world).
        info: what ``infos["shift"]`` reports for the episode (JSON-friendly scalars).
    """

    step: int
    values: dict[str, np.ndarray]
    info: dict[str, Any] = field(default_factory=dict)


class ShiftRule(Protocol):
    """Draws the plan of an episode from the world's own generator."""

    name: str

    def plan(
        self, rng: np.random.Generator, attributes: Attributes, agents: Sequence[str]
    ) -> ShiftPlan: ...


def _agent_index(agent: str | None, agents: Sequence[str], rng: np.random.Generator) -> int:
    if agent is None:
        return int(rng.integers(len(agents)))
    if agent not in agents:
        raise ValueError(f"unknown agent {agent!r}; this environment's agents are {list(agents)}.")
    return list(agents).index(agent)


class AttributeShiftRule:
    """Redraws attributes from uniform ranges (paper Table 5 by default).

    Args:
        ranges: attribute name -> ``(low, high)`` multiplier range; ``None`` shifts every
            attribute the world has with :data:`TABLE5_RANGES`.
        agents: for per-agent attributes: ``"one"`` (one random agent, the others keep their
            standard draw), ``"all"``, or a list of agent names; ``None`` uses
            :data:`DEFAULT_SHIFTED_AGENTS`.
        resample: draw new values every episode (default); ``False`` draws once, on the first
            episode, and keeps them.
    """

    name = "attribute"

    def __init__(
        self,
        ranges: Mapping[str, tuple[float, float]] | None = None,
        agents: str | Sequence[str] | None = None,
        resample: bool = True,
    ):
        self.ranges = dict(ranges) if ranges is not None else None
        for attribute, (low, high) in (self.ranges or {}).items():
            if not 0.0 <= low <= high:
                raise ValueError(
                    f"range of {attribute!r} must satisfy 0 <= low <= high, got ({low}, {high})."
                )
        self.agents = agents
        self.resample = resample
        self._kept: ShiftPlan | None = None

    def plan(
        self, rng: np.random.Generator, attributes: Attributes, agents: Sequence[str]
    ) -> ShiftPlan:
        if self._kept is not None and not self.resample:
            return self._kept
        ranges = self.ranges or {name: TABLE5_RANGES[name] for name in attributes}
        unknown = set(ranges) - set(attributes)
        if unknown:
            raise ValueError(
                f"this world has no attribute(s) {sorted(unknown)}; it has {sorted(attributes)}."
            )
        values, info = {}, {}
        for name, (low, high) in ranges.items():
            current = np.array(attributes[name], dtype=np.float64)
            if current.ndim == 0:
                current = np.asarray(rng.uniform(low, high))
            else:
                shifted = self._shifted_agents(name, agents, rng)
                current[shifted] = rng.uniform(low, high, size=len(shifted))
                info[f"{name}_agents"] = [agents[i] for i in shifted]
            values[name] = current
        plan = ShiftPlan(0, values, info)
        if not self.resample:
            self._kept = plan
        return plan

    def _shifted_agents(
        self, attribute: str, agents: Sequence[str], rng: np.random.Generator
    ) -> list[int]:
        choice = (
            self.agents if self.agents is not None else DEFAULT_SHIFTED_AGENTS.get(attribute, "all")
        )
        if choice == "one":
            return [_agent_index(None, agents, rng)]
        if choice == "all":
            return list(range(len(agents)))
        return [_agent_index(name, agents, rng) for name in choice]


class DropoutRule:
    """One agent's speed (MPE) or power (MuJoCo) becomes 0: it still observes and may act, but
    its actions move nothing.

    Args:
        agent: the agent to drop; ``None`` draws one uniformly every episode.
        dropout_step: ``0`` drops it from the first step; ``(low, high)`` drops it at a step
            drawn uniformly from ``low..high`` inclusive ("sudden disconnection").
    """

    name = "dropout"

    def __init__(self, agent: str | None = None, dropout_step: int | tuple[int, int] = 0):
        low, high = (dropout_step, dropout_step) if np.isscalar(dropout_step) else dropout_step
        if not 0 <= int(low) <= int(high):
            raise ValueError(
                f"dropout_step must be a step >= 0 or a range (low, high) with "
                f"0 <= low <= high, got {dropout_step!r}."
            )
        self.agent = agent
        self.step_range = (int(low), int(high))

    def plan(
        self, rng: np.random.Generator, attributes: Attributes, agents: Sequence[str]
    ) -> ShiftPlan:
        name = next((a for a in DROPOUT_ATTRIBUTES if a in attributes), None)
        if name is None:
            raise ValueError(
                f"dropout needs one of the attributes {DROPOUT_ATTRIBUTES}; "
                f"this world has {sorted(attributes)}."
            )
        index = _agent_index(self.agent, agents, rng)
        low, high = self.step_range
        step = low if low == high else int(rng.integers(low, high + 1))
        values = np.array(attributes[name], dtype=np.float64)
        values[index] = 0.0
        return ShiftPlan(
            step, {name: values}, {"dropout_agent": agents[index], "dropout_step": step}
        )


RULES: dict[str, type] = {"attribute": AttributeShiftRule, "dropout": DropoutRule}
"""Every shift by name, as ``shift=`` takes it."""


def rule_options(shift: str) -> list[str]:
    """The keyword arguments the rule called ``shift`` takes (its ``shift_options``)."""
    return list(inspect.signature(RULES[shift]).parameters)


def make_rule(shift: str, options: Mapping[str, Any] | None = None) -> ShiftRule:
    """The rule called ``shift`` (``"attribute"`` or ``"dropout"``) with ``options``.

    Raises:
        ValueError: for an unknown shift, options that are not a mapping, or an option the
            rule does not take.
    """
    if not isinstance(shift, str) or shift not in RULES:
        raise ValueError(f"unknown shift {shift!r}; choose one of {sorted(RULES)} (or None).")
    options = {} if options is None else options
    if not isinstance(options, Mapping):
        raise ValueError(
            f"shift_options must be a dict of the {shift} shift's options, got "
            f"{options!r}; e.g. shift_options={{{rule_options(shift)[0]!r}: ...}}."
        )
    unknown = sorted(set(options) - set(rule_options(shift)))
    if unknown:
        raise ValueError(
            f"the {shift} shift has no option(s) {unknown}; its options are {rule_options(shift)}."
        )
    return RULES[shift](**options)
