"""What an agent knows of its task: the agents, the sizes, and the environment it was trained for.

>>> task = TaskSpec(("agent_0", "agent_1"), obs_dim=12, act_dim=3, env_id="mcgd/HalfCheetah-2x3-v0")
>>> task.num_agents
2
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from typing import Any


@dataclass(frozen=True)
class TaskSpec:
    """The task of a dataset (and of the agents trained on it).

    Attributes:
        agents: the ``N`` agent names, in the order of every array's agent axis.
        obs_dim: per-agent observation size.
        act_dim: per-agent action size.
        env_id: the environment the data comes from.
        env_kwargs: the keyword arguments it was built with.
    """

    agents: tuple[str, ...]
    obs_dim: int
    act_dim: int
    env_id: str
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)

    @property
    def num_agents(self) -> int:
        """``N``."""
        return len(self.agents)

    @classmethod
    def from_dataset(cls, dataset: Any) -> TaskSpec:
        """The task of an :class:`data_tools.dataset.OfflineDataset`."""
        return cls(
            agents=tuple(dataset.agents),
            obs_dim=int(dataset.obs_dim),
            act_dim=int(dataset.act_dim),
            env_id=dataset.env_id,
            env_kwargs=dict(dataset.env_kwargs),
        )

    def to_dict(self) -> dict[str, Any]:
        """Plain values for a checkpoint."""
        values = asdict(self)
        values["agents"] = list(self.agents)
        values["env_kwargs"] = dict(self.env_kwargs)
        return values

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> TaskSpec:
        """The inverse of :meth:`to_dict`."""
        return cls(
            agents=tuple(values["agents"]),
            obs_dim=int(values["obs_dim"]),
            act_dim=int(values["act_dim"]),
            env_id=str(values["env_id"]),
            env_kwargs=dict(values["env_kwargs"]),
        )
