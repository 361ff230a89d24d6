import torch

from mcgd_agent.baselines.diffusion_policy import reverse_chain

from ..agent_testing import random_batch, random_task
from .baseline_testing import make_learner, parameters

TASK = random_task(num_agents=3, obs_dim=6, act_dim=2)
CENTRES = torch.tensor([[0.5, -0.3], [-0.7, 0.2], [0.1, 0.8]])
"""Agent ``i``'s actions in the one-mode data: ``CENTRES[i] + N(0, 0.05^2)``."""


def test_without_the_q_term_the_policy_imitates_a_one_mode_action_distribution():
    learner = make_learner(
        "diffusion-ql", task=TASK, q_weight=0.0, ema_start=10**6, action_samples=1
    )  # the EMA stays a copy
    stream = torch.Generator().manual_seed(0)
    for step in range(150):
        batch = random_batch(TASK, 64, seed=step)
        batch["actions"] = CENTRES + 0.05 * torch.randn(64, 3, 2, generator=stream)
        learner.update(batch)
    policy = learner.make_policy(seed=0)
    actions = torch.as_tensor(policy.act(torch.randn(500, 3, 6, generator=stream).numpy()))
    assert (actions.mean(dim=0) - CENTRES).abs().max() < 0.03
    assert actions.std(dim=0).max() < 0.1


def test_the_reverse_chain_runs_every_step_down_to_the_last_prediction():
    learner = make_learner("diffusion-ql", task=TASK, diffusion_steps=4)
    calls = []
    forward = learner.denoisers.forward

    def recording_forward(noisy_actions, steps, observations):
        predicted = forward(noisy_actions, steps, observations)
        calls.append((steps.tolist(), predicted))
        return predicted

    learner.denoisers.forward = recording_forward
    observations = torch.randn(5, 3, 6, generator=torch.Generator().manual_seed(0))
    actions = reverse_chain(learner.denoisers, learner.nodes, observations)
    assert [steps for steps, _ in calls] == [[k] * 5 for k in (4, 3, 2, 1)]
    assert torch.equal(actions, calls[-1][1])


def test_acting_executes_the_drawn_action_the_critics_rate_highest():
    learner = make_learner("diffusion-ql", task=TASK, action_samples=8)
    policy = learner.make_policy(seed=0)
    policy.critics.min_q = lambda inputs, actions: 1e8 * actions[..., 0]  # prefer a large a_0
    observations = torch.randn(5, 3, 6, generator=torch.Generator().manual_seed(0))
    with torch.inference_mode():
        drawn = reverse_chain(
            policy.denoisers, policy.nodes, observations.repeat(8, 1, 1), policy.generator
        ).view(8, 5, 3, 2)
    policy.reset()
    actions = torch.as_tensor(policy.act(observations.numpy()))
    best = drawn[..., 0].argmax(dim=0)
    expected = drawn.gather(0, best[None, ..., None].expand(1, 5, 3, 2))[0]
    torch.testing.assert_close(actions, expected)


def test_ema_denoisers_are_a_copy_during_warm_up_then_decay_at_0_995():
    learner = make_learner("diffusion-ql", task=TASK, ema_start=1, ema_decay=0.995)
    batch = random_batch(TASK, 8, seed=0)
    learner.update(batch)
    assert torch.equal(parameters(learner.ema_denoisers), parameters(learner.denoisers))
    before = parameters(learner.ema_denoisers)
    learner.update(batch)
    expected = 0.995 * before + 0.005 * parameters(learner.denoisers)
    assert torch.allclose(parameters(learner.ema_denoisers), expected, atol=1e-7)
