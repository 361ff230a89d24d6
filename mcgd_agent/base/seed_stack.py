"""Seeds trained as one stack: ``S`` learners of one algorithm and config, each with its own
seed, whose networks are one set of tensors with a leading seed axis ``(S, ...)``.

:func:`stack_learners` turns the learners into one, the *stack*: its networks' parameters and
buffers are each seed's stacked, its optimisers step all seeds at once (Adam, Polyak and EMA
averages are element-wise, so each seed's slice moves as its own run would), and its
``generator`` is a :class:`~mcgd_agent.base.noise.SeedStreams` of the seeds' own generators.
Its ``update`` is the algorithm's own code: the learner runs every per-seed computation through
:func:`per_seed` and every gradient step through :func:`mcgd_agent.base.learning.gradient_step`,
which for a stack call :meth:`SeedStack.map` and :meth:`SeedStack.gradient_step`: the
computation of one seed, vectorised over the seed axis by ``torch.func.vmap`` with each seed's
parameters and buffers in the networks' places and each gradient taken by
``torch.func.grad``. The batch carries the seed axis too, one data stream per seed; the losses
come back ``(S,)``. :func:`unstack_learners` copies the stack back into the seeds' own
learners (networks, optimiser states, update count), which then act, evaluate and write their
ordinary checkpoints.

A seed of a stack equals its run alone up to float rounding: the same initial weights, batches
and noise, and the same operations on a batched layout.
"""

from __future__ import annotations

import copy
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import AbstractContextManager, contextmanager
from typing import Any

import torch
from torch import nn
from torch.func import grad, vmap

from mcgd_agent.base.noise import SeedStreams

GRADIENT_CLIP_EPSILON = 1e-6
"""The ``eps`` of ``torch.nn.utils.clip_grad_norm_``, which a single run's step uses."""


class _NetworkTensors:
    """Every parameter and buffer of a learner's networks once, and where each sits, so a
    block can run with other values in their place (a module shared by two networks, such as
    the observation normaliser, is one place)."""

    def __init__(self, networks: Sequence[nn.Module]) -> None:
        modules = list(dict.fromkeys(part for network in networks for part in network.modules()))
        index_of: dict[int, int] = {}
        self.tensors: list[torch.Tensor] = []
        self.places: list[tuple[dict[str, Any], str, int]] = []
        for module in modules:
            for table in (module._parameters, module._buffers):
                for name, tensor in table.items():
                    if tensor is None:
                        continue
                    if id(tensor) not in index_of:
                        index_of[id(tensor)] = len(self.tensors)
                        self.tensors.append(tensor)
                    self.places.append((table, name, index_of[id(tensor)]))

    @contextmanager
    def replaced(self, values: Sequence[torch.Tensor]) -> Iterator[None]:
        """Inside the block the networks read ``values[i]`` where they read ``tensors[i]``."""
        originals = [table[name] for table, name, _ in self.places]
        for table, name, index in self.places:
            table[name] = values[index]
        try:
            yield
        finally:
            for (table, name, _), original in zip(self.places, originals, strict=True):
                table[name] = original


class SeedStack:
    """What the stack's learner does per seed.

    Args:
        networks: the learner's networks, holding the stacked tensors.
        streams: the seeds' generators.
    """

    def __init__(self, networks: Sequence[nn.Module], streams: SeedStreams) -> None:
        self.networks = _NetworkTensors(networks)
        self.streams = streams
        self.size = len(streams.generators)

    def map(self, function: Callable[..., Any], *inputs: Any) -> Any:
        """``function(*inputs)`` for every seed, without gradients.

        Args:
            function: one seed's computation; it reads the learner's networks.
            inputs: tensors (or dicts and tuples of them) with the seed axis first.

        Returns:
            What ``function`` returns, each tensor with the seed axis first.
        """
        values = [tensor.detach() for tensor in self.networks.tensors]

        def one_seed(values: list[torch.Tensor], index: torch.Tensor, inputs: Any) -> Any:
            with self._seed(index), self.networks.replaced(values):
                return function(*inputs)

        with torch.no_grad():
            return vmap(one_seed, randomness="same")(values, self._indices(), inputs)

    def gradient_step(
        self,
        optimizer: torch.optim.Optimizer,
        module: nn.Module,
        grad_clip: float,
        loss_of: Callable[..., tuple[torch.Tensor, dict[str, torch.Tensor]]],
        inputs: tuple[Any, ...],
    ) -> tuple[dict[str, torch.Tensor], torch.Tensor]:
        """One step of ``optimizer`` on ``module``'s stacked parameters, each seed's gradient
        of its own ``loss_of(*inputs)``, each seed's gradient norm clipped at ``grad_clip``
        (0: no clipping), as a single run's step does.

        Returns:
            The logs ``loss_of`` returned, each float ``(S,)``, and the seeds' gradient norms
            before clipping, float ``(S,)``.
        """
        tensors = self.networks.tensors
        trained_ids = {id(parameter) for parameter in module.parameters()}
        trained = [index for index, tensor in enumerate(tensors) if id(tensor) in trained_ids]
        values = [tensor.detach() for tensor in tensors]

        def one_seed(
            trained_values: list[torch.Tensor],
            values: list[torch.Tensor],
            index: torch.Tensor,
            inputs: tuple[Any, ...],
        ) -> tuple[list[torch.Tensor], dict[str, torch.Tensor]]:
            def loss(trained_values: list[torch.Tensor]) -> tuple[torch.Tensor, Any]:
                substituted = list(values)
                for position, value in zip(trained, trained_values, strict=True):
                    substituted[position] = value
                with self.networks.replaced(substituted):
                    return loss_of(*inputs)

            with self._seed(index):
                return grad(loss, has_aux=True)(trained_values)

        gradients, logs = vmap(one_seed, randomness="same")(
            [values[index] for index in trained], values, self._indices(), inputs
        )
        norms = seed_norms(gradients)
        if grad_clip > 0:
            scale = (grad_clip / (norms + GRADIENT_CLIP_EPSILON)).clamp(max=1.0)
            gradients = [gradient * _along_seeds(scale, gradient) for gradient in gradients]
        optimizer.zero_grad(set_to_none=True)
        for index, gradient in zip(trained, gradients, strict=True):
            # vmap's gradients may be strided otherwise than their parameter, and the fused
            # Adam kernel pairs the two element by element in memory: laid out alike, or wrong
            tensors[index].grad = gradient.contiguous()
        optimizer.step()
        optimizer.zero_grad(set_to_none=True)
        return logs, norms

    def _indices(self) -> torch.Tensor:
        return torch.arange(self.size, device=self.streams.device)

    def _seed(self, index: torch.Tensor) -> _SeedIndex:
        return _SeedIndex(self.streams, index)


class _SeedIndex:
    """Inside the block, the streams draw for the seed ``index`` (batched by ``vmap``), and
    attention runs as its matrix products and softmax (``vmap`` has no batching rule for the
    fused attention kernels and would loop over the seeds)."""

    def __init__(self, streams: SeedStreams, index: torch.Tensor) -> None:
        self.streams, self.index = streams, index
        self._kernels = _attention_as_matrix_products()

    def __enter__(self) -> None:
        self._kernels.__enter__()
        self.streams.seed_index = self.index

    def __exit__(self, *exc_info: object) -> None:
        self.streams.seed_index = None
        self._kernels.__exit__(*exc_info)


def _attention_as_matrix_products() -> AbstractContextManager[None]:
    """A block in which ``scaled_dot_product_attention`` takes its plain (math) path."""
    try:
        from torch.nn.attention import SDPBackend, sdpa_kernel  # torch >= 2.3
    except ImportError:
        return torch.backends.cuda.sdp_kernel(enable_flash=False, enable_mem_efficient=False)
    return sdpa_kernel(SDPBackend.MATH)


def seed_norms(gradients: Sequence[torch.Tensor]) -> torch.Tensor:
    """Each seed's total gradient 2-norm: float ``(S,)`` from tensors ``(S, ...)``."""
    per_tensor = [torch.linalg.vector_norm(g.reshape(len(g), -1), dim=1) for g in gradients]
    return torch.linalg.vector_norm(torch.stack(per_tensor), dim=0)


def _along_seeds(values: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    """``values (S,)`` shaped to broadcast over ``like (S, ...)``."""
    return values.view(-1, *([1] * (like.dim() - 1)))


def per_seed(stack: SeedStack | None, function: Callable[..., Any], *inputs: Any) -> Any:
    """``function(*inputs)``: for one run a plain call, for a stack every seed's
    (:meth:`SeedStack.map`, without gradients)."""
    if stack is None:
        return function(*inputs)
    return stack.map(function, *inputs)


def stack_learners(learners: Sequence[Any]) -> Any:
    """One learner training every one of ``learners`` (one algorithm and config, their own
    seeds, at the same update count) as a stack.

    A learner names its networks and optimisers in ``state_names`` and keeps its update noise
    in ``generator``; the stack holds their state, the learners keep theirs until
    :func:`unstack_learners` copies it back.

    Raises:
        ValueError: fewer than two learners, or learners of different classes, configs or
            update counts.
    """
    if len(learners) < 2:
        raise ValueError(f"a stack takes at least 2 learners, got {len(learners)}.")
    first = learners[0]
    for learner in learners[1:]:
        if type(learner) is not type(first) or learner.config != first.config:
            raise ValueError("the learners of a stack must share one algorithm and config.")
        if learner.updates != first.updates:
            raise ValueError(
                f"the learners of a stack must be at one update count, got {first.updates} "
                f"and {learner.updates}; resume every seed from checkpoints of the same step."
            )
    generators = [learner.generator for learner in learners]
    first.generator = None  # the template's copy does not need its own stream
    try:
        stacked = copy.deepcopy(first)
    finally:
        first.generator = generators[0]
    for parts in _parts(stacked, learners):
        if isinstance(parts[0], nn.Module):
            for target, *sources in zip(*(_module_tensors(part) for part in parts), strict=True):
                target.data = torch.stack([source.detach() for source in sources])
        else:
            parts[0].load_state_dict(_stacked_optimizer_state(parts[1:]))
    for name in getattr(first, "per_seed_state", ()):
        setattr(stacked, name, stack_values([getattr(one, name) for one in learners]))
    stacked.generator = SeedStreams(generators)
    parts = [getattr(stacked, name) for name in first.state_names]
    networks = [part for part in parts if isinstance(part, nn.Module)]
    stacked.seed_stack = SeedStack(networks, stacked.generator)
    return stacked


def unstack_learners(stacked: Any, learners: Sequence[Any]) -> None:
    """Copies the stack's state into each seed's learner: networks, optimiser states, update
    count and the learner's ``per_seed_state`` (their generators are the stack's already)."""
    for parts in _parts(stacked, learners):
        if isinstance(parts[0], nn.Module):
            for stacked_tensor, *targets in zip(
                *(_module_tensors(part) for part in parts), strict=True
            ):
                for index, target in enumerate(targets):
                    target.data.copy_(stacked_tensor[index])
        else:
            state = parts[0].state_dict()
            for index, target in enumerate(parts[1:]):
                target.load_state_dict(_optimizer_state_of_seed(state, index))
    for index, learner in enumerate(learners):
        learner.updates = stacked.updates
        for name in getattr(learner, "per_seed_state", ()):
            setattr(learner, name, value_of_seed(getattr(stacked, name), index))


def stack_values(values: Sequence[Mapping[str, Any]]) -> dict[str, torch.Tensor]:
    """Dicts of tensors (or numbers), one per seed, as one dict of tensors with the seed axis
    first: seeds' batches as the stack's batch, seeds' ``()`` losses as ``(S,)``."""
    return {name: torch.stack([torch.as_tensor(one[name]) for one in values]) for name in values[0]}


def value_of_seed(values: dict[str, torch.Tensor], index: int) -> dict[str, torch.Tensor]:
    """Seed ``index``'s entries of a dict of ``(S,)`` tensors."""
    return {name: value[index] for name, value in values.items()}


def _parts(stacked: Any, learners: Sequence[Any]) -> Iterator[list[Any]]:
    """For every network and optimiser the learners name: the stack's, then each seed's."""
    for name in stacked.state_names:
        yield [getattr(stacked, name), *(getattr(one, name) for one in learners)]


def _module_tensors(module: nn.Module) -> list[torch.Tensor]:
    return [*module.parameters(), *module.buffers()]


STEP_FIELD = "step"
"""The optimiser state field that counts steps (torch's Adam): one per parameter, equal in
every seed of a stack; every other tensor of a parameter's state is per seed (a moment shaped
like the parameter, 0-dim for a 0-dim parameter)."""


def _stacked_optimizer_state(optimizers: Sequence[torch.optim.Optimizer]) -> dict[str, Any]:
    """The state dict of an optimiser over stacked parameters: each parameter's moments
    stacked over seeds, the step counts (equal in every seed) taken once."""
    states = [optimizer.state_dict() for optimizer in optimizers]
    stacked = copy.deepcopy(states[0])
    for key, entry in stacked["state"].items():
        for field, value in entry.items():
            if torch.is_tensor(value) and field != STEP_FIELD:
                entry[field] = torch.stack([state["state"][key][field] for state in states])
    return stacked


def _optimizer_state_of_seed(state: dict[str, Any], index: int) -> dict[str, Any]:
    """Seed ``index``'s optimiser state dict from a stack's."""
    seed_state = {"param_groups": copy.deepcopy(state["param_groups"]), "state": {}}
    for key, entry in state["state"].items():
        seed_state["state"][key] = {
            field: (value if field == STEP_FIELD else value[index]).clone()
            if torch.is_tensor(value)
            else value
            for field, value in entry.items()
        }
    return seed_state
