"""The training loop's config (:class:`TrainConfig`), and the flat JSON form in which a run
saves it beside its algorithm's config (``config.json``, and inside every checkpoint);
``--config FILE`` reads the same format, so a finished run's ``config.json`` can start another.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from data_tools.common.config_checks import MAX_THREADS, require


@dataclass(frozen=True)
class TrainConfig:
    """The training loop shared by every algorithm: steps, batches, evaluation, checkpoints."""

    steps: int = 100_000
    """Gradient steps to train for (a resumed run continues up to this count)."""
    seed: int = 0
    """Seed of the batch draws, the diffusion noise, the network initialisation and evaluation."""
    batch_size: int = 256
    """Transitions per gradient step (the paper uses 32; 256 uses the CPU far better)."""
    eval_every: int = 5_000
    """Steps between evaluations in the dataset's environment (0: never)."""
    eval_episodes: int = 10
    """Episodes per evaluation, one per world of a vector env (OMAR evaluates 10)."""
    checkpoint_every: int = 5_000
    """Steps between checkpoints (one is also written at the end and on Ctrl-C)."""
    log_every: int = 100
    """Steps per line of ``progress.jsonl`` (the mean of each loss over those steps)."""
    torch_threads: int = 1
    """CPU threads of torch; one is fastest for networks this small and leaves a core free."""

    def __post_init__(self) -> None:
        require(self.steps >= 0, "steps", self.steps, "0 or more")
        require(self.batch_size >= 1, "batch_size", self.batch_size, "at least 1")
        require(self.eval_every >= 0, "eval_every", self.eval_every, "0 or more")
        require(self.eval_episodes >= 1, "eval_episodes", self.eval_episodes, "at least 1")
        require(self.checkpoint_every >= 1, "checkpoint_every", self.checkpoint_every, ">= 1")
        require(self.log_every >= 1, "log_every", self.log_every, "at least 1")
        require(
            1 <= self.torch_threads <= MAX_THREADS,
            "torch_threads",
            self.torch_threads,
            f"in 1..{MAX_THREADS}",
        )


def flat_config(*configs: Any, **extra: Any) -> dict[str, Any]:
    """The fields of ``configs`` (and ``extra``) as one flat dict, the ``config.json`` format."""
    values: dict[str, Any] = dict(extra)
    for config in configs:
        values.update(dataclasses.asdict(config))
    return values


def split_config(values: Mapping[str, Any], *config_classes: type) -> list[dict[str, Any]]:
    """Splits a flat dict into one dict of fields per class in ``config_classes``.

    Raises:
        ValueError: a key belongs to none of the classes.
    """
    owned = [{field.name for field in dataclasses.fields(cls)} for cls in config_classes]
    known = set().union(*owned)
    unknown = sorted(set(values) - known)
    if unknown:
        raise ValueError(f"unknown config field(s) {unknown}; the fields are {sorted(known)}.")
    return [{key: values[key] for key in names if key in values} for names in owned]
