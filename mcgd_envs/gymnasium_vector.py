"""``gymnasium.make_vec(id, num_envs)``: the batched engine as a Gymnasium vector env.

Every id registers :class:`JointVectorEnv` as its ``vector_entry_point``: ``make_vec(id, B)``
(``vectorization_mode=None`` or ``"vector_entry_point"``) steps ``B`` worlds of
:func:`mcgd_envs.vector_env` with whole-batch array operations, behind the spaces of
``gymnasium.make(id)`` (:class:`mcgd_envs.joint_env.JointEnv`), batched:

* observation: ``Dict`` keyed by agent name, each ``(B, obs_dim)`` in the dtype of the joint
  view (``float32`` for MPE; ``float64`` for MuJoCo, whose engine returns the physics' values
  rounded to ``float32`` once);
* action: ``float32 (B, N * act_dim)``, one joint action per world;
* reward: ``float64 (B,)``, every world's team reward (the mean of its agents' rewards);
* terminated, truncated: ``bool (B,)``; truncated only where not terminated, as the joint view;
* autoreset (``autoreset_mode=``, an ``AutoresetMode`` or its value): Gymnasium's default,
  ``AutoresetMode.NEXT_STEP``, which every Gymnasium vector wrapper takes: the step where a
  world's episode ends returns its last observation, and the next step ignores that world's
  action and returns the first observation of its next episode, with reward 0 and neither
  flag set (the engine holds the world for that step). ``AutoresetMode.SAME_STEP`` is the
  engine's own mode, one step fewer per episode: where a world's episode ended, the returned
  observation is already the first one of its next episode, and ``infos["final_obs"]`` /
  ``infos["final_info"]`` hold the end of the finished one;
* infos: Gymnasium's layout (:mod:`mcgd_envs.vector_infos`). By default (``info_format=
  "flat"``) fixed keys of numeric arrays, the same at reset and after every step
  (:class:`~mcgd_envs.vector_infos.FlatVectorInfos`): ``state`` (``float32 (B, state_dim)``),
  ``rewards/<agent>``, ``attributes/<name>``, ``prey_reward`` in Tag and World, and the flat
  ``shift/<key>`` entries; ``info_format="nested"`` gives the engine's own entries
  (``attributes`` and ``rewards`` as dicts, ``shift`` as the readable reports). ``state`` and
  the shift belong to the episode the returned observation belongs to (in next-step mode, the
  ended one on the step it ends); the attributes are those in force in the world for its
  coming step.

``reset(seed=s)`` seeds world ``b`` with ``s + b``, as ``SyncVectorEnv`` seeds its ``b``-th env,
so both give the same episodes. The engine does not render; ``vectorization_mode="sync"``
renders every world.

>>> import gymnasium, mcgd_envs
>>> envs = gymnasium.make_vec("mcgd/Spread-v0", num_envs=64)
>>> observations, infos = envs.reset(seed=0)   # observations["agent_0"]: (64, 18)
>>> same_step = gymnasium.make_vec("mcgd/Spread-v0", 64, autoreset_mode="SameStep")
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from mcgd_envs.actions import InvalidActionError
from mcgd_envs.info_formats import checked_info_format
from mcgd_envs.joint_env import JointEnv
from mcgd_envs.registry import vector_env
from mcgd_envs.vector_infos import FlatVectorInfos, masked, split_final, world_mask


class JointVectorEnv(VectorEnv):
    """``num_envs`` worlds of ``env_id`` through Gymnasium's vector API (see the module docs).

    Args:
        env_id: a registered id, e.g. ``"mcgd/Spread-v0"``.
        num_envs: number of worlds ``B``.
        render_mode: must be ``None``: the engine does not render.
        **kwargs: keyword arguments of :func:`mcgd_envs.vector_env` (``max_cycles``,
            ``shift_options``, ``processes`` ...).

    Attributes:
        engine: the :class:`mcgd_envs.vector.VectorEnv` stepping the worlds.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    @property
    def autoreset_mode(self) -> AutoresetMode:
        """The autoreset mode, as ``metadata["autoreset_mode"]`` says (clients such as
        TorchRL's ``GymWrapper`` read the attribute)."""
        return self.metadata["autoreset_mode"]

    def __init__(
        self,
        env_id: str,
        num_envs: int,
        render_mode: str | None = None,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        info_format: str = "flat",
        **kwargs: Any,
    ):
        mode = checked_autoreset_mode(autoreset_mode)
        flat = checked_info_format(info_format) == "flat"
        self.metadata = {**self.metadata, "autoreset_mode": mode}
        if render_mode is not None:
            raise ValueError(
                f"the batched engine of {env_id!r} does not render (render_mode="
                f"{render_mode!r}); use gymnasium.make_vec(..., vectorization_mode='sync') to "
                "render every world."
            )
        joint = JointEnv(env_id, info_format="flat")
        self.single_observation_space = joint.observation_space
        self.single_action_space = joint.action_space
        layout = joint.parallel.layout  # one world's flat infos
        joint.close()
        self.engine = vector_env(env_id, num_envs, **kwargs)
        self.num_envs = self.engine.num_envs
        self._flat_infos = self._flat_final_infos = None
        if flat:  # the current entries and the ended episodes' ones change at other times
            self._flat_infos = FlatVectorInfos(layout, self.num_envs)
            self._flat_final_infos = FlatVectorInfos(layout, self.num_envs)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._agent_dtypes = [
            (agent, self.single_observation_space[agent].dtype)
            for agent in self.engine.possible_agents
        ]
        self._engine_action_shape = (
            self.num_envs,
            len(self.engine.possible_agents),
            self.engine.act_dim,
        )
        self._every_world = world_mask(np.ones(self.num_envs, dtype=bool))
        self._ended = np.zeros(self.num_envs, dtype=bool)  # next-step mode: to reset next step

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Starts a new episode in every world; ``seed`` seeds world ``b`` with ``seed + b``.

        Raises:
            ValueError: for a list of seeds or for ``options`` (the engine takes neither).
        """
        if seed is not None:
            if not isinstance(seed, int | np.integer):
                raise ValueError(
                    f"reset takes one int seed (world b is seeded with seed + b), got {seed!r}."
                )
            seed = int(seed)
        if options:
            raise ValueError(f"reset takes no options (every world is reset), got {options!r}.")
        super().reset(seed=seed)
        self._ended[:] = False
        observations, engine_infos = self.engine.reset(seed=seed)
        entries = {"state": self.engine.state(), **engine_infos}
        infos = masked(self._laid_out(entries), self._every_world)
        return self._joint_observations(observations), infos

    def step(
        self, actions: np.ndarray
    ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every world with its joint action, ``actions (B, N * act_dim)``.

        Raises:
            InvalidActionError: for actions of another shape, or non-finite values.
        """
        joint_actions = np.asarray(actions)
        if joint_actions.shape != self.action_space.shape:
            raise InvalidActionError(
                f"actions have shape {joint_actions.shape}, expected {self.action_space.shape}: "
                f"per world, the actions of {list(self.engine.possible_agents)} concatenated."
            )
        next_step = self.autoreset_mode is AutoresetMode.NEXT_STEP
        hold = self._ended.copy() if next_step and self._ended.any() else None
        observations, rewards, terminated, truncated, engine_infos = self.engine.step(
            joint_actions.reshape(self._engine_action_shape), hold
        )
        current, final = split_final(engine_infos)
        current = {"state": self.engine.state(), **current}
        ended = terminated | truncated
        if next_step:
            self._ended = ended
            observations = _rows_replaced(observations, final.pop("obs"), ended)
            for name, final_rows in final.items():  # the ended episodes' state and shift
                current[name] = _rows_replaced(current[name], final_rows, ended)
        per_agent = {
            agent: rewards[:, index] for index, (agent, _) in enumerate(self._agent_dtypes)
        }
        entries = {"rewards": per_agent, **current}
        infos = masked(self._laid_out(entries), self._every_world)
        if ended.any() and not next_step:
            last_observations = self._joint_observations(final.pop("obs"))
            final_obs = np.full(self.num_envs, None, dtype=object)
            for world in np.flatnonzero(ended):
                final_obs[world] = {agent: rows[world] for agent, rows in last_observations.items()}
            ended_worlds = world_mask(ended)
            infos["final_obs"], infos["_final_obs"] = final_obs, ended_worlds
            final_info = masked(self._laid_out_final(final), ended_worlds)
            infos["final_info"], infos["_final_info"] = final_info, ended_worlds
        team_rewards = rewards.sum(axis=1, dtype=np.float64) / rewards.shape[1]
        return (
            self._joint_observations(observations),
            team_rewards,
            terminated.copy(),
            truncated & ~terminated,
            infos,
        )

    def _laid_out(self, entries: dict[str, Any]) -> dict[str, Any]:
        """The engine's current ``entries`` in the env's ``info_format``."""
        return entries if self._flat_infos is None else self._flat_infos.entries(entries)

    def _laid_out_final(self, final: dict[str, Any]) -> dict[str, Any]:
        """The ended episodes' entries (``state``, ``shift``) in the env's ``info_format``."""
        if self._flat_final_infos is None:
            return final
        return self._flat_final_infos.ended_entries(final)

    def close_extras(self, **kwargs: Any) -> None:
        """Closes the engine (and the process stepping half of the MuJoCo worlds, if any)."""
        self.engine.close()

    def _joint_observations(self, observations: np.ndarray) -> dict[str, np.ndarray]:
        """Observations ``(B, N, obs_dim)`` as the joint view's dict, agent -> a new array
        ``(B, obs_dim)`` in the joint view's dtype."""
        return {
            agent: observations[:, index].astype(dtype)
            for index, (agent, dtype) in enumerate(self._agent_dtypes)
        }


def checked_autoreset_mode(mode: AutoresetMode | str) -> AutoresetMode:
    """``mode`` as an ``AutoresetMode`` (its value, e.g. ``"SameStep"``, is taken too).

    Raises:
        ValueError: another value, or ``AutoresetMode.DISABLED`` (the engine resets worlds
            itself).
    """
    offered = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP)
    for offer in offered:
        if mode is offer or mode == offer.value:
            return offer
    names = ", ".join(f"AutoresetMode.{offer.name} ({offer.value!r})" for offer in offered)
    raise ValueError(f"autoreset_mode must be {names}; got {mode!r}.")


def _rows_replaced(values: Any, rows: Any, worlds: np.ndarray) -> Any:
    """``values`` (an array or a list with a leading world axis) with the entries of
    ``worlds`` (``bool (B,)``) taken from ``rows``; a new object where any is replaced."""
    if not worlds.any():
        return values
    if isinstance(values, list):
        return [row if world else value for value, row, world in zip(values, rows, worlds)]
    replaced = np.array(values)
    replaced[worlds] = rows[worlds]
    return replaced
