"""What every trained policy shares (MCGD's and the baselines'): the acting interface of
:mod:`mcgd_envs.policies` (batched arrays or one environment's dict, a seeded random stream that
``reset`` restarts), the device it acts on, and reading a run directory's checkpoint.

A subclass turns observations into actions (:meth:`JointPolicy.joint_actions`) and builds itself
from a run's config, task and learner state (:meth:`JointPolicy.from_run`), which
:meth:`JointPolicy.load` reads from a run directory.
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np
import torch

from data_tools.common.config_arguments import check_field_types
from mcgd_agent.base.checkpoint import load_checkpoint, rebuilding_from, stored_config
from mcgd_agent.base.device import Device, resolve_device
from mcgd_envs.policies import EnvInfo


class JointPolicy(ABC):
    """Joint actions of ``N`` agents, batched or for one environment.

    Args:
        task: agents and sizes.
        seed: the random stream (:attr:`generator`) starts here; :meth:`reset` returns to it.
        device: where the networks are and the actions are computed (the observations go there
            and the actions come back as NumPy arrays); the random stream lives there too.
    """

    RUN_CONFIGS: ClassVar[Mapping[str, type]] = {}
    """The algorithms whose runs :meth:`load` reads: name -> config class."""

    def __init__(self, task: EnvInfo, seed: int = 0, device: Device = "cpu") -> None:
        self.task = task
        self.seed = int(seed)
        self.device = resolve_device(device)
        self.generator = torch.Generator(device=self.device)
        self.reset()

    @classmethod
    def load(
        cls,
        directory: str | os.PathLike,
        seed: int = 0,
        device: Device = "cpu",
        acting: Mapping[str, Any] | None = None,
        checkpoint: Mapping[str, Any] | None = None,
    ) -> JointPolicy:
        """The policy of a run directory's checkpoint, on ``device``.

        ``acting`` replaces fields of how the agent acts (see :func:`load_run`); ``checkpoint``
        is the directory's checkpoint where the caller has read it already (it is read once).

        Raises:
            FileNotFoundError: no run directory or checkpoint there.
            ValueError: the run is not one of :attr:`RUN_CONFIGS`' algorithms.
        """
        config, task, state = load_run(directory, cls.RUN_CONFIGS, acting, checkpoint)
        with rebuilding_from(directory):
            return cls.from_run(config, task, state, resolve_device(device), seed)

    @classmethod
    @abstractmethod
    def from_run(
        cls, config: Any, task: EnvInfo, state: Mapping[str, Any], device: torch.device, seed: int
    ) -> JointPolicy:
        """The policy of a run's algorithm ``config``, ``task`` and learner ``state`` (its
        checkpoint's ``learner``), its networks frozen on ``device``."""

    @abstractmethod
    def joint_actions(self, observations: torch.Tensor) -> torch.Tensor:
        """``observations`` float ``(B, N, obs_dim)`` -> actions float ``(B, N, act_dim)`` in
        ``[-1, 1]``, drawing any randomness from :attr:`generator`."""

    def reset(self, seed: int | None = None) -> None:
        """Restarts the random stream at the seed (same observations, same actions again).

        Args:
            seed: a new seed to restart from (and keep); ``None`` keeps the current one.
        """
        if seed is not None:
            self.seed = int(seed)
        self.generator.manual_seed(self.seed)

    def act(self, observations: Any, states: Any = None) -> Any:
        """Joint actions for a dict (one environment) or an array (:meth:`act_batch`).

        Args:
            observations: a dict ``{agent: (obs_dim,)}`` for one environment, or float
                ``(B, N, obs_dim)``.
            states: ignored (execution reads the observations only).

        Returns:
            ``{agent: (act_dim,)}`` for a dict, else float32 ``(B, N, act_dim)``.
        """
        if isinstance(observations, Mapping):
            return self._act_one(observations)
        return self.act_batch(observations)

    def act_batch(self, observations: Any, states: Any = None) -> np.ndarray:
        """Joint actions of ``B`` environments.

        Args:
            observations: float ``(B, N, obs_dim)``.
            states: ignored.

        Returns:
            float32 ``(B, N, act_dim)`` in ``[-1, 1]``.
        """
        array = np.asarray(observations, dtype=np.float32)
        expected = (self.task.num_agents, self.task.obs_dim)
        if array.ndim != 3 or array.shape[1:] != expected:
            raise ValueError(
                f"observations must have shape (B, {expected[0]}, {expected[1]}) "
                f"(environments, agents, observation), got {array.shape}."
            )
        with torch.inference_mode():
            actions = self.joint_actions(torch.from_numpy(array).to(self.device))
            return actions.cpu().numpy()

    def _act_one(self, observations: Mapping[str, Any]) -> dict[str, np.ndarray]:
        agents = self.task.agents
        if set(observations) != set(agents):
            raise ValueError(
                f"the observation dict must hold exactly the agents {list(agents)}, "
                f"got {sorted(observations)}."
            )
        stacked = np.stack([np.asarray(observations[name]) for name in agents])[None]
        actions = self.act_batch(stacked)[0]
        return {name: actions[index] for index, name in enumerate(agents)}


def load_run(
    directory: str | os.PathLike,
    configs: Mapping[str, type],
    acting: Mapping[str, Any] | None = None,
    checkpoint: Mapping[str, Any] | None = None,
) -> tuple[Any, EnvInfo, Mapping[str, Any]]:
    """The algorithm config, the task and the learner state of a run trained by one of the
    algorithms of ``configs`` (algorithm name -> its config class).

    Args:
        acting: config fields that change how the trained agent acts, not what it learned (the
            config class's ``ACTING_FIELDS``, e.g. MCGD's sampler), replacing the run's.
        checkpoint: the directory's checkpoint, read already (``None``: read it here).

    Raises:
        FileNotFoundError: no run directory or checkpoint there.
        ValueError: the run was trained by another algorithm; ``acting`` holds a field that is
            not an acting field of the run's algorithm, or a value the config refuses.
    """
    checkpoint = load_checkpoint(directory) if checkpoint is None else checkpoint
    algo = checkpoint.get("algo")
    if algo not in configs:
        raise ValueError(
            f"'{directory}' holds a {algo!r} run, not one of {list(configs)}; load any run with "
            "mcgd_agent.training.algorithms.load_policy."
        )
    config_class = configs[algo]
    acting = dict(acting or {})
    allowed = getattr(config_class, "ACTING_FIELDS", ())
    if unknown := sorted(set(acting) - set(allowed)):
        raise ValueError(
            f"{unknown} do not change how a {algo!r} run acts; its acting fields are "
            f"{list(allowed) or 'none'}."
        )
    check_field_types(acting, "--acting", config_class)
    with rebuilding_from(directory):
        config = stored_config(config_class, {**checkpoint["algo_config"], **acting})
        return config, EnvInfo.from_dict(checkpoint["task"]), checkpoint["learner"]
