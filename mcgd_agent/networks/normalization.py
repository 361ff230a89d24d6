"""Observation standardisation shared by the denoiser and the critics.

The statistics are one mean and standard deviation per observation entry, pooled over the
dataset's transitions and agents, so a network sees inputs of unit scale whatever the task
(MPE offsets of order 1, MuJoCo velocities of order 10). They live in buffers, so a checkpoint
carries them. The coordination graph is still built from the raw observations.

>>> normalizer = ObservationNormalizer(torch.tensor([1.0, 0.0]), torch.tensor([2.0, 0.0]))
>>> normalizer(torch.tensor([[3.0, 5.0]])).tolist()
[[1.0, 500.0]]
"""

from __future__ import annotations

import numpy as np
import torch
from torch import nn

MIN_STD = 1e-2
"""Floor of the standard deviations: an entry that never varies (e.g. MPE's silent
communication channel) is scaled by ``1 / MIN_STD`` instead of dividing by zero."""


class ObservationNormalizer(nn.Module):
    """``(o - mean) / max(std, MIN_STD)`` entry by entry.

    Args:
        mean: float ``(obs_dim,)``.
        std: float ``(obs_dim,)``, non-negative.
    """

    def __init__(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        super().__init__()
        mean = torch.as_tensor(mean, dtype=torch.float32)
        std = torch.as_tensor(std, dtype=torch.float32)
        if mean.ndim != 1 or mean.shape != std.shape:
            raise ValueError(
                f"mean and std must both have shape (obs_dim,), got {tuple(mean.shape)} and "
                f"{tuple(std.shape)}."
            )
        self.register_buffer("mean", mean.clone())
        self.register_buffer("scale", std.clamp_min(MIN_STD).clone())

    @classmethod
    def identity(cls, obs_dim: int) -> ObservationNormalizer:
        """The normaliser that changes nothing (mean 0, std 1), e.g. before loading weights."""
        return cls(torch.zeros(obs_dim), torch.ones(obs_dim))

    @property
    def obs_dim(self) -> int:
        """The observation size it expects."""
        return self.mean.shape[0]

    def forward(self, observations: torch.Tensor) -> torch.Tensor:
        """Standardised ``observations (..., obs_dim)``, same shape."""
        if observations.shape[-1] != self.obs_dim:
            raise ValueError(
                f"observations have {observations.shape[-1]} entries per agent; this network "
                f"was built for obs_dim = {self.obs_dim}."
            )
        return (observations - self.mean) / self.scale


def observation_statistics(
    observations: np.ndarray, chunk_rows: int = 1 << 16
) -> tuple[torch.Tensor, torch.Tensor]:
    """Mean and standard deviation per entry of ``observations (T, N, obs_dim)``, pooled over
    transitions and agents; float32 ``(obs_dim,)`` each.

    Sums are accumulated in float64 over chunks of ``chunk_rows`` transitions, so a large dataset
    is never copied whole.
    """
    obs_dim = observations.shape[-1]
    total, total_square, count = np.zeros(obs_dim), np.zeros(obs_dim), 0
    for start in range(0, len(observations), chunk_rows):
        chunk = np.asarray(observations[start : start + chunk_rows], dtype=np.float64)
        chunk = chunk.reshape(-1, obs_dim)
        total += chunk.sum(axis=0)
        total_square += np.square(chunk).sum(axis=0)
        count += len(chunk)
    mean = total / count
    std = np.sqrt(np.maximum(total_square / count - np.square(mean), 0.0))
    return torch.as_tensor(mean, dtype=torch.float32), torch.as_tensor(std, dtype=torch.float32)
