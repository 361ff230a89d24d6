"""Consistency checks shared by the writer (on incoming batches) and the validator (on files).

Each check returns ``None`` when the arrays are consistent, or a noun phrase describing the first
problem (``"NaN or inf in observations (first at row 17)"``); callers frame it into an error
that names the file. Shapes: ``T`` transitions, ``E`` episodes.
"""

from __future__ import annotations

import numpy as np

from data_tools.file_format.schema import Field

RETURN_TOLERANCE = 1e-6
"""Relative and absolute tolerance between stored returns and sums of stored rewards."""


def shape_problem(
    name: str, shape: tuple[int, ...], rows: int, row_field: Field, leading_axis: str
) -> str | None:
    """Whether an array of ``shape`` fits ``rows`` rows of ``row_field``."""
    expected = (rows, *row_field.row_shape)
    if tuple(shape) == expected:
        return None
    axes = ", ".join((leading_axis, *row_field.axes))
    return f"{name} of shape {tuple(shape)}, expected {expected} ({axes})"


def dtype_problem(name: str, dtype: np.dtype, row_field: Field, *, exact: bool) -> str | None:
    """Whether ``dtype`` suits ``row_field``: equal to it if ``exact``, else convertible
    without reinterpretation (bool for flags; bool, int or float for numbers)."""
    dtype, wanted = np.dtype(dtype), row_field.dtype
    if dtype == wanted:
        return None
    if exact:
        return f"{name} of dtype {dtype}, expected {wanted}"
    if wanted.kind == "b":
        return f"{name} of dtype {dtype}, expected bool"
    if dtype.kind not in "biuf":
        return f"{name} of dtype {dtype}, expected real numbers ({wanted})"
    return None


ACTION_BOUND = 1.0 + 1e-6
"""Stored actions lie in every environment's action box ``[-1, 1]`` (float32 rounding allowed)."""
LOWEST_VALUES = {"attributes/": 0.0, "episodes/seed": -1.0}
"""The least value an array may hold, by name prefix: attribute multipliers (speed, power,
density, friction) are not negative; a reset seed is ``-1`` (unknown) or more."""


def value_problem(name: str, values: np.ndarray, row_offset: int = 0) -> str | None:
    """Whether ``values`` of the array ``name`` (leading dim: rows) break the format: NaN or
    inf, an action outside ``[-1, 1]``, an attribute below 0, a seed below ``-1``."""
    problem = finite_problem(name, values, row_offset)
    if problem is not None or values.size == 0:
        return problem
    rows = values.reshape(len(values), -1)
    if name == "actions":
        bad = np.flatnonzero((np.abs(rows) > ACTION_BOUND).any(axis=1))
        wanted = "in [-1, 1]"
    else:
        lowest = next((low for key, low in LOWEST_VALUES.items() if name.startswith(key)), None)
        if lowest is None:
            return None
        bad = np.flatnonzero((rows < lowest).any(axis=1))
        wanted = f"at least {lowest:g}"
    if bad.size == 0:
        return None
    first = int(bad[0])
    shown = ", ".join(f"{value:.4g}" for value in rows[first][:4])
    return (
        f"{name} outside its range (values must be {wanted}; first at row {row_offset + first}: "
        f"[{shown}{', ...' if rows.shape[1] > 4 else ''}], {bad.size} rows)"
    )


def finite_problem(name: str, values: np.ndarray, row_offset: int = 0) -> str | None:
    """Whether every value of ``values`` (leading dim: rows) is finite."""
    if values.dtype.kind != "f":
        return None
    finite = np.isfinite(values).reshape(len(values), -1).all(axis=1)
    if finite.all():
        return None
    bad = np.flatnonzero(~finite)
    return f"NaN or inf in {name} (first at row {row_offset + int(bad[0])}, {bad.size} rows)"


def boundary_problem(start: np.ndarray, length: np.ndarray, num_transitions: int) -> str | None:
    """Whether episodes ``start (E,)``, ``length (E,)`` are contiguous, in order, non-empty and
    cover the ``num_transitions`` transitions exactly.

    >>> boundary_problem(np.array([0, 3]), np.array([3, 2]), 5) is None
    True
    >>> boundary_problem(np.array([0, 4]), np.array([3, 2]), 5)  # doctest: +ELLIPSIS
    'episode 1 starting at transition 4, expected 3 (episodes are contiguous: ...)'
    """
    if start.size == 0:
        return "no episodes"
    short = np.flatnonzero(length < 1)
    if short.size:
        return f"episode {int(short[0])} of length {int(length[short[0]])} (at least 1 step)"
    expected = np.concatenate(([0], np.cumsum(length[:-1])))
    wrong = np.flatnonzero(start != expected)
    if wrong.size:
        e = int(wrong[0])
        return (
            f"episode {e} starting at transition {int(start[e])}, expected {int(expected[e])} "
            "(episodes are contiguous: start[e] = start[e-1] + length[e-1])"
        )
    covered = int(start[-1] + length[-1])
    if covered != num_transitions:
        return f"episodes covering {covered} transitions, but there are {num_transitions}"
    return None


def episode_ends(start: np.ndarray, length: np.ndarray) -> np.ndarray:
    """Index of each episode's last transition, int64 ``(E,)``."""
    return np.asarray(start, dtype=np.int64) + np.asarray(length, dtype=np.int64) - 1


def done_flag_problem(
    terminations: np.ndarray, truncations: np.ndarray, start: np.ndarray, length: np.ndarray
) -> str | None:
    """Whether ``terminations | truncations`` (bool ``(T,)``) is set exactly at episode ends."""
    done = terminations | truncations
    at_end = np.zeros(done.shape, dtype=bool)
    at_end[episode_ends(start, length)] = True
    unflagged = np.flatnonzero(at_end & ~done)
    if unflagged.size:
        e = int(np.searchsorted(start, unflagged[0], side="right") - 1)
        return (
            f"episode {e} ending at transition {int(unflagged[0])} with neither termination "
            "nor truncation set"
        )
    early = np.flatnonzero(done & ~at_end)
    if early.size:
        return f"a termination or truncation at transition {int(early[0])}, which ends no episode"
    return None


def episode_sums(values: np.ndarray, start: np.ndarray) -> np.ndarray:
    """Float64 sums of ``values`` (leading dim ``T``) over each episode, ``(E, ...)``."""
    return np.add.reduceat(np.asarray(values, dtype=np.float64), start, axis=0)


def return_problem(
    name: str, stored: np.ndarray, rewards: np.ndarray, start: np.ndarray, reward_name: str
) -> str | None:
    """Whether ``stored`` returns ``(E, ...)`` equal the episode sums of ``rewards (T, ...)``."""
    sums = episode_sums(rewards, start)
    close = np.isclose(stored, sums, rtol=RETURN_TOLERANCE, atol=RETURN_TOLERANCE)
    wrong = np.flatnonzero(~close.reshape(len(close), -1).all(axis=1))
    if wrong.size == 0:
        return None
    e = int(wrong[0])
    return (
        f"{name}[{e}] = {np.array2string(stored[e])}, but the {reward_name} of episode {e} sum "
        f"to {np.array2string(sums[e])}"
    )
