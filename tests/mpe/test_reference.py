"""The engine against an independent, plain-Python reading of OMAR's particle envs.

``OmarReference`` below is written from OMAR's ``core.py`` and ``scenarios/simple_{spread,tag,
world}.py`` (as summarised in the suite's REFERENCE.md), one entity and one pair at a time. It
shares no code with the engine; the tests drive both with the same seed and random actions
over whole episodes and compare every observation and reward.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest
from gymnasium.utils import seeding

from mcgd_envs.mpe import spread_v0, tag_v0, world_v0

DT, DAMPING, CONTACT_FORCE, CONTACT_MARGIN = 0.1, 0.25, 1e2, 1e-3


@dataclass(eq=False)
class Body:
    kind: str  # "learner", "prey", "obstacle", "food", "forest", "landmark"
    size: float
    collide: bool
    spawn: float = 1.0
    force_scale: float = 0.0
    max_speed: float | None = None

    def __post_init__(self) -> None:
        self.movable = self.kind in ("learner", "prey")
        self.pos = np.zeros(2)
        self.vel = np.zeros(2)


def spread_bodies() -> list[Body]:
    agents = [Body("learner", 0.15, True, force_scale=5.0) for _ in range(3)]
    return agents + [Body("landmark", 0.05, False) for _ in range(3)]


def chase_agents(prey_size: float) -> list[Body]:
    predators = [Body("learner", 0.075, True, force_scale=9.0, max_speed=1.0) for _ in range(3)]
    return predators + [Body("prey", prey_size, True, force_scale=16.0, max_speed=1.3)]


def tag_bodies() -> list[Body]:
    return chase_agents(0.05) + [Body("obstacle", 0.2, True, spawn=0.9) for _ in range(2)]


def world_bodies() -> list[Body]:
    return (
        chase_agents(0.045)
        + [Body("obstacle", 0.2, True, spawn=0.9)]
        + [Body("food", 0.03, False, spawn=0.9) for _ in range(2)]
        + [Body("forest", 0.3, False, spawn=0.9) for _ in range(2)]
    )


def touching(a: Body, b: Body) -> bool:
    return float(np.sqrt(np.sum(np.square(a.pos - b.pos)))) < a.size + b.size


def distance(a: Body, b: Body) -> float:
    return float(np.sqrt(np.sum(np.square(a.pos - b.pos))))


def bound(x: float) -> float:
    if x < 0.9:
        return 0.0
    if x < 1.0:
        return (x - 0.9) * 10
    return min(np.exp(2 * x - 2), 10)


class OmarReference:
    """One world of a task, stepped entity by entity like OMAR's ``World.step``."""

    def __init__(self, task: str, speed_range: tuple[float, float], forest_hiding: bool = False):
        self.task = task
        self.bodies = {"spread": spread_bodies, "tag": tag_bodies, "world": world_bodies}[task]()
        self.speed_range = speed_range
        self.forest_hiding = forest_hiding
        self.learners = [b for b in self.bodies if b.kind == "learner"]
        self.speed = np.ones(len(self.learners))

    def of_kind(self, *kinds: str) -> list[Body]:
        return [b for b in self.bodies if b.kind in kinds]

    def reset(self, rng: np.random.Generator) -> None:
        for body in self.bodies:
            body.pos = rng.uniform(-body.spawn, body.spawn, 2)
            body.vel = np.zeros(2)
        self.speed = rng.uniform(*self.speed_range, len(self.learners))

    def step(self, actions: np.ndarray, prey_action: np.ndarray | None) -> None:
        forces: list = [None] * len(self.bodies)
        for i, body in enumerate(self.bodies):
            if body.kind == "learner":
                k = self.learners.index(body)
                forces[i] = body.force_scale * self.speed[k] * np.clip(actions[k], -1, 1)
            elif body.kind == "prey":
                forces[i] = body.force_scale * np.clip(prey_action, -1, 1)
        for a, first in enumerate(self.bodies):
            for b, second in enumerate(self.bodies):
                if b <= a or not (first.collide and second.collide):
                    continue
                if not (first.movable or second.movable):
                    continue
                delta = first.pos - second.pos
                dist = np.sqrt(np.sum(np.square(delta)))
                k = CONTACT_MARGIN
                penetration = np.logaddexp(0, -(dist - (first.size + second.size)) / k) * k
                force = CONTACT_FORCE * delta / dist * penetration
                if first.movable:
                    forces[a] = force + forces[a]
                if second.movable:
                    forces[b] = -force + forces[b]
        for i, body in enumerate(self.bodies):
            if not body.movable:
                continue
            body.vel = body.vel * (1 - DAMPING)
            body.vel = body.vel + forces[i] * DT
            max_speed = body.max_speed
            if body.kind == "learner" and max_speed is not None:
                max_speed *= self.speed[self.learners.index(body)]
            if max_speed is not None:
                speed = np.sqrt(np.square(body.vel[0]) + np.square(body.vel[1]))
                if speed > max_speed:
                    body.vel = body.vel / speed * max_speed
            if body.kind == "learner" and self.speed[self.learners.index(body)] == 0:
                body.vel = np.zeros(2)
            body.pos = body.pos + body.vel * DT

    def observation(self, agent: Body) -> np.ndarray:
        agents = self.of_kind("learner", "prey")
        landmarks = [b for b in self.bodies if not b.movable]
        parts = [agent.vel, agent.pos] + [lm.pos - agent.pos for lm in landmarks]
        others = [other for other in agents if other is not agent]
        if self.task == "spread":
            return np.concatenate(parts + [o.pos - agent.pos for o in others] + [np.zeros(4)])
        forests = self.of_kind("forest")
        inside = [touching(agent, f) for f in forests]
        other_pos, other_vel = [], []
        for other in others:
            other_inside = [touching(other, f) for f in forests]
            visible = (
                not self.forest_hiding
                or any(a and o for a, o in zip(inside, other_inside))
                or not (any(inside) or any(other_inside))
            )
            other_pos.append(other.pos - agent.pos if visible else np.zeros(2))
            if other.kind == "prey":
                other_vel.append(other.vel if visible else np.zeros(2))
        in_forest = [np.array([1.0 if i else -1.0]) for i in inside]
        return np.concatenate(parts + other_pos + other_vel + in_forest)

    def rewards(self) -> tuple[list[float], float | None]:
        if self.task == "spread":
            return [self.spread_reward(agent) for agent in self.learners], None
        catch = 10 if self.task == "tag" else 5
        (prey,) = self.of_kind("prey")
        predator = 0.0
        for adv in self.learners:
            predator -= 0.1 * distance(prey, adv)
        for adv in self.learners:
            if touching(prey, adv):
                predator += catch
        prey_reward = 0.0
        for adv in self.learners:
            prey_reward += 0.1 * distance(prey, adv)
        for adv in self.learners:
            if touching(adv, prey):
                prey_reward -= catch
        for p in range(2):
            prey_reward -= (1 if self.task == "tag" else 2) * bound(abs(prey.pos[p]))
        if self.task == "world":
            food = self.of_kind("food")
            for item in food:
                if touching(prey, item):
                    prey_reward += 2
            prey_reward += 0.05 * min(distance(item, prey) for item in food)
        return [predator] * len(self.learners), prey_reward

    def spread_reward(self, agent: Body) -> float:
        reward = 0.0
        for landmark in self.of_kind("landmark"):
            dists = [distance(a, landmark) for a in self.learners]
            reward += min(1.0 / min(dists), 10.0)
        for other in self.learners:
            if other is not agent and touching(other, agent):
                reward -= 5
        return reward


def idle_prey(observations: np.ndarray) -> np.ndarray:
    return np.zeros((len(observations), 2))


MODULES = {"spread": spread_v0, "tag": tag_v0, "world": world_v0}

CASES = [
    # (task, speed_range, prey policy (None: the default evader), extra keyword arguments)
    ("spread", (1.0, 1.0), None, {}),
    ("tag", (1.0, 1.0), idle_prey, {}),
    ("world", (1.0, 1.0), idle_prey, {}),
    ("spread", (0.8, 1.0), None, {}),
    ("tag", (0.8, 1.0), None, {}),
    ("world", (0.8, 1.0), None, {}),
    ("world", (1.0, 1.0), None, {"forest_hiding": True}),
]


def contact_pairs(reference: OmarReference) -> int:
    """How many colliding pairs overlap (centre distance below the sum of radii)."""
    colliders = [b for b in reference.bodies if b.collide]
    return sum(
        touching(a, b) and (a.movable or b.movable)
        for i, a in enumerate(colliders)
        for b in colliders[i + 1 :]
    )


def reference_actions(
    reference: OmarReference, rng: np.random.Generator, converge: bool
) -> np.ndarray:
    """Random actions in [-1.2, 1.2] (so clipping is exercised); in converging episodes every
    learner also heads for the arena centre, so that agents bump into each other."""
    actions = rng.uniform(-1.2, 1.2, (len(reference.learners), 2))
    if converge:
        actions = 0.3 * actions - np.array([b.pos for b in reference.learners])
    return actions.astype(np.float32)


@pytest.mark.parametrize(("task", "speed_range", "prey", "extra"), CASES)
def test_engine_matches_the_reference_over_whole_episodes(task, speed_range, prey, extra):
    seed, episodes = 11, 4
    kwargs = {"speed_range": speed_range, **extra}
    if task != "spread":
        kwargs["prey_policy"] = prey
    env = MODULES[task].parallel_env(info_format="nested", **kwargs)
    reference = OmarReference(task, speed_range, extra.get("forest_hiding", False))
    prey_policy = env.scenario.prey_policy
    reference_rng, _ = seeding.np_random(seed)
    action_rng = np.random.default_rng(seed + 1)
    names = env.possible_agents
    prey_rewards_compared = contacts = forest_visits = 0
    for episode in range(episodes):
        observations, infos = env.reset(seed=seed if episode == 0 else None)
        reference.reset(reference_rng)
        np.testing.assert_array_equal(infos[names[0]]["attributes"]["speed"], reference.speed)
        for _ in range(env.max_cycles):
            expected = [reference.observation(agent) for agent in reference.learners]
            for name, obs in zip(names, expected):
                np.testing.assert_allclose(observations[name], obs, rtol=0, atol=1e-6)
            prey_action = None
            if prey_policy is not None:
                (prey_body,) = reference.of_kind("prey")
                prey_obs = reference.observation(prey_body).astype(np.float32)
                prey_action = prey_policy(prey_obs[None])[0]
            actions = reference_actions(reference, action_rng, converge=episode % 2 == 1)
            observations, rewards, _, truncations, infos = env.step(dict(zip(names, actions)))
            reference.step(actions.astype(np.float64), prey_action)
            contacts += contact_pairs(reference)
            forest_visits += sum(
                touching(a, f) for a in reference.learners for f in reference.of_kind("forest")
            )
            learner_rewards, prey_reward = reference.rewards()
            np.testing.assert_allclose(
                [rewards[n] for n in names], learner_rewards, rtol=1e-7, atol=1e-9
            )
            if prey_reward is not None:
                assert infos[names[0]]["prey_reward"] == pytest.approx(prey_reward, abs=1e-9)
                prey_rewards_compared += 1
        assert all(truncations.values())
    assert contacts > 10, "the compared episodes should include collisions"
    if task == "world":
        assert forest_visits > 10, "the compared episodes should include agents in forests"
    if task != "spread":
        assert prey_rewards_compared == episodes * env.max_cycles
