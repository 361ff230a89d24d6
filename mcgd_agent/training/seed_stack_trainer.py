"""Seeds of one method on one dataset trained as one stack, each writing its ordinary run.

``SeedStackTrainer`` takes one :class:`~mcgd_agent.training.trainer.Trainer` per seed (new, or
resumed from its run directory) and trains their learners as one
(:func:`mcgd_agent.base.seed_stack.stack_learners`): every step stacks each seed's own batch,
runs one update of the stack and hands each seed its losses. Before an evaluation and a
checkpoint the stack's state is copied back into each seed's learner, so every run directory
holds what a run of that seed alone writes (config, checkpoint, progress, timing) and loads,
evaluates and resumes like one; a seed's numbers equal its run alone up to float rounding.

On the command line: ``mcgd train --dataset D --algo A --seeds 0-4 --out OUT`` writes
``OUT/seed-0`` ... ``OUT/seed-4``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import torch

from mcgd_agent.base.seed_stack import (
    stack_learners,
    stack_values,
    unstack_learners,
    value_of_seed,
)
from mcgd_agent.training.trainer import Trainer, train_together


class SeedStackTrainer:
    """Trains ``trainers``' runs as one stack.

    Args:
        trainers: at least two, one per seed: one algorithm, algorithm config, dataset and
            device, one training config but for the seed, all at one step.

    Raises:
        ValueError: the runs differ in anything but their seeds, or stand at different steps.
    """

    def __init__(self, trainers: Sequence[Trainer]) -> None:
        trainers = list(trainers)
        if len(trainers) < 2:
            raise ValueError(f"a stack trains at least 2 seeds, got {len(trainers)}.")
        first = trainers[0]
        for trainer in trainers[1:]:
            differing = _differences(first, trainer)
            if differing:
                raise ValueError(
                    f"'{first.run_dir}' and '{trainer.run_dir}' differ in {', '.join(differing)}; "
                    "a stack trains seeds of one method, config and dataset at one step."
                )
        seeds = [trainer.train_config.seed for trainer in trainers]
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"the seeds of a stack must differ, got {seeds}.")
        self.trainers = trainers
        self.learner = stack_learners([trainer.learner for trainer in trainers])

    @property
    def step(self) -> int:
        """The step every seed stands at."""
        return self.trainers[0].step

    @property
    def stop_signal(self) -> int | None:
        """The signal (SIGINT or SIGTERM) that stopped the last :meth:`train` early, if any."""
        return self.trainers[0].stop_signal

    def train(self, progress: bool = True) -> bool:
        """Trains every seed up to ``train_config.steps``; writes each seed's checkpoint at the
        end.

        Returns:
            ``True`` if they reached the step count, ``False`` if Ctrl-C or SIGTERM stopped
            them first (:attr:`stop_signal` then says which).
        """
        return train_together(self.trainers, self._update, self._settle, progress)

    def _update(self) -> list[Mapping[str, torch.Tensor]]:
        losses = self.learner.update(stack_values([trainer.batch() for trainer in self.trainers]))
        return [value_of_seed(losses, index) for index in range(len(self.trainers))]

    def _settle(self) -> None:
        unstack_learners(self.learner, [trainer.learner for trainer in self.trainers])


def _differences(first: Trainer, other: Trainer) -> list[str]:
    """What, besides the seed, keeps ``first`` and ``other`` out of one stack."""
    checks: dict[str, tuple[Any, Any]] = {
        "algorithm": (first.algo, other.algo),
        "algorithm config": (first.algo_config, other.algo_config),
        "dataset": (first.fingerprint, other.fingerprint),
        "device": (first.device, other.device),
        "step": (first.step, other.step),
    }
    own, theirs = first.train_config, other.train_config
    checks |= {
        f"training config ({name})": (getattr(own, name), getattr(theirs, name))
        for name in own.__dataclass_fields__
        if name != "seed"
    }
    return [name for name, (mine, yours) in checks.items() if mine != yours]
