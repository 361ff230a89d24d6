"""The seeded generator every single-world environment of the suite draws from."""

from __future__ import annotations

import numpy as np
from gymnasium.utils import seeding


class SeededGenerator:
    """Mixin giving an environment ``np_random``: the generator of its resets (and of shift
    draws), reseeded by ``reset(seed=...)`` exactly as Gymnasium seeds its environments."""

    _np_random: np.random.Generator | None = None

    @property
    def np_random(self) -> np.random.Generator:
        """The generator, seeded by the last ``reset(seed)`` (unseeded before any)."""
        if self._np_random is None:
            self._np_random, _ = seeding.np_random()
        return self._np_random

    def _reseed(self, seed: int | None) -> None:
        """Reseeds :attr:`np_random` when ``seed`` is given (a ``reset(seed)`` argument)."""
        if seed is not None:
            self._np_random, _ = seeding.np_random(seed)
