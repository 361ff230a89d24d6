"""What a BenchMARL task of the suite can set: episode length and shift."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass
class McgdTaskConfig:
    """The configuration of one suite task in BenchMARL (``task.config`` holds it as a dict).

    Attributes:
        max_cycles: steps after which an episode is truncated; ``None`` keeps the id's default
            (25 in MPE, 1000 in MuJoCo). BenchMARL's evaluation rollouts run this many steps.
        shift: ``None`` (unshifted), ``"attribute"`` or ``"dropout"``: the world of
            ``mcgd/<Task>-AttributeShift-v0`` / ``mcgd/<Task>-Dropout-v0``.
        shift_options: keyword arguments of the shift, as ``mcgd_envs.make_parallel`` takes
            them (e.g. ``{"dropout_step": [5, 15]}``); needs ``shift``.
    """

    max_cycles: int | None = None
    shift: str | None = None
    shift_options: dict[str, Any] | None = None

    def make_parallel_kwargs(self) -> dict[str, Any]:
        """The keyword arguments of ``mcgd_envs.make_parallel`` this config sets (unset ones are
        left to the id's defaults)."""
        return {name: value for name, value in vars(self).items() if value is not None}
