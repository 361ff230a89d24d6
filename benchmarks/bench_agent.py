"""Agent speed: the training step of every algorithm against an earlier revision's, and the
latency of one MCGD joint decision.

Run ``python -m benchmarks.bench_agent`` from the repository root (``--help`` for options).
Networks are untrained (speed does not depend on the weights) at each algorithm's defaults;
observations are Spread-sized (18 per agent, 2-D actions). Every number is a median; other
processes on the machine shift them, so compare numbers from one run.

- training (:mod:`benchmarks.training_step`, one CPU thread): for every algorithm, today's
  ``update`` on batches of 256 transitions of 3 agents and the same update of the revision
  ``--baseline`` (default :data:`BASELINE_REVISION`, the step before it was made lean),
  each in its own process started in a folder holding that version's packages, the two taking
  turns ``--rounds`` times. Reported: updates/s, FLOPs per update, the GFLOP/s reached
  against a large matrix product on the same core in the same process, the torch operations
  per update (``torch.profiler``, nested ones included) with the most frequent ones, and the
  share of the profiled time spent in matrix products (what bounds the step from below); and
  what ``STACKED_SEEDS`` seeds trained as one stack gain per seed over that many updates one
  after another, beside the ceiling of that gain (one plain update on that many batches);
- decisions: ``MCGDPolicy.act`` for 3-64 agents, on 1 and on 64 environments at once (the
  per-environment latency is the batch's time over 64): at the default K with the chains of
  Algorithm 1 (``per_agent``: one chain per agent) and one chain per environment (``shared``),
  and shared chains at K = 50 with all 50 reverse steps and a strided 10.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
from collections.abc import Callable

import numpy as np
import torch

from benchmarks.step_comparison import (
    BASELINE_REVISION,
    compare_training_steps,
    stacking_gains,
)
from benchmarks.timing import SMOKE_HELP, print_table
from mcgd_agent.mcgd.config import MCGDConfig
from mcgd_agent.mcgd.learner import MCGDLearner
from mcgd_envs.policies import EnvInfo

OBS_DIM = 18
ACT_DIM = 2
SLOW_SECONDS = 20.0
"""A decision slower than this is timed once, not ``repeats`` times."""
STACKED_SEEDS = 5
MAX_NODES = 1 << 16
"""Configurations whose chains hold more nodes than this in all are skipped (minutes each)."""


def make_learner(num_agents: int, config: MCGDConfig) -> MCGDLearner:
    agents = tuple(f"agent_{i}" for i in range(num_agents))
    task = EnvInfo("mcgd/Spread-v0", agents, OBS_DIM, ACT_DIM, len(agents) * OBS_DIM)
    return MCGDLearner(config, task, torch.zeros(OBS_DIM), torch.ones(OBS_DIM), seed=0)


def median_seconds(run: Callable[[], object], repeats: int) -> float:
    """Median wall time of ``run`` (timed once if the first call is slower than SLOW_SECONDS)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        times.append(time.perf_counter() - start)
        if times[0] > SLOW_SECONDS:
            break
    return statistics.median(times)


def decision_latency(
    num_agents: int, batch: int, chains: str, steps: tuple[int, int], repeats: int
) -> float:
    """Median seconds of one ``act`` call on ``batch`` environments of ``num_agents`` agents,
    ``steps = (K, m)``: the diffusion steps and the reverse steps of acting."""
    diffusion_steps, sampling_steps = steps
    config = dataclasses.replace(
        MCGDConfig(),
        chains=chains,
        diffusion_steps=diffusion_steps,
        sampling_steps=sampling_steps,
        target_sampling_steps=min(5, diffusion_steps),
    )
    policy = make_learner(num_agents, config).make_policy(seed=0)
    observations = np.random.default_rng(0).normal(size=(batch, num_agents, OBS_DIM))
    observations = observations.astype(np.float32)
    policy.act(observations)  # warm-up
    return median_seconds(lambda: policy.act(observations), repeats)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs per number (median)")
    parser.add_argument("--threads", type=int, default=1, help="torch CPU threads (decisions)")
    parser.add_argument("--agents", type=int, nargs="+", default=[3, 8, 16, 32, 64])
    parser.add_argument("--train-steps", type=int, default=10, help="updates per timed run")
    parser.add_argument("--rounds", type=int, default=3, help="processes per version (median)")
    parser.add_argument(
        "--baseline",
        default=BASELINE_REVISION,
        help="the git revision whose training step is timed beside today's ('none': skip it)",
    )
    parser.add_argument("--skip-decisions", action="store_true", help="time the training only")
    parser.add_argument(
        "--stack-device", default="cpu", help="where the seed stacks are timed (cpu, cuda)"
    )
    parser.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = parser.parse_args()
    if args.smoke:
        args.repeats, args.agents, args.train_steps, args.rounds = 1, [3], 1, 1
    baseline = None if args.baseline == "none" else args.baseline
    compare_training_steps(baseline, args.train_steps, args.repeats, args.rounds)
    stacking_gains(
        STACKED_SEEDS, args.train_steps, args.repeats, args.rounds, device=args.stack_device
    )
    if args.skip_decisions:
        return
    torch.set_num_threads(args.threads)
    print(f"\ntorch threads: {args.threads}, K = {MCGDConfig().diffusion_steps}\n")
    rows = []
    default_steps = (MCGDConfig().diffusion_steps,) * 2
    for chains, steps in (
        ("per_agent", default_steps),
        ("shared", default_steps),
        ("shared", (50, 50)),
        ("shared", (50, 10)),
    ):
        for num_agents in args.agents:
            row: list[object] = [chains, *steps, num_agents]
            for batch in (1, 64):
                nodes = batch * num_agents * (num_agents if chains == "per_agent" else 1)
                if nodes > MAX_NODES:
                    row.append("skipped")
                    continue
                seconds = decision_latency(num_agents, batch, chains, steps, args.repeats)
                row.append(1e3 * seconds / batch)
            rows.append(row)
            print(*row, flush=True)
    header = ["chains", "K", "reverse steps", "agents", "ms / decision (B=1)", "ms / env (B=64)"]
    print_table(header, rows)


if __name__ == "__main__":
    main()
