"""B worlds of an MPE task stepped with arrays: the :class:`mcgd_envs.vector.VectorEnv` of MPE.

World ``b`` draws from its own generator ``np_random[b]``, seeded with ``seed + b``; it follows
exactly the trajectory of the PettingZoo env reset with ``seed + b`` under the same actions,
including later episodes (an auto-reset continues the world's generator like ``reset()``
without a seed). Resets loop over the worlds that end (one draw per world); steps are whole-
batch array operations.

``infos`` of a step: ``final_obs`` float32 ``(B, N, obs_dim)`` and ``final_state``
``(B, state_dim)`` (the last observation / state of the episodes that ended this step; on a
step where no world ended they are the returned observations themselves), ``attributes``
(``{"speed": float64 (B, N)}`` in force for the next step, i.e. after any auto-reset), and for
Tag and World ``prey_reward`` float32 ``(B,)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from gymnasium.utils import seeding

from mcgd_envs.actions import check_batch_actions
from mcgd_envs.copying import WritableWhenUnpickled
from mcgd_envs.episode_length import check_max_cycles
from mcgd_envs.mpe.parallel import (
    ACT_DIM,
    DEFAULT_MAX_CYCLES,
    DEFAULT_SPEED_RANGE,
    action_box,
    observation_box,
)
from mcgd_envs.mpe.scenario import Scenario
from mcgd_envs.mpe.worlds import WorldBatch, check_speed_range, check_speeds
from mcgd_envs.sizes import MPE_BYTES_PER_WORLD, check_worlds_fit, checked_num_worlds
from mcgd_envs.vector import checked_hold


class MPEVectorEnv(WritableWhenUnpickled):
    """``num_envs`` worlds of ``scenario`` (see the module docstring and
    :class:`mcgd_envs.vector.VectorEnv`).

    Args:
        scenario: the task.
        num_envs: ``B``.
        seed: world ``b`` is seeded with ``seed + b``; ``None`` seeds every world from entropy.
        max_cycles: steps per episode.
        speed_range: bounds of the per-episode speed draw of every learning agent.
    """

    def __init__(
        self,
        scenario: Scenario,
        num_envs: int,
        seed: int | None = None,
        max_cycles: int = DEFAULT_MAX_CYCLES,
        speed_range: Sequence[float] = DEFAULT_SPEED_RANGE,
    ) -> None:
        self.num_envs = checked_num_worlds(num_envs)
        check_worlds_fit(
            self.num_envs, MPE_BYTES_PER_WORLD, type(scenario).__name__.removesuffix("Scenario")
        )
        self.scenario = scenario
        self.max_cycles = check_max_cycles(max_cycles)
        self.possible_agents = tuple(scenario.learner_names)
        self.obs_dim = scenario.obs_dim
        self.act_dim = ACT_DIM
        self.state_dim = scenario.num_learners * scenario.obs_dim
        self.single_observation_space = observation_box(self.obs_dim)
        self.single_action_space = action_box()
        self.np_random = self._generators(seed)
        self._worlds = WorldBatch(scenario, self.num_envs, check_speed_range(speed_range))
        self._elapsed = np.zeros(self.num_envs, dtype=np.int64)
        self._obs: np.ndarray | None = None
        self._attributes = self.attributes

    def _generators(self, seed: int | None) -> list[np.random.Generator]:
        return [
            seeding.np_random(None if seed is None else seed + world)[0]
            for world in range(self.num_envs)
        ]

    @property
    def attributes(self) -> dict[str, np.ndarray]:
        """``{"speed": float64 (B, N)}``: the learners' speed multipliers in force."""
        return {"speed": self._worlds.speed.copy()}

    def set_attributes(self, worlds: np.ndarray, **values: np.ndarray) -> None:
        """Sets ``speed`` (``(W, N)``) of the worlds ``worlds`` (int ``(W,)``), from the next
        step on."""
        unknown = set(values) - {"speed"}
        if unknown or "speed" not in values:
            raise ValueError(
                f"MPE worlds have one attribute, 'speed'; got {sorted(values)}. "
                "Call set_attributes(worlds, speed=array of shape (W, N))."
            )
        indices = np.asarray(worlds)
        if indices.ndim != 1 or not np.issubdtype(indices.dtype, np.integer):
            raise ValueError(f"worlds must be a 1-D integer array, got {worlds!r}.")
        if ((indices < 0) | (indices >= self.num_envs)).any():
            raise ValueError(f"worlds must lie in [0, {self.num_envs}), got {indices}.")
        speed = check_speeds(values["speed"], (len(indices), len(self.possible_agents)))
        self._worlds.set_speed(indices, speed)
        self._attributes = self.attributes

    def reset(self, seed: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts a new episode in every world; ``seed`` re-seeds world ``b`` with ``seed + b``."""
        if seed is not None:
            self.np_random = self._generators(seed)
        self._worlds.reset_worlds(range(self.num_envs), self.np_random)
        self._elapsed[:] = 0
        self._obs = self._worlds.observe()
        self._attributes = self.attributes
        return self._obs, {"attributes": self._attributes}

    def step(
        self, actions: np.ndarray, hold: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """:meth:`mcgd_envs.vector.VectorEnv.step` (``hold``: worlds that stay this step)."""
        if self._obs is None:
            raise RuntimeError("call reset() before step().")
        batch = check_batch_actions(actions, (self.num_envs, len(self.possible_agents), ACT_DIM))
        held = checked_hold(hold, self.num_envs)
        holding = held.any()
        kept = self._worlds.kinematics[..., held].copy() if holding else None
        rewards, prey_reward = self._worlds.step(batch)
        if holding:  # the step moved every world: put the held ones back
            self._worlds.kinematics[..., held] = kept
            rewards[held] = 0.0
            if prey_reward is not None:
                prey_reward[held] = 0.0
        final_obs = obs = self._worlds.observe()
        self._elapsed += ~held
        truncated = self._elapsed >= self.max_cycles
        if truncated.any():
            ended = np.flatnonzero(truncated)
            self._worlds.reset_worlds(ended, [self.np_random[world] for world in ended])
            self._elapsed[ended] = 0
            obs = self._worlds.observe()
            self._attributes = self.attributes
        self._obs = obs
        infos: dict[str, Any] = {
            "final_obs": final_obs,
            "final_state": final_obs.reshape(self.num_envs, -1),
            "attributes": self._attributes,
        }
        if prey_reward is not None:
            infos["prey_reward"] = prey_reward.astype(np.float32)
        terminated = np.zeros(self.num_envs, dtype=bool)
        return obs, rewards.astype(np.float32), terminated, truncated, infos

    def state(self) -> np.ndarray:
        """float32 ``(B, state_dim)``: every world's learner observations, concatenated."""
        if self._obs is None:
            raise RuntimeError("call reset() before state().")
        return self._obs.reshape(self.num_envs, -1)

    def close(self) -> None:
        """Nothing to release."""
