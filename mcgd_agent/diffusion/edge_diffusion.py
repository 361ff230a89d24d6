"""Categorical diffusion of the coordination edges (paper section 4.1.1, Eqs. 8-9, 13, 16).

Every agent ``i`` has ``k`` edge slots, each a categorical variable over the ``n`` agents (the agent
the slot points at). A slot diffuses independently with the heat kernel of the similarity
generator ``L = C - D``: ``q(x_k | x_0) = Cat(x_0 Qbar_k)`` with ``Qbar_k = expm(L tau_k)`` and
``tau_k = c * sum_{j <= k} beta_j``. The per-graph factor ``c`` makes ``Qbar_K`` uniform within a
set tolerance for every graph, whatever its spectral gap. The reverse step for an x0-prediction
``p_hat_i`` (the denoiser's row-softmaxed edge logits) is, from step ``k`` to any ``s < k``,

    p(x_s | x_k) ∝ Q_{s->k}[x_s, x_k] * (p_hat_i Qbar_s)[x_s],

which is Bayes' rule with ``x_0`` summed out under ``p_hat_i``; ``Qbar_s^{-1}`` is never needed.
The reverse process starts from the stationary distribution, uniform over agents.

>>> from mcgd_agent.diffusion.graph import build_coordination_graph
>>> from mcgd_agent.diffusion.schedule import NoiseSchedule
>>> observations = torch.randn(2, 4, 6, generator=torch.Generator().manual_seed(0))
>>> graph = build_coordination_graph(observations, k=2)
>>> edges = EdgeDiffusion(NoiseSchedule.linear(50), graph.generator)
>>> bool((edges.cumulative(50) - 0.25).abs().max() <= 1e-3)
True
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import torch

from mcgd_agent.base.noise import RandomStream, integers, uniform
from mcgd_agent.diffusion.graph import select_agents
from mcgd_agent.diffusion.heat_kernel import HeatKernel
from mcgd_agent.diffusion.schedule import NoiseSchedule, Steps
from mcgd_agent.diffusion.value_checks import refuse_where

DEFAULT_UNIFORM_TOLERANCE = 1e-3
"""Largest ``|Qbar_K - 1 1^T / n|`` entry allowed at the last step."""

_TOLERANCE_MARGIN = 0.99
"""The share of the tolerance the last step aims at."""


class EdgeDiffusion:
    """The edge noise process of ``B`` coordination graphs, from one eigendecomposition each.

    Args:
        schedule: the betas; ``tau_k`` follows their partial sums.
        generator: float ``(B, n, n)``, ``L = C - D`` of connected similarity graphs.
        uniform_tolerance: largest entry of ``|Qbar_K - 1 1^T / n|`` allowed, in ``(0, 1 - 1/n)``.
    """

    def __init__(
        self,
        schedule: NoiseSchedule,
        generator: torch.Tensor,
        uniform_tolerance: float = DEFAULT_UNIFORM_TOLERANCE,
    ) -> None:
        self.schedule = schedule
        self.kernel = HeatKernel(generator)
        num_agents = self.kernel.num_agents
        if not 0 < uniform_tolerance < 1 - 1 / num_agents:
            raise ValueError(
                f"uniform_tolerance must lie in (0, {1 - 1 / num_agents:.3g}) for "
                f"n = {num_agents}, got {uniform_tolerance}."
            )
        gap = self.kernel.spectral_gap
        refuse_where(
            gap <= 1e-6 * generator.abs().amax(),
            "a similarity graph is disconnected (spectral gap of D - C is 0), so its edges "
            "never reach the uniform distribution; floor the similarities "
            "(similarity_matrix(floor=...)).",
        )
        # max |Qbar - 1 1^T / n| <= exp(-gap * t) * (1 - 1/n) (Cauchy-Schwarz on the eigenvectors
        # beyond the constant one), so this total time meets the tolerance for every graph. It aims
        # 1 % inside, as the bound is tight for n = 2 and rounding must not cross it.
        target = _TOLERANCE_MARGIN * uniform_tolerance
        total_time = math.log((1 - 1 / num_agents) / target) / gap
        taus = schedule.taus.to(dtype=generator.dtype, device=generator.device)
        self.time_scale = total_time / taus[-1]
        """float ``(B,)``: ``c``, turning ``sum beta_j`` into each graph's diffusion time."""
        self._taus = taus

    @property
    def batch_size(self) -> int:
        """``B``, the number of graphs."""
        return self.time_scale.shape[0]

    @property
    def num_agents(self) -> int:
        """``n``, the agents of each graph (the categories of a slot)."""
        return self.kernel.num_agents

    def diffusion_time(self, steps: Steps) -> torch.Tensor:
        """float ``(B,)``: ``tau_k = c * sum_{j <= k} beta_j`` for each graph."""
        return self._taus[self.schedule.step_tensor(steps, self.batch_size)] * self.time_scale

    def cumulative(self, steps: Steps) -> torch.Tensor:
        """``Qbar_k = expm(L tau_k)``, float ``(B, n, n)``; ``Qbar_0 = I``."""
        return self.kernel(self.diffusion_time(steps))

    def transition(self, from_steps: Steps, to_steps: Steps) -> torch.Tensor:
        """The exact transition from step ``s`` to a later step ``k``: ``expm(L (tau_k - tau_s))``.

        ``transition(k - 1, k)`` is the one-step ``Q_{beta_k}`` of Eq. 8.

        Args:
            from_steps: ``s``, an int or long ``(B,)``.
            to_steps: ``k >= s``, an int or long ``(B,)``.

        Returns:
            float ``(B, n, n)``, row ``a`` is ``q(x_k | x_s = a)``.
        """
        start = self.schedule.step_tensor(from_steps, self.batch_size, name="from_steps")
        end = self.schedule.step_tensor(to_steps, self.batch_size, name="to_steps")
        refuse_where(
            start > end,
            lambda: (
                "the forward transition goes from step s to a later step k >= s; got "
                f"s = {start.tolist()} and k = {end.tolist()}. Use posterior() to go back."
            ),
        )
        return self.kernel(self.diffusion_time(end) - self.diffusion_time(start))

    def q_probabilities(self, clean_slots: torch.Tensor, steps: Steps) -> torch.Tensor:
        """``q(x_k | x_0)`` of every slot: row ``x_0`` of ``Qbar_k``.

        Args:
            clean_slots: long ``(B, n, k)``, values in ``0 .. n - 1``.
            steps: ``k``, an int or long ``(B,)``.

        Returns:
            float ``(B, n, k, n)``, each slot's distribution over agents.
        """
        self._check_slots(clean_slots)
        return select_agents(self.cumulative(steps), clean_slots)

    def q_sample(
        self, clean_slots: torch.Tensor, steps: Steps, generator: RandomStream = None
    ) -> torch.Tensor:
        """Noisy slots ``x_k ~ Cat(x_0 Qbar_k)``, each slot drawn independently.

        Args:
            clean_slots: long ``(B, n, k)``, e.g. :attr:`CoordinationGraph.neighbours`.
            steps: ``k``, an int or long ``(B,)``.
            generator: the random stream.

        Returns:
            long ``(B, n, k)``, values in ``0 .. n - 1`` (a slot may now point at its own agent).
        """
        return sample_categorical(self.q_probabilities(clean_slots, steps), generator)

    def sample_prior(self, num_slots: int, generator: RandomStream = None) -> torch.Tensor:
        """Slots at step ``K``: the stationary distribution, uniform over the ``n`` agents.

        Returns:
            long ``(B, n, num_slots)``, values in ``0 .. n - 1``.
        """
        shape = (self.batch_size, self.num_agents, num_slots)
        device = self.time_scale.device
        return integers(0, self.num_agents, shape, generator, device)

    def posterior(
        self,
        noisy_slots: torch.Tensor,
        clean_probabilities: torch.Tensor,
        steps: Steps,
        earlier_steps: Steps | None = None,
    ) -> torch.Tensor:
        """``p(x_s | x_k) ∝ Q_{s->k}[x_s, x_k] * (p_hat_i Qbar_s)[x_s]`` for every slot.

        Args:
            noisy_slots: long ``(B, n, k)``, ``x_k``.
            clean_probabilities: float ``(B, n, n)``, row ``i`` is ``p_hat_i``, the predicted
                distribution of a clean slot of agent ``i`` (the same for all its slots).
            steps: ``k``, each in ``1 .. K``.
            earlier_steps: ``s``, each in ``0 .. k - 1``; ``None`` means ``k - 1``.

        Returns:
            float ``(B, n, k, n)``, each slot's distribution of ``x_s`` over agents.
        """
        self._check_slots(noisy_slots)
        self._check_clean_probabilities(clean_probabilities)
        later, earlier = self.schedule.stride(steps, earlier_steps, self.batch_size)
        return posterior_from_kernels(
            self.transition(earlier, later),
            self.cumulative(earlier),
            noisy_slots,
            clean_probabilities,
        )

    def reverse_kernels(self, steps: Sequence[int]) -> ReverseKernels:
        """The matrices of every step of a reverse chain ``k_0 > k_1 > ... > k_m``, from one
        batched kernel evaluation (a sampler needs nothing else of the process).

        Args:
            steps: the chain's steps, strictly decreasing, in ``0 .. K`` (e.g.
                :meth:`NoiseSchedule.sampling_steps`).

        Returns:
            :class:`ReverseKernels` with ``m`` entries; entry ``j`` moves ``k_j -> k_{j+1}``.
        """
        steps = list(steps)
        table = self.schedule.step_tensor(torch.as_tensor(steps), len(steps))  # ints in 0..K
        message = f"steps must decrease strictly, at least two; got {steps}."
        if len(steps) < 2:
            raise ValueError(message)
        refuse_where(table[1:] >= table[:-1], message)
        times = self._taus[table].unsqueeze(1) * self.time_scale  # (m + 1, B)
        return ReverseKernels(
            transitions=self.kernel(times[:-1] - times[1:]),
            cumulatives=self.kernel(times[1:]),
        )

    def sample_posterior(
        self,
        noisy_slots: torch.Tensor,
        clean_probabilities: torch.Tensor,
        steps: Steps,
        earlier_steps: Steps | None = None,
        generator: RandomStream = None,
    ) -> torch.Tensor:
        """Slots ``x_s`` drawn from :meth:`posterior`; long ``(B, n, k)``."""
        probabilities = self.posterior(noisy_slots, clean_probabilities, steps, earlier_steps)
        return sample_categorical(probabilities, generator)

    def _check_slots(self, slots: torch.Tensor) -> None:
        expected = (self.batch_size, self.num_agents)
        if slots.ndim != 3 or tuple(slots.shape[:2]) != expected:
            raise ValueError(
                f"slots must have shape ({expected[0]}, {expected[1]}, k), "
                f"got {tuple(slots.shape)}."
            )
        if slots.dtype != torch.long:
            raise ValueError(f"slots must be long (agent indices), got dtype {slots.dtype}.")
        refuse_where(
            (slots < 0) | (slots >= self.num_agents),
            f"slot values must lie in 0..{self.num_agents - 1}.",
        )

    def _check_clean_probabilities(self, probabilities: torch.Tensor) -> None:
        expected = (self.batch_size, self.num_agents, self.num_agents)
        if tuple(probabilities.shape) != expected:
            raise ValueError(
                f"clean_probabilities must have shape {expected}, got {tuple(probabilities.shape)}."
            )
        row_error = (probabilities.sum(-1) - 1).abs().amax()
        refuse_where(
            (probabilities < 0).any() | (row_error > 1e-4),
            lambda: (
                "clean_probabilities must be row-stochastic (softmax the edge logits over the "
                f"last dimension); got rows off by {float(row_error):.2e} or negative entries."
            ),
        )


class ReverseKernels(NamedTuple):
    """The matrices of a reverse chain ``k_0 > ... > k_m``, from
    :meth:`EdgeDiffusion.reverse_kernels`.

    Attributes:
        transitions: float ``(m, B, n, n)``, entry ``j`` is ``Q_{k_{j+1} -> k_j}``.
        cumulatives: float ``(m, B, n, n)``, entry ``j`` is ``Qbar_{k_{j+1}}``.
    """

    transitions: torch.Tensor
    cumulatives: torch.Tensor


def posterior_from_kernels(
    transition: torch.Tensor,
    cumulative: torch.Tensor,
    noisy_slots: torch.Tensor,
    clean_probabilities: torch.Tensor,
) -> torch.Tensor:
    """``p(x_s | x_k) ∝ Q_{s->k}[x_s, x_k] * (p_hat_i Qbar_s)[x_s]`` from the two matrices.

    Args:
        transition: float ``(B, n, n)``, ``Q_{s->k}``.
        cumulative: float ``(B, n, n)``, ``Qbar_s``.
        noisy_slots: long ``(B, n, k)``, ``x_k``.
        clean_probabilities: float ``(B, n, n)``, row ``i`` is ``p_hat_i``.

    Returns:
        float ``(B, n, k, n)``, each slot's distribution of ``x_s`` over agents.
    """
    joint = posterior_weights(transition, cumulative, noisy_slots, clean_probabilities)
    return joint / joint.sum(-1, keepdim=True).clamp_min(torch.finfo(joint.dtype).tiny)


def posterior_weights(
    transition: torch.Tensor,
    cumulative: torch.Tensor,
    noisy_slots: torch.Tensor,
    clean_probabilities: torch.Tensor,
) -> torch.Tensor:
    """:func:`posterior_from_kernels` before normalisation: float ``(B, n, k, n)``, each slot's
    ``Q_{s->k}[x_s, x_k] * (p_hat_i Qbar_s)[x_s]`` (what :func:`sample_categorical` draws from as
    it is)."""
    # Q_{s->k} is symmetric, so its column x_k is its row x_k.
    likelihood = select_agents(transition, noisy_slots)
    prior = (clean_probabilities.to(likelihood.dtype) @ cumulative).unsqueeze(2)
    return likelihood * prior


def sample_categorical(probabilities: torch.Tensor, generator: RandomStream = None) -> torch.Tensor:
    """One draw per row of ``probabilities`` by inverting the cumulative distribution.

    Args:
        probabilities: float ``(..., n)``, non-negative rows with a positive sum (normalised
            or not).
        generator: the random stream.

    Returns:
        long ``(...)``, values in ``0 .. n - 1``; a zero-probability category is never drawn.
    """
    cumulative = probabilities.cumsum(-1)
    cumulative = cumulative / cumulative[..., -1:]
    draw = uniform(cumulative.shape[:-1] + (1,), generator, cumulative.device, cumulative.dtype)
    return (cumulative <= draw).sum(-1)


def edge_cross_entropy(edge_logits: torch.Tensor, clean_adjacency: torch.Tensor) -> torch.Tensor:
    """``-sum_j E_0[i, j] log p_hat_i(j)`` averaged over graphs and agents (Eq. 14).

    Args:
        edge_logits: float ``(B, n, n)``; ``p_hat_i = softmax(edge_logits[:, i], -1)`` (so
            log-probabilities are valid logits too).
        clean_adjacency: float ``(B, n, n)``, the directed k-NN adjacency ``E_0``.

    Returns:
        A scalar tensor.
    """
    if edge_logits.shape != clean_adjacency.shape or edge_logits.ndim != 3:
        raise ValueError(
            "edge_logits and clean_adjacency must both have shape (B, n, n); got "
            f"{tuple(edge_logits.shape)} and {tuple(clean_adjacency.shape)}."
        )
    log_probabilities = torch.log_softmax(edge_logits, dim=-1)
    # A masked logit (-inf) where there is no clean edge contributes 0, not 0 * -inf.
    picked = torch.where(clean_adjacency > 0, clean_adjacency * log_probabilities, 0.0)
    return -picked.sum(-1).mean()
