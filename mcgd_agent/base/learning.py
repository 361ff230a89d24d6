"""What every learner (MCGD and the baselines) is made of besides its own losses: an optimiser
step with gradient clipping, Polyak averaging, frozen critics for an actor's loss, Diffusion-QL's
scale-free Q term, and the state a checkpoint holds.

>>> q = torch.tensor([[[1.0, 2.0]], [[-2.0, 4.0]]])  # (2 heads, B = 1, n = 2)
>>> float(normalised_q_loss(q, first_head=True)), float(normalised_q_loss(100 * q, True))
(-0.5, -0.5)
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import Any

import torch
from torch import nn


def gradient_step(
    optimizer: torch.optim.Optimizer, loss: torch.Tensor, module: nn.Module, grad_clip: float
) -> None:
    """Backpropagates ``loss`` and steps ``optimizer``, the gradient norm of ``module`` clipped
    at ``grad_clip`` (0: no clipping)."""
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    if grad_clip > 0:
        nn.utils.clip_grad_norm_(module.parameters(), grad_clip)
    optimizer.step()


@torch.no_grad()
def polyak_update(target: nn.Module, source: nn.Module, rate: float) -> None:
    """``target <- (1 - rate) target + rate source`` for every parameter and float buffer.

    ``rate = 1`` copies ``source``; the EMA of decay ``beta`` is ``rate = 1 - beta``.
    """
    for target_tensor, source_tensor in zip(_float_tensors(target), _float_tensors(source)):
        target_tensor.lerp_(source_tensor, rate)


def _float_tensors(module: nn.Module) -> list[torch.Tensor]:
    tensors = [*module.parameters(), *module.buffers()]
    return [tensor for tensor in tensors if tensor.is_floating_point()]


@contextmanager
def frozen(module: nn.Module) -> Iterator[nn.Module]:
    """``module`` with ``requires_grad`` off inside the block: an actor's loss flows through the
    critics to the actions without filling the critics' gradients."""
    module.requires_grad_(False)
    try:
        yield module
    finally:
        module.requires_grad_(True)


def normalised_q_loss(q_values: torch.Tensor, first_head: bool) -> torch.Tensor:
    """Diffusion-QL's scale-free Q term: ``-Q_a.mean() / |Q_b|.mean()``, ``Q_b`` detached.

    Args:
        q_values: float ``(2, ...)``, both heads' values of the predicted actions.
        first_head: ``a = 0, b = 1`` if true, else ``a = 1, b = 0``.

    Returns:
        A scalar tensor; multiplying every Q value by ``c > 0`` leaves it unchanged.
    """
    ascent, scale = (q_values[0], q_values[1]) if first_head else (q_values[1], q_values[0])
    return -ascent.mean() / scale.abs().mean().detach()


def learner_state(learner: Any, names: Sequence[str]) -> dict[str, Any]:
    """What a resumed run needs of ``learner``: the state dicts of its attributes ``names``
    (networks, averaged copies, optimisers), its ``generator`` state (and that generator's
    device type) and ``updates`` count."""
    state = {name: getattr(learner, name).state_dict() for name in names}
    generator = learner.generator
    return state | {
        "generator": generator.get_state(),
        "generator_device": generator.device.type,
        "updates": learner.updates,
    }


def load_learner_state(learner: Any, state: Mapping[str, Any]) -> None:
    """Restores what :func:`learner_state` returned into ``learner``.

    A CPU and a CUDA generator keep different states, so a run resumed on another device type
    cannot continue its noise stream: the generator restarts at ``seed + updates`` instead (a
    state without ``generator_device`` was written on the CPU).
    """
    state = dict(state)
    learner.updates = int(state.pop("updates"))
    generator_state = state.pop("generator")
    if state.pop("generator_device", "cpu") == learner.generator.device.type:
        learner.generator.set_state(generator_state)
    else:
        learner.generator.manual_seed(learner.generator.initial_seed() + learner.updates)
    for name, value in state.items():
        getattr(learner, name).load_state_dict(value)
