"""Size, load time and sampling speed of the dataset format on a realistic file.

The file holds uniform-random Spread episodes of 25 steps, generated with
``data_tools.generation.generate.generate`` (kept at ``--file`` and reused when it already holds
``--episodes`` episodes; 40,000 episodes = 1,000,000 transitions, OMAR's size). It is
rewritten with every compression to compare size, write time and full-load time. Sampling
rates count transitions per second: ``OfflineDataset.sample`` in memory and on disk, against
naive h5py fancy indexing (sorted unique indices, one read per array) on the same file; then
chunk streaming and the torch DataLoader. First, generation: transitions per second of rolling
out each task's top shipped behaviour level, and of the whole ``mcgd data generate`` on Spread.

Run from the repository root: ``python -m benchmarks.bench_data [--episodes 4000]``
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import h5py
import numpy as np
import torch

from benchmarks.timing import SMOKE_HELP, SMOKE_SCALE, median_rate, print_table
from data_tools import DatasetWriter, load
from data_tools.behavior.catalogue import shipped_levels
from data_tools.behavior.levels import levels_of
from data_tools.file_format.schema import COMPRESSIONS
from data_tools.generation.generate import collect_wave, generate, load_level
from data_tools.loading.dataset import OfflineDataset
from mcgd_envs import registered_ids, spec, vector_env

ENV_ID = "mcgd/Spread-v0"
BATCH_SIZE = 256
SAMPLE_BATCHES = 2000
"""Batches per timed sampling run in memory."""
DISK_BATCHES = 5
"""Batches per timed run reading random rows from the file (each decompresses most chunks)."""
WRITE_EPISODES = 4096
"""Episodes per ``append_episodes`` call when rewriting, as a generator would."""


def realistic_file(path: Path, episodes: int) -> Path:
    """Random-policy Spread data with ``episodes`` episodes at ``path`` (generated if needed)."""
    if path.exists():
        with h5py.File(path, "r") as file:
            if int(file.attrs.get("num_episodes", -1)) == episodes:
                return path
    generate(ENV_ID, "random", episodes, seed=0, out=path, num_envs=2000, overwrite=True)
    return path


def rewrite(dataset: OfflineDataset, path: Path, compression: str) -> float:
    """Writes ``dataset`` again at ``path`` with ``compression``; returns the seconds taken."""
    meta, layout, table = dataset.metadata, dataset.layout, dataset.episodes
    start = time.perf_counter()
    writer = DatasetWriter(
        path,
        env_id=meta.env_id,
        agents=meta.agents,
        obs_dim=layout.obs_dim,
        act_dim=layout.act_dim,
        state_dim=layout.state_dim,
        quality=meta.quality,
        behavior_policy=meta.behavior_policy,
        seed=meta.seed,
        env_kwargs=meta.env_kwargs,
        attribute_shapes=dict(layout.attribute_shapes),
        ref_returns=(meta.ref_random_return, meta.ref_expert_return),
        compression=compression,
        overwrite=True,
    )
    with writer:
        for first in range(0, len(table), WRITE_EPISODES):
            last = min(first + WRITE_EPISODES, len(table))
            rows = np.arange(table.start[first], table.ends[last - 1] + 1)
            batch = dataset.gather(rows)
            writer.append_episodes(
                lengths=table.length[first:last],
                observations=batch["observations"],
                actions=batch["actions"],
                rewards=batch["rewards"],
                team_rewards=batch["team_rewards"],
                terminations=batch["terminations"],
                truncations=batch["truncations"],
                states=batch["states"],
                attributes=batch["attributes"],
                final_observations=table.final_observations[first:last],
                final_states=table.final_states[first:last],
                seeds=table.seed[first:last],
            )
    return time.perf_counter() - start


def compression_rows(dataset: OfflineDataset, folder: Path) -> list[tuple]:
    """``(compression, MB, write s, load s, load transitions/s)`` per compression."""
    rows = []
    for compression in COMPRESSIONS:
        path = folder / f"spread-{compression}.h5"
        write_seconds = rewrite(dataset, path, compression)
        rate = median_rate(lambda path=path: load(path).num_transitions)
        rows.append(
            (
                compression,
                os.path.getsize(path) / 1e6,
                write_seconds,
                dataset.num_transitions / rate,
                rate,
            )
        )
    return rows


def naive_h5py_run(path: Path, batches: int, seed: int) -> Callable[[], int]:
    """Batches read with h5py fancy indexing: sorted unique indices, every stored array."""
    with load(path, in_memory=False) as dataset:
        names = list(dataset.layout.transition_fields())

    def run() -> int:
        rng = np.random.default_rng(seed)
        with h5py.File(path, "r") as file:
            arrays = [file[name] for name in names]
            count = 0
            for _ in range(batches):
                indices = np.unique(rng.integers(0, len(arrays[0]), size=BATCH_SIZE))
                for array in arrays:
                    array[indices]
                count += len(indices)
        return count

    return run


def sample_run(dataset: OfflineDataset, batches: int, seed: int) -> Callable[[], int]:
    def run() -> int:
        rng = np.random.default_rng(seed)
        for _ in range(batches):
            dataset.sample(BATCH_SIZE, rng)
        return batches * BATCH_SIZE

    return run


def chunks_run(dataset: OfflineDataset) -> Callable[[], int]:
    def run() -> int:
        return sum(len(chunk["actions"]) for chunk in dataset.iter_chunks(1 << 16))

    return run


def dataloader_run(dataset: OfflineDataset, batches: int) -> Callable[[], int]:
    def run() -> int:
        count = 0
        for index, batch in enumerate(dataset.dataloader(BATCH_SIZE, shuffle=True, seed=0)):
            count += len(batch["actions"])
            if index + 1 == batches:
                break
        return count

    return run


def sampling_rows(path: Path, repeats: int = 3, scale: float = 1.0) -> list[tuple]:
    """``(method, transitions/s, ratio to naive h5py)`` for batches of ``BATCH_SIZE``;
    ``scale`` shortens the in-memory runs."""
    memory = load(path)
    memory_batches = max(int(SAMPLE_BATCHES * scale), 10)
    naive = median_rate(naive_h5py_run(path, DISK_BATCHES, seed=0), repeats)
    rows = [("naive h5py fancy indexing (stored arrays only)", naive, 1.0)]
    with load(path, in_memory=False) as disk:
        measured = [
            (
                "sample, in memory",
                median_rate(sample_run(memory, memory_batches, seed=0), repeats),
            ),
            (
                "sample, on disk (in_memory=False)",
                median_rate(sample_run(disk, DISK_BATCHES, seed=0), repeats),
            ),
            ("iter_chunks(65536), on disk", median_rate(chunks_run(disk), repeats)),
            (
                "dataloader (torch), in memory",
                median_rate(dataloader_run(memory, max(int(500 * scale), 10)), repeats),
            ),
        ]
    rows.extend((name, rate, rate / naive) for name, rate in measured)
    return rows


GENERATION_WORLDS = {"mpe": 1024, "mamujoco": 16}
"""Worlds per wave when timing generation: one wave of 25 (MPE) or 1000 (MuJoCo) steps."""


def generation_rows(repeats: int = 3, scale: float = 1.0) -> list[tuple]:
    """Transitions/s of rolling out each task's top shipped level (the rollout that
    ``mcgd data generate`` runs, file writing excluded), and of the whole command on Spread;
    ``scale`` shrinks the waves and the command's episodes."""
    command_episodes = max(int(4000 * scale), 64)
    torch.set_num_threads(1)  # as generate() does
    rows = []
    for env_id in registered_ids():
        if spec(env_id).kwargs:
            continue
        family = spec(env_id).family
        level = load_level(env_id, levels_of(env_id)[0]) if _shipped(env_id) else None
        if level is None:
            continue
        worlds = max(int(GENERATION_WORLDS[family] * scale), 2)
        env = vector_env(env_id, worlds)
        act = level.action_sources(env.act_dim)[0]
        rng = np.random.default_rng(0)

        def wave(env=env, act=act, rng=rng) -> int:
            return int(collect_wave(env, act, 0, rng)["lengths"].sum())

        rows.append((f"{env_id} {level.name} rollout (B={worlds})", median_rate(wave, repeats)))
    with tempfile.TemporaryDirectory() as folder:

        def whole_command() -> int:
            generate(
                ENV_ID,
                "expert",
                command_episodes,
                0,
                Path(folder) / "g.h5",
                num_envs=min(1024, command_episodes),
                progress=False,
                overwrite=True,
            )
            return command_episodes * 25

        rows.append(
            (
                f"{ENV_ID} expert, mcgd data generate incl. writing",
                median_rate(whole_command, repeats),
            )
        )
    return rows


def _shipped(env_id: str) -> bool:
    try:
        shipped_levels(env_id)
    except FileNotFoundError:
        return False
    return True


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=40_000, help="Spread episodes of 25 steps")
    parser.add_argument(
        "--file", type=Path, default=Path(tempfile.gettempdir()) / "bench-spread.h5"
    )
    parser.add_argument("--generation-only", action="store_true", help="only time generation")
    parser.add_argument("--repeats", type=int, default=3, help="timed runs per number")
    parser.add_argument("--smoke", action="store_true", help=SMOKE_HELP)
    args = parser.parse_args()
    repeats, scale = (1, SMOKE_SCALE) if args.smoke else (args.repeats, 1.0)
    episodes = max(int(args.episodes * scale), 100)
    print_table(("generation", "transitions/s"), generation_rows(repeats, scale))
    if args.generation_only:
        return
    print()
    source = realistic_file(args.file, episodes)
    dataset = load(source)
    print(f"{dataset.num_transitions:,} transitions, {dataset.num_episodes:,} episodes of {ENV_ID}")
    with tempfile.TemporaryDirectory(dir=args.file.parent) as folder:
        print_table(
            ("compression", "size (MB)", "write (s)", "load (s)", "load (transitions/s)"),
            compression_rows(dataset, Path(folder)),
        )
    print()
    print_table(
        ("batch 256", "transitions/s", "ratio to naive h5py"),
        sampling_rows(source, repeats, scale),
    )


if __name__ == "__main__":
    main()
