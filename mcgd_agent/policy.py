"""A trained MCGD agent as a policy: ``MCGDPolicy.load(run_dir, seed)`` then ``act``.

>>> policy = MCGDPolicy.load("runs/spread", seed=0)  # doctest: +SKIP
>>> actions = policy.act_batch(observations)  # (B, N, obs_dim) -> (B, N, act_dim)  # doctest: +SKIP
>>> policy.act({"agent_0": o0, "agent_1": o1, "agent_2": o2})  # one environment  # doctest: +SKIP

Execution reads every agent's observation: the coordination graph, the neighbourhood means of the
critics and the denoiser's attention all need the neighbours' observations (see docs/agent.md).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np
import torch

from mcgd_agent.checkpoint import load_checkpoint
from mcgd_agent.config import MCGDConfig
from mcgd_agent.critics import AgentCritics
from mcgd_agent.denoiser import GraphDenoiser
from mcgd_agent.mcgd import build_networks
from mcgd_agent.normalization import ObservationNormalizer
from mcgd_agent.processes import GraphDiffusion
from mcgd_agent.sampler import sample_actions
from mcgd_agent.task import TaskSpec


class MCGDPolicy:
    """Joint actions from the EMA denoiser and the critics (Algorithm 1).

    Args:
        config: the agent's config (processes and sampler settings).
        task: agents and sizes.
        denoiser: the acting (EMA) denoiser.
        critics: the critics that score the candidate actions.
        seed: the sampler's random stream starts here; :meth:`reset` returns to it.
    """

    def __init__(
        self,
        config: MCGDConfig,
        task: TaskSpec,
        denoiser: GraphDenoiser,
        critics: AgentCritics,
        seed: int = 0,
    ) -> None:
        self.config = config
        self.task = task
        self.denoiser = denoiser
        self.critics = critics
        self.processes = GraphDiffusion.from_config(config)
        self.settings = config.sampler_settings()
        self.seed = int(seed)
        self.generator = torch.Generator()
        self.reset()

    @classmethod
    def load(cls, directory: str | os.PathLike, seed: int = 0) -> MCGDPolicy:
        """The policy of a run directory's checkpoint (EMA denoiser and critics).

        Raises:
            FileNotFoundError: no run directory or checkpoint there.
            ValueError: the checkpoint is not an MCGD one.
        """
        checkpoint = load_checkpoint(directory)
        if checkpoint.get("algo") != "mcgd":
            raise ValueError(
                f"'{directory}' holds a {checkpoint.get('algo')!r} checkpoint, not an MCGD one."
            )
        config = MCGDConfig(**checkpoint["algo_config"])
        task = TaskSpec.from_dict(checkpoint["task"])
        normalizer = ObservationNormalizer.identity(task.obs_dim)
        denoiser, critics = build_networks(config, task, normalizer)
        denoiser.load_state_dict(checkpoint["learner"]["ema_denoiser"])
        critics.load_state_dict(checkpoint["learner"]["critics"])
        denoiser.requires_grad_(False)
        critics.requires_grad_(False)
        return cls(config, task, denoiser, critics, seed=seed)

    def reset(self, seed: int | None = None) -> None:
        """Restarts the random stream at the seed (same observations, same actions again).

        Args:
            seed: a new seed to restart from (and keep); ``None`` keeps the current one.
        """
        if seed is not None:
            self.seed = int(seed)
        self.generator.manual_seed(self.seed)

    def act(self, observations: Any, states: Any = None) -> Any:
        """Joint actions for a dict (one environment, the :class:`mcgd_envs.policies.Policy`
        form) or an array (:meth:`act_batch`).

        Args:
            observations: a dict ``{agent: (obs_dim,)}`` for one environment, or float
                ``(B, N, obs_dim)``.
            states: ignored.

        Returns:
            ``{agent: (act_dim,)}`` for a dict, else float32 ``(B, N, act_dim)``.
        """
        if isinstance(observations, Mapping):
            return self._act_one(observations)
        return self.act_batch(observations)

    def act_batch(self, observations: Any, states: Any = None) -> np.ndarray:
        """Joint actions of ``B`` environments (:class:`mcgd_envs.policies.BatchedPolicy`).

        Args:
            observations: float ``(B, N, obs_dim)`` (every environment's agents).
            states: ignored (execution reads the observations only).

        Returns:
            float32 ``(B, N, act_dim)`` in ``[-1, 1]`` (one-hot for discrete actions).
        """
        array = np.asarray(observations, dtype=np.float32)
        expected = (self.task.num_agents, self.task.obs_dim)
        if array.ndim != 3 or array.shape[1:] != expected:
            raise ValueError(
                f"observations must have shape (B, {expected[0]}, {expected[1]}) "
                f"(environments, agents, observation), got {array.shape}."
            )
        with torch.inference_mode():
            actions = sample_actions(
                self.denoiser,
                self.critics,
                self.processes,
                torch.from_numpy(array),
                self.settings,
                self.generator,
                self.config.discrete_actions,
            )
        return actions.numpy()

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
