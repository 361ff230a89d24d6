"""The noise schedule shared by the edge and node diffusion processes.

Steps are numbered as in the paper: ``k = 0`` is clean data and ``k = 1 .. K`` are the noising
iterations, so every cumulative quantity has ``K + 1`` entries indexed by the step itself:

- ``betas[k - 1] = beta_k`` (``K`` entries, one per iteration),
- ``alpha_bars[k] = prod_{j <= k} (1 - beta_j)`` with ``alpha_bars[0] = 1`` (node noise, Eq. 11),
- ``taus[k] = sum_{j <= k} beta_j`` with ``taus[0] = 0`` (edge diffusion time, Eq. 9).

>>> schedule = NoiseSchedule.linear(100)
>>> schedule.num_steps, float(schedule.alpha_bars[0]), float(schedule.taus[0])
(100, 1.0, 0.0)
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import torch

from mcgd_agent.diffusion.value_checks import refuse_where

NOISE_SCHEDULES = ("linear", "cosine", "vp")
"""The schedules a config may name: the constructors :meth:`NoiseSchedule.linear`,
:meth:`NoiseSchedule.cosine` and :meth:`NoiseSchedule.vp`."""

Steps = int | torch.Tensor
"""A diffusion step: one ``int`` for the whole batch, or a long tensor ``(B,)``, one per graph."""


@dataclass(frozen=True, eq=False)
class NoiseSchedule:
    """Betas over ``K`` iterations and the cumulative quantities both processes read.

    Attributes:
        betas: float64 ``(K,)``, ``betas[k - 1]`` is ``beta_k``, each in ``(0, 1)``.
    """

    betas: torch.Tensor

    def __post_init__(self) -> None:
        betas = torch.as_tensor(self.betas, dtype=torch.float64)
        if betas.ndim != 1 or betas.numel() == 0:
            raise ValueError(
                f"betas must be a non-empty 1-D tensor, got shape {tuple(betas.shape)}."
            )
        if not bool(((betas > 0) & (betas < 1)).all()):
            raise ValueError(
                f"every beta must lie in (0, 1); got min {betas.min().item():.4g}, "
                f"max {betas.max().item():.4g}. Use more steps or a smaller beta_end."
            )
        object.__setattr__(self, "betas", betas)

    @classmethod
    def linear(
        cls, num_steps: int, beta_start: float | None = None, beta_end: float | None = None
    ) -> NoiseSchedule:
        """Betas rising linearly from ``beta_start`` to ``beta_end``.

        The defaults are DDPM's ``1e-4 .. 0.02`` for 1000 steps rescaled by ``1000 / K``, so that
        ``alpha_bars[K]`` stays of order ``1e-5`` for any ``K`` (``8e-6`` at 50 steps, ``2e-5`` at
        100); ``beta_end = 20 / K`` must stay below 1, which needs ``K > 20``.

        Args:
            num_steps: ``K``, the number of iterations.
            beta_start: ``beta_1``; default ``0.1 / K``.
            beta_end: ``beta_K``; default ``20 / K``.
        """
        _check_num_steps(num_steps)
        start = 0.1 / num_steps if beta_start is None else beta_start
        end = 20.0 / num_steps if beta_end is None else beta_end
        return cls(torch.linspace(start, end, num_steps, dtype=torch.float64))

    @classmethod
    def cosine(
        cls, num_steps: int, offset: float = 0.008, max_beta: float = 0.999
    ) -> NoiseSchedule:
        """Improved-DDPM cosine schedule: ``alpha_bar(k) = cos^2((k/K + s) / (1 + s) * pi / 2)``.

        Args:
            num_steps: ``K``, the number of iterations.
            offset: ``s``, keeps the first betas away from zero.
            max_beta: the clip on each beta (the last ones approach 1).
        """
        _check_num_steps(num_steps)
        fraction = torch.arange(num_steps + 1, dtype=torch.float64) / num_steps
        alpha_bar = torch.cos((fraction + offset) / (1 + offset) * math.pi / 2) ** 2
        betas = 1 - alpha_bar[1:] / alpha_bar[:-1]
        return cls(betas.clamp(max=max_beta))

    @classmethod
    def vp(cls, num_steps: int, beta_min: float = 0.1, beta_max: float = 10.0) -> NoiseSchedule:
        """The variance-preserving SDE's schedule discretised over ``K`` steps (Diffusion-QL's
        ``vp_beta_schedule``, its default): ``beta_k = 1 - exp(-beta_min / K - (beta_max -
        beta_min) (2k - 1) / (2 K^2))``.

        Args:
            num_steps: ``K``, the number of iterations.
            beta_min, beta_max: the SDE's noise rates at its start and end.
        """
        _check_num_steps(num_steps)
        k = torch.arange(1, num_steps + 1, dtype=torch.float64)
        exponent = beta_min / num_steps + 0.5 * (beta_max - beta_min) * (2 * k - 1) / num_steps**2
        return cls(1 - torch.exp(-exponent))

    @classmethod
    def from_name(cls, name: str, num_steps: int) -> NoiseSchedule:
        """The schedule called ``name`` (one of :data:`NOISE_SCHEDULES`) with its default
        settings."""
        makers = {"linear": cls.linear, "cosine": cls.cosine, "vp": cls.vp}
        if name not in makers:
            raise ValueError(f"unknown noise schedule {name!r}; choose one of {sorted(makers)}.")
        return makers[name](num_steps)

    @property
    def num_steps(self) -> int:
        """``K``, the number of noising iterations."""
        return self.betas.numel()

    @property
    def alpha_bars(self) -> torch.Tensor:
        """float64 ``(K + 1,)``: ``prod_{j <= k} (1 - beta_j)``, with ``alpha_bars[0] = 1``."""
        return torch.cat([self.betas.new_ones(1), torch.cumprod(1 - self.betas, 0)])

    @property
    def taus(self) -> torch.Tensor:
        """float64 ``(K + 1,)``: ``sum_{j <= k} beta_j``, with ``taus[0] = 0``."""
        return torch.cat([self.betas.new_zeros(1), torch.cumsum(self.betas, 0)])

    def step_tensor(self, steps: Steps, batch_size: int, name: str = "steps") -> torch.Tensor:
        """``steps`` as a long tensor ``(B,)``, checked to lie in ``0 .. K`` (an ``int`` in
        Python, so a reverse chain's steps cost no read back from the device).

        Args:
            steps: one ``int`` for the batch, or a tensor ``(B,)``.
            batch_size: ``B``.
            name: what the caller calls the argument, for the error message.
        """
        if isinstance(steps, int) and not isinstance(steps, bool):  # checked without a tensor
            if not 0 <= steps <= self.num_steps:
                raise ValueError(
                    f"{name} must lie in 0..{self.num_steps} (K = {self.num_steps}), got {steps}."
                )
            return torch.as_tensor(steps).expand(batch_size).long()
        tensor = torch.as_tensor(steps)
        if tensor.is_floating_point() or tensor.is_complex():
            raise ValueError(f"{name} must be integers, got dtype {tensor.dtype}.")
        if tensor.ndim == 0:
            tensor = tensor.expand(batch_size)
        if tensor.shape != (batch_size,):
            raise ValueError(
                f"{name} must be an int or a tensor of shape ({batch_size},), "
                f"got shape {tuple(tensor.shape)}."
            )
        refuse_where(
            (tensor < 0) | (tensor > self.num_steps),
            lambda: (
                f"{name} must lie in 0..{self.num_steps} (K = {self.num_steps}), "
                f"got values {int(tensor.min())}..{int(tensor.max())}."
            ),
        )
        return tensor.long()

    def stride(
        self, steps: Steps, earlier_steps: Steps | None, batch_size: int
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """The pair (``k``, ``s``) of a reverse step from ``k`` to an earlier ``s < k``.

        Args:
            steps: ``k``, each in ``1 .. K``.
            earlier_steps: ``s``, each in ``0 .. k - 1``; ``None`` means ``k - 1``.
            batch_size: ``B``.

        Returns:
            Two long tensors ``(B,)``: ``k`` and ``s``.
        """
        if isinstance(steps, int) and (earlier_steps is None or isinstance(earlier_steps, int)):
            earlier_step = steps - 1 if earlier_steps is None else earlier_steps
            if earlier_step >= steps:  # one int each: checked without reading a tensor back
                raise ValueError(
                    "a reverse step goes from step k to an earlier step s < k; got "
                    f"k = {steps} and s = {earlier_step}."
                )
            later = self.step_tensor(steps, batch_size)
            return later, self.step_tensor(earlier_step, batch_size, name="earlier_steps")
        later = self.step_tensor(steps, batch_size)
        earlier = later - 1 if earlier_steps is None else earlier_steps
        earlier = self.step_tensor(earlier, batch_size, name="earlier_steps")
        refuse_where(
            earlier >= later,
            lambda: (
                "a reverse step goes from step k to an earlier step s < k; got "
                f"k = {later.tolist()} and s = {earlier.tolist()}."
            ),
        )
        return later, earlier

    def sampling_steps(self, num_sampling_steps: int) -> list[int]:
        """Evenly spaced steps ``K = k_0 > k_1 > ... > k_m = 0`` for a strided reverse pass.

        >>> NoiseSchedule.linear(100).sampling_steps(4)
        [100, 75, 50, 25, 0]

        Args:
            num_sampling_steps: ``m``, the number of reverse steps, ``1 .. K``.
        """
        if not 1 <= num_sampling_steps <= self.num_steps:
            raise ValueError(
                f"num_sampling_steps must lie in 1..{self.num_steps}, got {num_sampling_steps}."
            )
        return list(_evenly_spaced_steps(self.num_steps, num_sampling_steps))


@functools.cache
def _evenly_spaced_steps(num_steps: int, count: int) -> tuple[int, ...]:
    """``K = k_0 > ... > k_count = 0`` evenly spaced and rounded, computed once per pair (a
    reverse chain asks at every update, and this reads the grid back from a tensor)."""
    grid = torch.linspace(num_steps, 0, count + 1, dtype=torch.float64)
    return tuple(int(step) for step in grid.round().long())


def _check_num_steps(num_steps: int) -> None:
    if not isinstance(num_steps, int) or num_steps < 1:
        raise ValueError(f"num_steps must be a positive int, got {num_steps!r}.")
