"""Networks over a leading member axis, evaluated by batched matrix products: the MLPs the
behaviour policies (one per agent) and the agent's critics (one per agent and twin) are made
of."""

from __future__ import annotations

import math

import torch
from torch import nn


class EnsembleLinear(nn.Module):
    """``members`` independent linear layers: ``x (members, B, in) -> (members, B, out)``."""

    def __init__(self, members: int, in_dim: int, out_dim: int):
        super().__init__()
        bound = 1.0 / math.sqrt(in_dim)
        self.weight = nn.Parameter(torch.empty(members, in_dim, out_dim).uniform_(-bound, bound))
        self.bias = nn.Parameter(torch.empty(members, 1, out_dim).uniform_(-bound, bound))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias, x, self.weight)


ACTIVATIONS = {"relu": nn.ReLU, "mish": nn.Mish}
"""The hidden activations an :class:`EnsembleMLP` may use, by name."""


class EnsembleMLP(nn.Module):
    """``members`` MLPs: ``(members, B, in) -> (members, B, out)``.

    Args:
        members, in_dim, hidden_dim, out_dim: the ensemble's size and widths.
        hidden_layers: how many hidden layers (two by default).
        activation: a name of :data:`ACTIVATIONS` (ReLU by default).
    """

    def __init__(
        self,
        members: int,
        in_dim: int,
        hidden_dim: int,
        out_dim: int,
        hidden_layers: int = 2,
        activation: str = "relu",
    ):
        super().__init__()
        if activation not in ACTIVATIONS:
            raise ValueError(
                f"unknown activation {activation!r}; choose one of {sorted(ACTIVATIONS)}."
            )
        widths = [in_dim] + [hidden_dim] * hidden_layers
        layers: list[nn.Module] = []
        for width_in, width_out in zip(widths, widths[1:]):
            layers += [EnsembleLinear(members, width_in, width_out), ACTIVATIONS[activation]()]
        self.layers = nn.Sequential(*layers, EnsembleLinear(members, widths[-1], out_dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.layers(x)
