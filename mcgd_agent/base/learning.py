"""What every learner (MCGD and the baselines) is made of besides its own losses: an Adam
optimiser with one kernel for all its parameters, an optimiser step with gradient clipping,
Polyak averaging, frozen critics for an actor's loss, Diffusion-QL's scale-free Q term, and the
state a checkpoint holds.

None of them reads a tensor back to the host, so an update runs without waiting on its device.

>>> q = torch.tensor([[[1.0, 2.0]], [[-2.0, 4.0]]])  # (2 heads, B = 1, n = 2)
>>> float(normalised_q_loss(q, first_head=True)), float(normalised_q_loss(100 * q, True))
(-0.5, -0.5)
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import torch
from torch import nn

from mcgd_agent.base.noise import RandomStream, stream_device, uniform

if TYPE_CHECKING:
    from mcgd_agent.base.seed_stack import SeedStack

Losses = dict[str, torch.Tensor]
"""What an update returns: each loss by name, a detached float ``()`` tensor on the learner's
device, read back to the host only when it is logged (``float(loss)``)."""


def adam(parameters: Iterable[nn.Parameter], lr: float) -> torch.optim.Adam:
    """Adam over ``parameters``, every step one fused kernel for all of them where torch has
    one for their device (torch >= 2.4 on the CPU), else the multi-tensor (``foreach``)
    implementation: the same algorithm as the one-tensor-at-a-time loop, rounded differently
    in the last bits."""
    parameters = list(parameters)
    try:
        return torch.optim.Adam(parameters, lr=lr, fused=True)
    except RuntimeError:  # no fused kernel for these parameters' device in this torch
        return torch.optim.Adam(parameters, lr=lr, foreach=True)


def gradient_step(
    optimizer: torch.optim.Optimizer,
    module: nn.Module,
    grad_clip: float,
    loss_of: Callable[..., tuple[torch.Tensor, Losses]],
    *inputs: Any,
    stack: SeedStack | None = None,
) -> tuple[Losses, torch.Tensor]:
    """Steps ``optimizer`` down the gradient of ``loss_of(*inputs)`` with respect to
    ``module``, its norm clipped at ``grad_clip`` (0: no clipping).

    Args:
        optimizer: over ``module``'s parameters.
        loss_of: ``(*inputs) -> (loss, logs)``, a scalar loss and detached logs by name; it
            may read any of the learner's networks.
        inputs: what ``loss_of`` reads besides the networks: tensors, or dicts and tuples of
            them.
        stack: the learner's :class:`~mcgd_agent.base.seed_stack.SeedStack` where it trains
            seeds as one (each seed's gradient, clipped by its own norm); ``None`` for one run.

    Returns:
        The logs, and the gradient's total 2-norm before clipping (logged as
        ``*_grad_norm``): float ``()`` tensors on the device, ``(S,)`` for a stack.
    """
    if stack is not None:
        return stack.gradient_step(optimizer, module, grad_clip, loss_of, inputs)
    loss, logs = loss_of(*inputs)
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    if grad_clip > 0:
        norm = nn.utils.clip_grad_norm_(module.parameters(), grad_clip, foreach=True)
    else:
        gradients = [p.grad for p in module.parameters() if p.grad is not None]
        norm = torch.linalg.vector_norm(torch.stack(torch._foreach_norm(gradients)))
    optimizer.step()
    return logs, norm.detach()


class SteppingLearner:
    """What a learner's update uses of :func:`gradient_step`: its gradient steps go to its
    seed stack where it trains seeds as one (:mod:`mcgd_agent.base.seed_stack`), and its batch
    is cut to its ``batch_keys``."""

    batch_keys: tuple[str, ...] = ()
    """The dataset keys an update reads."""
    seed_stack: SeedStack | None = None
    """Where this learner trains seeds as one stack; ``None`` for one run."""

    def step(
        self,
        optimizer: torch.optim.Optimizer,
        module: nn.Module,
        grad_clip: float,
        loss_of: Callable[..., tuple[torch.Tensor, Losses]],
        *inputs: Any,
    ) -> tuple[Losses, torch.Tensor]:
        """:func:`gradient_step` of ``module``, for every seed of the stack if there is one."""
        return gradient_step(optimizer, module, grad_clip, loss_of, *inputs, stack=self.seed_stack)

    def own_batch(self, batch: Mapping[str, torch.Tensor]) -> dict[str, torch.Tensor]:
        """``batch``'s tensors of :attr:`batch_keys`."""
        return {key: batch[key] for key in self.batch_keys}


@torch.no_grad()
def polyak_update(target: nn.Module, source: nn.Module, rate: float) -> None:
    """``target <- (1 - rate) target + rate source`` for every parameter and float buffer.

    ``rate = 1`` copies ``source``; the EMA of decay ``beta`` is ``rate = 1 - beta``.
    """
    torch._foreach_lerp_(_float_tensors(target), _float_tensors(source), rate)


def _float_tensors(module: nn.Module) -> list[torch.Tensor]:
    tensors = [*module.parameters(), *module.buffers()]
    return [tensor for tensor in tensors if tensor.is_floating_point()]


@contextmanager
def frozen(module: nn.Module) -> Iterator[nn.Module]:
    """``module`` with ``requires_grad`` off inside the block: an actor's loss flows through the
    critics to the actions without filling the critics' gradients.

    In a stack's per-seed step (:mod:`mcgd_agent.base.seed_stack`) the networks hold plain
    per-seed tensors, not parameters, and only the trained network is differentiated; those
    are left as they are."""
    parameters = [p for p in module.parameters() if isinstance(p, nn.Parameter)]
    switched = [p for p in parameters if p.requires_grad]
    for parameter in switched:
        parameter.requires_grad_(False)
    try:
        yield module
    finally:
        for parameter in switched:
            parameter.requires_grad_(True)


def normalised_q_loss(q_values: torch.Tensor, first_head: bool | torch.Tensor) -> torch.Tensor:
    """Diffusion-QL's scale-free Q term: ``-Q_a.mean() / |Q_b|.mean()``, ``Q_b`` detached.

    Args:
        q_values: float ``(2, ...)``, both heads' values of the predicted actions.
        first_head: ``a = 0, b = 1`` if true, else ``a = 1, b = 0``; a bool tensor ``()``
            chooses on the device, without reading it back to the host.

    Returns:
        A scalar tensor; multiplying every Q value by ``c > 0`` leaves it unchanged.
    """
    means = q_values.flatten(1).mean(dim=1)  # (2,)
    scales = q_values.abs().flatten(1).mean(dim=1).detach()
    first = torch.as_tensor(first_head, device=means.device)
    ascended = torch.where(first, means[0], means[1])
    return -ascended / torch.where(first, scales[1], scales[0])


def critics_q_term(
    critics: nn.Module, inputs: torch.Tensor, actions: torch.Tensor, generator: RandomStream
) -> tuple[torch.Tensor, torch.Tensor]:
    """Diffusion-QL's Q term of a policy's ``actions``, the heads chosen by a coin of
    ``generator``; the gradient reaches ``actions``, not the critics.

    Args:
        critics: twin critics, ``critics(inputs, actions) -> (2, B, n)``.
        inputs, actions: what they read, ``(B, n, .)``.

    Returns:
        :func:`normalised_q_loss` and ``q_policy``, the critics' mean value of ``actions``
        (detached), both float ``()``.
    """
    first_head = coin(generator)
    with frozen(critics):
        q_values = critics(inputs, actions)
    return normalised_q_loss(q_values, first_head), q_values.mean().detach()


def with_q_gap(losses: Losses) -> Losses:
    """``losses`` with ``q_gap = q_policy - q_mean``: how far the critics rate the policy's own
    actions above the data's (over-estimation grows it)."""
    return losses | {"q_gap": losses["q_policy"] - losses["q_mean"]}


def coin(generator: RandomStream) -> torch.Tensor:
    """A fair coin on ``generator``'s device: bool ``()``, true with probability 1/2."""
    return uniform((), generator, stream_device(generator)) < 0.5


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
