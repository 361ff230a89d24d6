"""The parameters of ``nn.Linear`` and ``nn.LayerNorm`` as plain callables, for the many tiny
products of a decision.

A reverse chain calls the denoiser 50 times on a few agents; each call is dozens of products of
a few rows, where the fixed cost of an operation dominates its arithmetic. Calling a module costs
its hook machinery (about 3 us here), and ``F.linear`` on three rows of 64 costs 3.8 us against
2.3 us for a product with the weight already transposed into contiguous memory plus the bias.
These maps are taken once per chain; they stay differentiable, so training runs through them
too.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
import torch.nn.functional as F
from torch import nn


class Affine(NamedTuple):
    """``x -> x @ weight_t + bias``, a linear layer's map.

    Attributes:
        weight_t: float ``(in, out)``, the layer's weight transposed, contiguous.
        bias: float ``(out,)``, or ``None``.
    """

    weight_t: torch.Tensor
    bias: torch.Tensor | None

    @classmethod
    def of(cls, linear: nn.Linear, columns: slice = slice(None)) -> Affine:
        """The map of ``linear``, or of its weight's ``columns`` (input features) only, without
        the bias unless all columns are taken."""
        bias = linear.bias if columns == slice(None) else None
        return cls(linear.weight[:, columns].t().contiguous(), bias)

    @classmethod
    def stacked(cls, *linears: nn.Linear) -> Affine:
        """One map whose output is the outputs of ``linears`` side by side (one product)."""
        weight_t = torch.cat([linear.weight for linear in linears]).t().contiguous()
        return cls(weight_t, torch.cat([linear.bias for linear in linears]))

    def __call__(self, inputs: torch.Tensor) -> torch.Tensor:
        """``(..., in) -> (..., out)``."""
        outputs = inputs @ self.weight_t
        return outputs if self.bias is None else outputs + self.bias


class Norm(NamedTuple):
    """A layer norm's map over the last dimension.

    Attributes:
        weight, bias: float ``(dim,)``.
        eps: the variance floor.
    """

    weight: torch.Tensor
    bias: torch.Tensor
    eps: float

    @classmethod
    def of(cls, norm: nn.LayerNorm) -> Norm:
        """The map of ``norm`` (elementwise affine)."""
        return cls(norm.weight, norm.bias, norm.eps)

    def __call__(self, inputs: torch.Tensor) -> torch.Tensor:
        """``(..., dim) -> (..., dim)``."""
        return F.layer_norm(inputs, self.weight.shape, self.weight, self.bias, self.eps)
