"""Checking and clipping the actions users send, shared by every environment.

Rule for out-of-range values: every action component is clipped to the action space's bounds
``[-1, 1]`` before it reaches the physics. Non-finite values (NaN, inf) and wrong shapes raise
:class:`InvalidActionError`, which names the problem and the expected form.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np


class InvalidActionError(ValueError):
    """Raised for actions of the wrong shape, with non-finite values, or for unknown agents."""


def check_batch_actions(actions: np.ndarray, expected_shape: tuple[int, ...]) -> np.ndarray:
    """Validates and clips an action array.

    Args:
        actions: array-like, expected shape ``expected_shape`` (e.g. ``(B, N, act_dim)``).
        expected_shape: the shape the environment needs.

    Returns:
        float64 array of ``expected_shape`` with values clipped to ``[-1, 1]``.
    """
    array = np.asarray(actions, dtype=np.float64)
    if array.shape != expected_shape:
        raise InvalidActionError(
            f"actions have shape {array.shape}, expected {expected_shape} "
            "(worlds, agents, action dimensions); reshape them to match."
        )
    if not np.isfinite(array).all():
        raise InvalidActionError(
            "actions contain NaN or inf; send finite values in [-1, 1] "
            "(out-of-range finite values are clipped)."
        )
    return np.clip(array, -1.0, 1.0)


def stack_agent_actions(
    actions: Mapping[str, np.ndarray], agents: Sequence[str], act_dim: int
) -> np.ndarray:
    """Turns a PettingZoo action dict into one validated ``(N, act_dim)`` array.

    Agents missing from ``actions`` act with zeros (PettingZoo lets a dict omit agents);
    names that are not agents of the environment raise :class:`InvalidActionError`.
    """
    if len(actions) == len(agents):
        values = _values_within_bounds(actions, agents, act_dim)
        if values is not None:
            return np.array(values, dtype=np.float64).reshape(len(agents), act_dim)
        try:  # every agent present: one array, checked as a whole
            stacked = np.array([actions[name] for name in agents], dtype=np.float64)
        except (KeyError, ValueError, TypeError):
            stacked = None
        if (
            stacked is not None
            and stacked.shape == (len(agents), act_dim)
            and np.isfinite(stacked).all()
        ):
            return np.minimum(np.maximum(stacked, -1.0), 1.0)
    return _stack_checked(actions, agents, act_dim)


def agent_action_values(
    actions: Mapping[str, np.ndarray], agents: Sequence[str], act_dim: int
) -> list[float]:
    """:func:`stack_agent_actions` as a flat list of ``N * act_dim`` floats, agent after
    agent: for one world, a list costs less than the numpy calls that build an array."""
    if len(actions) == len(agents):
        values = _values_within_bounds(actions, agents, act_dim)
        if values is not None:
            return values
    return stack_agent_actions(actions, agents, act_dim).ravel().tolist()


def _values_within_bounds(
    actions: Mapping[str, np.ndarray], agents: Sequence[str], act_dim: int
) -> list[float] | None:
    """The common case, checked in plain Python: every agent's action an array of
    ``act_dim`` finite values in ``[-1, 1]``. ``None`` where it is anything else, for the
    numpy checks to sort out. A NaN can hide from ``min`` and ``max`` (its comparisons are
    false) but not from the sum."""
    values: list[float] = []
    try:
        for name in agents:
            agent_values = actions[name].tolist()
            if len(agent_values) != act_dim:
                return None
            values += agent_values
        total = sum(values)  # TypeError where an action has more than one dimension
        if total == total and -1.0 <= min(values) and max(values) <= 1.0:
            return values
    except (KeyError, AttributeError, TypeError):
        pass
    return None


def _stack_checked(
    actions: Mapping[str, np.ndarray], agents: Sequence[str], act_dim: int
) -> np.ndarray:
    """:func:`stack_agent_actions` one agent at a time, naming what is wrong."""
    unknown = [name for name in actions if name not in agents]
    if unknown:
        raise InvalidActionError(
            f"unknown agent name(s) {unknown}; this environment's agents are {list(agents)}."
        )
    stacked = np.zeros((len(agents), act_dim), dtype=np.float64)
    for index, name in enumerate(agents):
        if name in actions:
            action = np.asarray(actions[name], dtype=np.float64)
            if action.shape != (act_dim,):
                raise InvalidActionError(
                    f"action of {name!r} has shape {action.shape}, expected ({act_dim},)."
                )
            stacked[index] = action
    return check_batch_actions(stacked, (len(agents), act_dim))
