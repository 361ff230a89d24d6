import torch

from ..agent_testing import random_task
from .baseline_testing import make_learner

TASK = random_task(num_agents=3, obs_dim=6, act_dim=2)
WEIGHTS = 0.5 * torch.randn(3, 6, 2, generator=torch.Generator().manual_seed(0)) / 6**0.5
"""Agent ``i``'s action is ``o_i @ WEIGHTS[i]`` (std about 0.45, rarely clipped)."""


def linear_batch(batch_size, generator):
    observations = torch.randn(batch_size, 3, 6, generator=generator)
    actions = torch.einsum("bno,nod->bnd", observations, WEIGHTS).clamp(-1, 1)
    return {"observations": observations, "actions": actions}


def test_bc_learns_a_linear_policy_to_a_small_fraction_of_the_action_variance():
    learner = make_learner("bc", task=TASK, actor_hidden_dim=64)
    stream = torch.Generator().manual_seed(1)
    for _ in range(300):
        learner.update(linear_batch(128, stream))
    held_out = linear_batch(1000, torch.Generator().manual_seed(2))
    with torch.no_grad():
        predicted = learner.actors(held_out["observations"])
    error = (predicted - held_out["actions"]).square().mean()
    assert error < 0.02 * held_out["actions"].var()


def test_the_action_loss_is_the_mean_squared_error_before_the_step():
    learner = make_learner("bc", task=TASK)
    batch = linear_batch(16, torch.Generator().manual_seed(3))
    with torch.no_grad():
        expected = (learner.actors(batch["observations"]) - batch["actions"]).square().mean()
    assert learner.update(batch)["action_loss"] == expected.item()
