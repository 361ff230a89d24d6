"""A one-step, 3-agent, 4-action toy: uniform random one-hot actions, the team reward is the
share of agents playing their part of the best joint action (2, 0, 3), plus 1 when all do."""

import dataclasses

import numpy as np
import pytest
import torch

from mcgd_agent.diffusion.node_diffusion import one_hot_actions
from mcgd_agent.mcgd.learner import MCGDLearner

from .agent_testing import TINY, random_task

BEST_JOINT_ACTION = torch.tensor([2, 0, 3])


def toy_batch(stream: torch.Generator, batch_size: int = 64) -> dict[str, torch.Tensor]:
    choices = torch.randint(4, (batch_size, 3), generator=stream)
    playing = (choices == BEST_JOINT_ACTION).float()
    team = playing.mean(1, keepdim=True) + (playing.sum(1, keepdim=True) == 3).float()
    return {
        "observations": torch.randn(batch_size, 3, 6, generator=stream),
        "actions": one_hot_actions(choices, 4),
        "rewards": team.expand(-1, 3).clone(),
        "next_observations": torch.randn(batch_size, 3, 6, generator=stream),
        "terminations": torch.ones(batch_size),
    }


def trained_policy(q_weight: float):
    config = dataclasses.replace(
        TINY, discrete_actions=True, q_weight=q_weight, denoiser_lr=2e-3, critic_lr=2e-3
    )
    learner = MCGDLearner(config, random_task(act_dim=4), torch.zeros(6), torch.ones(6), seed=0)
    stream = torch.Generator().manual_seed(0)
    for _ in range(300):
        learner.update(toy_batch(stream))
    return learner.make_policy(seed=0)


@pytest.fixture(scope="module")
def observations():
    return np.random.default_rng(1).normal(size=(100, 3, 6)).astype(np.float32)


def test_the_trained_policy_picks_the_best_joint_discrete_action(observations):
    actions = trained_policy(q_weight=1.0).act(observations)
    assert np.array_equal(actions.sum(-1), np.ones((100, 3)))  # one-hot
    picked = actions.argmax(-1)
    assert (picked == BEST_JOINT_ACTION.numpy()).all(axis=1).mean() >= 0.95


def test_without_the_q_term_cloning_uniform_data_does_not_find_it(observations):
    picked = trained_policy(q_weight=0.0).act(observations).argmax(-1)
    assert (picked == BEST_JOINT_ACTION.numpy()).all(axis=1).mean() < 0.5
