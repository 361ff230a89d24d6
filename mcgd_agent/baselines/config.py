"""The baselines' hyper-parameters, one frozen dataclass per algorithm, every field with a
docstring (the ``mcgd train`` options are generated from them).

A field shares its name with another algorithm's field only where it means the same thing
(``gamma``, ``tau``, ``critic_lr``, ``q_weight``, ...). This module imports no torch: the
``mcgd`` command reads it to build its options.

>>> MATD3BCConfig().policy_delay, OMARConfig().cql_alpha, DiffusionQLConfig().diffusion_steps
(2, 1.0, 5)
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, ClassVar

from data_tools.common.config_checks import check_ranges, require, require_choice
from mcgd_agent.diffusion.schedule import NOISE_SCHEDULES

PREDICTIONS = ("noise", "clean")
"""What a diffusion baseline's denoisers may predict."""
ACTIVATION_NAMES = ("mish", "relu")
"""The hidden activations a config may name (``data_tools.common.ensembles.ACTIVATIONS``)."""

LINEAR_SCHEDULE_MIN_STEPS = 21
"""The linear schedule's last beta is ``20 / K``, which must stay below 1."""


@dataclass(frozen=True)
class BCConfig:
    """MA-BC: one deterministic MLP actor per agent regressed on the dataset's actions."""

    actor_hidden_dim: int = 256
    """Width of the two hidden layers of every per-agent actor."""
    actor_lr: float = 3e-4
    """Adam learning rate of the actors."""

    def __post_init__(self) -> None:
        check_ranges(self, sizes=("actor_hidden_dim",), rates=("actor_lr",))


@dataclass(frozen=True)
class ActorCriticConfig:
    """What the actor-critic baselines (MATD3+BC, OMAR) share: per-agent actors and twin critics
    with target copies."""

    actor_hidden_dim: int = 256
    """Width of the two hidden layers of every per-agent actor."""
    critic_hidden_dim: int = 256
    """Width of the two hidden layers of every per-agent Q network."""
    actor_lr: float = 3e-4
    """Adam learning rate of the actors."""
    critic_lr: float = 3e-4
    """Adam learning rate of the critics."""
    gamma: float = 0.99
    """Discount factor."""
    tau: float = 0.005
    """Polyak rate of the target critics and target actors."""

    def __post_init__(self) -> None:
        check_ranges(self, ("actor_hidden_dim", "critic_hidden_dim"), ("actor_lr", "critic_lr"))


@dataclass(frozen=True)
class MATD3BCConfig(ActorCriticConfig):
    """MATD3+BC: per-agent TD3+BC (Fujimoto and Gu 2021) with decentralised twin critics."""

    policy_noise: float = 0.2
    """Std of the Gaussian noise on the target actors' next actions (target-policy smoothing)."""
    noise_clip: float = 0.5
    """The smoothing noise is clipped to [-noise_clip, noise_clip]."""
    policy_delay: int = 2
    """Critic updates per actor update (the targets move with the actor)."""
    td3_bc_alpha: float = 2.5
    """alpha of TD3+BC: the actor loss is -(alpha / mean|Q|) Q + MSE(pi(o), a)."""

    def __post_init__(self) -> None:
        super().__post_init__()
        require(self.policy_noise >= 0, "policy_noise", self.policy_noise, "0 or more")
        require(self.noise_clip >= 0, "noise_clip", self.noise_clip, "0 or more")
        require(self.policy_delay >= 1, "policy_delay", self.policy_delay, "at least 1")
        require(self.td3_bc_alpha >= 0, "td3_bc_alpha", self.td3_bc_alpha, "0 or more")


@dataclass(frozen=True)
class OMARConfig(ActorCriticConfig):
    """OMAR (Pan et al. 2022): per-agent CQL critics, and actors pulled towards the best action
    of a cross-entropy search on their own critic."""

    grad_clip: float = 10.0
    """Largest gradient norm of each network per step (0: no clipping)."""
    cql_alpha: float = 1.0
    """Weight of the conservative (CQL) penalty in the critic loss."""
    cql_samples: int = 10
    """Uniform random actions per agent and transition in the penalty's logsumexp."""
    cql_policy_samples: int = 0
    """Actions drawn around the actor's own action at o and at o' (this many each) that join
    the penalty's samples, which then form CQL's importance-sampled logsumexp. OMAR's code
    uses 10 on MaMuJoCo; 0 keeps the penalty on uniform actions alone."""
    cql_policy_noise: float = 0.2
    """Std of the Gaussian noise around the actor's actions in the penalty (OMAR's 0.2)."""
    imitation_weight: float = 0.9
    """OMAR's coefficient: the actor loss is w MSE(pi(o), a_best) - (1 - w) Q1(o, pi(o))."""
    cem_iterations: int = 3
    """Iterations of the cross-entropy search for a_best."""
    cem_samples: int = 10
    """Actions the search draws per agent and iteration."""
    cem_elites: int = 5
    """Best actions kept per iteration; they refit the search's Gaussian and stay candidates."""
    cem_sigma: float = 2.0
    """Initial std of the search's Gaussian (mean 0; draws are clipped to [-1, 1])."""

    def __post_init__(self) -> None:
        super().__post_init__()
        require(self.cql_alpha >= 0, "cql_alpha", self.cql_alpha, "0 or more")
        require(self.cql_samples >= 1, "cql_samples", self.cql_samples, "at least 1")
        require(
            self.cql_policy_samples >= 0, "cql_policy_samples", self.cql_policy_samples, "0 or more"
        )
        require(self.cql_policy_noise > 0, "cql_policy_noise", self.cql_policy_noise, "positive")
        require(
            0 <= self.imitation_weight <= 1, "imitation_weight", self.imitation_weight, "in [0, 1]"
        )
        require(self.cem_iterations >= 1, "cem_iterations", self.cem_iterations, "at least 1")
        require(
            2 <= self.cem_elites <= self.cem_samples,
            "cem_elites",
            self.cem_elites,
            f"in 2..cem_samples ({self.cem_samples}) to refit a std",
        )
        require(self.cem_sigma > 0, "cem_sigma", self.cem_sigma, "positive")


OMAR_MPE_SETTINGS: Mapping[str, Any] = MappingProxyType(
    {
        "actor_hidden_dim": 64,
        "critic_hidden_dim": 64,
        "actor_lr": 0.01,
        "critic_lr": 0.01,
        "gamma": 0.95,
        "tau": 0.01,
        "grad_clip": 0.5,
        "imitation_weight": 1.0,
    }
)
"""OMAR's defaults on the particle environments (``ling-pan/OMAR``, ``main.py`` and
``algorithms/maddpg.py``): 64-wide networks, learning rate 0.01, gamma 0.95, tau 0.01, gradient
norm clipped at 0.5 and pure imitation of the searched action. :class:`OMARConfig`'s own defaults
are OMAR's MaMuJoCo block (256 wide, 3e-4, gamma 0.99, tau 0.005)."""


OMAR_MAMUJOCO_RECIPE: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {
        "mamujoco": MappingProxyType(
            {
                "grad_clip": 0.5,
                "cql_policy_samples": 10,
                "cem_iterations": 2,
                "cem_samples": 20,
                "cem_elites": 5,
            }
        ),
        "mamujoco/good": MappingProxyType({"cql_alpha": 5.0, "imitation_weight": 0.5}),
        "mamujoco/expert": MappingProxyType({"cql_alpha": 5.0, "imitation_weight": 0.5}),
        "mamujoco/medium": MappingProxyType({"cql_alpha": 1.0, "imitation_weight": 0.7}),
        "mamujoco/medium-replay": MappingProxyType({"cql_alpha": 5.0, "imitation_weight": 0.9}),
        "mamujoco/poor": MappingProxyType({"cql_alpha": 1.0, "imitation_weight": 1.0}),
        "mamujoco/random": MappingProxyType({"cql_alpha": 1.0, "imitation_weight": 1.0}),
    }
)
"""OMAR's MaMuJoCo recipe (``ling-pan/OMAR`` @0e52ad6, ``main.py`` and ``algorithms/maddpg.py``,
its ``HalfCheetah-v2`` branches), by data kind
(:attr:`mcgd_agent.training.algorithms.Algorithm.data_defaults`): gradient norm
0.5, the penalty's 10 samples around the actors' actions, 2 search rounds of 20 draws with 5
elites; and per dataset ``cql_alpha`` / ``omar_coe``: expert 5.0 / 0.5 (the suite's ``good``
level too), medium 1.0 / 0.7, medium-replay 5.0 / 0.9, random 1.0 / 1.0. OMAR's code has no
``poor`` data; the suite's ``poor`` level takes random's settings, the nearest in quality."""

DIFFUSION_QL_GRADIENT_NORMS: Mapping[str, Mapping[str, Any]] = MappingProxyType(
    {
        "mamujoco/good": MappingProxyType({"grad_clip": 7.0}),
        "mamujoco/expert": MappingProxyType({"grad_clip": 7.0}),
        "mamujoco/medium-replay": MappingProxyType({"grad_clip": 2.0}),
    }
)
"""Diffusion-QL's gradient norm per dataset (its ``main.py`` hyperparameters for halfcheetah):
medium 9.0 (:class:`DiffusionQLConfig`'s default, also on the particle tasks, which its code does
not cover), medium-replay 2.0, medium-expert 7.0 (the suite's ``good`` and ``expert`` levels).
Its eta is 1.0 on every locomotion dataset, the default ``q_weight``."""


@dataclass(frozen=True)
class DiffusionQLConfig:
    """Diffusion-QL (Wang et al. 2023) for every agent on its own: a DDPM over its action given
    its own observation, twin decentralised critics, and the normalised Q term. The defaults are
    its authors' code (``Zhendong-Wang/Diffusion-Policies-for-Offline-RL``: ``main.py``,
    ``agents/ql_diffusion.py``, ``agents/diffusion.py``, ``agents/model.py``) for
    halfcheetah-medium."""

    ACTING_FIELDS: ClassVar[tuple[str, ...]] = ("action_samples",)
    """The fields only acting reads (``mcgd eval --acting``)."""
    EARLIER_DEFAULTS: ClassVar[Mapping[str, Any]] = MappingProxyType(
        {"prediction": "clean", "hidden_layers": 2, "activation": "relu", "ema_every": 1}
    )
    """What a run stored before these fields existed trained with (mcgd-suite 0.1.0: x0
    prediction, two ReLU layers, an EMA step every update), so it loads as it trained."""

    diffusion_steps: int = 5
    """K, the number of noising iterations (Diffusion-QL's T = 5)."""
    noise_schedule: str = "vp"
    """Betas: 'vp' (Diffusion-QL's default), 'cosine' (any K) or 'linear' (DDPM's, rescaled for
    K; needs K > 20)."""
    prediction: str = "noise"
    """What the denoisers predict: 'noise' (Diffusion-QL's predict_epsilon; the imitation loss
    is the noise's MSE) or 'clean' (the action itself, as MCGD's denoiser)."""
    denoiser_hidden_dim: int = 256
    """Width of the hidden layers of every per-agent denoiser MLP."""
    critic_hidden_dim: int = 256
    """Width of the hidden layers of every per-agent Q network."""
    hidden_layers: int = 3
    """Hidden layers of every denoiser and Q network (Diffusion-QL's 3)."""
    activation: str = "mish"
    """Their activation: 'mish' (Diffusion-QL's) or 'relu'."""
    denoiser_lr: float = 3e-4
    """Adam learning rate of the denoisers (Diffusion-QL's 3e-4)."""
    critic_lr: float = 3e-4
    """Adam learning rate of the critics."""
    q_weight: float = 1.0
    """eta, the weight of the normalised Q term beside the denoising loss (0: a diffusion BC;
    Diffusion-QL's 1.0 on every locomotion dataset)."""
    gamma: float = 0.99
    """Discount factor."""
    tau: float = 0.005
    """Polyak rate of the target critics."""
    ema_decay: float = 0.995
    """Decay of the exponential moving average of the denoisers (the acting networks)."""
    ema_start: int = 1_000
    """Steps during which the EMA denoisers are a plain copy (Diffusion-QL's step_start_ema; its
    EMA stays at the initial weights until then, which only its first targets see)."""
    ema_every: int = 5
    """Updates between two EMA steps after ``ema_start`` (Diffusion-QL's update_ema_every)."""
    grad_clip: float = 9.0
    """Largest gradient norm of each network per step (0: no clipping; Diffusion-QL's gn, 9.0
    for halfcheetah-medium; see the data-quality defaults in ``mcgd train --help``)."""
    action_samples: int = 50
    """Actions each agent draws when acting; it executes one drawn with probability softmax(Q)
    of the target critics (Diffusion-QL's selection; 1: a single draw)."""

    def __post_init__(self) -> None:
        require_choice("noise_schedule", self.noise_schedule, NOISE_SCHEDULES)
        require_choice("prediction", self.prediction, PREDICTIONS)
        require_choice("activation", self.activation, ACTIVATION_NAMES)
        minimum = LINEAR_SCHEDULE_MIN_STEPS if self.noise_schedule == "linear" else 1
        wanted = f"at least {minimum} with the {self.noise_schedule!r} schedule"
        if self.noise_schedule == "linear":
            wanted += " (its last beta is 20 / K); use 'vp' or 'cosine' for fewer steps"
        require(self.diffusion_steps >= minimum, "diffusion_steps", self.diffusion_steps, wanted)
        sizes = ("denoiser_hidden_dim", "critic_hidden_dim", "action_samples")
        check_ranges(self, sizes, rates=("denoiser_lr", "critic_lr"))
        require(self.q_weight >= 0, "q_weight", self.q_weight, "0 or more")
        require(0 <= self.ema_decay < 1, "ema_decay", self.ema_decay, "in [0, 1)")
        require(self.ema_every >= 1, "ema_every", self.ema_every, "at least 1")
        require(1 <= self.hidden_layers <= 8, "hidden_layers", self.hidden_layers, "in 1..8")
