"""Checks of tensor values (not shapes) that read a tensor back to the host, and the block in
which a learner skips them.

Every public function of the diffusion processes refuses bad values with a clear
``ValueError`` (negative times, slots outside ``0 .. n - 1``, non-finite observations, ...).
Each such check reads a tensor back to the host, which on a GPU waits for all queued work. A
learner's update feeds these functions only values it made itself or read from a validated
dataset, so it runs them inside :func:`trusted_values`, where the value checks are skipped and
the update reads nothing back; shape and dtype checks (free) always run.

>>> import torch
>>> refuse_where(torch.tensor([1.0, -2.0]) < 0, "times must be >= 0")
Traceback (most recent call last):
ValueError: times must be >= 0
>>> with trusted_values():
...     refuse_where(torch.tensor([1.0, -2.0]) < 0, "times must be >= 0")
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar

import torch

_CHECKING: ContextVar[bool] = ContextVar("value checks of the diffusion processes", default=True)


def checking_values() -> bool:
    """Whether value checks run here (false inside :func:`trusted_values`)."""
    return _CHECKING.get()


@contextmanager
def trusted_values() -> Iterator[None]:
    """A block whose diffusion calls skip their value checks (see the module docstring)."""
    token = _CHECKING.set(False)
    try:
        yield
    finally:
        _CHECKING.reset(token)


def refuse_where(condition: torch.Tensor, message: str | Callable[[], str]) -> None:
    """Raises ``ValueError(message)`` where any entry of the bool tensor ``condition`` is true
    (``message`` may be a function, called only then); skipped inside :func:`trusted_values`."""
    if checking_values() and bool(condition.any()):
        raise ValueError(message() if callable(message) else message)
