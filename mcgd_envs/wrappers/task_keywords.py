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

from collections.abc import Mapping
from typing import Any

from mcgd_envs.info_formats import FlatInfos, checked_info_format
from mcgd_envs.wrappers.parallel import ShiftWrapper
from mcgd_envs.wrappers.rules import shift_rule


def shifted_parallel(
    env: Any,
    shift: str | None = None,
    shift_options: Mapping[str, Any] | None = None,
    info_format: str = "flat",
) -> Any:
    """The parallel ``env`` under ``shift`` (none where ``None``), its infos in
    ``info_format`` (:mod:`mcgd_envs.info_formats`)."""
    flat = checked_info_format(info_format) == "flat"
    rule = shift_rule(shift, shift_options)
    shifted = env if rule is None else ShiftWrapper(env, rule)
    return FlatInfos(shifted) if flat else shifted
