"""The random draws of a learner's update, for one run or for seeds trained as one stack.

A learner draws its noise through these functions with its ``generator``. For one run that is
a ``torch.Generator`` (or ``None``: torch's global stream), and each function is the torch call
it names, with the same numbers. For seeds trained as one stack
(:mod:`mcgd_agent.base.seed_stack`) it is a :class:`SeedStreams`: every draw takes one tensor
from each seed's own generator, in the order a run of that seed alone draws them, and inside
the stack's per-seed functions (``torch.func.vmap``) each seed sees its own.

>>> streams = SeedStreams([torch.Generator().manual_seed(seed) for seed in (0, 1)])
>>> stacked = standard_normal((3,), streams)  # outside a per-seed function: (S, 3)
>>> alone = standard_normal((3,), torch.Generator().manual_seed(1))
>>> stacked.shape, torch.equal(stacked[1], alone)
(torch.Size([2, 3]), True)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import torch

Shape = Sequence[int]


class SeedStreams:
    """The generators of ``S`` seeds trained as one stack.

    Args:
        generators: one per seed, in the stack's order.
    """

    def __init__(self, generators: Sequence[torch.Generator]) -> None:
        self.generators = tuple(generators)
        self.seed_index: torch.Tensor | None = None
        """Inside a per-seed function, the seed's index (a long ``()`` tensor batched by
        ``vmap``); ``None`` outside."""

    @property
    def device(self) -> torch.device:
        """Where the draws are made (every generator's device)."""
        return self.generators[0].device

    def draw(self, draw_one: Callable[[torch.Generator], torch.Tensor]) -> torch.Tensor:
        """``draw_one`` on every seed's generator: float or long ``(S, *shape)`` outside a
        per-seed function, each seed's own ``shape`` inside one."""
        stacked = torch.stack([draw_one(generator) for generator in self.generators])
        if self.seed_index is None:
            return stacked
        return torch.index_select(stacked, 0, self.seed_index.reshape(1)).squeeze(0)


RandomStream = torch.Generator | SeedStreams | None
"""Where a draw comes from: one run's generator, a stack's :class:`SeedStreams`, or ``None``
(torch's global stream)."""


def standard_normal(
    shape: Shape,
    generator: RandomStream,
    device: torch.device | str | None = None,
    dtype: torch.dtype | None = None,
) -> torch.Tensor:
    """``torch.randn(shape)``: float ``shape``, N(0, 1) entries."""
    return _float_draw(torch.randn, shape, generator, device, dtype)


def uniform(
    shape: Shape,
    generator: RandomStream,
    device: torch.device | str | None = None,
    dtype: torch.dtype | None = None,
) -> torch.Tensor:
    """``torch.rand(shape)``: float ``shape``, U[0, 1) entries."""
    return _float_draw(torch.rand, shape, generator, device, dtype)


def integers(
    low: int,
    high: int,
    shape: Shape,
    generator: RandomStream,
    device: torch.device | str | None = None,
) -> torch.Tensor:
    """``torch.randint(low, high, shape)``: long ``shape``, entries in ``low..high - 1``."""
    return _draw(
        generator,
        lambda one: torch.randint(low, high, tuple(shape), generator=one, device=device),
    )


def stream_device(generator: RandomStream) -> torch.device:
    """The device ``generator`` draws on (the CPU for torch's global stream)."""
    return torch.device("cpu") if generator is None else generator.device


def _float_draw(
    draw: Callable[..., torch.Tensor],
    shape: Shape,
    generator: RandomStream,
    device: torch.device | str | None,
    dtype: torch.dtype | None,
) -> torch.Tensor:
    return _draw(
        generator, lambda one: draw(tuple(shape), generator=one, device=device, dtype=dtype)
    )


def _draw(
    generator: RandomStream, draw_one: Callable[[RandomStream], torch.Tensor]
) -> torch.Tensor:
    if isinstance(generator, SeedStreams):
        return generator.draw(draw_one)
    return draw_one(generator)
