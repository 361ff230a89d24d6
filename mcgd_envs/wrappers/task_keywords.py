"""The ``shift=`` and ``shift_options=`` keywords of the task modules' own constructors
(``spread_v0.parallel_env(shift="dropout")``), as PettingZoo's module-based clients and tests
(``max_cycles_test``) call them: the same shifted worlds as the registered ids.

>>> from mcgd_envs.mpe import spread_v0
>>> env = spread_v0.parallel_env(shift="dropout", shift_options={"severity": 2})
>>> type(env).__name__
'ShiftWrapper'
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from mcgd_envs.wrappers.parallel import ShiftWrapper
from mcgd_envs.wrappers.rules import shift_rule


def shifted_parallel(
    env: Any, shift: str | None = None, shift_options: Mapping[str, Any] | None = None
) -> Any:
    """The parallel ``env`` under ``shift`` (itself where there is none)."""
    rule = shift_rule(shift, shift_options)
    return env if rule is None else ShiftWrapper(env, rule)
