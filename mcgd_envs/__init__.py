"""Environments for robust offline multi-agent RL: MPE and multi-agent MuJoCo, with shifts.

Importing the package registers every id with Gymnasium (``gymnasium.make("mcgd/Spread-v0")``
gives the joint view) and with this package's own constructors:

>>> import mcgd_envs
>>> parallel = mcgd_envs.make_parallel("mcgd/Spread-v0")
>>> batch = mcgd_envs.vector_env("mcgd/Spread-v0", num_envs=64, seed=0)
"""

from mcgd_envs import registration as _registration  # noqa: F401  (registers the ids)
from mcgd_envs.actions import InvalidActionError
from mcgd_envs.package_version import package_version as _package_version
from mcgd_envs.registry import (
    EnvSpec,
    UnknownEnvironmentError,
    make_aec,
    make_parallel,
    registered_ids,
    spec,
    vector_env,
)

__version__ = _package_version()
"""The installed mcgd-suite version (the three packages share it)."""

__all__ = [
    "EnvSpec",
    "InvalidActionError",
    "UnknownEnvironmentError",
    "make_aec",
    "make_parallel",
    "registered_ids",
    "spec",
    "vector_env",
]
