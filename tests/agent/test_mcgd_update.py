import copy
import dataclasses

import torch

from mcgd_agent.base.learning import normalised_q_loss, polyak_update
from mcgd_agent.mcgd.learner import MCGDLearner

from .agent_testing import TINY, random_batch, random_task, record_adjacencies


def make_learner(config=TINY, seed=0, task=None):
    task = task or random_task()
    return MCGDLearner(config, task, torch.zeros(task.obs_dim), torch.ones(task.obs_dim), seed)


def parameters(module):
    return torch.cat([p.detach().flatten() for p in module.parameters()])


def test_q_loss_is_normalised_by_the_other_head_and_does_not_depend_on_the_q_scale():
    q = torch.tensor([[[1.0, 2.0], [3.0, 4.0]], [[-2.0, 1.0], [1.0, -4.0]]], requires_grad=True)
    loss = normalised_q_loss(q, first_head=True)
    assert torch.isclose(loss, torch.tensor(-2.5 / 2.0))
    loss.backward()
    assert torch.allclose(q.grad[0], torch.full((2, 2), -1 / (4 * 2.0)))
    assert torch.equal(q.grad[1], torch.zeros(2, 2))  # the denominator is detached
    swapped = normalised_q_loss(q.detach(), first_head=False)
    assert torch.isclose(swapped, torch.tensor(1.0 / 2.5))
    for scale in (0.01, 7.0, 1e4):
        assert torch.isclose(normalised_q_loss(scale * q.detach(), True), loss.detach())


def test_polyak_update_moves_every_float_tensor_by_the_rate():
    torch.manual_seed(0)
    source, target = torch.nn.Linear(3, 2), torch.nn.Linear(3, 2)
    before = parameters(target).clone()
    polyak_update(target, source, rate=0.005)
    assert torch.allclose(parameters(target), 0.995 * before + 0.005 * parameters(source))
    polyak_update(target, source, rate=1.0)
    assert torch.equal(parameters(target), parameters(source))


def test_ema_denoiser_is_a_copy_during_warm_up_then_decays_at_0_995():
    learner = make_learner(dataclasses.replace(TINY, ema_start=2, ema_decay=0.995))
    batch = random_batch(learner.task, 8, seed=0)
    for _ in range(2):
        learner.update(batch)
        assert torch.equal(parameters(learner.ema_denoiser), parameters(learner.denoiser))
    ema_before = parameters(learner.ema_denoiser).clone()
    learner.update(batch)
    expected = 0.995 * ema_before + 0.005 * parameters(learner.denoiser)
    assert torch.allclose(parameters(learner.ema_denoiser), expected, atol=1e-7)
    assert not torch.equal(parameters(learner.ema_denoiser), parameters(learner.denoiser))


def test_target_critics_follow_the_critics_at_rate_tau():
    learner = make_learner(dataclasses.replace(TINY, tau=0.005))
    targets_before = parameters(learner.target_critics).clone()
    learner.update(random_batch(learner.task, 8, seed=0))
    expected = 0.995 * targets_before + 0.005 * parameters(learner.critics)
    assert torch.allclose(parameters(learner.target_critics), expected, atol=1e-7)


def test_updates_are_reproducible_for_a_seed_and_differ_across_seeds():
    batch = random_batch(random_task(), 16, seed=3)
    runs = []
    for seed in (0, 0, 1):
        learner = make_learner(seed=seed)
        losses = [learner.update(batch) for _ in range(3)]
        runs.append((losses, parameters(learner.denoiser)))
    assert runs[0][0] == runs[1][0]
    assert torch.equal(runs[0][1], runs[1][1])
    assert not torch.equal(runs[0][1], runs[2][1])


def test_critic_loss_on_a_fixed_batch_falls():
    learner = make_learner(dataclasses.replace(TINY, critic_lr=3e-3))
    batch = random_batch(learner.task, 64, seed=0)
    first = learner.update(batch)
    for _ in range(40):
        last = learner.update(batch)
    assert last["critic_loss"] < 0.5 * first["critic_loss"]


def test_without_edge_diffusion_the_denoiser_sees_the_knn_graph_and_l_ce_is_off():
    task = random_task(num_agents=5)
    learner = make_learner(dataclasses.replace(TINY, edge_diffusion=False), task=task)
    batch = random_batch(task, 8, seed=0)
    seen = record_adjacencies(learner.denoiser)
    losses = learner.update(batch)
    knn = learner.processes.coordination_graph(batch["observations"]).symmetric_adjacency
    assert losses["edge_loss"] == 0.0
    assert len(seen) == 1 and torch.equal(seen[0], knn)


def test_with_edge_diffusion_the_denoiser_sees_noisy_edges_and_l_ce_is_on():
    task = random_task(num_agents=5)
    learner = make_learner(task=task)
    batch = random_batch(task, 64, seed=0)
    seen = record_adjacencies(learner.denoiser)
    losses = learner.update(batch)
    knn = learner.processes.coordination_graph(batch["observations"]).symmetric_adjacency
    assert losses["edge_loss"] > 0.0
    assert (seen[0] != knn).any(dim=(1, 2)).float().mean() > 0.3


def test_the_isotropic_ablation_uses_identity_node_noise():
    learner = make_learner(dataclasses.replace(TINY, isotropic=True))
    actions = torch.rand(4, 3, 2)
    neighbours = torch.tensor([[1], [0], [0]]).expand(4, 3, 1)
    covariance = learner.processes.nodes.covariance(actions, neighbours)
    assert torch.equal(covariance, torch.eye(2).expand(4, 3, 2, 2))
    anisotropic = make_learner().processes.nodes.covariance(actions, neighbours)
    assert (anisotropic - torch.eye(2)).abs().max() > 0.05


def test_state_dict_round_trip_continues_identically():
    learner = make_learner()
    batch = random_batch(learner.task, 16, seed=0)
    learner.update(batch)
    clone = make_learner(seed=5)
    clone.load_state_dict(copy.deepcopy(learner.state_dict()))
    assert learner.update(batch) == clone.update(batch)
    assert torch.equal(parameters(learner.denoiser), parameters(clone.denoiser))
