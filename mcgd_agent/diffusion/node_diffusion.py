"""Anisotropic Gaussian diffusion of the agents' actions (paper section 4.1.2, Eqs. 10-11).

Agent ``i``'s action is noised with a covariance ``Sigma_i`` shaped by the actions of its closed
k-NN neighbourhood (its ``k`` neighbours and itself):

    q(a_k | a_0) = N(sqrt(alpha_bar_k) a_0, (1 - alpha_bar_k) Sigma_i).

``Sigma_i = (1 - rho) * d * S_i / trace(S_i) + rho * I`` with ``S_i`` the empirical covariance of
the neighbourhood's actions: the trace is ``d`` as for ``I``, so only the shape of the noise
changes, and every eigenvalue is at least ``rho``. With ``isotropic=True``, ``Sigma_i = I`` (the
MCGD-AD ablation).

All covariances of the process are multiples of the same ``Sigma_i``, so the DDPM posterior keeps
the isotropic coefficients with ``Sigma_i``-shaped noise, and the deterministic DDIM step does not
depend on ``Sigma_i`` at all.

>>> from mcgd_agent.diffusion.schedule import NoiseSchedule
>>> nodes = NodeDiffusion(NoiseSchedule.linear(50))
>>> actions = torch.tensor([[[1.0, 0.0], [0.0, 1.0], [1.0, 1.0]]])
>>> neighbours = torch.tensor([[[1, 2], [0, 2], [0, 1]]])
>>> nodes.covariance(actions, neighbours).diagonal(dim1=-2, dim2=-1).sum(-1).tolist()
[[2.0, 2.0, 2.0]]
"""

from __future__ import annotations

import torch

from mcgd_agent.base.noise import RandomStream, standard_normal
from mcgd_agent.diffusion.graph import select_agents
from mcgd_agent.diffusion.schedule import NoiseSchedule, Steps
from mcgd_agent.diffusion.value_checks import refuse_where

DEFAULT_SHRINKAGE = 0.5
"""``rho``: the share of the noise variance that stays isotropic."""

_DEGENERATE_SPREAD = 1e-8
"""A neighbourhood whose action spread (trace of ``S_i``) is below this fraction of its mean squared
action is treated as having no spread: its ``Sigma_i`` is ``I``."""


class NodeDiffusion:
    """The node noise process: closed-form forward sampling and DDPM / DDIM reverse steps.

    Args:
        schedule: the betas; the node process reads ``alpha_bar_k``.
        shrinkage: ``rho`` in ``(0, 1]``, the weight of ``I`` in ``Sigma_i``.
        isotropic: when true, ``Sigma_i = I`` for every agent.
    """

    def __init__(
        self,
        schedule: NoiseSchedule,
        shrinkage: float = DEFAULT_SHRINKAGE,
        isotropic: bool = False,
    ) -> None:
        if not 0 < shrinkage <= 1:
            raise ValueError(
                f"shrinkage must lie in (0, 1] (0 would leave Sigma_i singular), got {shrinkage}."
            )
        self.schedule = schedule
        self.shrinkage = shrinkage
        self.isotropic = isotropic

    def covariance(self, actions: torch.Tensor, neighbours: torch.Tensor) -> torch.Tensor:
        """``Sigma_i`` of every agent from the actions of its neighbourhood.

        Args:
            actions: float ``(B, n, d)``, clean actions in training, current estimates in sampling.
            neighbours: long ``(B, n, k)``, the k-NN slots
                (:attr:`mcgd_agent.diffusion.graph.CoordinationGraph.neighbours`).

        Returns:
            float ``(B, n, d, d)``: symmetric, trace ``d``, eigenvalues ``>= rho``.
        """
        _check_actions(actions)
        batch_size, num_agents, action_dim = actions.shape
        identity = torch.eye(action_dim, dtype=actions.dtype, device=actions.device)
        if self.isotropic:
            return identity.expand(batch_size, num_agents, action_dim, action_dim).clone()
        if neighbours.ndim != 3 or tuple(neighbours.shape[:2]) != (batch_size, num_agents):
            raise ValueError(
                f"neighbours must have shape ({batch_size}, {num_agents}, k), "
                f"got {tuple(neighbours.shape)}."
            )
        members = torch.cat([actions.unsqueeze(2), select_agents(actions, neighbours)], dim=2)
        centred = members - members.mean(dim=2, keepdim=True)
        spread = centred.transpose(-1, -2) @ centred / members.shape[2]
        trace = spread.diagonal(dim1=-2, dim2=-1).sum(-1)
        mean_square = members.square().sum(-1).mean(-1)
        degenerate = trace <= _DEGENERATE_SPREAD * mean_square + torch.finfo(actions.dtype).tiny
        shape = action_dim * spread / torch.where(degenerate, 1.0, trace)[..., None, None]
        shape = torch.where(degenerate[..., None, None], identity, shape)
        return (1 - self.shrinkage) * shape + self.shrinkage * identity

    def noise_factor(self, actions: torch.Tensor, neighbours: torch.Tensor) -> torch.Tensor:
        """The Cholesky factor ``L_i`` of :meth:`covariance` (``Sigma_i = L_i L_i^T``).

        Returns:
            float ``(B, n, d, d)``, lower triangular.
        """
        return torch.linalg.cholesky(self.covariance(actions, neighbours))

    def add_noise(
        self,
        clean_actions: torch.Tensor,
        standard_noise: torch.Tensor,
        steps: Steps,
        noise_factor: torch.Tensor,
    ) -> torch.Tensor:
        """``a_k = sqrt(alpha_bar_k) a_0 + sqrt(1 - alpha_bar_k) L_i z`` for given ``z ~ N(0, I)``.

        Args:
            clean_actions: float ``(B, n, d)``, ``a_0``.
            standard_noise: float ``(B, n, d)``, ``z``.
            steps: ``k``, an int or long ``(B,)``.
            noise_factor: float ``(B, n, d, d)``, ``L_i`` from :meth:`noise_factor`.

        Returns:
            float ``(B, n, d)``, ``a_k``.
        """
        _check_actions(clean_actions)
        indices = self.schedule.step_tensor(steps, clean_actions.shape[0])
        alpha_bar = self._alpha_bar(indices, clean_actions)
        shaped = _shape_noise(noise_factor, standard_noise)
        return alpha_bar.sqrt() * clean_actions + (1 - alpha_bar).sqrt() * shaped

    def clean_from_noise(
        self,
        noisy_actions: torch.Tensor,
        predicted_noise: torch.Tensor,
        steps: Steps,
        noise_factor: torch.Tensor,
    ) -> torch.Tensor:
        """The clean actions :meth:`add_noise` started from, given its noise ``z_hat``:
        ``a_hat_0 = (a_k - sqrt(1 - alpha_bar_k) L_i z_hat) / sqrt(alpha_bar_k)``, clipped to
        ``[-1, 1]`` (Diffusion-QL's ``predict_start_from_noise`` and ``clip_denoised``).

        Args:
            noisy_actions: float ``(B, n, d)``, ``a_k``.
            predicted_noise: float ``(B, n, d)``, ``z_hat``.
            steps: ``k``, an int or long ``(B,)``, each in ``1 .. K``.
            noise_factor: float ``(B, n, d, d)``, ``L_i``.

        Returns:
            float ``(B, n, d)`` in ``[-1, 1]``.
        """
        indices = self.schedule.step_tensor(steps, noisy_actions.shape[0])
        alpha_bar = self._alpha_bar(indices, noisy_actions)
        shaped = _shape_noise(noise_factor, predicted_noise)
        return ((noisy_actions - (1 - alpha_bar).sqrt() * shaped) / alpha_bar.sqrt()).clamp(-1, 1)

    def q_sample(
        self,
        clean_actions: torch.Tensor,
        steps: Steps,
        noise_factor: torch.Tensor,
        generator: RandomStream = None,
    ) -> torch.Tensor:
        """A draw of ``a_k ~ q(a_k | a_0)`` (Eq. 11); float ``(B, n, d)``."""
        standard_noise = standard_normal(
            clean_actions.shape, generator, clean_actions.device, clean_actions.dtype
        )
        return self.add_noise(clean_actions, standard_noise, steps, noise_factor)

    def posterior_mean_variance(
        self,
        noisy_actions: torch.Tensor,
        predicted_clean: torch.Tensor,
        steps: Steps,
        earlier_steps: Steps | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``q(a_s | a_k, a_0 = a_hat)`` from step ``k`` to any ``s < k``: ``N(mean, v Sigma_i)``.

        With ``alpha = alpha_bar_k / alpha_bar_s``:
        ``mean = sqrt(alpha_bar_s) (1 - alpha) / (1 - alpha_bar_k) a_hat
        + sqrt(alpha) (1 - alpha_bar_s) / (1 - alpha_bar_k) a_k`` and
        ``v = (1 - alpha_bar_s) (1 - alpha) / (1 - alpha_bar_k)``.

        Args:
            noisy_actions: float ``(B, n, d)``, ``a_k``.
            predicted_clean: float ``(B, n, d)``, the denoiser's ``a_hat``.
            steps: ``k``, each in ``1 .. K``.
            earlier_steps: ``s``, each in ``0 .. k - 1``; ``None`` means ``k - 1``.

        Returns:
            ``mean`` float ``(B, n, d)`` and ``v`` float ``(B, 1, 1)``, the factor of ``Sigma_i``.
        """
        alpha_bar_k, alpha_bar_s = self._stride_alpha_bars(noisy_actions, steps, earlier_steps)
        alpha = alpha_bar_k / alpha_bar_s
        clean_weight = alpha_bar_s.sqrt() * (1 - alpha) / (1 - alpha_bar_k)
        noisy_weight = alpha.sqrt() * (1 - alpha_bar_s) / (1 - alpha_bar_k)
        variance = (1 - alpha_bar_s) * (1 - alpha) / (1 - alpha_bar_k)
        return clean_weight * predicted_clean + noisy_weight * noisy_actions, variance

    def ddpm_step(
        self,
        noisy_actions: torch.Tensor,
        predicted_clean: torch.Tensor,
        steps: Steps,
        noise_factor: torch.Tensor,
        earlier_steps: Steps | None = None,
        generator: RandomStream = None,
    ) -> torch.Tensor:
        """A draw of ``a_s`` from :meth:`posterior_mean_variance` with ``Sigma_i``-shaped noise.

        Args:
            noise_factor: float ``(B, n, d, d)``, ``L_i`` (e.g. from the current action estimates).

        Returns:
            float ``(B, n, d)``; at ``s = 0`` exactly ``predicted_clean``.
        """
        mean, variance = self.posterior_mean_variance(
            noisy_actions, predicted_clean, steps, earlier_steps
        )
        standard_noise = standard_normal(mean.shape, generator, mean.device, mean.dtype)
        return mean + variance.sqrt() * _shape_noise(noise_factor, standard_noise)

    def ddim_step(
        self,
        noisy_actions: torch.Tensor,
        predicted_clean: torch.Tensor,
        steps: Steps,
        earlier_steps: Steps | None = None,
    ) -> torch.Tensor:
        """The deterministic DDIM step (eta = 0) from ``k`` to ``s < k``.

        ``a_s = sqrt(alpha_bar_s) a_hat + sqrt((1 - alpha_bar_s) / (1 - alpha_bar_k))
        (a_k - sqrt(alpha_bar_k) a_hat)``: it reuses the implied noise ``L_i z``, so ``L_i``
        cancels.

        Returns:
            float ``(B, n, d)``; at ``s = 0`` exactly ``predicted_clean``.
        """
        alpha_bar_k, alpha_bar_s = self._stride_alpha_bars(noisy_actions, steps, earlier_steps)
        implied_noise = noisy_actions - alpha_bar_k.sqrt() * predicted_clean
        noise_weight = ((1 - alpha_bar_s) / (1 - alpha_bar_k)).sqrt()
        return alpha_bar_s.sqrt() * predicted_clean + noise_weight * implied_noise

    def _stride_alpha_bars(
        self, noisy_actions: torch.Tensor, steps: Steps, earlier_steps: Steps | None
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """``alpha_bar_k`` and ``alpha_bar_s`` of a reverse step, each ``(B, 1, 1)``."""
        _check_actions(noisy_actions)
        later, earlier = self.schedule.stride(steps, earlier_steps, noisy_actions.shape[0])
        return self._alpha_bar(later, noisy_actions), self._alpha_bar(earlier, noisy_actions)

    def _alpha_bar(self, indices: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
        """``alpha_bar_k`` of the checked steps ``indices`` (long ``(B,)``, from
        :meth:`NoiseSchedule.step_tensor`) as ``(B, 1, 1)`` in the dtype and device of ``like``."""
        alpha_bars = self.schedule.alpha_bars.to(device=indices.device)[indices]
        return alpha_bars.to(dtype=like.dtype, device=like.device).reshape(-1, 1, 1)


def one_hot_actions(action_indices: torch.Tensor, num_actions: int) -> torch.Tensor:
    """Discrete actions as node attributes: one-hot float32 ``(B, n, num_actions)``.

    Args:
        action_indices: long ``(B, n)``, values in ``0 .. num_actions - 1``.
        num_actions: ``d``, the number of discrete actions.
    """
    if action_indices.dtype != torch.long:
        raise ValueError(
            f"discrete actions must be long indices, got dtype {action_indices.dtype}."
        )
    refuse_where(
        (action_indices < 0) | (action_indices >= num_actions),
        f"discrete actions must lie in 0..{num_actions - 1}.",
    )
    return torch.nn.functional.one_hot(action_indices, num_actions).float()


def decode_one_hot(nodes: torch.Tensor) -> torch.Tensor:
    """The discrete actions of continuous node attributes ``(B, n, d)``: argmax, long ``(B, n)``.

    The paper applies a softmax first; it keeps the argmax, so it is left out.
    """
    return nodes.argmax(dim=-1)


def _shape_noise(noise_factor: torch.Tensor, standard_noise: torch.Tensor) -> torch.Tensor:
    """``L_i z`` for every agent: ``(B, n, d, d) x (B, n, d) -> (B, n, d)``."""
    expected = standard_noise.shape + standard_noise.shape[-1:]
    if noise_factor.shape != expected:
        raise ValueError(
            f"noise_factor must have shape (B, n, d, d) = {tuple(expected)} to match the "
            f"actions, got {tuple(noise_factor.shape)}."
        )
    return (noise_factor @ standard_noise.unsqueeze(-1)).squeeze(-1)


def _check_actions(actions: torch.Tensor) -> None:
    if actions.ndim != 3 or not actions.is_floating_point():
        raise ValueError(
            "actions must be floating point with shape (B, n, d), "
            f"got {tuple(actions.shape)} of dtype {actions.dtype}."
        )
