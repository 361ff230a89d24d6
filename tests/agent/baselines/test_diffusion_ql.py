import dataclasses
import json
from pathlib import Path

import pytest
import torch

from mcgd_agent.base.checkpoint import stored_config
from mcgd_agent.baselines.config import DiffusionQLConfig
from mcgd_agent.baselines.diffusion_policy import reverse_chain
from mcgd_agent.training.config import TrainConfig, split_config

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
    for step in range(300):
        batch = random_batch(TASK, 64, seed=step)
        batch["actions"] = CENTRES + 0.05 * torch.randn(64, 3, 2, generator=stream)
        learner.update(batch)
    policy = learner.make_policy(seed=0)
    actions = torch.as_tensor(policy.act(torch.randn(500, 3, 6, generator=stream).numpy()))
    assert (actions.mean(dim=0) - CENTRES).abs().max() < 0.03
    assert actions.std(dim=0).max() < 0.1


@pytest.mark.parametrize("prediction", ["noise", "clean"])
def test_the_reverse_chain_runs_every_step_down_to_the_last_prediction(prediction):
    learner = make_learner("diffusion-ql", task=TASK, diffusion_steps=4, prediction=prediction)
    calls = []
    forward = learner.denoisers.forward

    def recording_forward(noisy_actions, steps, observations):
        predicted = forward(noisy_actions, steps, observations)
        calls.append((steps.tolist(), noisy_actions, predicted))
        return predicted

    learner.denoisers.forward = recording_forward
    observations = torch.randn(5, 3, 6, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        actions = reverse_chain(learner.denoisers, learner.nodes, observations)
    assert [steps for steps, _, _ in calls] == [[k] * 5 for k in (4, 3, 2, 1)]
    _, last_input, last_output = calls[-1]
    if prediction == "clean":
        assert torch.equal(actions, last_output)
    else:  # a_hat_0 = (a_1 - sqrt(1 - alpha_bar_1) z_hat) / sqrt(alpha_bar_1), clipped
        alpha_bar = float(learner.nodes.schedule.alpha_bars[1])
        implied = (last_input - (1 - alpha_bar) ** 0.5 * last_output) / alpha_bar**0.5
        torch.testing.assert_close(actions, implied.clamp(-1, 1))


def test_acting_executes_the_drawn_action_the_critics_rate_highest():
    # tanh-bounded clean predictions: no two drawn actions tie at the clip of [-1, 1]
    learner = make_learner("diffusion-ql", task=TASK, action_samples=8, prediction="clean")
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


def test_ema_denoisers_are_a_copy_during_warm_up_then_decay_at_0_995_every_5_updates():
    learner = make_learner("diffusion-ql", task=TASK, ema_start=1, ema_decay=0.995)
    assert learner.config.ema_every == 5
    batch = random_batch(TASK, 8, seed=0)
    learner.update(batch)
    assert torch.equal(parameters(learner.ema_denoisers), parameters(learner.denoisers))
    before = parameters(learner.ema_denoisers)
    for _ in range(4):  # updates 1..4: no EMA step
        learner.update(batch)
        assert torch.equal(parameters(learner.ema_denoisers), before)
    learner.update(batch)  # update 5
    expected = 0.995 * before + 0.005 * parameters(learner.denoisers)
    assert torch.allclose(parameters(learner.ema_denoisers), expected, atol=1e-7)


def test_a_run_stored_before_the_authors_settings_loads_as_it_trained():
    run = Path(__file__).parents[3] / "results/standard/halfcheetah-2x3/diffusion-ql-seed0"
    values = json.loads((run / "config.json").read_text())
    values.pop("algo")
    _, fields = split_config(values, TrainConfig, DiffusionQLConfig)
    config = stored_config(DiffusionQLConfig, fields)
    assert (config.prediction, config.hidden_layers, config.activation) == ("clean", 2, "relu")
    assert (config.ema_every, config.noise_schedule, config.grad_clip) == (1, "cosine", 10.0)
    learner = make_learner("diffusion-ql", task=TASK, **dataclasses.asdict(config))
    linear = [name for name in learner.denoisers.state_dict() if name.endswith("weight")]
    assert len(linear) == 3 + 2 and not learner.denoisers.predicts_noise  # 3 MLP + 2 step MLP
    assert DiffusionQLConfig().hidden_layers == 3 and DiffusionQLConfig().prediction == "noise"


@pytest.mark.parametrize(
    ("env_id", "quality", "grad_clip"),
    [
        ("mcgd/HalfCheetah-2x3-v0", "medium", 9.0),
        ("mcgd/HalfCheetah-2x3-v0", "good", 7.0),
        ("mcgd/Ant-2x4-v0", "medium-replay", 2.0),
        ("mcgd/Spread-v0", "medium-replay", 9.0),
    ],
)
def test_diffusion_ql_takes_its_authors_gradient_norm_by_dataset(env_id, quality, grad_clip):
    from mcgd_agent.training.algorithms import algorithm

    config = algorithm("diffusion-ql").default_config(env_id, quality)
    assert config == dataclasses.replace(DiffusionQLConfig(), grad_clip=grad_clip)
