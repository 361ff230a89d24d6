"""The prey's policies: the still default and its statistics, the scripted evader's behaviour and
strength, and OMAR checkpoints."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from mcgd_envs.mpe import tag_v0, world_v0
from mcgd_envs.mpe.prey import OmarPreyPolicy, StillPrey
from mcgd_envs.mpe.tag import TagScenario
from mcgd_envs.mpe.world import WorldScenario
from mcgd_envs.rollout import run_episodes, uniform_random_policy

from ..zero_actions import zero_actions

PREY_OBS_DIM = {tag_v0: 14, world_v0: 22}


def tag_prey_observation(position, obstacles, predators) -> np.ndarray:
    """A Tag prey observation (14): velocity, position, obstacle and predator offsets."""
    position = np.asarray(position, float)
    parts = [np.zeros(2), position]
    parts += [np.asarray(o, float) - position for o in obstacles]
    parts += [np.asarray(p, float) - position for p in predators]
    return np.concatenate(parts).astype(np.float32)[None]


FAR_OBSTACLES = [(-0.5, 0.55), (-0.55, 0.5)]
FAR_PREDATORS = [(3.0, 3.0), (3.0, -3.0), (-3.0, 3.0)]


@pytest.fixture(scope="module")
def evader():
    return TagScenario(prey_policy="evader").prey_policy


def test_evader_runs_straight_away_from_a_close_predator(evader):
    obs = tag_prey_observation((0, 0), FAR_OBSTACLES, [(0.3, 0.0), *FAR_PREDATORS[:2]])
    np.testing.assert_allclose(evader(obs)[0], [-1.0, 0.0], atol=0.05)


def test_evader_turns_back_from_the_arena_bound(evader):
    # The predators are far and behind on the -x side; alone they would push it out of the arena.
    obs = tag_prey_observation((0.9, 0.0), FAR_OBSTACLES, [(-2.0, 0.1), (-2.0, -0.1), (-2.5, 0)])
    action = evader(obs)[0]
    assert action[0] < -0.5


def test_evader_slides_around_an_obstacle_in_its_way(evader):
    predators = [(-0.3, 0.0), *FAR_PREDATORS[:2]]
    blocked = evader(tag_prey_observation((0, 0), [(0.25, 0.05), FAR_OBSTACLES[0]], predators))
    free = evader(tag_prey_observation((0, 0), FAR_OBSTACLES, predators))
    assert free[0, 0] > 0.95
    # The obstacle sits ahead and a little above: the evader veers below it.
    assert blocked[0, 1] < -0.3


def test_evader_actions_are_unit_vectors_and_deterministic(evader):
    rng = np.random.default_rng(0)
    observations = rng.uniform(-1, 1, (64, 14)).astype(np.float32)
    actions = evader(observations)
    assert actions.shape == (64, 2)
    np.testing.assert_allclose(np.linalg.norm(actions, axis=1), 1.0, rtol=1e-9)
    np.testing.assert_array_equal(actions, evader(observations.copy()))
    np.testing.assert_allclose(actions[5:6], evader(observations[5:6]), rtol=1e-12)


def catch_statistics(module, prey_policy, worlds: int = 400) -> tuple[float, float]:
    """(fraction of episodes with a catch, steps per episode with the prey beyond |0.9|) under
    uniform random predators."""
    batch = module.vector_env(worlds, seed=0, prey_policy=prey_policy)
    batch.reset()
    rng = np.random.default_rng(1)
    scenario = batch.scenario
    prey_column = 4 + 2 * len(scenario.landmarks) + 4  # predator 0's offset to the prey
    caught = np.zeros(worlds, bool)
    outside_steps = 0
    for _ in range(batch.max_cycles):
        *_, infos = batch.step(rng.uniform(-1, 1, (worlds, 3, 2)))
        offsets = infos["final_obs"][:, :, prey_column : prey_column + 2]
        caught |= (np.linalg.norm(offsets, axis=-1) < scenario.catch_distance).any(axis=1)
        prey_position = infos["final_obs"][:, 0, 2:4] + offsets[:, 0]
        outside_steps += int((np.abs(prey_position) > 0.9).any(axis=1).sum())
    return caught.mean(), outside_steps / worlds


@pytest.mark.parametrize("module", [tag_v0, world_v0])
def test_random_predators_rarely_catch_the_evader(module):
    evader_caught, evader_outside = catch_statistics(module, "evader")
    still_caught, _ = catch_statistics(module, None)
    # The default still prey is caught in about 1 episode in 6, the evader in about 1 in 60.
    assert still_caught > 0.1
    assert evader_caught < 0.03
    assert evader_caught < 0.2 * still_caught
    assert evader_outside < 1.0


@pytest.mark.parametrize(
    "module, omar_mean, omar_stds", [(tag_v0, -5.1, (9.4, 10.8)), (world_v0, -7.3, (5.5, 5.7))]
)
def test_the_default_still_prey_gives_random_predators_omars_returns(module, omar_mean, omar_stds):
    """With OMAR's prey, uniform random predators score (agent 0's return) -5.1 ± 9.4 in Tag and
    -7.3 ± 5.5 in World in OMAR's scenarios; OMAR's Random datasets have stds 10.8 and 5.7
    (REFERENCE.md section 1)."""
    batch = module.vector_env(1000, seed=0)
    assert isinstance(batch.scenario.prey_policy, StillPrey)
    results = run_episodes(batch, uniform_random_policy(2, seed=0), seed=0)
    returns = results.agent_returns[:, 0]
    assert returns.mean() == pytest.approx(omar_mean, abs=1.0)  # standard error about 0.3
    assert 0.8 * omar_stds[0] < returns.std() < 1.25 * omar_stds[1]
    evader = module.vector_env(1000, seed=0, prey_policy="evader")
    evader_returns = run_episodes(evader, uniform_random_policy(2, seed=0), seed=0).agent_returns
    assert evader_returns[:, 0].mean() < omar_mean - 2.5


def test_still_prey_applies_no_force():
    actions = StillPrey()(np.ones((5, 14), np.float32))
    np.testing.assert_array_equal(actions, np.zeros((5, 2)))


class OmarActor(torch.nn.Module):
    """OMAR's MLPNetwork for a DDPG actor (BatchNorm input, two ReLU layers, tanh output)."""

    def __init__(self, obs_dim: int, hidden: int = 64) -> None:
        super().__init__()
        self.in_fn = torch.nn.BatchNorm1d(obs_dim)
        self.fc1 = torch.nn.Linear(obs_dim, hidden)
        self.fc2 = torch.nn.Linear(hidden, hidden)
        self.fc3 = torch.nn.Linear(hidden, 2)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = torch.relu(self.fc1(self.in_fn(x)))
        return torch.tanh(self.fc3(torch.relu(self.fc2(x))))


def make_actor(obs_dim: int, seed: int) -> OmarActor:
    torch.manual_seed(seed)
    actor = OmarActor(obs_dim)
    with torch.no_grad():
        actor.in_fn.running_mean.uniform_(-0.5, 0.5)
        actor.in_fn.running_var.uniform_(0.5, 2.0)
        actor.in_fn.weight.uniform_(0.5, 1.5)
    return actor.eval()


def save_checkpoint(path, prey_actors, num_predators: int = 3) -> None:
    """A file in OMAR's format: predators' entries first, then one entry per prey."""
    predator = {"policy": {"fc1.weight": torch.zeros(1)}, "critic": {}}
    prey = [
        {"policy": actor.state_dict(), "target_policy": actor.state_dict()} for actor in prey_actors
    ]
    torch.save({"agent_params": [predator] * num_predators + prey, "init_dict": {}}, path)


@pytest.mark.parametrize("module", [tag_v0, world_v0])
def test_omar_checkpoint_runs_the_saved_actor_in_eval_mode(tmp_path, module):
    obs_dim = PREY_OBS_DIM[module]
    actor = make_actor(obs_dim, seed=3)
    path = tmp_path / "pretrained_adv_model.pt"
    save_checkpoint(path, [actor])
    policy = OmarPreyPolicy(path, num_predators=3, obs_dim=obs_dim)
    observations = np.random.default_rng(0).normal(size=(8, obs_dim)).astype(np.float32)
    with torch.no_grad():
        expected = actor(torch.from_numpy(observations)).numpy()
    np.testing.assert_allclose(policy(observations), expected, rtol=1e-6, atol=1e-7)
    # Eval mode: one observation at a time gives the same actions (no batch statistics).
    np.testing.assert_allclose(policy(observations[:1]), expected[:1], rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("module", [tag_v0, world_v0])
def test_env_with_a_checkpoint_path_acts_like_the_same_actor_as_a_callable(tmp_path, module):
    obs_dim = PREY_OBS_DIM[module]
    actor = make_actor(obs_dim, seed=5)
    path = tmp_path / "prey.pt"
    save_checkpoint(path, [actor])

    def callable_prey(observations):
        with torch.no_grad():
            return actor(torch.as_tensor(observations)).numpy()

    from_path = module.parallel_env(prey_policy=str(path))
    from_callable = module.parallel_env(prey_policy=callable_prey)
    scripted = module.parallel_env()
    for env in (from_path, from_callable, scripted):
        env.reset(seed=8)
    actions = dict.fromkeys(from_path.possible_agents, np.zeros(2, np.float32))
    differs_from_scripted = False
    for _ in range(10):
        a = from_path.step(actions)
        b = from_callable.step(actions)
        c = scripted.step(actions)
        for name in from_path.possible_agents:
            np.testing.assert_allclose(a[0][name], b[0][name], atol=1e-6)
            differs_from_scripted |= not np.allclose(a[0][name], c[0][name])
    assert differs_from_scripted


def test_checkpoint_with_two_prey_is_refused(tmp_path):
    path = tmp_path / "two.pt"
    save_checkpoint(path, [make_actor(14, 0), make_actor(14, 1)])
    with pytest.raises(ValueError, match="exactly one prey"):
        tag_v0.parallel_env(prey_policy=path)


def test_checkpoint_for_another_observation_size_is_refused(tmp_path):
    path = tmp_path / "world_prey.pt"
    save_checkpoint(path, [make_actor(22, 0)])
    with pytest.raises(ValueError, match="prey observation size 14"):
        tag_v0.parallel_env(prey_policy=path)


def test_file_that_is_not_an_omar_checkpoint_is_refused(tmp_path):
    path = tmp_path / "weights.pt"
    torch.save({"policy": {}}, path)
    with pytest.raises(ValueError, match="agent_params"):
        WorldScenario(prey_policy=path)


def test_prey_policy_of_the_wrong_type_is_refused():
    with pytest.raises(TypeError, match="prey_policy"):
        tag_v0.parallel_env(prey_policy=3)


@pytest.mark.parametrize(
    ("output", "message"),
    [(np.zeros((1, 3)), r"expected \(1, 2\)"), (np.full((1, 2), np.nan), "NaN")],
)
def test_prey_policy_output_is_checked(output, message):
    env = tag_v0.parallel_env(prey_policy=lambda observations: output)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=message):
        env.step(zero_actions(env))


def test_prey_actions_beyond_the_bounds_are_clipped():
    def wild(observations):
        return np.tile([5.0, 0.0], (len(observations), 1))

    def unit(observations):
        return np.tile([1.0, 0.0], (len(observations), 1))

    first, second = tag_v0.parallel_env(prey_policy=wild), tag_v0.parallel_env(prey_policy=unit)
    first.reset(seed=2)
    second.reset(seed=2)
    for _ in range(4):
        a, b = first.step(zero_actions(first)), second.step(zero_actions(second))
        np.testing.assert_array_equal(a[0]["predator_0"], b[0]["predator_0"])
