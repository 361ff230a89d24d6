"""The PettingZoo parallel environment of a multi-agent MuJoCo task: a thin adapter over one world.

Each task module (``halfcheetah_2x3_v0`` ...) subclasses :class:`MaMuJoCoParallelEnv` with its
:class:`~mcgd_envs.mamujoco.tasks.Task`. Observations are ``float64`` like MaMuJoCo's.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from mcgd_envs.actions import write_agent_actions
from mcgd_envs.episode_length import check_max_cycles
from mcgd_envs.human_window import HumanWindow
from mcgd_envs.mamujoco.rendering import TrackingRenderer
from mcgd_envs.mamujoco.tasks import Task
from mcgd_envs.mamujoco.worlds import MujocoWorlds
from mcgd_envs.seeding import SeededGenerator

MAX_EPISODE_STEPS = 1000  # MaMuJoCo's time limit (Gymnasium's TimeLimit of the v5 tasks)
_WORLD = np.array([0])


class MaMuJoCoParallelEnv(SeededGenerator, ParallelEnv):
    """A MaMuJoCo task with PettingZoo's parallel API, observations and rewards as ``mamujoco_v1``.

    Args:
        render_mode: ``None``, ``"human"`` (a window shows the pictures after every reset and
            step, :mod:`mcgd_envs.human_window`) or ``"rgb_array"``.
        width, height: size of rendered pictures, pixels.
        max_cycles: steps after which an episode is truncated (MaMuJoCo's 1000 by default).

    Attributes:
        task: the task (set by each task's subclass).
        possible_agents, agents: agent names; ``agents`` is empty once the episode ended.
        state_space: ``Box(-inf, inf, (state_dim,), float64)``, the space of :meth:`state`.
    """

    task: Task
    metadata = {
        "render_modes": ["human", "rgb_array"],
        "render_fps": 20,
        "is_parallelizable": True,
    }

    def __init__(
        self,
        render_mode: str | None = None,
        width: int = 480,
        height: int = 480,
        max_cycles: int = MAX_EPISODE_STEPS,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode {render_mode!r} is not supported; use None or one of "
                f"{self.metadata['render_modes']}."
            )
        self.render_mode = render_mode
        self.max_cycles = check_max_cycles(max_cycles)
        self._window = (
            HumanWindow(self.task.name, self.metadata["render_fps"])
            if render_mode == "human"
            else None
        )
        self._render_size = (width, height)
        self._renderer: TrackingRenderer | None = None
        self._worlds = MujocoWorlds(self.task, 1)
        maps = self._worlds.maps
        self.possible_agents = list(self.task.agents)
        self.agents: list[str] = []
        self._act_dim = maps.actuators.shape[1]
        self._physics = self._worlds.physics[0]
        self._observation_index = list(zip(self.possible_agents, maps.observation))
        obs_dim = maps.observation.shape[1]
        self.observation_spaces = {
            agent: spaces.Box(-np.inf, np.inf, (obs_dim,), np.float64)
            for agent in self.possible_agents
        }
        self.action_spaces = {
            agent: spaces.Box(-1.0, 1.0, (self._act_dim,), np.float32)
            for agent in self.possible_agents
        }
        self.state_space = spaces.Box(-np.inf, np.inf, (len(maps.state),), np.float64)
        self._steps = 0
        self._reset_once = False
        self._refresh_info()

    def __getstate__(self) -> dict:
        """The state without the view of the world's physics row and the renderer
        (:mod:`mcgd_envs.copying`); a copy renders with a renderer of its own."""
        dropped = ("_physics", "_renderer")
        return {name: value for name, value in self.__dict__.items() if name not in dropped}

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._renderer = None
        self._physics = self._worlds.physics[0]

    @property
    def model(self):
        """The world's ``mujoco.MjModel`` (change attributes through :meth:`set_attributes`)."""
        return self._worlds.models[0]

    @property
    def data(self):
        """The world's ``mujoco.MjData``."""
        return self._worlds.datas[0]

    @property
    def agent_actuators(self) -> np.ndarray:
        """``int (N, act_dim)``: the actuator (index into ``data.ctrl``) of each action entry."""
        return self._worlds.maps.actuators.copy()

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[agent]

    def reset(self, seed: int | None = None, options: dict | None = None):
        """Starts an episode; ``seed`` reseeds :attr:`np_random` (same seed, same episode)."""
        self._reseed(seed)
        self._worlds.reset(_WORLD, [self.np_random])
        self._refresh_info()  # the reset restored the standard attributes
        self._steps = 0
        self._reset_once = True
        self.agents = self.possible_agents[:]
        if self._window is not None:
            self.render()
        return self._observations(), dict.fromkeys(self.agents, self._info)

    def step(self, actions: dict[str, np.ndarray]):
        """Applies every agent's action (``float32 (act_dim,)`` in ``[-1, 1]``) for 5 physics steps.

        Out-of-range values are clipped.

        Raises:
            InvalidActionError: for a missing or unknown agent, a wrong shape, a value that is
                not a real number, or a non-finite value.
            RuntimeError: when no episode is running.
        """
        agents = self.agents
        if not agents:
            raise RuntimeError(
                "step() needs a running episode: call reset() first (episodes end after "
                f"termination or {self.max_cycles} steps)."
            )
        worlds = self._worlds
        write_agent_actions(
            actions, self.possible_agents, self._act_dim, worlds.first_ctrl, worlds.agent_ctrl_slots
        )
        reward, ended = worlds.step_one()
        self._steps += 1
        truncated = self._steps >= self.max_cycles
        result = (
            self._observations(),
            dict.fromkeys(agents, reward),
            dict.fromkeys(agents, ended),
            dict.fromkeys(agents, truncated),
            dict.fromkeys(agents, self._info),
        )
        if ended or truncated:
            self.agents = []
        if self._window is not None:
            self.render()
        return result

    def state(self) -> np.ndarray:
        """The global state, ``float64 (state_dim,)``: Gymnasium's single-agent observation."""
        if not self._reset_once:
            raise RuntimeError("state() needs reset() first.")
        return self._physics[self._worlds.maps.state]

    @property
    def attributes(self) -> dict[str, np.ndarray]:
        """The multipliers in force: ``power float64 (N,)``, ``joint_power float64 (N,
        act_dim)``, ``density float64 ()``, ``friction float64 ()`` (1.0 is the standard
        model)."""
        return {name: value.copy() for name, value in self._info["attributes"].items()}

    @property
    def agent_joints(self) -> dict[str, tuple[str, ...]]:
        """Per agent, the MuJoCo names of its joints, in the order of its action entries."""
        return dict(zip(self.possible_agents, self._worlds.agent_joint_names))

    def set_attributes(
        self,
        *,
        power: np.ndarray | None = None,
        joint_power: np.ndarray | None = None,
        density: float | None = None,
        friction: float | None = None,
    ) -> None:
        """Sets any subset of the multipliers (see :mod:`mcgd_envs.mamujoco.attributes`).

        Args:
            power: ``(N,)``, per agent, scales that agent's actuator gears; ``>= 0``.
            joint_power: ``(N, act_dim)``, per joint, scales its actuator's gear on top of
                its agent's power; ``>= 0`` (0: the joint stopped acting).
            density: scales every body's mass and inertia; ``> 0``.
            friction: scales the sliding friction of every geom, the floor included; ``>= 0``.
        """
        agents = len(self.possible_agents)
        given = dict(power=power, joint_power=joint_power, density=density, friction=friction)
        shapes = {
            "power": ((agents,), "one multiplier per agent"),
            "joint_power": ((agents, self._act_dim), "one multiplier per joint of every agent"),
            "density": ((), "a scalar"),
            "friction": ((), "a scalar"),
        }
        values = {}
        for name, value in given.items():
            if value is None:
                continue
            array = np.asarray(value, dtype=np.float64)
            shape, meaning = shapes[name]
            if array.shape != shape:
                raise ValueError(f"{name} must have shape {shape} ({meaning}), got {array.shape}.")
            values[name] = array[None]
        self._worlds.set_attributes(_WORLD, **values)
        self._refresh_info()

    def render(self) -> np.ndarray | None:
        """An RGB picture ``uint8 (height, width, 3)`` for ``"rgb_array"``; ``None`` for
        ``"human"``, which shows it in the window (the env does so after every reset and
        step)."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "render() was called without a render mode; create the environment with "
                "render_mode='rgb_array'."
            )
            return None
        if self._renderer is None:
            self._renderer = TrackingRenderer(self.model, *self._render_size)
        picture = self._renderer.render(self.data)
        if self._window is None:
            return picture
        self._window.show(picture)
        return None

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._window is not None:
            self._window.close()
        self._worlds.close()

    def _observations(self) -> dict[str, np.ndarray]:
        """Each agent's observation, ``float64 (obs_dim,)``, a new array per agent."""
        physics = self._physics
        return {agent: physics[index] for agent, index in self._observation_index}

    def _refresh_info(self) -> None:
        """Rebuilds the per-agent info, shared by all agents and steps until attributes change."""
        snapshot = self._worlds.attributes.snapshot
        attributes = {
            "power": snapshot["power"][0],
            "joint_power": snapshot["joint_power"][0],
            "density": snapshot["density"][0:1].reshape(()),
            "friction": snapshot["friction"][0:1].reshape(()),
        }
        self._info: dict[str, Any] = {"attributes": attributes}
