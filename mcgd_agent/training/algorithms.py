"""The algorithms ``mcgd train --algo`` knows: name -> (config class, learner class, policy class).

An algorithm is three small pieces, so another one (a baseline) is one entry here and its own
module:

- a frozen config dataclass, one docstring per field (its fields become ``mcgd train`` options),
  and, where the algorithm's authors set it up differently per environment family or dataset
  quality, the fields that differ (``data_defaults``: OMAR's particle-environment settings and
  its MaMuJoCo recipe per dataset, Diffusion-QL's gradient norm per dataset, MCGD's Q weight
  on imperfect data);
- a learner: ``Learner(config, task, observation_mean, observation_std, seed, device="cpu")``
  with ``batch_keys`` (the dataset keys an update reads), ``check_dataset(config, dataset)``
  (a classmethod raising ``ValueError`` for data it cannot learn from),
  ``update(batch) -> {loss name: 0-dim tensor}`` (the batch and the losses on the learner's
  device: :data:`mcgd_agent.base.learning.Losses`),
  ``make_policy(seed)``, ``state_dict()`` and ``load_state_dict(state)``;
- a policy: ``Policy.load(run_dir, seed, device="cpu")``, ``reset(seed=None)`` and
  ``act(observations (B, N, obs_dim), states=None) -> actions (B, N, act_dim)``.

>>> sorted(ALGORITHMS)
['bc', 'diffusion-ql', 'matd3bc', 'mcgd', 'omar']
"""

from __future__ import annotations

import importlib
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

from mcgd_agent.baselines.config import (
    DIFFUSION_QL_GRADIENT_NORMS,
    OMAR_MAMUJOCO_RECIPE,
    OMAR_MPE_SETTINGS,
    BCConfig,
    DiffusionQLConfig,
    MATD3BCConfig,
    OMARConfig,
)
from mcgd_agent.mcgd.config import Q_WEIGHT_BY_QUALITY, MCGDConfig


@dataclass(frozen=True)
class Algorithm:
    """The pieces of one algorithm (see the module docstring).

    The learner and policy are named ``"module:Class"`` and imported on first use, so building
    the ``mcgd`` command's options (which reads only the config classes) stays free of torch.
    """

    config_class: type
    learner: str
    policy: str
    data_defaults: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    """``{data kind: {config field: value}}``: defaults that replace the class's on that kind
    of data. A kind is an environment family (``"mpe"``, ``"mamujoco"``:
    :attr:`mcgd_envs.registry.EnvSpec.family`) or a family and a dataset quality
    (``"mamujoco/medium"``), which applies after its family's."""
    data_defaults_origin: str = "its authors' for that kind"
    """Where :attr:`data_defaults` come from, as a report says it."""

    def default_config(self, env_id: str, quality: str | None = None) -> Any:
        """The config this algorithm trains with on ``env_id``'s data of ``quality`` (a level
        name, as the dataset records it; ``None``: unknown) when no field is set: the class's
        defaults, then the family's, then the family's for that quality.

        Raises:
            mcgd_envs.UnknownEnvironmentError: ``env_id`` is not registered.
        """
        from mcgd_envs.registry import spec

        return self.config_class(**self.defaults_for(spec(env_id).family, quality))

    def defaults_for(self, family: str, quality: str | None = None) -> dict[str, Any]:
        """The fields :meth:`default_config` changes on ``family``'s data of ``quality``."""
        kinds = (family, f"{family}/{quality}")
        return {
            name: value
            for kind in kinds
            for name, value in self.data_defaults.get(kind, {}).items()
        }

    @property
    def learner_class(self) -> type:
        """The learner class."""
        return _import(self.learner)

    @property
    def policy_class(self) -> type:
        """The policy class."""
        return _import(self.policy)


_BASELINES = "mcgd_agent.baselines"
_ACTOR_POLICY = f"{_BASELINES}.actor_policy:ActorPolicy"

ALGORITHMS: dict[str, Algorithm] = {
    "mcgd": Algorithm(
        MCGDConfig,
        "mcgd_agent.mcgd.learner:MCGDLearner",
        "mcgd_agent.mcgd.policy:MCGDPolicy",
        data_defaults=Q_WEIGHT_BY_QUALITY,
        data_defaults_origin="the suite's rule for that kind (docs/research/imperfect-data.md)",
    ),
    "bc": Algorithm(BCConfig, f"{_BASELINES}.bc:BCLearner", _ACTOR_POLICY),
    "matd3bc": Algorithm(MATD3BCConfig, f"{_BASELINES}.matd3bc:MATD3BCLearner", _ACTOR_POLICY),
    "omar": Algorithm(
        OMARConfig,
        f"{_BASELINES}.omar:OMARLearner",
        _ACTOR_POLICY,
        data_defaults={"mpe": OMAR_MPE_SETTINGS, **OMAR_MAMUJOCO_RECIPE},
    ),
    "diffusion-ql": Algorithm(
        DiffusionQLConfig,
        f"{_BASELINES}.diffusion_ql:DiffusionQLLearner",
        f"{_BASELINES}.diffusion_policy:DiffusionQLPolicy",
        data_defaults=DIFFUSION_QL_GRADIENT_NORMS,
    ),
}


def algorithm(name: str) -> Algorithm:
    """The algorithm called ``name``.

    Raises:
        ValueError: no algorithm has that name.
    """
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; choose one of {sorted(ALGORITHMS)}.")
    return ALGORITHMS[name]


def load_policy(
    directory: str | os.PathLike,
    seed: int = 0,
    device: Any = "cpu",
    acting: Mapping[str, Any] | None = None,
) -> Any:
    """The policy of a run directory, whatever algorithm trained it, acting on ``device``
    (``"cpu"``, ``"cuda"``, ``"auto"``: :func:`mcgd_agent.base.device.resolve_device`), with
    ``acting`` replacing fields of how it acts (the config class's ``ACTING_FIELDS``).

    Raises:
        ValueError: ``device`` is CUDA where torch finds none (checked before reading the run).
    """
    from mcgd_agent.base.checkpoint import load_checkpoint, rebuilding_from
    from mcgd_agent.base.device import resolve_device

    device = resolve_device(device)
    checkpoint = load_checkpoint(directory)
    with rebuilding_from(directory):
        policy_class = algorithm(checkpoint["algo"]).policy_class
    return policy_class.load(
        directory, seed=seed, device=device, acting=acting, checkpoint=checkpoint
    )


def _import(dotted: str) -> type:
    module, name = dotted.split(":")
    return getattr(importlib.import_module(module), name)
