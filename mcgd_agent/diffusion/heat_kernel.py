"""``Q_t = expm(L t)`` for a batch of symmetric generators, from one eigendecomposition each.

For a symmetric generator ``L = C - D`` (non-negative off-diagonal, rows summing to zero) with
eigendecomposition ``L = V diag(lambda) V^T``, ``Q_t = V diag(exp(lambda t)) V^T`` for every
``t >= 0`` (Theorem 4.1, Eq. 25). ``lambda`` is at most 0, with 0 once when the graph is connected;
the spectral gap is the second-smallest eigenvalue of ``D - C``, i.e. ``-lambda_2``.

>>> generator = torch.tensor([[[-1.0, 1.0], [1.0, -1.0]]])
>>> kernel = HeatKernel(generator)
>>> kernel(0.0)[0].diagonal().tolist(), round(float(kernel.spectral_gap[0]), 4)
([1.0, 1.0], 2.0)
"""

from __future__ import annotations

import torch

from mcgd_agent.diffusion.value_checks import checking_values, refuse_where

_SYMMETRY_TOLERANCE = 1e-5
"""Largest ``|L - L^T|`` and ``|L 1|`` accepted, relative to ``max |L|``."""


class HeatKernel:
    """The heat kernel ``t -> expm(L t)`` of ``B`` symmetric generators ``L`` of size ``n``.

    Args:
        generator: float ``(B, n, n)``, symmetric, off-diagonal entries ``>= 0``, rows summing
            to 0 (see :func:`mcgd_agent.diffusion.graph.generator_matrix`).
    """

    def __init__(self, generator: torch.Tensor) -> None:
        _check_generator(generator)
        eigenvalues, eigenvectors = torch.linalg.eigh(generator)
        self.eigenvalues = eigenvalues.clamp(max=0.0)
        """float ``(B, n)``, ascending, all ``<= 0``; the last is the constant vector's 0."""
        self.eigenvectors = eigenvectors
        """float ``(B, n, n)``, orthonormal columns, ``L = V diag(lambda) V^T``."""

    @property
    def num_agents(self) -> int:
        """``n``, the size of each generator."""
        return self.eigenvalues.shape[-1]

    @property
    def spectral_gap(self) -> torch.Tensor:
        """float ``(B,)``: the second-smallest eigenvalue of ``D - C``; positive iff connected."""
        return -self.eigenvalues[..., -2]

    def __call__(self, time: float | torch.Tensor) -> torch.Tensor:
        """``Q_t = V exp(lambda t) V^T``, made exactly stochastic.

        Rounding can leave entries of order ``-1e-7`` where the true value is a tiny positive
        number, so the result is symmetrised, clamped at 0 and its rows renormalised to sum to 1.

        Args:
            time: ``t >= 0``: one for all graphs, a tensor ``(B,)``, or a table ``(S, B)`` of
                ``S`` times per graph (all kernels of a reverse chain at once).

        Returns:
            float ``(B, n, n)`` (``(S, B, n, n)`` for a table): symmetric, non-negative, rows
            summing to 1.
        """
        time = torch.as_tensor(time, dtype=self.eigenvalues.dtype, device=self.eigenvalues.device)
        graphs = self.eigenvalues.shape[0]
        if time.ndim > 2 or (time.numel() != 1 and time.shape[-1] != graphs):
            raise ValueError(
                f"time must be one value, one per graph ({graphs},) or a table (S, {graphs}), "
                f"got shape {tuple(time.shape)}."
            )
        refuse_where(time < 0, lambda: f"diffusion time must be >= 0, got {float(time.min()):.4g}.")
        leading = time.shape[:-1] if time.ndim == 2 else ()
        decay = torch.exp(self.eigenvalues * time.reshape(*leading, -1, 1))
        kernel = (self.eigenvectors * decay.unsqueeze(-2)) @ self.eigenvectors.transpose(-1, -2)
        kernel = ((kernel + kernel.transpose(-1, -2)) / 2).clamp_min(0.0)
        return kernel / kernel.sum(-1, keepdim=True)


def _check_generator(generator: torch.Tensor) -> None:
    if generator.ndim != 3 or generator.shape[-1] != generator.shape[-2]:
        raise ValueError(f"the generator must have shape (B, n, n), got {tuple(generator.shape)}.")
    if generator.shape[-1] < 2:
        raise ValueError(f"the generator needs at least 2 agents, got n = {generator.shape[-1]}.")
    if not generator.is_floating_point():
        raise ValueError(f"the generator must be floating point, got dtype {generator.dtype}.")
    if not checking_values():
        return
    scale = generator.abs().amax().clamp_min(torch.finfo(generator.dtype).tiny)
    asymmetry = (generator - generator.transpose(-1, -2)).abs().amax() / scale
    row_sum = generator.sum(-1).abs().amax() / scale
    off_diagonal = generator - torch.diag_embed(generator.diagonal(dim1=-2, dim2=-1))
    refuse_where(
        (asymmetry > _SYMMETRY_TOLERANCE) | (row_sum > _SYMMETRY_TOLERANCE),
        lambda: (
            "the generator must be symmetric with rows summing to 0 (L = C - D with "
            f"symmetric C); got relative asymmetry {float(asymmetry):.2e} and row sum "
            f"{float(row_sum):.2e}."
        ),
    )
    refuse_where(
        off_diagonal < 0,
        lambda: (
            "the generator's off-diagonal entries must be >= 0 (similarities); "
            f"got {float(off_diagonal.min()):.4g}. "
            "Use mcgd_agent.diffusion.graph.similarity_matrix."
        ),
    )
