"""The Gymnasium (centralised) view of a multi-agent task: what ``gymnasium.make(id)`` returns.

* observation: ``Dict`` keyed by agent name, each that agent's observation;
* action: one ``Box(-1, 1, (N * act_dim,), float32)``, the agents' actions concatenated in
  ``possible_agents`` order;
* reward: the team reward, the mean of the agents' rewards (in Tag and World every predator gets
  the same reward, so this equals predator 0's; in MuJoCo the reward is shared);
* terminated: any agent terminated (agents of these tasks end together); truncated: the episode
  hit its time limit and did not terminate;
* info: ``{"agents": per-agent infos, "rewards": per-agent rewards, "state": global state}``,
  one structure at reset and after every step, so recorders that stack infos (Minari's
  ``DataCollector(record_infos=True)``) take them: reset infos hold ``rewards`` of 0.0 and the
  per-agent infos that only steps report at their reset value (``prey_reward`` 0.0 in Tag and
  World, :attr:`~mcgd_envs.mpe.parallel.MPEParallelEnv.step_info_defaults`). The per-agent
  infos follow ``info_format`` (:mod:`mcgd_envs.info_formats`): ``gymnasium.make(id,
  info_format="flat")`` gives them as flat dicts of numpy arrays.

As Gymnasium asks, every call returns fresh objects: observations and infos are copies, so data
a user keeps is never changed by a later step.
"""

from __future__ import annotations

import copy
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from mcgd_envs.actions import InvalidActionError
from mcgd_envs.info_formats import step_info_defaults
from mcgd_envs.registry import make_parallel


class JointEnv(gymnasium.Env):
    """One Gymnasium env driving every agent of a PettingZoo parallel env.

    >>> import gymnasium, mcgd_envs
    >>> env = gymnasium.make("mcgd/Spread-v0")
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 10}

    def __init__(self, env_id: str, render_mode: str | None = None, **kwargs: Any):
        self.parallel = make_parallel(env_id, render_mode=render_mode, **kwargs)
        self.render_mode = render_mode
        self.metadata = {**self.metadata, **self.parallel.metadata}
        self.agent_names = list(self.parallel.possible_agents)
        self.observation_space = spaces.Dict(
            {name: self.parallel.observation_space(name) for name in self.agent_names}
        )
        agent_spaces = [self.parallel.action_space(name) for name in self.agent_names]
        self._slices, start = [], 0
        for agent_space in agent_spaces:
            self._slices.append(slice(start, start + agent_space.shape[0]))
            start += agent_space.shape[0]
        self.action_space = spaces.Box(
            low=np.concatenate([s.low for s in agent_spaces]),
            high=np.concatenate([s.high for s in agent_spaces]),
            dtype=np.float32,
        )

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        observations, infos = self.parallel.reset(seed=seed, options=options)
        step_only = step_info_defaults(self.parallel)
        info = {
            "agents": {agent: {**step_only, **info} for agent, info in infos.items()},
            "rewards": dict.fromkeys(self.agent_names, 0.0),
            "state": self.parallel.state(),
        }
        return _fresh(observations), copy.deepcopy(info)

    def step(self, action: np.ndarray):
        joint = np.asarray(action)
        if joint.shape != self.action_space.shape:
            raise InvalidActionError(
                f"joint action has shape {joint.shape}, expected {self.action_space.shape}: "
                f"the actions of {self.agent_names} concatenated in that order."
            )
        actions = {name: joint[part] for name, part in zip(self.agent_names, self._slices)}
        observations, rewards, terminations, truncations, infos = self.parallel.step(actions)
        terminated = any(terminations.values())
        truncated = any(truncations.values()) and not terminated
        reward = float(np.mean(list(rewards.values())))
        info = {"agents": infos, "rewards": rewards, "state": self.parallel.state()}
        return _fresh(observations), reward, terminated, truncated, copy.deepcopy(info)

    def render(self):
        return self.parallel.render()

    def close(self):
        self.parallel.close()


def _fresh(observations: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    return {name: np.array(value) for name, value in observations.items()}
