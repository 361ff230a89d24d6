"""What a shift does to one world in one episode, independent of how the world is stepped.

A rule looks at the attributes the environment drew for a new episode and returns a
:class:`ShiftPlan`: the attribute values to put in force and the step from which they hold.
The PettingZoo wrappers (:mod:`mcgd_envs.wrappers.parallel`) and the batched wrapper
(:mod:`mcgd_envs.wrappers.vector`) both carry out plans, so a shift means the same in both.

Attribute names: MPE worlds have ``speed (N,)``; MuJoCo worlds ``power (N,)``, ``joint_power
(N, act_dim)``, ``density ()`` and ``friction ()``. All are multipliers of the standard value
(see the family docs).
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

MAX_ATTRIBUTE_SEVERITY = 4.0
"""The largest severity of the attribute shift: at 4 the Table 5 draws' distance from the
standard values is four times theirs (MuJoCo power in [0.2, 1.8], friction floored at 0)."""

ATTRIBUTE_FLOORS: dict[str, float] = {"speed": 0.0, "power": 0.0, "density": 0.05, "friction": 0.0}
"""The physical limit of each attribute under severities above 1: no negative speed, power or
friction (0: an agent that cannot move, a joint that cannot push, ice), and a density of at
least 5 % of the standard (a body keeps its mass)."""

DROPOUT_ATTRIBUTES = ("speed", "power")
"""The attribute that zeroes a dropped agent, whichever of these the world has."""
JOINT_DROPOUT_ATTRIBUTE = "joint_power"
"""The attribute that zeroes a dropped joint (MuJoCo worlds)."""


@dataclass(frozen=True)
class ShiftPlan:
    """The shift of one episode in one world.

    Attributes:
        step: the environment step (0-based) from which ``values`` hold; 0 is from the start.
        values: attribute name -> new value (``(N,)`` per agent, ``()`` per world); empty: the
            plan changes nothing (a severity of 0).
        info: what ``infos["shift"]`` reports for the episode (JSON-friendly scalars).
        later_step, later_values: a second change, from ``later_step >= step`` on (``None``:
            none), its values holding everything in force from then (a dropout severity
            between two whole numbers drops its last unit late).
    """

    step: int
    values: dict[str, np.ndarray]
    info: dict[str, Any] = field(default_factory=dict)
    later_step: int | None = None
    later_values: dict[str, np.ndarray] = field(default_factory=dict)


class ShiftRule(Protocol):
    """Draws the plan of an episode from the world's own generator.

    ``check`` is called once, when a wrapper takes the rule, with the names of the world's
    attributes and its episode length (``max_cycles`` steps); ``plan`` at every reset, with
    ``joints`` (per agent, its joint names in action order) in MuJoCo worlds.
    """

    name: str

    def check(self, attribute_names: Sequence[str], max_cycles: int | None = None) -> None: ...

    def plan(
        self,
        rng: np.random.Generator,
        attributes: Attributes,
        agents: Sequence[str],
        joints: Mapping[str, Sequence[str]] | None = None,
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
            attribute of :data:`TABLE5_RANGES` the world has, with those ranges.
        agents: for per-agent attributes: ``"one"`` (one random agent, the others keep their
            standard draw), ``"all"``, or a list of agent names; ``None`` uses
            :data:`DEFAULT_SHIFTED_AGENTS`.
        resample: draw new values every episode (default); ``False`` draws once, on the first
            episode, and keeps them.
        severity: ``s`` in ``[0, MAX_ATTRIBUTE_SEVERITY]``: every shifted value is
            ``(1 - s) x + s d``, the standard value ``x`` moved towards the range's draw ``d``
            (clipped at :data:`ATTRIBUTE_FLOORS`). ``0`` is the standard world (nothing is drawn),
            ``1`` (the default) the draws themselves, above 1 further in the same direction.
    """

    name = "attribute"

    def __init__(
        self,
        ranges: Mapping[str, tuple[float, float]] | None = None,
        agents: str | Sequence[str] | None = None,
        resample: bool = True,
        severity: float = 1.0,
    ):
        self.ranges = dict(ranges) if ranges is not None else None
        for attribute, bounds in (self.ranges or {}).items():
            if not (_is_pair(bounds) and all(_is_real(bound) for bound in bounds)):
                raise ValueError(
                    f"range of {attribute!r} must be a pair of numbers (low, high), got {bounds!r}."
                )
            low, high = bounds
            if not (np.isfinite([low, high]).all() and 0.0 <= low <= high):
                raise ValueError(
                    f"range of {attribute!r} must satisfy 0 <= low <= high (finite), got "
                    f"({low}, {high})."
                )
        if not (agents in (None, "one", "all") or _is_name_list(agents)):
            raise ValueError(
                f"agents must be 'one', 'all' or a list of agent names, got {agents!r}."
            )
        if not isinstance(resample, (bool, np.bool_)):
            raise ValueError(f"resample must be true or false, got {resample!r}.")
        if not (_is_real(severity) and 0.0 <= severity <= MAX_ATTRIBUTE_SEVERITY):
            raise ValueError(
                f"severity of the attribute shift must be a number in "
                f"[0, {MAX_ATTRIBUTE_SEVERITY:g}] (0: the standard world, 1: Table 5's ranges), "
                f"got {severity!r}."
            )
        self.agents = agents
        self.resample = bool(resample)
        self.severity = float(severity)
        self._kept: ShiftPlan | None = None

    def check(self, attribute_names: Sequence[str], max_cycles: int | None = None) -> None:
        """Raises ValueError for a range of an attribute the world does not have."""
        unknown = set(self.ranges or {}) - set(attribute_names)
        if unknown:
            raise ValueError(
                f"this world has no attribute(s) {sorted(unknown)}; it has "
                f"{sorted(attribute_names)}."
            )

    def plan(
        self,
        rng: np.random.Generator,
        attributes: Attributes,
        agents: Sequence[str],
        joints: Mapping[str, Sequence[str]] | None = None,
    ) -> ShiftPlan:
        if self._kept is not None and not self.resample:
            return self._kept
        self.check(list(attributes))
        if self.severity == 0.0:
            return ShiftPlan(0, {}, {})
        ranges = self.ranges or {
            name: TABLE5_RANGES[name] for name in attributes if name in TABLE5_RANGES
        }
        values, info = {}, {}
        for name, (low, high) in ranges.items():
            current = np.array(attributes[name], dtype=np.float64)
            if current.ndim == 0:
                current = self._graded(name, current, np.asarray(rng.uniform(low, high)))
            else:
                shifted = self._shifted_agents(name, agents, rng)
                drawn = rng.uniform(low, high, size=current[shifted].shape)
                current[shifted] = self._graded(name, current[shifted], drawn)
                info[f"{name}_agents"] = [agents[i] for i in shifted]
            values[name] = current
        plan = ShiftPlan(0, values, info)
        if not self.resample:
            self._kept = plan
        return plan

    def _graded(self, name: str, standard: np.ndarray, drawn: np.ndarray) -> np.ndarray:
        """``(1 - s) standard + s drawn`` at this rule's severity ``s``: exactly ``drawn`` at
        ``s = 1``, floored at :data:`ATTRIBUTE_FLOORS` above it."""
        if self.severity == 1.0:
            return drawn
        graded = (1.0 - self.severity) * standard + self.severity * drawn
        return np.maximum(graded, ATTRIBUTE_FLOORS.get(name, 0.0))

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


DROPOUT_UNITS = ("agent", "joint")


class DropoutRule:
    """One agent, or one joint, stops acting on the world (paper §5.2: "we randomly select a
    particle or joint to fix its speed or power attribute as zero"). A dropped agent or joint
    still observes and may act; its actions move nothing.

    Args:
        agent: the agent that drops (``unit="agent"``), or whose joint drops (``"joint"``);
            ``None`` draws uniformly every episode: an agent, or a joint among all joints.
        dropout_step: ``0`` drops from the first step; ``(low, high)`` drops at a step drawn
            uniformly from ``low..high`` inclusive ("sudden disconnection").
        unit: ``"agent"``: the agent's speed (MPE) or power (MuJoCo) becomes 0; ``"joint"``
            (MuJoCo only): one actuated joint's power becomes 0, the agent's other joints act
            as usual; ``None``: ``"joint"`` in MuJoCo worlds, ``"agent"`` in MPE worlds.
        severity: ``s = k + f`` (``k`` whole, ``f`` in ``[0, 1)``): ``k`` distinct units
            (agents, or joints among all joints, up to all but one) drop at ``dropout_step``,
            and where ``f > 0`` one more drops late, at step ``round((1 - f) T)`` of a
            ``T``-step episode (never, as ``f`` nears 0). ``0`` is the standard world (nothing
            drops, nothing is drawn), ``1`` (the default) one unit at ``dropout_step``.
    """

    name = "dropout"

    def __init__(
        self,
        agent: str | None = None,
        dropout_step: int | tuple[int, int] = 0,
        unit: str | None = None,
        severity: float = 1.0,
    ):
        steps = (dropout_step, dropout_step) if _is_int(dropout_step) else dropout_step
        if not (_is_pair(steps) and all(_is_int(step) for step in steps)):
            raise ValueError(
                f"dropout_step must be a whole step or a pair of whole steps (low, high), got "
                f"{dropout_step!r}."
            )
        low, high = steps
        if not 0 <= low <= high:
            raise ValueError(
                f"dropout_step must be a step >= 0 or a range (low, high) with "
                f"0 <= low <= high, got {dropout_step!r}."
            )
        if not (agent is None or isinstance(agent, str)):
            raise ValueError(f"agent must be an agent's name (or None), got {agent!r}.")
        if unit not in (None, *DROPOUT_UNITS):
            raise ValueError(f"unit must be one of {DROPOUT_UNITS} (or None), got {unit!r}.")
        if not (_is_real(severity) and 0 <= severity < np.inf):
            raise ValueError(
                "severity of the dropout must be a number >= 0: whole units drop at "
                f"dropout_step, a fraction drops one more late; got {severity!r}."
            )
        if 0 < severity < 1 and steps != (0, 0):
            raise ValueError(
                f"a dropout severity below 1 ({severity}) sets the step at which the unit drops; "
                "leave dropout_step at 0."
            )
        if severity > 1 and agent is not None:
            raise ValueError(
                f"agent names the one unit that drops; a severity of {severity:g} drops several "
                "units, drawn at random: leave agent unset."
            )
        self.agent = agent
        self.step_range = (int(low), int(high))
        self.unit = unit
        self.severity = float(severity)
        self._episode_steps: int | None = None

    def check(self, attribute_names: Sequence[str], max_cycles: int | None = None) -> None:
        """Raises ValueError where a world with ``attribute_names`` cannot carry the rule, or
        where the dropout would come after the last of its ``max_cycles`` steps (it would never
        happen, and the dropout world would score as the standard one)."""
        self._attribute(attribute_names)
        self._episode_steps = max_cycles
        if self.severity % 1 and max_cycles is None:
            raise ValueError(
                f"a dropout severity of {self.severity:g} drops a unit late and needs the "
                "episode's length to place it; this world has none (max_cycles)."
            )
        if max_cycles is not None and self.step_range[1] >= max_cycles:
            raise ValueError(
                f"dropout_step {self.step_range[1]} is past the episode's last step "
                f"({max_cycles - 1}: it has {max_cycles} steps); choose steps 0..{max_cycles - 1}."
            )

    def plan(
        self,
        rng: np.random.Generator,
        attributes: Attributes,
        agents: Sequence[str],
        joints: Mapping[str, Sequence[str]] | None = None,
    ) -> ShiftPlan:
        name = self._attribute(list(attributes))
        if self.severity == 0.0:
            return ShiftPlan(0, {}, {})
        values = np.array(attributes[name], dtype=np.float64)
        if self.severity > 1:
            return self._several_units(rng, name, values, agents, joints)
        if name == JOINT_DROPOUT_ATTRIBUTE:
            index, joint = self._joint(rng, agents, values.shape[1])
            values[index, joint] = 0.0
            info = {"dropout_joint": joints[agents[index]][joint] if joints else joint}
        else:
            index = _agent_index(self.agent, agents, rng)
            values[index] = 0.0
            info = {}
        step = self._step(rng)
        info = {"dropout_agent": agents[index], **info, "dropout_step": step}
        return ShiftPlan(step, {name: values}, info)

    def _step(self, rng: np.random.Generator) -> int:
        """The step the units drop at: ``dropout_step`` (a draw from its range), or where a
        severity below 1 places it."""
        if self.severity < 1:
            return self._late_step()
        low, high = self.step_range
        return low if low == high else int(rng.integers(low, high + 1))

    def _late_step(self) -> int:
        """``round((1 - f) T)``: where the fraction ``f`` of the severity drops its unit."""
        return round((1 - self.severity % 1) * self._episode_steps)

    def _several_units(
        self,
        rng: np.random.Generator,
        name: str,
        values: np.ndarray,
        agents: Sequence[str],
        joints: Mapping[str, Sequence[str]] | None,
    ) -> ShiftPlan:
        """The plan of a severity ``s > 1``: ``ceil(s)`` distinct agents, or joints among all
        joints, drawn uniformly; the first ``floor(s)`` drop at ``dropout_step``, and the last
        one late where ``s`` has a fraction."""
        count = int(np.ceil(self.severity))
        units = values.size if name == JOINT_DROPOUT_ATTRIBUTE else len(agents)
        if count > units - 1:
            kind = "joints" if name == JOINT_DROPOUT_ATTRIBUTE else "agents"
            raise ValueError(
                f"a dropout severity of {count} drops {count} {kind}, but this world has "
                f"{units}: at most {units - 1} (all but one) may drop."
            )
        drawn = [int(unit) for unit in rng.choice(units, size=count, replace=False)]
        late = bool(self.severity % 1)
        chosen = sorted(drawn[:-1]) + drawn[-1:] if late else sorted(drawn)
        if name == JOINT_DROPOUT_ATTRIBUTE:
            pairs = [divmod(unit, values.shape[1]) for unit in chosen]
            names = [joints[agents[i]][j] if joints else j for i, j in pairs]
            info = {
                "dropout_agent": agents[pairs[0][0]],
                "dropout_joint": names[0],
                "dropout_joints": [[agents[i], name] for (i, _), name in zip(pairs, names)],
            }
            cells = [tuple(pair) for pair in pairs]
        else:
            info = {
                "dropout_agent": agents[chosen[0]],
                "dropout_agents": [agents[i] for i in chosen],
            }
            cells = [(unit,) for unit in chosen]
        step = self._step(rng)
        info["dropout_step"] = step
        early = values.copy()
        for cell in cells[:-1] if late else cells:
            early[cell] = 0.0
        if not late:
            return ShiftPlan(step, {name: early}, info)
        for cell in cells:
            values[cell] = 0.0
        late_step = max(self._late_step(), step)
        info["late_dropout_step"] = late_step
        return ShiftPlan(step, {name: early}, info, late_step, {name: values})

    def _attribute(self, attribute_names: Sequence[str]) -> str:
        """The attribute this rule zeroes in a world that has ``attribute_names``."""
        unit = self.unit
        if unit is None:
            unit = "joint" if JOINT_DROPOUT_ATTRIBUTE in attribute_names else "agent"
        if unit == "joint":
            if JOINT_DROPOUT_ATTRIBUTE not in attribute_names:
                raise ValueError(
                    "unit='joint' drops one MuJoCo joint; this world has no joints to drop "
                    f"(its attributes are {sorted(attribute_names)}): use unit='agent'."
                )
            return JOINT_DROPOUT_ATTRIBUTE
        name = next((a for a in DROPOUT_ATTRIBUTES if a in attribute_names), None)
        if name is None:
            raise ValueError(
                f"dropout needs one of the attributes {DROPOUT_ATTRIBUTES}; "
                f"this world has {sorted(attribute_names)}."
            )
        return name

    def _joint(
        self, rng: np.random.Generator, agents: Sequence[str], joints_per_agent: int
    ) -> tuple[int, int]:
        """(agent index, joint index): uniform over every joint, or over ``agent``'s."""
        if self.agent is None:
            return divmod(int(rng.integers(len(agents) * joints_per_agent)), joints_per_agent)
        return _agent_index(self.agent, agents, rng), int(rng.integers(joints_per_agent))


def _is_int(value: object) -> bool:
    """A whole number that is not a bool."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _is_real(value: object) -> bool:
    """A real number that is not a bool."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(
        value, (bool, np.bool_)
    )


def _is_pair(value: object) -> bool:
    """A list or tuple of two entries."""
    return isinstance(value, (list, tuple)) and len(value) == 2


def _is_name_list(value: object) -> bool:
    """A list or tuple of strings."""
    return isinstance(value, (list, tuple)) and all(isinstance(name, str) for name in value)


RULES: dict[str, type] = {"attribute": AttributeShiftRule, "dropout": DropoutRule}
"""Every shift by name, as ``shift=`` takes it."""


def rule_options(shift: str) -> list[str]:
    """The keyword arguments the rule called ``shift`` takes (its ``shift_options``)."""
    return list(inspect.signature(RULES[shift]).parameters)


def shift_rule(shift: str | None, options: Mapping[str, Any] | None = None) -> ShiftRule | None:
    """The rule of the ``shift=`` and ``shift_options=`` keywords an environment takes;
    ``None`` for no shift (``None`` or ``"none"``).

    Raises:
        ValueError: options without a shift, or what :func:`make_rule` refuses.
    """
    if shift not in (None, "none"):
        return make_rule(shift, options)
    if options:
        raise ValueError(
            "shift_options were given without a shift; pass shift='attribute' or shift='dropout'."
        )
    return None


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
