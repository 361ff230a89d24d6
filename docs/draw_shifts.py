"""Draws docs/shifts.png: one Spread episode under the same policy in the standard,
attribute-shifted and dropout worlds (agent_1 drops out at step 8).

    python docs/draw_shifts.py [--seed 3] [--out docs/shifts.png]

The policy is the shipped Spread expert behaviour policy.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from data_tools.behavior.policy import BehaviorPolicy
from mcgd_envs.trajectory_plot import plot_shift_trajectories

ENV_ID = "mcgd/Spread-v0"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=3)
    parser.add_argument("--out", default=str(Path(__file__).with_name("shifts.png")))
    args = parser.parse_args()
    expert = BehaviorPolicy.shipped(ENV_ID, "expert")
    options = {"dropout": {"agent": "agent_1", "dropout_step": 8}}
    path = plot_shift_trajectories(
        ENV_ID,
        expert.act,
        args.seed,
        Path(args.out),
        policy_name="expert behaviour policy",
        shift_options=options,
    )
    print(f"saved {path}")


if __name__ == "__main__":
    main()
