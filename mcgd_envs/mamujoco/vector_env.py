"""``B`` worlds of a multi-agent MuJoCo task behind :class:`mcgd_envs.vector.VectorEnv`.

World ``b`` is seeded with ``seed + b`` and follows exactly the trajectory of the PettingZoo
environment reset with ``seed + b`` under the same actions (same physics, same reset noise,
auto-resets drawing from the world's own generator). Observations, states and rewards are
returned as ``float32`` (the physics runs in ``float64``; the values are the PettingZoo
environment's, rounded once). With ``processes=2`` (the default from ``TWO_PROCESSES_FROM``
worlds) a child process steps the second half of the worlds while this one steps the first, on
two cores, with the same numbers.
"""

from __future__ import annotations

import multiprocessing
import time
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding

from mcgd_envs.actions import check_batch_actions
from mcgd_envs.copying import WritableWhenUnpickled
from mcgd_envs.episode_length import check_max_cycles
from mcgd_envs.mamujoco.models import bytes_per_world
from mcgd_envs.mamujoco.parallel_env import MAX_EPISODE_STEPS
from mcgd_envs.mamujoco.tasks import Task
from mcgd_envs.mamujoco.worlds import MujocoWorlds
from mcgd_envs.sizes import check_worlds_fit, checked_num_worlds
from mcgd_envs.vector import checked_hold

TIGHT_LOOP_SECONDS = 50e-6
"""A caller back in ``step`` this soon after its last return is stepping in a tight loop."""
TWO_PROCESSES_FROM = {"half_cheetah.xml": 32, "ant.xml": 8}
"""Per robot, the worlds from which a second process steps half of them by default: below,
handing the controls over and the physics back costs about what the second core saves. With a
policy run between steps (the child then sleeps between jobs), two processes against one
measured 0.72x / 0.80x / 1.01x at 8 / 16 / 32 HalfCheetah worlds (27 us of physics a world)
and 1.23x / 1.36x / 1.46x for the Ant (165 us)."""


class MaMuJoCoVectorEnv(WritableWhenUnpickled):
    """``num_envs`` worlds of ``task`` stepped with arrays, a :class:`mcgd_envs.vector.VectorEnv`.

    Args:
        task: the task.
        num_envs: number of worlds ``B``.
        seed: world ``b``'s generator is seeded with ``seed + b`` (``None``: unpredictable).
        processes: 1 or 2 processes stepping the worlds; ``None``: 2 from
            ``TWO_PROCESSES_FROM`` worlds on, where the second core pays for the hand-over
            (1 inside a daemonic process, which may not start children).
        max_cycles: steps after which an episode is truncated (MaMuJoCo's 1000 by default).

    >>> import mcgd_envs
    >>> batch = mcgd_envs.vector_env("mcgd/HalfCheetah-2x3-v0", num_envs=16, seed=0)
    >>> obs, infos = batch.reset()
    """

    def __init__(
        self,
        task: Task,
        num_envs: int,
        seed: int | None = None,
        processes: int | None = None,
        max_cycles: int = MAX_EPISODE_STEPS,
    ):
        self.num_envs = checked_num_worlds(num_envs)
        self.max_cycles = check_max_cycles(max_cycles)
        check_worlds_fit(self.num_envs, bytes_per_world(task), task.name)
        if processes is None:  # a daemonic process (a Pool's worker) may not start children
            large = self.num_envs >= TWO_PROCESSES_FROM[task.robot.xml_file]
            processes = 2 if large and not multiprocessing.current_process().daemon else 1
        self._worlds = MujocoWorlds(task, self.num_envs, processes=processes)
        maps = self._worlds.maps
        self.possible_agents = task.agents
        self.obs_dim = maps.observation.shape[1]
        self.act_dim = maps.actuators.shape[1]
        self.state_dim = len(maps.state)
        self.single_observation_space = spaces.Box(-np.inf, np.inf, (self.obs_dim,), np.float32)
        self.single_action_space = spaces.Box(-1.0, 1.0, (self.act_dim,), np.float32)
        self._action_shape = (self.num_envs, len(self.possible_agents), self.act_dim)
        self.np_random = self._generators(seed)
        self._steps = np.zeros(self.num_envs, dtype=np.int64)
        self._returned_at = -np.inf  # when step() last returned (time.perf_counter)
        self._reset_once = False

    @property
    def models(self) -> list:
        """One ``mujoco.MjModel`` per world (change attributes through :meth:`set_attributes`)."""
        return self._worlds.models

    @property
    def attributes(self) -> dict[str, np.ndarray]:
        """``power float64 (B, N)``, ``joint_power float64 (B, N, act_dim)``, ``density
        float64 (B,)``, ``friction float64 (B,)``."""
        return {name: value.copy() for name, value in self._worlds.attributes.snapshot.items()}

    @property
    def agent_joints(self) -> dict[str, tuple[str, ...]]:
        """Per agent, the MuJoCo names of its joints, in the order of its action entries."""
        return dict(zip(self.possible_agents, self._worlds.agent_joint_names))

    def set_attributes(self, worlds: np.ndarray, **values: np.ndarray) -> None:
        """Sets ``power (W, N)``, ``joint_power (W, N, act_dim)``, ``density (W,)`` and/or
        ``friction (W,)`` of ``worlds (W,)``."""
        self._worlds.set_attributes(worlds, **values)

    def reset(self, seed: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets every world; ``seed`` reseeds world ``b`` with ``seed + b``.

        Returns:
            ``obs float32 (B, N, obs_dim)`` and ``{"attributes": ...}``.
        """
        if seed is not None:
            self.np_random = self._generators(seed)
        self._worlds.reset(range(self.num_envs), self.np_random)
        self._steps[:] = 0
        self._reset_once = True
        observations = self._worlds.observations().astype(np.float32)
        return observations, {"attributes": self._worlds.attributes.snapshot}

    def step(self, actions: np.ndarray, hold: np.ndarray | None = None):
        """Steps every world with ``actions (B, N, act_dim)``; ended worlds reset in the same step.
        The worlds of ``hold`` (``bool (B,)``) stay as they are (:meth:`mcgd_envs.vector.
        VectorEnv.step`).

        Returns:
            ``obs float32 (B, N, obs_dim)``, ``rewards float32 (B, N)``, ``terminated bool (B,)``,
            ``truncated bool (B,)`` (the ``max_cycles`` limit), and infos with ``final_obs float32
            (B, N, obs_dim)``, ``final_state float32 (B, state_dim)`` and ``attributes``
            (read-only). Where no world ended, ``final_obs`` may be the ``obs`` array itself.

        Raises:
            InvalidActionError: for a wrong shape or non-finite values.
        """
        # Back within TIGHT_LOOP_SECONDS of the last return: the caller does no work of its own
        # between steps, so the child process may hold the second core for the next one.
        next_step_soon = time.perf_counter() - self._returned_at < TIGHT_LOOP_SECONDS
        if not self._reset_once:
            raise RuntimeError("step() needs reset() first.")
        agent_actions = check_batch_actions(actions, self._action_shape)
        held = checked_hold(hold, self.num_envs)
        moving = ~held if held.any() else None
        team_rewards, terminated = self._worlds.step(agent_actions, next_step_soon, moving)
        team_rewards[held], terminated[held] = 0.0, False
        self._steps += ~held
        truncated = self._steps >= self.max_cycles
        final_obs = self._worlds.observations().astype(np.float32)
        final_state = self._worlds.states().astype(np.float32)
        ended = np.flatnonzero(terminated | truncated)
        obs = final_obs
        if len(ended):
            self._worlds.reset(ended, self.np_random)
            self._steps[ended] = 0
            obs = final_obs.copy()
            obs[ended] = self._worlds.observations()[ended]
        rewards = np.repeat(team_rewards.astype(np.float32)[:, None], len(self.possible_agents), 1)
        infos = {
            "final_obs": final_obs,
            "final_state": final_state,
            "attributes": self._worlds.attributes.snapshot,
        }
        self._returned_at = time.perf_counter()
        return obs, rewards, terminated, truncated, infos

    def state(self) -> np.ndarray:
        """Global states, ``float32 (B, state_dim)``."""
        if not self._reset_once:
            raise RuntimeError("state() needs reset() first.")
        return self._worlds.states().astype(np.float32)

    def close(self) -> None:
        """Ends the child process stepping half of the worlds, if any."""
        self._worlds.close()

    def _generators(self, seed: int | None) -> list[np.random.Generator]:
        seeds = [None if seed is None else seed + world for world in range(self.num_envs)]
        return [seeding.np_random(world_seed)[0] for world_seed in seeds]
