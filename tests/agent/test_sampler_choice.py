"""Does the sampler choose the action its critics prefer? A toy with a known best action.

Every agent's data holds two modes, ``-0.6`` and ``+0.6`` (std 0.05), equally often, whatever it
observes; one-step episodes reward the positive mode with 1 and the negative with 0. With
``q_weight = 0`` and no edge diffusion MCGD is a diffusion model that clones the data, and its
critics learn that the positive mode is worth 1. What each sampler then executes (measured on 512
observations; docs/agent.md, section "Why MCGD trailed its baselines"):

- DDPM from one candidate: both modes, about half each: the diffusion clone of the data;
- Algorithm 1 (the best of 50 uniform candidates starts a "replace" or DDPM chain): the same
  share as one candidate: the critics' choice does not survive the chain;
- the same start with DDIM: the positive mode (a deterministic chain carries its start through);
- ``selection="final"`` with DDPM: the positive mode, inside the data's modes.
"""

import dataclasses

import pytest
import torch

from mcgd_agent.mcgd.config import MCGDConfig
from mcgd_agent.mcgd.learner import MCGDLearner
from mcgd_agent.mcgd.sampler import sample_actions
from mcgd_envs.policies import EnvInfo

NUM_AGENTS, OBS_DIM, BATCH = 3, 4, 128
TOY = EnvInfo("toy", ("agent_0", "agent_1", "agent_2"), OBS_DIM, 1, NUM_AGENTS * OBS_DIM)
CLONE = MCGDConfig(
    q_weight=0.0,
    edge_diffusion=False,
    hidden_dim=32,
    num_layers=1,
    num_heads=2,
    critic_hidden_dim=64,
    diffusion_steps=10,
    noise_schedule="cosine",
    sampling_steps=10,
    target_sampling_steps=2,
    denoiser_lr=2e-3,
    critic_lr=2e-3,
    ema_decay=0.9,
    ema_start=0,
)
"""A small, fast diffusion clone (300 updates take about 15 s)."""


def toy_batch(generator: torch.Generator) -> dict[str, torch.Tensor]:
    observations = torch.randn(BATCH, NUM_AGENTS, OBS_DIM, generator=generator)
    signs = torch.randint(0, 2, (BATCH, NUM_AGENTS, 1), generator=generator) * 2 - 1
    actions = 0.6 * signs + 0.05 * torch.randn(BATCH, NUM_AGENTS, 1, generator=generator)
    return {
        "observations": observations,
        "next_observations": torch.randn(BATCH, NUM_AGENTS, OBS_DIM, generator=generator),
        "actions": actions.clamp(-1.0, 1.0),
        "rewards": (signs[..., 0] > 0).float(),
        "terminations": torch.ones(BATCH),
    }


@pytest.fixture(scope="module")
def clone() -> MCGDLearner:
    learner = MCGDLearner(CLONE, TOY, torch.zeros(OBS_DIM), torch.ones(OBS_DIM), seed=0)
    generator = torch.Generator().manual_seed(1)
    for _ in range(300):
        learner.update(toy_batch(generator))
    return learner


def executed(learner: MCGDLearner, **settings) -> tuple[float, float]:
    """The share of executed actions in the positive mode, and the share within 0.15 of a mode."""
    sampler = dataclasses.replace(learner.config.sampler_settings(), **settings)
    observations = torch.randn(512, NUM_AGENTS, OBS_DIM, generator=torch.Generator().manual_seed(2))
    actions = sample_actions(
        learner.ema_denoiser,
        learner.critics,
        learner.processes,
        observations,
        sampler,
        torch.Generator().manual_seed(3),
    )
    near_a_mode = ((actions.abs() - 0.6).abs() < 0.15).float().mean()
    return float((actions > 0).float().mean()), float(near_a_mode)


def test_the_critics_learned_which_mode_is_worth_more(clone):
    observations = torch.randn(64, NUM_AGENTS, OBS_DIM, generator=torch.Generator().manual_seed(4))
    inputs = clone.critics.inputs(
        observations, clone.processes.coordination_graph(observations).neighbours
    )
    with torch.no_grad():
        values = [
            clone.critics.min_q(inputs, torch.full((64, NUM_AGENTS, 1), a)).mean()
            for a in (-0.6, 0.6)
        ]
    assert float(values[1] - values[0]) > 0.5


def test_without_the_q_term_and_graph_mcgd_clones_both_modes(clone):
    positive, near_a_mode = executed(clone, node_update="ddpm", num_candidates=1)
    assert 0.35 < positive < 0.65 and near_a_mode > 0.85


@pytest.mark.parametrize("node_update", ["replace", "ddpm"])
def test_algorithm_1s_start_choice_does_not_survive_a_replace_or_ddpm_chain(clone, node_update):
    chosen, _ = executed(clone, node_update=node_update, num_candidates=50)
    unchosen, _ = executed(clone, node_update=node_update, num_candidates=1)
    assert abs(chosen - unchosen) < 0.1 and chosen < 0.7


def test_a_ddim_chain_carries_the_chosen_start_to_the_best_mode(clone):
    positive, near_a_mode = executed(clone, node_update="ddim", num_candidates=50)
    assert positive > 0.95 and near_a_mode > 0.9


def test_choosing_among_final_ddpm_samples_picks_the_best_mode(clone):
    positive, near_a_mode = executed(
        clone, node_update="ddpm", num_candidates=50, selection="final"
    )
    assert positive > 0.95 and near_a_mode > 0.9


def test_replace_chains_on_a_fixed_graph_are_deterministic_so_a_final_choice_is_void(clone):
    assert executed(clone, node_update="replace", num_candidates=50, selection="final") == (
        executed(clone, node_update="replace", num_candidates=1)
    )
