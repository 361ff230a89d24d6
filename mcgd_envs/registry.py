"""The table of environment ids, and the functions that build an environment from its id.

Every task module (for example ``mcgd_envs.mpe.spread_v0``) exports ``parallel_env(**kwargs)``,
``env(**kwargs)`` (AEC) and ``vector_env(num_envs, seed=None, **kwargs)``. The registry maps an
id such as ``"mcgd/Spread-v0"`` to that module and to the keyword arguments the id fixes, and
registers the id with Gymnasium so that ``gymnasium.make(id)`` returns the joint view
(:class:`mcgd_envs.joint_env.JointEnv`) and ``gymnasium.make_vec(id, num_envs)`` the batched
engine behind the same spaces (:class:`mcgd_envs.gymnasium_vector.JointVectorEnv`).

Modules are imported only when an environment is built, so ``import mcgd_envs`` stays cheap.
"""

from __future__ import annotations

import difflib
import importlib
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

import gymnasium

from mcgd_envs.sizes import checked_num_worlds


class UnknownEnvironmentError(ValueError):
    """Raised for an environment id that is not registered."""


class UnknownKeywordError(TypeError, ValueError):
    """Raised for a keyword an environment does not take: a ``TypeError``, as Python raises
    for an unexpected keyword argument (clients such as TorchRL's ``GymEnv`` catch it to drop
    the keyword), and a ``ValueError``, as this suite raised before."""


@dataclass(frozen=True)
class EnvSpec:
    """One registered environment id.

    Attributes:
        env_id: the id users pass around, e.g. ``"mcgd/Spread-v0"``.
        module: dotted path of the task module that builds it.
        family: ``"mpe"`` or ``"mamujoco"``.
        description: one line for ``mcgd envs``.
        kwargs: keyword arguments the id fixes (e.g. ``{"shift": "dropout"}``); a caller's own
            keyword arguments override them.
    """

    env_id: str
    module: str
    family: str
    description: str
    kwargs: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))


_SPECS: dict[str, EnvSpec] = {}


def register(spec: EnvSpec) -> None:
    """Adds ``spec`` to the table and registers its id with Gymnasium (joint view, and the
    batched engine as its vector entry point)."""
    _SPECS[spec.env_id] = spec
    if spec.env_id not in gymnasium.registry:
        gymnasium.register(
            id=spec.env_id,
            entry_point="mcgd_envs.joint_env:JointEnv",
            vector_entry_point="mcgd_envs.gymnasium_vector:JointVectorEnv",
            kwargs={"env_id": spec.env_id},
            disable_env_checker=False,
        )


def registered_ids() -> list[str]:
    """All registered ids, in registration order."""
    return list(_SPECS)


def spec(env_id: str) -> EnvSpec:
    """The spec of ``env_id``; raises :class:`UnknownEnvironmentError` with close matches."""
    if not isinstance(env_id, str):
        raise UnknownEnvironmentError(
            f"an environment id is a string such as 'mcgd/Spread-v0', got {env_id!r} "
            f"({type(env_id).__name__}). Run 'mcgd envs' to list the registered ids."
        )
    try:
        return _SPECS[env_id]
    except KeyError:
        close = difflib.get_close_matches(env_id, _SPECS, n=3, cutoff=0.5)
        hint = f" Did you mean {', '.join(repr(c) for c in close)}?" if close else ""
        raise UnknownEnvironmentError(
            f"Unknown environment id {env_id!r}.{hint} Run 'mcgd envs' to list the registered ids."
        ) from None


def _resolve(env_id: str, kwargs: Mapping[str, Any]):
    """The task module, its keyword arguments, and the shift rule (or ``None``) for a call.

    Raises:
        ValueError: for a shift that contradicts the one ``env_id`` fixes, and for bad
            ``shift`` / ``shift_options`` values.
    """
    env_spec = spec(env_id)
    fixed_shift = env_spec.kwargs.get("shift")
    if "shift" in kwargs and fixed_shift is not None and kwargs["shift"] != fixed_shift:
        base_id = next(
            other.env_id
            for other in _SPECS.values()
            if other.module == env_spec.module and not other.kwargs
        )
        raise ValueError(
            f"{env_id!r} is the {fixed_shift} shift and cannot take shift={kwargs['shift']!r}; "
            f"use {base_id!r} with shift={kwargs['shift']!r}."
        )
    merged = {**env_spec.kwargs, **kwargs}
    from mcgd_envs.wrappers.rules import shift_rule

    rule = shift_rule(merged.pop("shift", None), merged.pop("shift_options", None))
    return importlib.import_module(env_spec.module), merged, rule


def _construct(env_id: str, constructor, *arguments: Any, **kwargs: Any):
    """``constructor(*arguments, **kwargs)``, with a keyword of the caller's that the env does
    not take reported as a ValueError naming it (and ``shift_options`` where it is a shift's)."""
    try:
        return constructor(*arguments, **kwargs)
    except TypeError as error:
        unexpected = re.search(r"unexpected keyword argument '(\w+)'", str(error))
        if unexpected is None or unexpected.group(1) not in kwargs:
            raise
        name = unexpected.group(1)
    from mcgd_envs.wrappers.rules import RULES, rule_options

    shifts = [shift for shift in RULES if name in rule_options(shift)]
    route = (
        f"it is an option of the {shifts[0]} shift: pass shift_options={{{name!r}: ...}}"
        if shifts
        else f"help({spec(env_id).module}) lists the keywords this environment takes"
    )
    raise UnknownKeywordError(
        f"{env_id!r} got an unexpected keyword argument {name!r}; {route}."
    ) from None


def make_parallel(env_id: str, info_format: str = "flat", **kwargs: Any):
    """A PettingZoo ``ParallelEnv`` for ``env_id``.

    ``shift="attribute" | "dropout"`` (with ``shift_options``, the keyword arguments of
    :class:`~mcgd_envs.wrappers.AttributeShift` / :class:`~mcgd_envs.wrappers.AgentDropout`)
    wraps the env in that shift; the ``-AttributeShift-v0`` / ``-Dropout-v0`` ids fix it.
    Every agent's infos are a flat dict of numpy arrays, the same keys, dtypes and shapes at
    reset and at every step (what TorchRL and other clients that stack infos take);
    ``info_format="nested"`` gives the readable nested report instead
    (:mod:`mcgd_envs.info_formats`).

    >>> import mcgd_envs
    >>> env = mcgd_envs.make_parallel("mcgd/Spread-v0", shift="dropout")
    """
    from mcgd_envs.info_formats import checked_info_format
    from mcgd_envs.wrappers.task_keywords import wrapped_parallel

    checked_info_format(info_format)  # before any env is built
    module, merged, rule = _resolve(env_id, kwargs)
    env = _construct(env_id, module.parallel_env, info_format="nested", **merged)
    return wrapped_parallel(env, rule, info_format)


def make_aec(env_id: str, info_format: str = "flat", **kwargs: Any):
    """A PettingZoo ``AECEnv`` for ``env_id``: the parallel env of :func:`make_parallel`
    (its shifts and ``info_format``) turned into an AEC env by PettingZoo's
    ``parallel_to_aec``."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(make_parallel(env_id, info_format=info_format, **kwargs))


def vector_env(env_id: str, num_envs: int, seed: int | None = None, **kwargs: Any):
    """A batch of ``num_envs`` worlds of ``env_id`` stepped with arrays.

    World ``b`` is seeded with ``seed + b``: it follows exactly the trajectory of
    ``make_parallel(env_id).reset(seed=seed + b)`` under the same actions, auto-resets included
    (a later reset draws from the world's own generator, like ``reset()`` without a seed).
    See :class:`mcgd_envs.vector.VectorEnv` for the interface.
    """
    num_envs = checked_num_worlds(num_envs)
    module, merged, rule = _resolve(env_id, kwargs)
    env = _construct(env_id, module.vector_env, num_envs, seed, **merged)
    if rule is None:
        return env
    from mcgd_envs.wrappers.vector import ShiftedVectorEnv

    return ShiftedVectorEnv(env, rule)
