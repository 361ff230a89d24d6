"""The prey's policies in Tag and World: a still prey, the scripted evader, or an OMAR checkpoint.

A prey policy is any callable mapping the prey's observations, float32 ``(B, prey_obs_dim)``,
to actions, ``(B, 2)`` in ``[-1, 1]``; the environment applies them with the prey's own force
(16 per unit action) and speed limit (1.3). A task's ``prey_policy=`` takes one of the names of
:data:`NAMED_PREY_POLICIES`, a path to an OMAR checkpoint, or such a callable.

``"still"`` (:class:`StillPrey`, the default) applies no force: the prey stays where it spawned
unless bumped. It is the stand-in for the prey of OMAR's datasets, whose statistics it
reproduces: uniform random predators score -5.0 ± 10.4 against it in Tag and -7.0 ± 5.8 in World
(OMAR's scenarios with OMAR's prey: -5.1 ± 9.4 and -7.3 ± 5.5), and MATD3 predators trained with
the suite's recipe reach about 200 in Tag, as OMAR's expert data (207.9 ± 77.5); docs/mpe.md.

``"evader"`` (:class:`ScriptedEvader`) is a much harder prey. It is a fixed function of the
observation, so it needs no training data, gives the same numbers on every machine, costs a few
array operations per step, and runs on a whole batch of worlds at once. It flees the predators
(each weighted by the inverse square of its distance, so the nearest one dominates), turns away
from the arena bound before the prey's bound penalty starts, and steers around obstacles.
Random predators catch it in about 1 episode in 60, and trained ones score about 40 in Tag.

:class:`OmarPreyPolicy` runs the frozen DDPG actor OMAR ships with its datasets
(``pretrained_adv_model.pt``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from os import PathLike

import numpy as np

PreyPolicy = Callable[[np.ndarray], np.ndarray]
"""float32 ``(B, prey_obs_dim)`` prey observations -> ``(B, 2)`` actions in ``[-1, 1]``."""

POSITION_COLUMNS = slice(2, 4)
"""Every MPE observation holds the observer's own position in columns 2-3."""


class StillPrey:
    """A prey that applies no force (zero actions)."""

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        return np.zeros((len(observations), 2))


class ScriptedEvader:
    """Flees the predators, keeps inside the arena and out of the obstacles.

    The action is the unit vector along ``flee + wall + obstacle`` where

    * ``flee``: the unit vector along ``sum_j -u_j / d_j^2`` over the predators (``u_j`` the
      unit vector from the prey to predator j, ``d_j`` its distance);
    * ``wall``: per axis, ``-sign(x) * WALL_WEIGHT * ((|x| - WALL_START) / (1 - WALL_START))^2``
      once ``|x| > WALL_START``;
    * ``obstacle``: ``-u_o * OBSTACLE_WEIGHT * clip((reach + OBSTACLE_MARGIN - d_o) /
      OBSTACLE_MARGIN, 0, 1)`` for every obstacle o, ``reach`` the sum of the two radii.

    Args:
        predator_columns: columns of the prey observation holding the offsets to the
            predators (pairs of x, y).
        obstacle_columns: columns holding the offsets to the obstacles (pairs of x, y).
        obstacle_reach: float ``(n_obstacles,)`` centre distance at which the prey touches each
            obstacle.
    """

    WALL_START = 0.6
    WALL_WEIGHT = 5.0
    OBSTACLE_MARGIN = 0.15
    OBSTACLE_WEIGHT = 2.0

    def __init__(
        self,
        predator_columns: slice,
        obstacle_columns: Sequence[int],
        obstacle_reach: np.ndarray,
    ) -> None:
        self.predator_columns = predator_columns
        self.obstacle_columns = np.asarray(obstacle_columns, dtype=np.intp)
        self.obstacle_reach = np.asarray(obstacle_reach, dtype=np.float64)

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        obs = np.asarray(observations, dtype=np.float64)
        batch = len(obs)
        predators = obs[:, self.predator_columns].reshape(batch, -1, 2)
        distance = np.maximum(_lengths(predators), 1e-6)[..., None]
        direction = _unit(-(predators / distance**3).sum(axis=1))

        position = obs[:, POSITION_COLUMNS]
        depth = np.maximum(np.abs(position) - self.WALL_START, 0.0) / (1.0 - self.WALL_START)
        direction -= np.sign(position) * self.WALL_WEIGHT * depth**2

        if len(self.obstacle_columns):
            obstacles = obs[:, self.obstacle_columns].reshape(batch, -1, 2)
            gap = np.maximum(_lengths(obstacles), 1e-6)
            closeness = np.clip(
                (self.obstacle_reach + self.OBSTACLE_MARGIN - gap) / self.OBSTACLE_MARGIN, 0, 1
            )
            push = obstacles * (self.OBSTACLE_WEIGHT * closeness / gap)[..., None]
            direction -= push.sum(axis=1)
        return _unit(direction)


def _lengths(vectors: np.ndarray) -> np.ndarray:
    """Euclidean lengths along the last axis."""
    return np.sqrt(np.sum(np.square(vectors), axis=-1))


def _unit(vectors: np.ndarray) -> np.ndarray:
    """Rows of ``vectors`` (``(B, 2)``) scaled to length 1; zero rows stay zero."""
    return vectors / np.maximum(_lengths(vectors), 1e-12)[:, None]


class OmarPreyPolicy:
    """OMAR's pretrained prey: its DDPG actor loaded from a checkpoint, run in eval mode.

    The network is ``BatchNorm1d(obs) -> Linear(obs, 64) -> ReLU -> Linear(64, 64) -> ReLU ->
    Linear(64, 2) -> tanh``, stored as OMAR's ``MLPNetwork`` state dict (keys ``in_fn.*``,
    ``fc1.*``, ``fc2.*``, ``fc3.*``) under ``save_dict["agent_params"][num_predators:]``, one
    dict per prey with the actor under ``"policy"``. torch is imported only here.

    Args:
        path: the checkpoint (OMAR's ``pretrained_adv_model.pt``).
        num_predators: how many entries of ``agent_params`` belong to the predators.
        obs_dim: the prey observation size the task produces.
    """

    HIDDEN = 64

    def __init__(self, path: str | PathLike, num_predators: int, obs_dim: int) -> None:
        import torch

        self._torch = torch
        save_dict = torch.load(path, map_location="cpu", weights_only=True)
        try:
            prey_params = save_dict["agent_params"][num_predators:]
        except (KeyError, TypeError) as error:
            raise ValueError(
                f"{path!s} is not an OMAR checkpoint: expected a dict with 'agent_params', a list "
                "of per-agent dicts (predators first, then the prey)."
            ) from error
        if len(prey_params) != 1:
            raise ValueError(
                f"{path!s} holds {len(prey_params)} prey entries after the {num_predators} "
                "predators; this task has exactly one prey."
            )
        if "policy" not in prey_params[0]:
            raise ValueError(f"the prey entry of {path!s} has no 'policy' state dict.")
        nn = torch.nn
        self.network = nn.ModuleDict(
            {
                "in_fn": nn.BatchNorm1d(obs_dim),
                "fc1": nn.Linear(obs_dim, self.HIDDEN),
                "fc2": nn.Linear(self.HIDDEN, self.HIDDEN),
                "fc3": nn.Linear(self.HIDDEN, 2),
            }
        )
        try:
            self.network.load_state_dict(prey_params[0]["policy"])
        except RuntimeError as error:
            raise ValueError(
                f"the prey policy in {path!s} does not fit this task (prey observation size "
                f"{obs_dim}, hidden size {self.HIDDEN}): {error}"
            ) from error
        self.network.eval()

    def __call__(self, observations: np.ndarray) -> np.ndarray:
        torch, net = self._torch, self.network
        with torch.no_grad():
            x = net["in_fn"](torch.as_tensor(observations, dtype=torch.float32))
            x = torch.relu(net["fc1"](x))
            x = torch.relu(net["fc2"](x))
            return torch.tanh(net["fc3"](x)).numpy()


NAMED_PREY_POLICIES = ("still", "evader")
"""The prey policies a task builds itself, by name; the first is the default."""


def resolve_prey_policy(
    prey_policy: PreyPolicy | str | PathLike | None,
    evader: Callable[[], ScriptedEvader],
    num_predators: int,
    obs_dim: int,
) -> PreyPolicy:
    """The prey policy a task's ``prey_policy=`` keyword asks for.

    Args:
        prey_policy: ``None`` or ``"still"`` for :class:`StillPrey`, ``"evader"`` for the task's
            :class:`ScriptedEvader`, another string or a path for an OMAR checkpoint, or a
            callable.
        evader: builds the task's scripted evader.
        num_predators, obs_dim: passed to :class:`OmarPreyPolicy` for a checkpoint.
    """
    if prey_policy is None or prey_policy == "still":
        return StillPrey()
    if prey_policy == "evader":
        return evader()
    if isinstance(prey_policy, str | PathLike):
        return OmarPreyPolicy(prey_policy, num_predators, obs_dim)
    if callable(prey_policy):
        return prey_policy
    raise TypeError(
        f"prey_policy must be one of {NAMED_PREY_POLICIES}, None, a path to an OMAR checkpoint "
        f"or a callable mapping (B, {obs_dim}) observations to (B, 2) actions; got "
        f"{type(prey_policy).__name__}."
    )
