"""The diagnostics every Q-based learner logs beside its losses: the critics' values of the data's
and of the policy's actions and their gap, the weighted Q term, and the gradient norms before
clipping."""

import pytest
import torch
from torch import nn

from mcgd_agent.base.learning import adam, gradient_step
from mcgd_agent.mcgd.learner import MCGDLearner

from .agent_testing import TINY, random_batch, random_task
from .baselines.baseline_testing import make_learner

Q_LEARNERS = ("matd3bc", "omar", "diffusion-ql", "mcgd")


def learner(algo: str):
    if algo == "mcgd":
        task = random_task()
        return MCGDLearner(TINY, task, torch.zeros(task.obs_dim), torch.ones(task.obs_dim), 0)
    return make_learner(algo)


def squared_loss(module: nn.Module) -> torch.Tensor:
    return (module(torch.linspace(-1, 1, 12).view(4, 3)) - 5.0).square().sum()


@pytest.mark.parametrize("grad_clip", [0.0, 0.1, 1e6])
def test_gradient_step_returns_the_norm_before_clipping(grad_clip):
    torch.manual_seed(0)
    module = nn.Linear(3, 2)
    reference = nn.Linear(3, 2)
    reference.load_state_dict(module.state_dict())
    squared_loss(reference).backward()
    expected = torch.cat([p.grad.flatten() for p in reference.parameters()]).norm()
    optimizer = adam(module.parameters(), 1e-3)
    logs, norm = gradient_step(optimizer, module, grad_clip, lambda: (squared_loss(module), {}))
    assert logs == {}
    assert float(norm) == pytest.approx(float(expected), rel=1e-6)
    assert float(expected) > 1.0  # the clip at 0.1 cut it: the norm is still the unclipped one
    clipped = torch.cat([p.grad.flatten() for p in module.parameters()]).norm()
    assert float(clipped) == pytest.approx(min(float(expected), grad_clip or 1e9), rel=1e-5)


@pytest.mark.parametrize("algo", Q_LEARNERS)
def test_every_q_learner_logs_its_values_gap_terms_and_gradient_norms(algo):
    subject = learner(algo)
    losses = subject.update(random_batch(random_task(), 16, seed=3))
    names = {"q_mean", "q_policy", "q_gap", "q_term", "critic_grad_norm", "policy_grad_norm"}
    assert names <= set(losses)
    assert float(losses["q_gap"]) == pytest.approx(
        float(losses["q_policy"]) - float(losses["q_mean"]), abs=1e-6
    )
    assert float(losses["critic_grad_norm"]) > 0 and float(losses["policy_grad_norm"]) > 0
    if algo == "omar":
        total = float(losses["imitation_term"]) + float(losses["q_term"])
        assert total == pytest.approx(float(losses["actor_loss"]), rel=1e-5, abs=1e-7)
    if algo == "matd3bc":
        total = float(losses["action_loss"]) + float(losses["q_term"])
        assert total == pytest.approx(float(losses["actor_loss"]), rel=1e-5, abs=1e-7)
        assert abs(float(losses["q_term"])) <= subject.config.td3_bc_alpha + 1e-6  # scale-free
    if algo in ("diffusion-ql", "mcgd"):
        weighted = subject.config.q_weight * float(losses["q_loss"])
        assert float(losses["q_term"]) == pytest.approx(weighted, rel=1e-6)
