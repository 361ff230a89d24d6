"""Actions a test steps with when what the agents do does not matter."""

from __future__ import annotations

import numpy as np


def zero_actions(env) -> dict[str, np.ndarray]:
    """A zero action for every current agent of the PettingZoo parallel ``env``."""
    return {agent: np.zeros(env.action_space(agent).shape, np.float32) for agent in env.agents}
