import dataclasses
import math

import pytest
import torch

from mcgd_agent.baselines.config import OMARConfig
from mcgd_agent.baselines.omar import (
    actions_around,
    cem_search,
    conservative_penalty,
    importance_sampled_penalty,
)

from ..agent_testing import random_batch
from .baseline_testing import TINY_CONFIGS, make_learner

TARGET = torch.tensor([0.3, -0.6])


def quadratic_q(actions):
    """``-|a - TARGET|^2``: ``(S, B, n, 2) -> (S, B, n)``, best at TARGET."""
    return -(actions - TARGET).square().sum(-1)


def test_the_penalty_is_never_negative_and_grows_with_the_value_of_sampled_actions():
    stream = torch.Generator().manual_seed(0)
    data_q = 5 * torch.randn(2, 64, 3, generator=stream)
    sampled_q = 5 * torch.randn(2, 10, 64, 3, generator=stream)
    penalty = conservative_penalty(data_q, sampled_q)
    assert penalty.shape == (2, 64, 3) and bool((penalty >= 0).all())
    overvalued = conservative_penalty(data_q, sampled_q + 3.0)
    assert bool((overvalued > penalty).all())
    assert overvalued.mean() > penalty.mean() + 1.5


def test_the_importance_sampled_penalty_weighs_each_sample_by_its_density():
    data_q = torch.full((2, 5, 3), 0.25)
    sampled_q = torch.ones(2, 4, 5, 3)
    log_density = torch.full((4, 5, 3), math.log(0.5))
    penalty = importance_sampled_penalty(data_q, sampled_q, log_density)
    # logsumexp of four samples worth 1 at density 1/2: log(4 * e / 0.5) = log 8 + 1.
    assert torch.allclose(penalty, torch.full((2, 5, 3), math.log(8.0) + 1.0 - 0.25))
    rarer = log_density.clone()
    rarer[0] = math.log(0.01)  # a sample from a sparser density stands for more actions
    assert bool((importance_sampled_penalty(data_q, sampled_q, rarer) > penalty + 2.5).all())


def test_actions_around_a_centre_carry_their_noise_density_and_are_clipped():
    stream = torch.Generator().manual_seed(0)
    centres = torch.zeros(1000, 1, 2)
    actions, log_density = actions_around(centres, 3, 0.2, stream)
    assert actions.shape == (3, 1000, 1, 2) and log_density.shape == (3, 1000, 1)
    assert abs(actions.mean().item()) < 0.01 and abs(actions.std().item() - 0.2) < 0.01
    # 0.2-std noise around 0 never reaches the bounds, so the action is the noise itself.
    normal_log_pdf = -(actions**2) / (2 * 0.2**2) - math.log(0.2 * math.sqrt(2 * math.pi))
    assert torch.allclose(log_density, normal_log_pdf.sum(dim=-1), atol=1e-5)
    near_bound, _ = actions_around(torch.full((1000, 1, 2), 0.95), 3, 0.2, stream)
    assert bool((near_bound <= 1).all()) and (near_bound == 1.0).float().mean() > 0.3


def test_samples_around_the_actors_make_the_critics_value_their_actions_below_the_data():
    gaps = {}
    for policy_samples in (0, 10):
        learner = make_learner(
            "omar", cql_alpha=5.0, cql_policy_samples=policy_samples, imitation_weight=0.5
        )
        batch = random_batch(learner.task, 64, seed=0)
        for _ in range(80):
            learner.update(batch)
        inputs = learner.critics.inputs(batch["observations"])
        with torch.no_grad():
            data_q = learner.critics(inputs, batch["actions"]).mean()
            policy_q = learner.critics(inputs, learner.actors(batch["observations"])).mean()
        gaps[policy_samples] = (data_q - policy_q).item()
    assert gaps[10] > 0.15 and gaps[10] > 3 * gaps[0]


@pytest.mark.parametrize(
    ("field", "value"), [("cql_policy_samples", -1), ("cql_policy_noise", 0.0)]
)
def test_a_bad_policy_sample_setting_is_named(field, value):
    with pytest.raises(ValueError, match=field):
        OMARConfig(**{field: value})


def test_conservative_training_values_random_actions_below_the_data():
    gaps = {}
    for alpha in (0.0, 5.0):
        learner = make_learner("omar", cql_alpha=alpha)
        batch = random_batch(learner.task, 64, seed=0)
        history = [learner.update(batch)["cql_penalty"] for _ in range(60)]
        inputs = learner.critics.inputs(batch["observations"])
        uniform = torch.rand(
            10, *batch["actions"].shape, generator=torch.Generator().manual_seed(1)
        )
        random_actions = 2 * uniform - 1
        with torch.no_grad():
            data_q = learner.critics(inputs, batch["actions"]).mean()
            random_q = learner.critics(inputs.expand(10, *inputs.shape), random_actions).mean()
        gaps[alpha] = (data_q - random_q).item()
        if alpha > 0:
            assert history[-1] < history[0] - 0.4
    assert gaps[0.0] < 0.1 and gaps[5.0] > 0.3


def test_the_search_beats_the_best_of_its_first_draws():
    calls = []

    def recording_q(actions):
        calls.append(actions.clone())
        return quadratic_q(actions)

    config = TINY_CONFIGS["omar"]
    actions, values = cem_search(recording_q, (64, 3, 2), config, torch.Generator().manual_seed(0))
    assert len(calls) == config.cem_iterations
    assert actions.shape == (64, 3, 2) and bool((actions.abs() <= 1).all())
    assert torch.equal(values, quadratic_q(actions))
    best_first = quadratic_q(calls[0]).max(dim=0).values
    assert bool((values >= best_first).all())
    assert values.mean() > best_first.mean()


def test_a_longer_search_finds_the_maximum():
    config = dataclasses.replace(
        TINY_CONFIGS["omar"], cem_iterations=8, cem_samples=50, cem_elites=10
    )
    actions, _ = cem_search(quadratic_q, (16, 3, 2), config, torch.Generator().manual_seed(0))
    errors = (actions - TARGET).abs().amax(dim=-1)
    assert errors.mean() < 0.01 and (errors < 0.01).float().mean() > 0.9


def test_the_actors_imitate_the_searched_action_when_it_beats_their_own():
    learner = make_learner("omar", imitation_weight=1.0)
    batch = random_batch(learner.task, 32, seed=0)
    losses = learner.update(batch)
    assert losses["actor_loss"] == losses["imitation_loss"] > 0


def test_omar_takes_its_authors_particle_settings_on_mpe_tasks_and_its_own_elsewhere():
    from mcgd_agent.baselines.config import OMAR_MPE_SETTINGS, BCConfig, OMARConfig
    from mcgd_agent.training.algorithms import algorithm

    for env_id in ("mcgd/Spread-v0", "mcgd/Tag-Dropout-v0", "mcgd/World-AttributeShift-v0"):
        config = algorithm("omar").default_config(env_id)
        assert config == dataclasses.replace(OMARConfig(), **OMAR_MPE_SETTINGS)
        assert (config.critic_hidden_dim, config.critic_lr, config.gamma) == (64, 0.01, 0.95)
    assert OMARConfig().critic_hidden_dim == 256
    assert algorithm("bc").default_config("mcgd/Spread-v0") == BCConfig()


@pytest.mark.parametrize(
    ("quality", "cql_alpha", "imitation_weight"),
    [("good", 5.0, 0.5), ("medium", 1.0, 0.7), ("poor", 1.0, 1.0), ("random", 1.0, 1.0)],
)
def test_omar_takes_its_authors_mamujoco_recipe_by_dataset_quality(
    quality, cql_alpha, imitation_weight
):
    from mcgd_agent.baselines.config import OMARConfig
    from mcgd_agent.training.algorithms import algorithm

    config = algorithm("omar").default_config("mcgd/HalfCheetah-2x3-v0", quality)
    recipe = dict(grad_clip=0.5, cql_policy_samples=10, cem_iterations=2, cem_samples=20)
    expected = dict(recipe, cem_elites=5, cql_alpha=cql_alpha, imitation_weight=imitation_weight)
    assert config == dataclasses.replace(OMARConfig(), **expected)
    assert config.critic_hidden_dim == 256 and config.actor_lr == 3e-4  # OMAR's MaMuJoCo block
    unknown_quality = algorithm("omar").default_config("mcgd/Ant-4x2-v0", "custom")
    assert unknown_quality == dataclasses.replace(OMARConfig(), **recipe, cem_elites=5)
