"""``mcgd envs``: the environment package's subcommands."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from mcgd_envs.evaluation import evaluate_under_shifts, format_table
from mcgd_envs.registry import make_parallel, registered_ids, spec, vector_env
from mcgd_envs.rollout import ActFunction
from mcgd_envs.trajectory_plot import plot_shift_trajectories

BASE_FAMILY_IDS = ("mcgd/Spread-v0", "mcgd/HalfCheetah-2x3-v0")


def _describe(env_id: str) -> str:
    env = make_parallel(env_id)
    agents = list(env.possible_agents)
    observation = env.observation_space(agents[0])
    action = env.action_space(agents[0])
    env.close()
    return (
        f"{env_id}\n    {spec(env_id).description}\n"
        f"    agents: {', '.join(agents)}\n"
        f"    per agent: observation {observation.shape} {observation.dtype}, "
        f"action Box({action.low.min():g}, {action.high.max():g}, {action.shape}, {action.dtype})"
    )


def _list_envs(args: argparse.Namespace) -> int:
    ids = [env_id for env_id in registered_ids() if args.family in (None, spec(env_id).family)]
    for env_id in ids:
        print(_describe(env_id))
    return 0


def uniform_random_policy(act_dim: int, seed: int) -> ActFunction:
    """Uniform random actions in ``[-1, 1]``, from a generator seeded with ``seed``."""
    rng = np.random.default_rng(seed)
    return lambda observations, states: rng.uniform(-1, 1, (*observations.shape[:2], act_dim))


def _demo(args: argparse.Namespace) -> int:
    print("Stepping every task with random actions (vector_env, 16 worlds, 200 steps):")
    for env_id in [i for i in registered_ids() if "Shift-v" not in i and "Dropout-v" not in i]:
        env = vector_env(env_id, 16, seed=0)
        act = uniform_random_policy(env.act_dim, 0)
        observations, _ = env.reset(seed=0)
        start = time.perf_counter()
        for _ in range(200):
            observations, *_ = env.step(act(observations, None))
        rate = 16 * 200 / (time.perf_counter() - start)
        print(f"  {env_id:26s} obs {observations.shape}  {rate:>12,.0f} env-steps/s")
    print("\nUniform random actions under the shifts (mean team return, 2 seeds):")
    for env_id in BASE_FAMILY_IDS:
        act = uniform_random_policy(vector_env(env_id, 1).act_dim, 0)
        results = evaluate_under_shifts(env_id, act, episodes=args.episodes, seeds=(0, 1))
        print(format_table(env_id, results, "uniform random") + "\n")
    picture = plot_shift_trajectories(
        "mcgd/Spread-v0",
        uniform_random_policy(2, 0),
        0,
        Path(args.picture),
        policy_name="uniform random",
    )
    print(f"saved {picture}")
    return 0


def add_commands(subparsers: argparse._SubParsersAction) -> None:
    """Mounts ``mcgd envs`` and ``mcgd demo`` on the ``mcgd`` command."""
    envs = subparsers.add_parser("envs", help="list every registered environment id")
    envs.add_argument("--family", choices=["mpe", "mamujoco"], help="only this family")
    envs.set_defaults(handler=_list_envs)
    demo = subparsers.add_parser(
        "demo", help="step every task, score random actions under the shifts, save a picture"
    )
    demo.add_argument("--episodes", type=int, default=16, help="episodes per seed and shift")
    demo.add_argument("--picture", default="demo-shifts.png", help="where to save the picture")
    demo.set_defaults(handler=_demo)
