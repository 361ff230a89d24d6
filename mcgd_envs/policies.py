"""What the evaluation harness can run: the policy protocol, the built-in random policy, and
``resolve_policy`` for ``"random"`` and ``"module:factory"`` specs.

A policy has ``reset(seed)`` and at least one of the two ways to act:

- ``act(observations)`` for one environment: ``{agent: (obs_dim,)} -> {agent: (act_dim,)}``,
  the PettingZoo parallel form (:class:`Policy`);
- ``act_batch(observations, states)`` for ``B`` environments at once:
  ``(B, N, obs_dim), (B, state_dim) -> (B, N, act_dim)`` (:class:`BatchedPolicy`).

The harness uses ``act_batch`` when there is one and otherwise calls ``act`` once per world.
Actions lie in ``[-1, 1]`` (larger values are clipped by the environment).

Errors split in two kinds. What a policy *is* or *returns* (a factory that gives no policy, a
``reset`` without ``seed``, actions of the wrong type or shape) is a ``ValueError`` of one line
that names the policy and what it must be. An exception raised *inside* the policy's code (its
module, factory, ``reset`` or ``act``) is a :class:`PolicyCodeError` that keeps the traceback of
that code, from the policy's own frame down.

>>> env = EnvInfo.of("mcgd/Spread-v0")
>>> policy = resolve_policy("random", env)
>>> policy.reset(seed=0)
>>> policy.act_batch(np.zeros((4, 3, env.obs_dim))).shape
(4, 3, 2)
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import os
import sys
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any, Protocol, runtime_checkable

import numpy as np

from mcgd_envs.actions import check_batch_actions
from mcgd_envs.registry import vector_env
from mcgd_envs.rollout import ActFunction

RANDOM_POLICY = "random"
"""The spec of :class:`RandomPolicy`."""

_HARNESS_FRAMES = (os.path.dirname(importlib.__file__), "<frozen importlib", __file__)
"""Where the frames of ``importlib`` and of this module come from, left out of a policy's
traceback."""


class PolicyCodeError(Exception):
    """The code of policy ``name`` raised ``error`` during ``call`` (e.g. ``"act_batch"``).

    Attributes:
        error: the exception the policy raised (also the ``__cause__``).
        user_traceback: its traceback as text, from the policy's frame down (the harness's and
            the import machinery's frames left out).
    """

    def __init__(self, name: str, call: str, error: Exception) -> None:
        super().__init__(
            f"policy {name!r} raised {type(error).__name__} in {call} (its traceback is above); "
            "fix the policy's code."
        )
        self.error = error
        frames = traceback.extract_tb(error.__traceback__.tb_next)
        own = [frame for frame in frames if not frame.filename.startswith(_HARNESS_FRAMES)]
        self.user_traceback = "".join(
            ["Traceback (most recent call last):\n"]
            + traceback.format_list(own)
            + traceback.format_exception_only(type(error), error)
        )


def call_policy(
    name: str, call: str, function: Callable[..., Any], *args: Any, **kwargs: Any
) -> Any:
    """``function(*args, **kwargs)``, a piece of policy ``name``'s code; what it raises comes
    out as :class:`PolicyCodeError` (``KeyboardInterrupt`` passes unchanged)."""
    try:
        return function(*args, **kwargs)
    except Exception as error:
        raise PolicyCodeError(name, call, error) from error


@runtime_checkable
class Policy(Protocol):
    """A policy that acts in one environment at a time."""

    def reset(self, seed: int | None = None) -> None:
        """Starts again from ``seed``: the same seed and the same observations must give the
        same actions. The harness calls it with an int before each seed's episodes; ``None``
        means the seed of the last reset."""

    def act(self, observations: Mapping[str, np.ndarray]) -> Mapping[str, np.ndarray]:
        """``{agent: float (obs_dim,)}`` -> ``{agent: float (act_dim,)}``, every agent."""


@runtime_checkable
class BatchedPolicy(Protocol):
    """A policy that acts in ``B`` environments at once."""

    def reset(self, seed: int | None = None) -> None:
        """As :meth:`Policy.reset`."""

    def act_batch(self, observations: np.ndarray, states: np.ndarray | None = None) -> np.ndarray:
        """``observations (B, N, obs_dim)``, ``states (B, state_dim)`` or ``None`` ->
        ``actions (B, N, act_dim)``."""


@dataclass(frozen=True)
class EnvInfo:
    """What a policy factory is told about the environment it will act in, and what an agent
    knows of the task it was trained for (checkpoints store it as ``"task"``).

    >>> EnvInfo.of("mcgd/HalfCheetah-2x3-v0").num_agents
    2


    Attributes:
        env_id: the registered id, e.g. ``"mcgd/Spread-v0"``.
        agents: the ``N`` learning agents, in the order of every array's agent axis.
        obs_dim: per-agent observation size.
        act_dim: per-agent action size (actions in ``[-1, 1]``).
        state_dim: global state size.
        env_kwargs: keyword arguments the environment is built with.
    """

    env_id: str
    agents: tuple[str, ...]
    obs_dim: int
    act_dim: int
    state_dim: int
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)

    @property
    def num_agents(self) -> int:
        """``N``."""
        return len(self.agents)

    @classmethod
    def from_dataset(cls, dataset: Any) -> EnvInfo:
        """The environment of an offline dataset (``data_tools.OfflineDataset``: its id,
        keyword arguments, agents and sizes)."""
        return cls(
            dataset.env_id,
            tuple(dataset.agents),
            int(dataset.obs_dim),
            int(dataset.act_dim),
            int(dataset.state_dim),
            dict(dataset.env_kwargs),
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain values, for a checkpoint's ``"task"``."""
        values = dataclasses.asdict(self)
        values["agents"] = list(self.agents)
        values["env_kwargs"] = dict(self.env_kwargs)
        return values

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> EnvInfo:
        """The inverse of :meth:`to_dict`. Checkpoints written before ``state_dim`` was stored
        (their ``"task"`` had agents, sizes, env id and keyword arguments only) get the state
        size of their environment."""
        env_id, env_kwargs = str(values["env_id"]), dict(values["env_kwargs"])
        state_dim = values.get("state_dim")
        if state_dim is None:
            state_dim = cls.of(env_id, **env_kwargs).state_dim
        return cls(
            env_id,
            tuple(values["agents"]),
            int(values["obs_dim"]),
            int(values["act_dim"]),
            int(state_dim),
            env_kwargs,
        )

    @classmethod
    def of(cls, env_id: str, **env_kwargs: Any) -> EnvInfo:
        """The sizes of ``env_id``, read from a one-world ``vector_env``.

        Raises:
            UnknownEnvironmentError: ``env_id`` is not registered.
        """
        env = vector_env(env_id, 1, **env_kwargs)
        info = cls(
            env_id,
            tuple(env.possible_agents),
            int(env.obs_dim),
            int(env.act_dim),
            int(env.state_dim),
            dict(env_kwargs),
        )
        env.close()
        return info


class SeededPolicy:
    """A base for policies whose randomness is one numpy generator, ``self.rng``: ``reset``
    restarts it (seed 0 until a reset names another)."""

    seed = 0

    def reset(self, seed: int | None = None) -> None:
        """Restarts ``self.rng`` at ``seed`` (``None``: at the last seed)."""
        if seed is not None:
            self.seed = int(seed)
        self.rng = np.random.default_rng(self.seed)


class RandomPolicy(SeededPolicy):
    """Uniform random actions in ``[-1, 1]``, from a generator seeded by :meth:`reset`.

    Args:
        env: the environment's agents and sizes.
    """

    def __init__(self, env: EnvInfo) -> None:
        self.agents = env.agents
        self.act_dim = env.act_dim
        self.reset()

    def act(self, observations: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """One environment: ``{agent: (act_dim,)}`` for every agent."""
        actions = self.rng.uniform(-1, 1, (len(self.agents), self.act_dim))
        return dict(zip(self.agents, actions))

    def act_batch(self, observations: np.ndarray, states: np.ndarray | None = None) -> np.ndarray:
        """``(B, N, act_dim)`` uniform actions for ``observations (B, N, obs_dim)``."""
        return self.rng.uniform(-1, 1, (*np.shape(observations)[:2], self.act_dim))


def import_user_module(name: str, folder: str | os.PathLike | None = None) -> ModuleType:
    """The module ``name`` that a user named, found on ``sys.path`` or else in ``folder``
    (default the working directory).

    ``folder`` is searched after every installed location and only while this module is
    imported, so a file there never replaces an installed module (a ``json.py`` or
    ``pettingzoo.py`` beside the user's code stays unread) and no later import finds it.

    Raises:
        ImportError: neither place holds the module.
    """
    entry = os.fspath(folder if folder is not None else os.getcwd())
    added = entry not in sys.path
    if added:
        sys.path.append(entry)
    try:
        return importlib.import_module(name)
    finally:
        if added:
            sys.path.remove(entry)
            importlib.invalidate_caches()


def resolve_policy(spec: str, env: EnvInfo) -> Policy | BatchedPolicy:
    """The policy that ``spec`` names, built for ``env``.

    Args:
        spec: ``"random"`` (:class:`RandomPolicy`), or ``"module:factory"``: ``module`` is
            imported (see :func:`import_user_module`) and ``factory(env)`` (a function or a
            class) must return a policy.
        env: the environment the policy will act in, passed to the factory.

    Raises:
        ValueError: ``spec`` has neither form, the module cannot be imported or has a syntax
            error, it has no such factory, or the factory returns no policy (see
            :func:`check_policy`).
        PolicyCodeError: the module or the factory raised an exception.
    """
    if spec == RANDOM_POLICY:
        return RandomPolicy(env)
    module_name, _, factory_name = spec.partition(":")
    if not (module_name and factory_name):
        raise ValueError(
            f"policy {spec!r} is neither 'random' nor 'module:factory' "
            "(e.g. 'my_policy:make_policy', where my_policy.py is importable)."
        )
    try:
        module = call_policy(spec, "its module", import_user_module, module_name)
    except PolicyCodeError as wrapped:
        error = wrapped.error
        if isinstance(error, SyntaxError):
            raise ValueError(
                f"policy {spec!r}: {error.filename} line {error.lineno}: {error.msg}; fix the "
                "module's syntax."
            ) from None
        if not isinstance(error, ImportError):
            raise
        raise ValueError(
            f"policy {spec!r}: cannot import module {module_name!r} ({error}); run from the "
            "folder that holds it, add that folder to PYTHONPATH, or check the spelling."
        ) from None
    factory = getattr(module, factory_name, None)
    if not callable(factory):
        found = "is not callable" if hasattr(module, factory_name) else "does not exist"
        raise ValueError(
            f"policy {spec!r}: {module_name}.{factory_name} {found}; name a function or class "
            f"of {module_name!r} that takes the environment's EnvInfo and returns a policy."
        )
    policy = call_policy(spec, f"{module_name}.{factory_name}(env)", factory, env)
    check_policy(policy, spec)
    return policy


_CALLS = {
    "reset": ((), {"seed": 0}, "reset(self, seed=None)"),
    "act": ((None,), {}, "act(self, observations)"),
    "act_batch": ((None, None), {}, "act_batch(self, observations, states=None)"),
}
"""How the harness calls each method: positional and keyword arguments, and the signature
that accepts them."""


def check_policy(policy: Any, name: str) -> None:
    """Raises ``ValueError`` naming what ``policy`` lacks to be a :class:`Policy` or a
    :class:`BatchedPolicy`: a method, or a signature that takes the harness's arguments."""
    if not isinstance(policy, (Policy, BatchedPolicy)):
        missing = [
            method for method in ("reset", "act") if not callable(getattr(policy, method, None))
        ]
        raise ValueError(
            f"policy {name!r} is not a policy: its {type(policy).__name__} object lacks "
            f"{' and '.join(missing)}; a policy needs reset(seed=None) and act(observations) or "
            "act_batch(observations, states) (see docs/evaluate-your-policy.md)."
        )
    acting = "act_batch" if isinstance(policy, BatchedPolicy) else "act"
    for method in ("reset", acting):
        args, kwargs, wanted = _CALLS[method]
        try:
            signature = inspect.signature(getattr(policy, method))
        except (TypeError, ValueError):  # no signature to read (e.g. some built-ins)
            continue
        try:
            signature.bind(*args, **kwargs)
        except TypeError:
            raise ValueError(
                f"policy {name!r}: its {method}{signature} cannot be called as the harness "
                f"calls it; define {wanted} (see docs/evaluate-your-policy.md)."
            ) from None


def batched_act(policy: Policy | BatchedPolicy, env: EnvInfo, name: str) -> ActFunction:
    """``act(observations (B, N, obs_dim), states (B, S)) -> actions (B, N, act_dim)`` for
    :func:`mcgd_envs.rollout.run_episodes`: ``policy.act_batch``, or ``policy.act`` called once
    per world. The actions are checked (shape, finite values) with errors that name ``name``.
    """
    batched = isinstance(policy, BatchedPolicy)

    def act(observations: np.ndarray, states: np.ndarray) -> np.ndarray:
        shape = (len(observations), len(env.agents), env.act_dim)
        if batched:
            returned = call_policy(name, "act_batch", policy.act_batch, observations, states)
            actions = _float_array(returned, name, "act_batch", shape)
        else:
            actions = [_act_in_one_world(policy, env, name, row) for row in observations]
        try:
            return check_batch_actions(actions, shape)
        except ValueError as error:
            raise ValueError(f"policy {name!r} returned bad actions: {error}") from None

    return act


def _act_in_one_world(
    policy: Policy, env: EnvInfo, name: str, observations: np.ndarray
) -> np.ndarray:
    """``policy.act`` on one world's ``(N, obs_dim)`` observations, as ``(N, act_dim)`` actions
    in agent order."""
    actions = call_policy(name, "act", policy.act, dict(zip(env.agents, observations)))
    if not isinstance(actions, Mapping) or set(actions) != set(env.agents):
        found = sorted(actions) if isinstance(actions, Mapping) else type(actions).__name__
        raise ValueError(
            f"policy {name!r}: act must return a dict with exactly the agents "
            f"{list(env.agents)}, got {found}."
        )
    rows = [
        _float_array(actions[agent], name, f"act for {agent!r}", (env.act_dim,))
        for agent in env.agents
    ]
    wrong = [agent for agent, row in zip(env.agents, rows) if row.shape != (env.act_dim,)]
    if wrong:
        raise ValueError(
            f"policy {name!r} returned bad actions: act gave {wrong[0]!r} an action of shape "
            f"{rows[env.agents.index(wrong[0])].shape}, expected ({env.act_dim},)."
        )
    return np.stack(rows)


def _float_array(value: Any, name: str, call: str, shape: tuple[int, ...]) -> np.ndarray:
    """``value`` as a float64 array; a ``ValueError`` naming the policy and the ``shape`` it
    must have if it is no array of numbers (e.g. a dict). The shape is checked by the caller."""
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(
            f"policy {name!r}: {call} returned a {type(value).__name__}, not an array of floats "
            f"of shape {shape}; return a numpy array of that shape."
        ) from None
