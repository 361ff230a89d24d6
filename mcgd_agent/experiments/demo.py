"""``mcgd demo``: the suite end to end in a few minutes on a laptop-class CPU.

1. generate a small Spread dataset from the shipped expert behaviour policy;
2. train MCGD and the behaviour-cloning baseline (MA-BC) on it briefly;
3. score uniform random actions, the expert behaviour policy, BC and MCGD in the standard,
   attribute-shifted and dropout worlds (same seeds for all);
4. print the table, save it as a bar plot, and save a picture of MCGD's episodes under the
   three shifts.

A demo's budget is short for MCGD, which learns more slowly than BC: where MCGD scores below BC
in the standard world the demo says so beside the table (:func:`budget_note`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from mcgd_agent.mcgd.config import MCGDConfig
from mcgd_agent.training.config import TrainConfig
from mcgd_envs.evaluation import evaluate_under_shifts, format_table
from mcgd_envs.policies import EnvInfo, RandomPolicy, SeededPolicy
from mcgd_envs.score_plot import plot_shift_scores
from mcgd_envs.trajectory_plot import plot_shift_trajectories

ENV_ID = "mcgd/Spread-v0"
FULL_BUDGET = 2_000
"""Training steps at which MCGD reached the data's return on Spread expert data in the defaults
sweep (``docs/sweeps/mcgd-defaults-2.json``, docs/research/mcgd-defaults.md)."""


def demo_config(steps: int) -> MCGDConfig:
    """MCGD for a run of only ``steps`` steps: the EMA only from the end (so the policy is the
    trained network itself)."""
    return MCGDConfig(ema_start=steps)


class NoisyBehaviorPolicy(SeededPolicy):
    """A behaviour policy with the rollout noise of its datasets, as a batched policy.

    Args:
        behavior: a ``data_tools.behavior.policy.BehaviorPolicy`` (noise included).
    """

    def __init__(self, behavior: Any) -> None:
        self.behavior = behavior
        self.reset()

    def act_batch(self, observations: np.ndarray, states: np.ndarray | None = None) -> np.ndarray:
        """``(B, N, act_dim)`` actions for ``observations (B, N, obs_dim)``, ``states (B, S)``."""
        return self.behavior.act(observations, states, self.rng)


def run_demo(out: Path, episodes: int, steps: int, eval_episodes: int, seed: int) -> str:
    """Runs the four stages into ``out``; returns the printed results table."""
    # torch comes in with these, only when the demo runs, so that `mcgd` starts fast
    from data_tools.behavior.levels import ROLLOUT_NOISE
    from data_tools.behavior.policy import BehaviorPolicy
    from data_tools.generation.generate import generate
    from mcgd_agent.base.device import resolve_device
    from mcgd_agent.training.algorithms import algorithm, load_policy
    from mcgd_agent.training.trainer import Trainer

    device = resolve_device("cpu")  # the demo's two minutes are set for one CPU core
    out.mkdir(parents=True, exist_ok=True)
    dataset = generate(ENV_ID, "expert", episodes, seed, out / "spread-expert.h5", overwrite=True)
    train_config = TrainConfig(steps=steps, seed=seed, eval_every=0, checkpoint_every=steps)
    bc_config = algorithm("bc").default_config(ENV_ID)
    for algo, config in (("mcgd", demo_config(steps)), ("bc", bc_config)):
        run_dir = out / f"{algo}-run"
        Trainer(dataset, run_dir, algo, train_config, config, device).train(progress=True)
    expert = BehaviorPolicy.shipped(ENV_ID, "expert", noise_std=ROLLOUT_NOISE["mpe"])
    mcgd = load_policy(out / "mcgd-run", seed=seed, device=device)
    policies = {
        "uniform random": RandomPolicy(EnvInfo.of(ENV_ID)),
        "expert behaviour (data)": NoisyBehaviorPolicy(expert),
        f"BC ({steps} steps)": load_policy(out / "bc-run", seed=seed, device=device),
        f"MCGD ({steps} steps)": mcgd,
    }
    seeds = (seed, seed + 1)
    results = {
        name: evaluate_under_shifts(ENV_ID, policy, episodes=eval_episodes, seeds=seeds)
        for name, policy in policies.items()
    }
    scores = plot_shift_scores(results, out / "scores.png")
    mcgd.reset(seed=seed)
    picture = plot_shift_trajectories(
        ENV_ID, mcgd.act_batch, seed, out / "mcgd-shifts.png", policy_name="MCGD"
    )
    table = format_table(ENV_ID, results)
    note = budget_note(results[f"MCGD ({steps} steps)"], results[f"BC ({steps} steps)"], steps)
    return (
        f"{table}\n\nmean team return ± std over seeds {list(seeds)}, "
        f"{eval_episodes} episodes each; plot: {scores}; MCGD's episodes: {picture}" + note
    )


def budget_note(mcgd: dict[str, Any], bc: dict[str, Any], steps: int) -> str:
    """The sentence that says a standard-world score of MCGD below BC's is the demo's short
    budget (empty where MCGD is not below, or the budget is not short)."""
    if mcgd["none"]["mean"] >= bc["none"]["mean"] or steps >= FULL_BUDGET:
        return ""
    return (
        f"\nMCGD trails BC here because {steps} steps are too few for it, not because of the "
        f"shifts: on Spread expert data it needs about {FULL_BUDGET:,} steps to reach the data's "
        f"return (docs/research/mcgd-defaults.md); 'mcgd demo --steps {FULL_BUDGET}' shows it."
    )
