"""Range checks of config dataclasses: one line naming the field, what it must be and what it
was, raised from ``__post_init__`` so that a config is never built with a value out of range."""

from __future__ import annotations

from typing import Any


def require(condition: bool, name: str, value: Any, wanted: str) -> None:
    """Raises ``ValueError("<name> must be <wanted>, got <value>.")`` unless ``condition``."""
    if not condition:
        raise ValueError(f"{name} must be {wanted}, got {value!r}.")


def require_choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    """:func:`require` that ``value`` is one of ``choices``."""
    require(value in choices, name, value, f"one of {list(choices)}")


def check_ranges(config: object, sizes: tuple[str, ...], rates: tuple[str, ...]) -> None:
    """Sizes at least 1, learning rates positive, and ``gamma``, ``tau`` and ``grad_clip`` in
    range where the config has them."""
    for name in sizes:
        require(getattr(config, name) >= 1, name, getattr(config, name), "at least 1")
    for name in rates:
        require(getattr(config, name) > 0, name, getattr(config, name), "positive")
    if hasattr(config, "gamma"):
        require(0 <= config.gamma <= 1, "gamma", config.gamma, "in [0, 1]")
    if hasattr(config, "tau"):
        require(0 < config.tau <= 1, "tau", config.tau, "in (0, 1]")
    if hasattr(config, "grad_clip"):
        require(config.grad_clip >= 0, "grad_clip", config.grad_clip, "0 or more")
