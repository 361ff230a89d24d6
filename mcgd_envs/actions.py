"""Checking and clipping the actions users send, shared by every environment.

Rule for out-of-range values: every action component is clipped to the action space's bounds
``[-1, 1]`` before it reaches the physics. Non-finite values (NaN, inf), wrong shapes, values
that are not real numbers (strings, booleans, complex numbers, objects) and an action dict that
misses an agent raise :class:`InvalidActionError`, which names the problem and the expected
form: nothing is converted or filled in silently.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np


class InvalidActionError(ValueError):
    """Raised for actions of the wrong shape, with non-finite values, or for unknown agents."""


def check_batch_actions(actions: np.ndarray, expected_shape: tuple[int, ...]) -> np.ndarray:
    """Validates and clips an action array.

    Args:
        actions: array-like of real numbers (floats or integers), expected shape
            ``expected_shape`` (e.g. ``(B, N, act_dim)``).
        expected_shape: the shape the environment needs.

    Returns:
        float64 array of ``expected_shape`` with values clipped to ``[-1, 1]``.
    """
    array = _real_array(
        actions,
        f"actions must be a numeric array of shape {expected_shape} (worlds, agents, action "
        "dimensions)",
    )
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

    The dict holds one action per agent; a missing agent, a name that is not an agent of the
    environment, and anything but a dict raise :class:`InvalidActionError`.
    """
    try:  # the common case, every agent's action an array of reals: checked as a whole
        stacked = None
        if len(actions) == len(agents):
            rows = [actions[name] for name in agents]
            if all(row.dtype.kind in REAL_KINDS for row in rows):
                stacked = np.array(rows, dtype=np.float64)
    except (KeyError, ValueError, TypeError, IndexError, AttributeError):
        pass
    if stacked is not None:
        if stacked.shape == (len(agents), act_dim) and np.isfinite(stacked).all():
            return np.minimum(np.maximum(stacked, -1.0), 1.0)
    return _stack_checked(actions, agents, act_dim)


def write_agent_actions(
    actions: Mapping[str, np.ndarray],
    agents: Sequence[str],
    act_dim: int,
    out: np.ndarray,
    slots: Sequence[slice | np.ndarray],
) -> None:
    """:func:`stack_agent_actions`, agent ``i``'s row written to ``out[slots[i]]``, for one
    world whose controls ``out`` (e.g. ``data.ctrl``) the slots cover.

    The common case, every agent sending ``act_dim`` finite values in ``[-1, 1]``, is
    checked on ``out`` in plain Python: for a handful of values Python's ``min``, ``max`` and
    ``sum`` cost a fraction of numpy's calls. Anything else goes through
    :func:`stack_agent_actions`, which clips or names the problem.
    """
    shape = (act_dim,)
    try:
        if len(actions) == len(agents):
            for name, slot in zip(agents, slots):
                action = actions[name]
                if action.shape != shape or action.dtype.kind not in REAL_KINDS:
                    break
                out[slot] = action
            else:
                values = out.tolist()
                total = sum(values)  # a NaN hides from min and max, not from the sum
                if total == total and -1.0 <= min(values) and max(values) <= 1.0:
                    return
    except (KeyError, AttributeError, TypeError, ValueError, IndexError):
        pass
    for row, slot in zip(stack_agent_actions(actions, agents, act_dim), slots):
        out[slot] = row


def _stack_checked(
    actions: Mapping[str, np.ndarray], agents: Sequence[str], act_dim: int
) -> np.ndarray:
    """:func:`stack_agent_actions` one agent at a time, naming what is wrong."""
    if not isinstance(actions, Mapping):
        raise InvalidActionError(
            f"actions must be a dict of agent name -> array of shape ({act_dim},), one entry "
            f"per agent of {list(agents)}, got {_kind(actions)}."
        )
    unknown = [name for name in actions if name not in agents]
    if unknown:
        raise InvalidActionError(
            f"unknown agent name(s) {unknown}; this environment's agents are {list(agents)}."
        )
    missing = [name for name in agents if name not in actions]
    if missing:
        raise InvalidActionError(
            f"no action for agent(s) {missing}; send one action of shape ({act_dim},) for every "
            f"agent of {list(agents)}."
        )
    rows = []
    for name in agents:
        action = _real_array(actions[name], f"action of {name!r} must be a numeric array")
        if action.shape != (act_dim,):
            raise InvalidActionError(
                f"action of {name!r} has shape {action.shape}, expected ({act_dim},)."
            )
        rows.append(action)
    return check_batch_actions(np.stack(rows), (len(agents), act_dim))


REAL_KINDS = frozenset("fiu")
"""The numpy dtype kinds an action may have: floats and (unsigned) integers; booleans,
complex numbers, strings and objects are refused."""


def _real_array(values: object, problem: str) -> np.ndarray:
    """``values`` as a float64 array, if they are real numbers.

    Raises:
        InvalidActionError: ``"<problem>, got <what values are>."`` otherwise.
    """
    try:
        array = np.asarray(values)
    except (TypeError, ValueError):
        array = None
    if array is None or array.dtype.kind not in REAL_KINDS:
        kind = _kind(values) if array is None else f"{_kind(values)} of dtype {array.dtype}"
        raise InvalidActionError(f"{problem} of real numbers, got {kind}.")
    return array.astype(np.float64)


def _kind(value: object) -> str:
    """What ``value`` is, for an error message: its type, and its shape where it has one."""
    shape = getattr(value, "shape", None)
    return f"{type(value).__name__} of shape {shape}" if shape is not None else repr(value)[:60]
