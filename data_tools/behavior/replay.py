"""The replay buffer of the behaviour-policy trainer: a ring of transitions in numpy arrays."""

from __future__ import annotations

from pathlib import Path

import numpy as np

FIELDS = (
    "observations",
    "states",
    "actions",
    "rewards",
    "next_observations",
    "next_states",
    "terminations",
)


class ReplayBuffer:
    """Fixed-capacity ring buffer of multi-agent transitions.

    Shapes per transition: observations / next_observations ``(N, obs_dim)``, states /
    next_states ``(state_dim,)``, actions ``(N, act_dim)``, rewards ``(N,)``, terminations ``()``
    (only true terminations: a time-limit truncation still bootstraps).
    """

    def __init__(self, capacity: int, num_agents: int, obs_dim: int, act_dim: int, state_dim: int):
        shapes = {
            "observations": (num_agents, obs_dim),
            "states": (state_dim,),
            "actions": (num_agents, act_dim),
            "rewards": (num_agents,),
            "next_observations": (num_agents, obs_dim),
            "next_states": (state_dim,),
            "terminations": (),
        }
        self.capacity = capacity
        self.arrays = {
            name: np.zeros((capacity, *shape), np.float32) for name, shape in shapes.items()
        }
        self.size = 0
        self.cursor = 0

    def add(self, **batch: np.ndarray) -> None:
        """Appends ``W`` transitions; every field has leading dimension ``W``."""
        count = len(batch["actions"])
        rows = (self.cursor + np.arange(count)) % self.capacity
        for name in FIELDS:
            self.arrays[name][rows] = batch[name]
        self.cursor = int((self.cursor + count) % self.capacity)
        self.size = min(self.size + count, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """``batch_size`` transitions drawn uniformly with replacement."""
        rows = rng.integers(0, self.size, size=batch_size)
        return {name: array[rows] for name, array in self.arrays.items()}

    def save(self, path: Path) -> None:
        """Writes the filled part and the cursor to ``path`` (``.npz``)."""
        np.savez(
            path,
            size=self.size,
            cursor=self.cursor,
            **{name: array[: self.size] for name, array in self.arrays.items()},
        )

    def restore(self, path: Path) -> None:
        """Reads a buffer written by :meth:`save` into this one (same capacity and shapes)."""
        with np.load(path) as saved:
            self.size, self.cursor = int(saved["size"]), int(saved["cursor"])
            for name in FIELDS:
                self.arrays[name][: self.size] = saved[name]
