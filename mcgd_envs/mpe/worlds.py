"""A batch of B worlds of one MPE task: their state, resets, steps and speed attributes.

Both the PettingZoo env (a batch of one) and the vector env drive a :class:`WorldBatch`, so
the two follow the same code path number for number.

Speed attribute: every learning agent carries a multiplier ``speed >= 0`` on its action force
and on its maximum speed (Spread's agents have no maximum speed, so there it scales the force
only). A speed of exactly 0 makes the agent immobile: its velocity is held at zero every step,
so neither its actions nor collisions move it (other agents still bump into it). The standard
draw is ``U(speed_range)`` per agent at every reset, after the positions. Scripted agents (the
prey) always move at their own standard speed.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from mcgd_envs.copying import WritableWhenUnpickled
from mcgd_envs.mpe.physics import advance
from mcgd_envs.mpe.scenario import Scenario


def check_speed_range(speed_range: Sequence[float]) -> tuple[float, float]:
    """Validates a ``speed_range=(low, high)`` keyword."""
    try:
        low, high = (float(value) for value in speed_range)
    except (TypeError, ValueError):
        raise ValueError(
            f"speed_range must be a pair (low, high) of numbers, got {speed_range!r}."
        ) from None
    if not (np.isfinite([low, high]).all() and 0.0 <= low <= high):
        raise ValueError(
            f"speed_range must satisfy 0 <= low <= high (finite), got {speed_range!r}; "
            "the standard range is (0.8, 1.0)."
        )
    return low, high


def check_speeds(speed: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """Validates speed multipliers: shape ``shape``, finite, non-negative. Returns float64."""
    values = np.array(speed, dtype=np.float64)
    if values.shape != shape:
        raise ValueError(
            f"speed has shape {values.shape}, expected {shape} (one multiplier per learning "
            "agent, in possible_agents order)."
        )
    if not np.isfinite(values).all() or (values < 0).any():
        raise ValueError(
            f"speed multipliers must be finite and >= 0 (0 makes an agent immobile), got {values}."
        )
    return values


class WorldBatch(WritableWhenUnpickled):
    """B worlds of ``scenario``, stepped together with arrays.

    Args:
        scenario: the task.
        num_worlds: ``B``.
        speed_range: bounds of the standard speed draw.

    Attributes:
        kinematics: float64 ``(2E + 1, 2, B)`` state buffer (:mod:`mcgd_envs.mpe.physics`);
            ``positions`` and ``velocities`` are its ``(B, E, 2)`` views.
        speed: float64 ``(B, N)`` speed multipliers of the learning agents (read-only view).
    """

    def __init__(
        self,
        scenario: Scenario,
        num_worlds: int,
        speed_range: tuple[float, float],
    ) -> None:
        self.scenario = scenario
        self.num_worlds = num_worlds
        self.speed_range = speed_range
        bodies = scenario.bodies
        entities, agents = bodies.num_entities, bodies.num_agents
        self.kinematics = np.zeros((2 * entities + 1, 2, num_worlds))
        # Speed multipliers of every agent: learners first, scripted agents fixed at 1.
        self._agent_speed = np.ones((num_worlds, agents))
        self._prey_obs: np.ndarray | None = None
        self._bind_views()

    def __getstate__(self) -> dict:
        """The state without the views and the factors derived from the speeds
        (:mod:`mcgd_envs.copying`)."""
        derived = ("positions", "velocities", "_force_scale", "_max_speed", "_mobile")
        return {name: value for name, value in self.__dict__.items() if name not in derived}

    def __setstate__(self, state: dict) -> None:
        super().__setstate__(state)
        self._bind_views()

    def _bind_views(self) -> None:
        """Points ``positions`` and ``velocities`` into ``kinematics`` and derives the
        per-agent factors of the step from the speeds."""
        entities = self.scenario.bodies.num_entities
        self.positions = self.kinematics[:entities].transpose(2, 0, 1)
        self.velocities = self.kinematics[entities : 2 * entities].transpose(2, 0, 1)
        self._update_dynamics()

    @property
    def speed(self) -> np.ndarray:
        view = self._agent_speed[:, : self.scenario.num_learners]
        view.flags.writeable = False
        return view

    def set_speed(self, worlds: np.ndarray, speed: np.ndarray) -> None:
        """Sets the learners' speed multipliers of ``worlds`` (``(W,)``) to ``speed``
        (``(W, N)``, already validated); they act from the next step on."""
        self._agent_speed[worlds, : self.scenario.num_learners] = speed
        self._update_dynamics()

    def _update_dynamics(self) -> None:
        """Derives the world-last per-agent factors of :func:`advance` from the speeds."""
        bodies = self.scenario.bodies
        speed = self._agent_speed.T  # (A, B)
        self._force_scale = (bodies.force_scale[:, None] * speed)[:, None]
        self._max_speed = None if bodies.max_speed is None else bodies.max_speed[:, None] * speed
        immobile = speed == 0.0
        self._mobile = (~immobile)[:, None].astype(np.float64) if immobile.any() else None

    def reset_worlds(
        self, worlds: Sequence[int], generators: Sequence[np.random.Generator]
    ) -> None:
        """Draws new episodes for ``worlds``, world ``worlds[i]`` from ``generators[i]``.

        Each world takes ``2E + N`` standard uniforms ``u`` from its generator: the positions
        ``low + (high - low) * u`` in entity order (x, then y), then the learners' speeds
        ``speed_low + (speed_high - speed_low) * u``; number for number what
        ``rng.uniform(spawn_low, spawn_high)`` followed by ``rng.uniform(speed_low, speed_high,
        N)`` gives. Velocities restart at zero.
        """
        scenario = self.scenario
        entities, learners = scenario.bodies.num_entities, scenario.num_learners
        indices = np.asarray(worlds, dtype=np.intp)
        draws = np.array([rng.random(2 * entities + learners) for rng in generators])
        spawn = draws[:, : 2 * entities].reshape(len(indices), entities, 2)
        low, high = scenario.spawn_low, scenario.spawn_high
        self.positions[indices] = low + (high - low) * spawn
        speed_low, speed_high = self.speed_range
        self._agent_speed[indices, :learners] = (
            speed_low + (speed_high - speed_low) * draws[:, 2 * entities :]
        )
        self.velocities[indices] = 0.0
        self._update_dynamics()

    def observe(self) -> np.ndarray:
        """The learners' observations of the current state, float32 ``(B, N, obs_dim)``; also
        prepares the prey's observation for its next action."""
        learners, prey = self.scenario.observe(self.kinematics)
        if prey is not None:
            self._prey_obs = prey.T.astype(np.float32, order="C")
        return learners.transpose(2, 0, 1).astype(np.float32, order="C")

    def prey_observations(self) -> np.ndarray:
        """float32 ``(B, prey_obs_dim)`` observations the prey acts on next."""
        if self._prey_obs is None:
            raise RuntimeError("this task has no prey, or observe() was not called yet.")
        return self._prey_obs

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Moves every world one step.

        Args:
            actions: float64 ``(B, N, 2)`` learner actions, already validated and clipped.

        Returns:
            learner rewards float64 ``(B, N)`` and prey rewards float64 ``(B,)`` (or ``None``).
            Call :meth:`observe` for the new observations.
        """
        agent_actions = actions.transpose(1, 2, 0)  # world-last (N, 2, B)
        prey_policy = self.scenario.prey_policy
        if prey_policy is not None:
            prey = _checked_prey_actions(prey_policy(self.prey_observations()), len(actions))
            agent_actions = np.concatenate([agent_actions, prey.T[None]], axis=0)
        bodies = self.scenario.bodies
        force = agent_actions * self._force_scale
        advance(self.kinematics, force, bodies, self._max_speed, self._mobile)
        learners, prey_reward = self.scenario.rewards(self.kinematics)
        return learners.T, prey_reward


def _checked_prey_actions(actions: np.ndarray, batch: int) -> np.ndarray:
    """The prey policy's output as float64 ``(B, 2)`` clipped to ``[-1, 1]``."""
    values = np.asarray(actions, dtype=np.float64)
    if values.shape != (batch, 2):
        raise ValueError(
            f"the prey policy returned shape {values.shape}, expected ({batch}, 2): one 2-D "
            "action per world."
        )
    if not np.isfinite(values).all():
        raise ValueError("the prey policy returned NaN or inf actions.")
    return np.clip(values, -1.0, 1.0)
