"""The ``shift=``, ``shift_options=`` and ``info_format=`` keywords of the task modules' own
constructors (``spread_v0.parallel_env(shift="dropout")``), as PettingZoo's module-based
clients and tests (``max_cycles_test``) call them: the same shifted worlds, with the same
infos, as the registered ids.

>>> from mcgd_envs.mpe import spread_v0
>>> env = spread_v0.parallel_env(shift="dropout", shift_options={"severity": 2})
>>> type(env).__name__, type(env.env).__name__
('FlatInfos', 'ShiftWrapper')
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from mcgd_envs.info_formats import FlatInfos, checked_info_format
from mcgd_envs.wrappers.parallel import ShiftWrapper
from mcgd_envs.wrappers.rules import ShiftRule, shift_rule


def wrapped_parallel(env: Any, rule: ShiftRule | None, info_format: str) -> Any:
    """The parallel ``env`` under ``rule`` (none where ``None``), its infos in ``info_format``
    (:mod:`mcgd_envs.info_formats`): what :func:`mcgd_envs.make_parallel` and the task
    modules' ``parallel_env`` both return.

    Raises:
        ValueError: an unknown ``info_format``.
    """
    flat = checked_info_format(info_format) == "flat"
    shifted = env if rule is None else ShiftWrapper(env, rule)
    return FlatInfos(shifted) if flat else shifted


def parallel_constructor(raw_env: Callable[..., Any]) -> Callable[..., Any]:
    """A task module's ``parallel_env(shift=None, shift_options=None, info_format="flat",
    **kwargs)``: ``raw_env(**kwargs)`` under ``shift`` where one is named, with infos in
    ``info_format``."""

    def parallel_env(
        shift: str | None = None,
        shift_options: Mapping[str, Any] | None = None,
        info_format: str = "flat",
        **kwargs: Any,
    ) -> Any:
        """The task through PettingZoo's parallel API, under ``shift`` where one is named,
        with infos in ``info_format``."""
        return wrapped_parallel(raw_env(**kwargs), shift_rule(shift, shift_options), info_format)

    return parallel_env
