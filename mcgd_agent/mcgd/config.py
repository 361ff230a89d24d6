"""The MCGD agent's hyper-parameters (:class:`MCGDConfig`), every field with a docstring (the
``mcgd train`` options are generated from them), and the sampler settings they make. A run
saves them with the training loop's (:mod:`mcgd_agent.training.config`).

>>> config = MCGDConfig(q_weight=2.5)
>>> config.sampler_settings().node_update
'replace'
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, ClassVar

from data_tools.common.config_checks import check_ranges, require, require_choice
from mcgd_agent.diffusion.schedule import NOISE_SCHEDULES

NODE_UPDATES = ("replace", "ddpm", "ddim")
CHAIN_MODES = ("per_agent", "shared")
SELECTIONS = ("start", "final")


@dataclass(frozen=True)
class SamplerSettings:
    """How a reverse chain is run.

    Attributes:
        sampling_steps: ``m``, reverse steps, ``1 .. K`` (``m < K`` strides the chain).
        node_update: ``"replace"`` (Algorithm 1), ``"ddpm"`` or ``"ddim"``.
        num_candidates: ``N``, candidate actions per agent.
        chains: ``"per_agent"`` (one chain per agent) or ``"shared"`` (one per environment).
        selection: where the critics choose among the ``N`` candidates: ``"start"``
            (Algorithm 1: the best uniform candidate starts the chain) or ``"final"`` (``N``
            shared chains start from the candidates and each agent executes its row of the
            chain its critics rate highest at the end).
    """

    sampling_steps: int
    node_update: str = "replace"
    num_candidates: int = 50
    chains: str = "shared"
    selection: str = "start"

    def __post_init__(self) -> None:
        if self.node_update not in NODE_UPDATES:
            raise ValueError(
                f"node_update must be one of {NODE_UPDATES}, got {self.node_update!r}."
            )
        if self.chains not in CHAIN_MODES:
            raise ValueError(f"chains must be one of {CHAIN_MODES}, got {self.chains!r}.")
        if self.num_candidates < 1:
            raise ValueError(f"num_candidates must be at least 1, got {self.num_candidates}.")
        if self.selection not in SELECTIONS:
            raise ValueError(f"selection must be one of {SELECTIONS}, got {self.selection!r}.")
        if self.selection == "final" and self.chains != "shared":
            raise ValueError(
                "selection 'final' runs one shared chain per candidate; set chains to 'shared'."
            )


@dataclass(frozen=True)
class MCGDConfig:
    """The MCGD agent: graph diffusion, denoiser and critic sizes, losses, sampling."""

    ACTING_FIELDS: ClassVar[tuple[str, ...]] = (
        "sampling_steps",
        "node_update",
        "num_candidates",
        "chains",
        "candidate_selection",
    )
    """The fields a trained agent's sampler reads and training does not (``mcgd eval
    --acting``); ``node_update`` is also the TD targets' update, so a changed one acts
    differently from how the critics were trained."""

    diffusion_steps: int = 5
    """K, the number of noising iterations: 5, Diffusion-QL's, below the paper's 50-200 (why:
    docs/research/mcgd-defaults.md)."""
    noise_schedule: str = "cosine"
    """Betas of both processes: 'cosine' (any K) or 'linear' (DDPM's, rescaled for K; its last
    beta is 20 / K, so it needs K > 20)."""
    num_neighbours: int = 1
    """k of the k-NN coordination graph (clipped to n - 1; k = n - 1 makes it complete, so
    its edges carry no information); 1 is the sparsest graph."""
    shrinkage: float = 0.5
    """rho: the share of the node-noise variance that stays isotropic (0 < rho <= 1)."""
    isotropic: bool = False
    """Isotropic node noise, Sigma_i = I (the MCGD-AD ablation)."""
    edge_diffusion: bool = True
    """Diffuse the edges; off fixes the graph to the k-NN graph (the MCGD-CD ablation)."""
    discrete_actions: bool = False
    """Actions are one-hot vectors (decoded by argmax) instead of boxes in [-1, 1]."""
    hidden_dim: int = 64
    """Width of the graph transformer (node features, attention, observation encoder)."""
    num_layers: int = 2
    """Graph-transformer layers."""
    num_heads: int = 4
    """Attention heads per layer (must divide hidden_dim)."""
    agent_ids: bool = True
    """Give the denoiser a learned embedding of each agent's index (agents play fixed roles)."""
    detached_edge_head: bool = True
    """The edge head reads the graph transformer's node features detached, so L_ce trains the
    edge head alone: when L_ce trained the shared layers too, the action error stalled
    (docs/agent.md section 1)."""
    critic_hidden_dim: int = 256
    """Width of the two hidden layers of every per-agent Q network."""
    critic_own_observation: bool = True
    """Critics read the agent's own observation beside the neighbourhood mean o_bar_i."""
    denoiser_lr: float = 1e-3
    """Adam learning rate of the denoiser (the paper's 2e-4 is for runs of 10^5 steps and more;
    why 1e-3 here: docs/research/mcgd-defaults.md)."""
    critic_lr: float = 1e-3
    """Adam learning rate of the critics (1e-3, with the denoiser's; see denoiser_lr)."""
    q_weight: float = 0.1
    """lambda, the weight of the normalised Q term in L_ad: 0.1 on near-expert data (expert,
    good), the low end of the paper's 0.1-20 ("small for expert data"; chosen in
    docs/research/mcgd-defaults.md); on imperfect data the rule of :data:`Q_WEIGHT_BY_QUALITY`
    sets it larger."""
    gamma: float = 0.99
    """Discount factor."""
    tau: float = 0.005
    """Polyak rate of the target critics."""
    ema_decay: float = 0.995
    """Decay of the exponential moving average of the denoiser (the acting network):
    Diffusion-QL's 0.995 (0: no average)."""
    ema_start: int = 1_000
    """Steps during which the EMA denoiser is a plain copy (Diffusion-QL's step_start_ema)."""
    grad_clip: float = 10.0
    """Largest gradient norm of each network per step (0: no clipping)."""
    reward_scale: float = 1.0
    """Factor applied to the dataset's rewards in the TD target."""
    target_sampling_steps: int = 5
    """Reverse steps of the EMA denoiser that draw the TD targets' next actions (strided when
    below K)."""
    target_num_candidates: int = 1
    """N for the TD targets' next actions (1: a uniform start action, no critic scoring)."""
    sampling_steps: int = 5
    """Reverse steps when acting, m <= K (strided when m < K)."""
    node_update: str = "replace"
    """Node update between reverse steps: 'replace' (Algorithm 1), 'ddpm' or 'ddim'."""
    num_candidates: int = 50
    """N, uniform candidate actions per agent scored by its Q to start the reverse chain."""
    chains: str = "shared"
    """'shared' (default): one chain per environment holding every agent's candidate, which is
    what every agent computes from common random numbers, n times cheaper and as good on Spread
    (507.5 vs 509.0); 'per_agent': every agent runs its own chain with the others' start actions
    N(0, I), Algorithm 1 read literally."""
    candidate_selection: str = "start"
    """Where the critics choose among the N candidates: 'start' (Algorithm 1: the best uniform
    candidate starts the chain) or 'final' (N shared chains start from the candidates; each agent
    executes its row of the chain its critics rate highest, as Diffusion-QL selects)."""

    def __post_init__(self) -> None:
        sizes = ("hidden_dim", "critic_hidden_dim", "num_layers")
        check_ranges(self, sizes, rates=("denoiser_lr", "critic_lr"))
        require(self.diffusion_steps >= 2, "diffusion_steps", self.diffusion_steps, ">= 2")
        require(self.num_neighbours >= 1, "num_neighbours", self.num_neighbours, ">= 1")
        require(0 < self.shrinkage <= 1, "shrinkage", self.shrinkage, "in (0, 1]")
        require(
            self.num_heads >= 1 and self.hidden_dim % self.num_heads == 0,
            "num_heads",
            self.num_heads,
            f"a divisor of hidden_dim ({self.hidden_dim})",
        )
        require(self.q_weight >= 0, "q_weight", self.q_weight, "0 or more")
        require(0 <= self.ema_decay < 1, "ema_decay", self.ema_decay, "in [0, 1)")
        for name in ("num_candidates", "target_num_candidates"):
            require(getattr(self, name) >= 1, name, getattr(self, name), "at least 1")
        for name in ("target_sampling_steps", "sampling_steps"):
            value = getattr(self, name)
            wanted = (
                f"in 1..diffusion_steps (K = {self.diffusion_steps}); set it too when lowering K"
            )
            require(1 <= value <= self.diffusion_steps, name, value, wanted)
        require_choice("node_update", self.node_update, NODE_UPDATES)
        require_choice("chains", self.chains, CHAIN_MODES)
        require_choice("candidate_selection", self.candidate_selection, SELECTIONS)
        require(
            self.candidate_selection == "start" or self.chains == "shared",
            "chains",
            self.chains,
            "'shared' with candidate_selection 'final'",
        )
        require_choice("noise_schedule", self.noise_schedule, NOISE_SCHEDULES)

    def sampler_settings(self) -> SamplerSettings:
        """The :class:`SamplerSettings` of acting."""
        return SamplerSettings(
            self.sampling_steps,
            self.node_update,
            self.num_candidates,
            self.chains,
            self.candidate_selection,
        )

    def target_sampler_settings(self) -> SamplerSettings:
        """The :class:`SamplerSettings` of the TD targets' next actions: a short strided
        chain, one shared chain per transition."""
        return SamplerSettings(
            self.target_sampling_steps, self.node_update, self.target_num_candidates, "shared"
        )


IMPERFECT_DATA = (
    "mpe/medium",
    "mpe/medium-replay",
    "mpe/random",
    "mamujoco/medium",
    "mamujoco/poor",
    "mamujoco/random",
)
"""Every data kind (family / quality level) below near-expert: each family's levels but its
best (MPE's ``expert``, MaMuJoCo's ``good``)."""

IMPERFECT_DATA_Q_WEIGHT = 10.0
"""lambda on imperfect data: the best of 0.1, 0.3, 1, 3 and 10 by the mean normalised
standard-world return over Spread ``medium-replay`` and HalfCheetah 2x3 ``medium``, 2 seeds
each (``docs/sweeps/q-weight-by-quality-mcgd.json``; docs/research/imperfect-data.md)."""

Q_WEIGHT_BY_QUALITY: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {kind: MappingProxyType({"q_weight": IMPERFECT_DATA_Q_WEIGHT}) for kind in IMPERFECT_DATA}
)
"""MCGD's Q weight follows the dataset's recorded quality (the paper, section 7.4.1: "a small
lambda for expert data and a larger one for the rest"): :class:`MCGDConfig`'s 0.1 on
near-expert data, :data:`IMPERFECT_DATA_Q_WEIGHT` on every kind of :data:`IMPERFECT_DATA`
(:attr:`mcgd_agent.training.algorithms.Algorithm.data_defaults`); ``--q-weight`` overrides
it."""
