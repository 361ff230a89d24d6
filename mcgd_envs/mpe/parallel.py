"""The PettingZoo face of an MPE task: a thin parallel-API adapter over a batch of one world.

Conventions shared by every task (``spread_v0``, ``tag_v0``, ``world_v0``):

* agents: the learning agents only (Tag and World's prey is part of the environment);
* action of every agent: ``Box(-1, 1, (2,), float32)``, the force direction and strength;
  out-of-range values are clipped; wrong shapes, NaN, values that are not real numbers and a
  dict that misses an agent raise :class:`mcgd_envs.actions.InvalidActionError`;
* observation: ``Box(-inf, inf, (obs_dim,), float32)``; state: the learners' observations
  concatenated in ``possible_agents`` order;
* episodes never terminate; they are truncated after ``max_cycles`` steps (25, as OMAR's runner);
* ``infos[agent]["attributes"]`` holds the attributes in force (``{"speed": float64 (N,)}``),
  one dict shared by all agents; Tag and World add ``infos[agent]["prey_reward"]`` after steps;
* ``render_mode="rgb_array"`` gives ``(400, 400, 3)`` uint8 pictures drawn with numpy;
  ``render_mode="human"`` shows them in a window after every reset and step
  (:mod:`mcgd_envs.human_window`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv, ParallelEnv
from pettingzoo.utils.conversions import parallel_to_aec

from mcgd_envs.actions import stack_agent_actions
from mcgd_envs.episode_length import check_max_cycles
from mcgd_envs.human_window import HumanWindow
from mcgd_envs.mpe.render import draw_arena
from mcgd_envs.mpe.scenario import Scenario
from mcgd_envs.mpe.worlds import WorldBatch, check_speed_range, check_speeds
from mcgd_envs.seeding import SeededGenerator

ACT_DIM = 2
DEFAULT_MAX_CYCLES = 25
DEFAULT_SPEED_RANGE = (0.8, 1.0)


def task_metadata(name: str) -> dict[str, Any]:
    """The PettingZoo metadata dict of the task called ``name`` (e.g. ``"spread_v0"``)."""
    return {
        "name": name,
        "render_modes": ["human", "rgb_array"],
        "is_parallelizable": True,
        "render_fps": 10,
    }


def observation_box(dim: int) -> spaces.Box:
    """The ``Box(-inf, inf, (dim,), float32)`` of observations and states."""
    return spaces.Box(-np.inf, np.inf, (dim,), np.float32)


def action_box() -> spaces.Box:
    """Every agent's ``Box(-1, 1, (2,), float32)``."""
    return spaces.Box(-1.0, 1.0, (ACT_DIM,), np.float32)


class MPEParallelEnv(SeededGenerator, ParallelEnv):
    """An MPE task through PettingZoo's parallel API (see the module docstring).

    Args:
        scenario: the task.
        max_cycles: steps per episode.
        speed_range: bounds of the per-episode speed draw of every learning agent.
        render_mode: ``None``, ``"human"`` or ``"rgb_array"``.
    """

    metadata: dict[str, Any] = task_metadata("mpe")

    def __init__(
        self,
        scenario: Scenario,
        max_cycles: int = DEFAULT_MAX_CYCLES,
        speed_range: Sequence[float] = DEFAULT_SPEED_RANGE,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode {render_mode!r} is not supported; use None or one of "
                f"{self.metadata['render_modes']}."
            )
        self.scenario = scenario
        self.max_cycles = check_max_cycles(max_cycles)
        self.render_mode = render_mode
        self._window = (
            HumanWindow(self.metadata["name"], self.metadata["render_fps"])
            if render_mode == "human"
            else None
        )
        self.possible_agents = list(scenario.learner_names)
        self.agents: list[str] = []
        self.observation_spaces = {
            a: observation_box(scenario.obs_dim) for a in self.possible_agents
        }
        self.action_spaces = {a: action_box() for a in self.possible_agents}
        self.state_space = observation_box(scenario.num_learners * scenario.obs_dim)
        self._worlds = WorldBatch(scenario, 1, check_speed_range(speed_range))
        self._cycles = 0
        self._obs = np.zeros((1, scenario.num_learners, scenario.obs_dim), np.float32)
        self._info = self._attribute_info()

    def observation_space(self, agent: str) -> spaces.Box:
        return self.observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self.action_spaces[agent]

    @property
    def attributes(self) -> dict[str, np.ndarray]:
        """``{"speed": float64 (N,)}``: the learners' speed multipliers in force."""
        return {"speed": self._worlds.speed[0].copy()}

    @property
    def step_info_defaults(self) -> dict[str, float]:
        """The numeric per-agent infos that steps add and resets lack, with the value they
        take at reset where a layout needs them there (``info_format="flat"``, the joint
        view): ``{"prey_reward": 0.0}`` in Tag and World, else empty."""
        return {} if self.scenario.prey_policy is None else {"prey_reward": 0.0}

    def set_attributes(self, speed: np.ndarray) -> None:
        """Sets the learners' speed multipliers (``(N,)``, finite, >= 0) from the next step on."""
        values = check_speeds(speed, (self.scenario.num_learners,))
        self._worlds.set_speed(np.array([0]), values[None])
        self._info = self._attribute_info()

    @property
    def entity_positions(self) -> np.ndarray:
        """float64 ``(E, 2)``: every entity's centre, arena units, in ``scenario.bodies``
        order (learners, then scripted agents, then landmarks)."""
        return self._worlds.positions[0].copy()

    def _attribute_info(self) -> dict[str, Any]:
        return {"attributes": self.attributes}

    def reset(
        self, seed: int | None = None, options: dict | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        """Starts an episode; ``options`` is accepted and unused."""
        self._reseed(seed)
        self._worlds.reset_worlds([0], [self.np_random])
        self._cycles = 0
        self.agents = self.possible_agents[:]
        self._obs = self._worlds.observe()
        self._info = self._attribute_info()
        if self._window is not None:
            self.render()
        return dict(zip(self.agents, self._obs[0])), dict.fromkeys(self.agents, self._info)

    def step(self, actions: dict[str, np.ndarray]):
        if not self.agents:
            raise RuntimeError("the episode is over (or never started); call reset() first.")
        names = self.agents
        batch = stack_agent_actions(actions, names, ACT_DIM)
        rewards, prey_reward = self._worlds.step(batch[None])
        self._obs = self._worlds.observe()
        self._cycles += 1
        truncated = self._cycles >= self.max_cycles
        info = self._info
        if prey_reward is not None:
            info = {**info, "prey_reward": float(prey_reward[0])}
        result = (
            dict(zip(names, self._obs[0])),
            dict(zip(names, rewards[0].tolist())),
            dict.fromkeys(names, False),
            dict.fromkeys(names, truncated),
            dict.fromkeys(names, info),
        )
        if truncated:
            self.agents = []
        if self._window is not None:
            self.render()
        return result

    def state(self) -> np.ndarray:
        """float32 ``(N * obs_dim,)``: the learners' current observations, concatenated."""
        return self._obs.reshape(-1)

    def render(self) -> np.ndarray | None:
        """The picture, ``uint8 (400, 400, 3)``, for ``"rgb_array"``; ``None`` for
        ``"human"``, which shows it in the window (the env does so after every reset and
        step)."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "render() called without a render_mode; pass render_mode='rgb_array'."
            )
            return None
        bodies = self.scenario.bodies
        picture = draw_arena(
            self._worlds.positions[0], bodies.sizes, self.scenario.colors, bodies.num_agents
        )
        if self._window is None:
            return picture
        self._window.show(picture)
        return None

    def close(self) -> None:
        """Closes the ``"human"`` window, if one is open."""
        if self._window is not None:
            self._window.close()


def pettingzoo_constructors(
    raw_env: type[MPEParallelEnv],
) -> tuple[Callable[..., AECEnv], Callable[..., MPEParallelEnv]]:
    """The module-level ``env(**kwargs)`` (AEC, order-enforced) and ``parallel_env(**kwargs)``
    of a task whose parallel class is ``raw_env``; both take ``shift=`` and ``shift_options=``
    as the registered ids do (:mod:`mcgd_envs.wrappers.task_keywords`)."""

    def env(**kwargs: Any) -> AECEnv:
        """The task through PettingZoo's AEC API (``parallel_to_aec`` of the parallel env)."""
        return parallel_to_aec(parallel_env(**kwargs))

    from mcgd_envs.wrappers.task_keywords import parallel_constructor

    parallel_env = parallel_constructor(raw_env)
    return env, parallel_env
