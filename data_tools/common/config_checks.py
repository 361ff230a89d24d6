"""Range checks of config dataclasses: one line naming the field, what it must be and what it
was, raised from ``__post_init__`` so that a config is never built with a value out of range.

Every float of a config is finite (a learning rate of ``Infinity`` would train NaN weights and
exit 0), and the sizes that allocate memory or threads have upper bounds the machine can run
with: :data:`MAX_WIDTH` for network widths, :data:`MAX_THREADS` for torch's CPU threads.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

MAX_WIDTH = 16_384
"""The widest hidden layer a config may ask for (a 16,384-square float32 layer is 1 GiB)."""
MAX_THREADS = 256
"""The most CPU threads a config may give torch (more crash its thread pool)."""


def require(condition: bool, name: str, value: Any, wanted: str) -> None:
    """Raises ``ValueError("<name> must be <wanted>, got <value>.")`` unless ``condition``."""
    if not condition:
        raise ValueError(f"{name} must be {wanted}, got {value!r}.")


def require_choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    """:func:`require` that ``value`` is one of ``choices``."""
    require(value in choices, name, value, f"one of {list(choices)}")


def check_finite(config: object) -> None:
    """Every float field of the dataclass ``config`` is finite (not inf or NaN)."""
    for field in dataclasses.fields(config):
        value = getattr(config, field.name)
        if isinstance(value, float):
            require(math.isfinite(value), field.name, value, "a finite number")


def check_ranges(config: object, sizes: tuple[str, ...], rates: tuple[str, ...]) -> None:
    """Every float finite, sizes at least 1 (widths ``*hidden_dim`` at most :data:`MAX_WIDTH`,
    ``torch_threads`` at most :data:`MAX_THREADS`), learning rates positive, and ``gamma``,
    ``tau`` and ``grad_clip`` in range where the config has them."""
    check_finite(config)
    for name in sizes:
        require(getattr(config, name) >= 1, name, getattr(config, name), "at least 1")
        if name.endswith("hidden_dim"):
            width = getattr(config, name)
            require(width <= MAX_WIDTH, name, width, f"at most {MAX_WIDTH:,}")
    if hasattr(config, "torch_threads"):
        threads = config.torch_threads
        require(threads <= MAX_THREADS, "torch_threads", threads, f"at most {MAX_THREADS}")
    for name in rates:
        require(getattr(config, name) > 0, name, getattr(config, name), "positive")
    if hasattr(config, "gamma"):
        require(0 <= config.gamma <= 1, "gamma", config.gamma, "in [0, 1]")
    if hasattr(config, "tau"):
        require(0 < config.tau <= 1, "tau", config.tau, "in (0, 1]")
    if hasattr(config, "grad_clip"):
        require(config.grad_clip >= 0, "grad_clip", config.grad_clip, "0 or more")
