"""What one training step of one algorithm costs, measured in this process on one CPU thread:
updates per second, FLOPs per update, the GFLOP/s of a large matrix product on the same core,
the torch operations an update dispatches, the share of its profiled time spent in matrix
products, and how often it reads a tensor back to the host.

:mod:`benchmarks.bench_agent` runs this module once per algorithm and per version of the
suite (today's tree and an earlier revision's, each process importing the packages of the
folder it starts in), so it reads only what every version of the learner protocol offers:
``algorithm(name).learner_class(config, task, mean, std, seed=0)`` and ``update(batch)``.

``python -m benchmarks.training_step --algo mcgd`` prints one JSON object; ``--compiled`` times
the update under ``torch.compile`` (with its compile time), ``--plain-allocator`` in a process
whose memory allocator is left as it starts.
"""

from __future__ import annotations

import argparse
import collections
import dataclasses
import json
import statistics
import time
from collections.abc import Callable, Mapping

import torch
from torch.profiler import profile
from torch.utils.flop_counter import FlopCounterMode

NUM_AGENTS, OBS_DIM, ACT_DIM, BATCH_SIZE = 3, 18, 2, 256
"""A Spread-sized batch: 3 agents, 18 observation and 2 action entries each, 256 transitions."""
ENV_ID = "mcgd/Spread-v0"
MATRIX_SIZE = 1024
"""The side of the square matrix product whose speed is the core's reference."""
MATRIX_PRODUCTS = frozenset(
    {"aten::mm", "aten::bmm", "aten::addmm", "aten::baddbmm", "aten::addbmm"}
)
"""The operations whose self time counts as matrix products (attention's are not among them)."""
TOP_OPERATIONS = 5


def make_learner(name: str, earlier: bool = False, seed: int = 0, device: str = "cpu"):
    """The learner of algorithm ``name`` at its defaults on a Spread-sized task, ``seed``; with
    ``earlier``, at the values of the fields its config gained since the baseline revision
    (the config class's ``EARLIER_DEFAULTS``: Diffusion-QL's x0, ReLU, two-layer networks), so
    that both revisions time the same networks."""
    from mcgd_agent.training.algorithms import algorithm
    from mcgd_envs.policies import EnvInfo

    agents = tuple(f"agent_{i}" for i in range(NUM_AGENTS))
    task = EnvInfo(ENV_ID, agents, OBS_DIM, ACT_DIM, NUM_AGENTS * OBS_DIM)
    entry = algorithm(name)
    config = entry.default_config(ENV_ID)
    if earlier:
        config = dataclasses.replace(config, **getattr(config, "EARLIER_DEFAULTS", {}))
    mean, std = torch.zeros(OBS_DIM), torch.ones(OBS_DIM)
    return entry.learner_class(config, task, mean, std, seed=seed, device=device)


def random_batch(
    seed: int = 0, batch_size: int = BATCH_SIZE, device: str = "cpu"
) -> dict[str, torch.Tensor]:
    """A batch of random transitions: ``observations`` and ``next_observations`` ``(B, n,
    obs_dim)``, ``actions`` ``(B, n, d)`` in ``[-1, 1]``, ``rewards`` ``(B, n)``,
    ``terminations`` ``(B,)``, on ``device``."""
    stream = torch.Generator().manual_seed(seed)
    shape = (batch_size, NUM_AGENTS)
    batch = {
        "observations": torch.randn(*shape, OBS_DIM, generator=stream),
        "actions": torch.rand(*shape, ACT_DIM, generator=stream) * 2 - 1,
        "rewards": torch.randn(*shape, generator=stream),
        "next_observations": torch.randn(*shape, OBS_DIM, generator=stream),
        "terminations": torch.zeros(batch_size),
    }
    return {key: value.to(device) for key, value in batch.items()}


def matrix_product_speed(repeats: int = 5) -> float:
    """Median GFLOP/s of a ``MATRIX_SIZE`` square float32 matrix product on this thread."""
    left, right = torch.randn(MATRIX_SIZE, MATRIX_SIZE), torch.randn(MATRIX_SIZE, MATRIX_SIZE)
    left @ right
    products = 8
    speeds = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(products):
            left @ right
        seconds = time.perf_counter() - start
        speeds.append(2 * MATRIX_SIZE**3 * products / seconds / 1e9)
    return statistics.median(speeds)


def update_rate(update: Callable[[], object], steps: int, repeats: int) -> float:
    """Median updates per second over ``repeats`` runs of ``steps`` updates (each run read
    back to the host at its end, so queued device work is timed too)."""
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(steps):
            losses = update()
        _read_back(losses)
        rates.append(steps / (time.perf_counter() - start))
    return statistics.median(rates)


def flops_per_update(update: Callable[[], object]) -> int:
    """The FLOPs of one update as :class:`torch.utils.flop_counter.FlopCounterMode` counts
    them (matrix products and attention)."""
    with FlopCounterMode(display=False) as counter:
        update()
    return counter.get_total_flops()


HOST_READS = ("__bool__", "__float__", "__int__", "item", "tolist")
"""The tensor methods that read a value back to the host (on a GPU each waits for the device)."""


def host_reads_per_update(update: Callable[[], object]) -> int:
    """How many times one update reads a tensor's value back to the host from Python
    (``bool(t)``, ``float(t)``, ``t.item()``, ...), counted by wrapping those methods."""
    count = 0
    originals = {name: getattr(torch.Tensor, name) for name in HOST_READS}

    def counted(original):
        def read(self, *args, **kwargs):
            nonlocal count
            count += 1
            return original(self, *args, **kwargs)

        return read

    try:
        for name, original in originals.items():
            setattr(torch.Tensor, name, counted(original))
        update()
    finally:
        for name, original in originals.items():
            setattr(torch.Tensor, name, original)
    return count


def operation_profile(update: Callable[[], object], updates: int) -> dict[str, object]:
    """What ``updates`` updates dispatch, per update: every ``aten::`` operation the profiler
    records (nested ones included), the most frequent ones with their share, and the share
    of the operations' self time spent in matrix products."""
    with profile() as recorded:
        for _ in range(updates):
            update()
    events = [event for event in recorded.events() if event.name.startswith("aten::")]
    counts = collections.Counter(event.name for event in events)
    self_time = sum(event.self_cpu_time_total for event in events)
    product_time = sum(
        event.self_cpu_time_total for event in events if event.name in MATRIX_PRODUCTS
    )
    return {
        "operations": len(events) / updates,
        "top_operations": [
            [name.removeprefix("aten::"), count / len(events)]
            for name, count in counts.most_common(TOP_OPERATIONS)
        ],
        "matrix_product_time_share": product_time / max(self_time, 1e-9),
    }


def stacking_gains(
    name: str,
    seeds: int,
    steps: int,
    repeats: int,
    as_trainer: bool = True,
    device: str = "cpu",
) -> tuple[float, float]:
    """How much faster per seed ``seeds`` seeds train as one stack
    (:func:`mcgd_agent.base.seed_stack.stack_learners`, one update on a batch of 256 per seed)
    than one after another (``seeds`` updates on 256 each), and the ceiling of that gain: one
    plain update on ``seeds`` batches' worth of transitions, the same operations on bigger
    tensors without the stack's per-seed bookkeeping (``> 1``: the step has per-operation
    overhead to share). Every learner and batch lives on ``device``.

    Returns:
        ``(stack gain, ceiling)``, each a speed-up per seed.
    """
    from mcgd_agent.base.seed_stack import stack_learners, stack_values

    if as_trainer:
        prepare_like_the_trainer()
    one, bigger = make_learner(name, device=device), make_learner(name, device=device)
    stack = stack_learners([make_learner(name, seed=s, device=device) for s in range(seeds)])
    one_batch = random_batch(device=device)
    bigger_batch = random_batch(batch_size=seeds * BATCH_SIZE, device=device)
    stacked_batch = stack_values([random_batch(seed, device=device) for seed in range(seeds)])
    updates = (
        lambda: one.update(one_batch),
        lambda: bigger.update(bigger_batch),
        lambda: stack.update(stacked_batch),
    )
    for update in updates:
        for _ in range(2):
            update()
    one_rate, bigger_rate, stack_rate = (update_rate(u, steps, repeats) for u in updates)
    return seeds * stack_rate / one_rate, seeds * bigger_rate / one_rate


def measure(
    name: str,
    steps: int,
    repeats: int,
    profiled_updates: int,
    as_trainer: bool = True,
    compiled: bool = False,
    earlier: bool = False,
) -> dict[str, object]:
    """Every figure of the module docstring for algorithm ``name``, on one thread; with
    ``as_trainer`` the process is set up as the version's trainer sets it up (today: freed
    memory kept, :func:`prepare_like_the_trainer`); with ``compiled`` the update runs under
    ``torch.compile`` (its compile time is reported as ``compile_seconds``); ``earlier`` as
    :func:`make_learner`."""
    import mcgd_agent

    if as_trainer:
        prepare_like_the_trainer()
    torch.set_num_threads(1)
    learner = make_learner(name, earlier)
    batch = random_batch()
    step = torch.compile(learner.update) if compiled else learner.update

    def update() -> Mapping[str, object]:
        return step(batch)

    started = time.perf_counter()
    for _ in range(3):  # warm-up: first-call allocations, the first actor step, compilation
        update()
    compile_seconds = time.perf_counter() - started
    flops = flops_per_update(update)
    host_reads = host_reads_per_update(update)
    rate = update_rate(update, steps, repeats)
    return {
        "algorithm": name,
        "package": str(mcgd_agent.__file__),
        "updates_per_second": rate,
        "flops_per_update": flops,
        "host_reads_per_update": host_reads,
        "gflops_per_second": flops * rate / 1e9,
        "matrix_product_gflops_per_second": matrix_product_speed(),
        "compile_seconds": compile_seconds if compiled else None,
        **operation_profile(update, profiled_updates),
    }


def prepare_like_the_trainer() -> None:
    """What the trainer of the imported version does to the process before it trains: keep
    freed memory for reuse (:mod:`mcgd_agent.base.allocator`), where the version has it."""
    try:
        from mcgd_agent.base.allocator import keep_freed_memory
    except ImportError:  # an earlier version
        return
    keep_freed_memory()


def _read_back(losses: object) -> None:
    """Waits for ``losses`` (floats or tensors) to exist on the host."""
    if isinstance(losses, Mapping):
        [torch.as_tensor(value).tolist() for value in losses.values()]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--algo", required=True, help="an algorithm name, e.g. mcgd")
    parser.add_argument("--steps", type=int, default=10, help="updates per timed run")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs (median)")
    parser.add_argument(
        "--profiled-updates", type=int, default=2, help="updates the operation count spans"
    )
    parser.add_argument(
        "--plain-allocator",
        action="store_true",
        help="leave the memory allocator as it starts (to time what keeping freed memory gains)",
    )
    parser.add_argument(
        "--compiled", action="store_true", help="time the update under torch.compile"
    )
    parser.add_argument(
        "--earlier-defaults",
        action="store_true",
        help="time the config the baseline revision had (make_learner's earlier)",
    )
    parser.add_argument(
        "--stacking-gains",
        type=int,
        metavar="SEEDS",
        help="measure stacking_gains for SEEDS seeds instead (prints two numbers)",
    )
    parser.add_argument("--device", default="cpu", help="where --stacking-gains trains (cpu, cuda)")
    args = parser.parse_args()
    as_trainer = not args.plain_allocator
    if args.stacking_gains:
        torch.set_num_threads(1)
        seeds = args.stacking_gains
        gains = stacking_gains(args.algo, seeds, args.steps, args.repeats, as_trainer, args.device)
        print(*gains)
        return
    steps, repeats, profiled = args.steps, args.repeats, args.profiled_updates
    figures = measure(
        args.algo, steps, repeats, profiled, as_trainer, args.compiled, args.earlier_defaults
    )
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
