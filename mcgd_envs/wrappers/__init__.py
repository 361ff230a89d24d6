"""Shifted worlds: agent-attribute shifts and agent dropout, for every task of both families.

>>> import mcgd_envs
>>> from mcgd_envs.wrappers import AgentDropout
>>> env = AgentDropout(mcgd_envs.make_parallel("mcgd/Spread-v0"), agent="agent_0")
"""

from mcgd_envs.wrappers.parallel import AgentDropout, AttributeShift, ShiftWrapper
from mcgd_envs.wrappers.rules import (
    TABLE5_RANGES,
    AttributeShiftRule,
    DropoutRule,
    ShiftPlan,
    make_rule,
)
from mcgd_envs.wrappers.vector import ShiftedVectorEnv

__all__ = [
    "TABLE5_RANGES",
    "AgentDropout",
    "AttributeShift",
    "AttributeShiftRule",
    "DropoutRule",
    "ShiftPlan",
    "ShiftWrapper",
    "ShiftedVectorEnv",
    "make_rule",
]
