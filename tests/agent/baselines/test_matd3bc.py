import torch

from mcgd_agent.baselines.matd3bc import td3_bc_actor_loss

from ..agent_testing import random_batch
from .baseline_testing import make_learner, parameters


def test_the_q_term_of_the_actor_loss_is_scale_free():
    stream = torch.Generator().manual_seed(0)
    q = torch.randn(8, 3, generator=stream) + 2.0
    policy, data = torch.rand(2, 8, 3, 2, generator=stream)
    loss, action_loss = td3_bc_actor_loss(q, policy, data, alpha=2.5)
    assert torch.isclose(action_loss, (policy - data).square().mean())
    assert torch.isclose(loss, -2.5 * q.mean() / q.abs().mean() + action_loss)
    for scale in (0.01, 7.0, 1e4):
        scaled, _ = td3_bc_actor_loss(scale * q, policy, data, alpha=2.5)
        assert torch.isclose(scaled, loss)


def test_no_gradient_reaches_the_q_normaliser():
    q = torch.tensor([[1.0, 3.0]], requires_grad=True)
    loss, _ = td3_bc_actor_loss(q, torch.zeros(1, 2, 1), torch.zeros(1, 2, 1), alpha=2.0)
    loss.backward()
    assert torch.allclose(q.grad, torch.full((1, 2), -2.0 / (2 * 2.0)))


def test_actors_and_targets_move_every_policy_delay_updates_only():
    learner = make_learner("matd3bc", policy_delay=2)
    batch = random_batch(learner.task, 16, seed=0)
    moved = []
    for _ in range(4):
        actors, targets = parameters(learner.actors), parameters(learner.target_critics)
        learner.update(batch)
        moved.append(
            (
                not torch.equal(actors, parameters(learner.actors)),
                not torch.equal(targets, parameters(learner.target_critics)),
            )
        )
    assert moved == [(True, True), (False, False), (True, True), (False, False)]


def test_the_target_actors_follow_at_rate_tau():
    learner = make_learner("matd3bc", tau=0.005)
    before = parameters(learner.target_actors)
    learner.update(random_batch(learner.task, 16, seed=0))
    expected = 0.995 * before + 0.005 * parameters(learner.actors)
    assert torch.allclose(parameters(learner.target_actors), expected, atol=1e-7)
