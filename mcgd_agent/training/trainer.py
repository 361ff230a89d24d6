"""The offline training loop shared by every algorithm: batches from the dataset, updates,
losses logged, evaluation in the dataset's environment, checkpoints, resume, Ctrl-C.

A run directory holds:

- ``config.json``: ``{"algo": ..., <TrainConfig fields>, <algorithm config fields>}``;
- ``checkpoint.pt``: configs, task, dataset fingerprint, step, learner state, batch generator
  state and the unfinished loss window (so a resumed run continues exactly);
- ``progress.jsonl``: one line every ``log_every`` steps (``"kind": "train"``, the mean of each
  loss over the window) and one per evaluation (``"kind": "eval"``, mean and std of the team
  return over ``eval_episodes`` episodes).

Ctrl-C (or SIGTERM) stops after the current step and writes the checkpoint; ``Trainer.resume``
continues it. A trainer keeps the process's freed memory for the next step
(:func:`mcgd_agent.base.allocator.keep_freed_memory`): 7-31 % more updates per second, the
same numbers.

``device`` (``"cpu"``, ``"cuda"`` or ``"auto"``) is where the networks train. On the CPU a batch is
drawn from the dataset's arrays as always, so a seed gives the same numbers as before the option
existed; on CUDA the dataset's arrays go to the device once and batches are indexed there (the
same transitions: the indices come from the same NumPy generator). A run may resume on another
device; its noise stream then restarts (see :func:`mcgd_agent.base.learning.load_learner_state`).
"""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

import data_tools
import mcgd_envs
from data_tools.common.atomic import no_space_as_error, write_atomically
from mcgd_agent.base.allocator import keep_freed_memory
from mcgd_agent.base.checkpoint import (
    file_fingerprint,
    load_checkpoint,
    rebuilding_from,
    save_checkpoint,
    stored_config,
)
from mcgd_agent.base.device import Device, resolve_device
from mcgd_agent.networks.normalization import observation_statistics
from mcgd_agent.training.algorithms import algorithm
from mcgd_agent.training.config import TrainConfig, flat_config
from mcgd_envs.policies import EnvInfo
from mcgd_envs.rollout import run_episodes

EVAL_SEED_OFFSET = 1_000_000
"""Evaluation worlds and the evaluation policy are seeded ``seed + EVAL_SEED_OFFSET``."""

PROGRESS_NAME = "progress.jsonl"
CONFIG_NAME = "config.json"
TIMING_NAME = "timing.json"
"""``{"train_seconds": S}``: the wall time the run has trained up to its checkpoint (its
learning-curve evaluations included), summed over every resume (rewritten with each
checkpoint)."""


class LossWindow:
    """The losses since the last log line.

    An update's losses stay as it returned them (tensors on the learner's device) until the
    window is flushed or saved; they are then read back to the host in one transfer, so the
    training loop does not wait on the device at every step.
    """

    def __init__(self, sums: Mapping[str, float] | None = None, count: int = 0) -> None:
        self.sums = dict(sums or {})
        self.count = int(count)
        self._pending: list[Mapping[str, torch.Tensor | float]] = []

    def add(self, losses: Mapping[str, torch.Tensor | float]) -> None:
        """Adds one step's losses (0-dim tensors or floats)."""
        self._pending.append(losses)
        self.count += 1

    def flush(self) -> dict[str, float]:
        """The means since the last flush, and a fresh window."""
        self._settle()
        means = {name: total / max(self.count, 1) for name, total in self.sums.items()}
        self.sums, self.count = {}, 0
        return means

    def state(self) -> dict[str, Any]:
        """Plain values for a checkpoint."""
        self._settle()
        return {"sums": dict(self.sums), "count": self.count}

    def _settle(self) -> None:
        """Adds the pending steps' losses to the sums, in step order, in float64."""
        names = dict.fromkeys(name for losses in self._pending for name in losses)
        for name in names:
            values = [torch.as_tensor(losses[name]) for losses in self._pending if name in losses]
            for value in torch.stack(values).double().cpu().tolist():
                self.sums[name] = self.sums.get(name, 0.0) + value
        self._pending = []


class Trainer:
    """Trains one algorithm on one dataset into a run directory.

    Args:
        dataset_path: the ``.h5`` dataset.
        run_dir: where config, checkpoint and progress go (created if missing).
        algo: a name of :data:`mcgd_agent.training.algorithms.ALGORITHMS`.
        train_config: the loop's settings.
        algo_config: the algorithm's config (an instance of its config class).
        device: where to train (:func:`mcgd_agent.base.device.resolve_device`); not part of the
            config, so a run may continue on another device.

    Raises:
        FileNotFoundError, data_tools.DatasetError: the dataset cannot be read.
        ValueError: the config is not the algorithm's, the algorithm refuses the data, or
            ``device`` is CUDA where torch finds none (checked first).
    """

    def __init__(
        self,
        dataset_path: str | os.PathLike,
        run_dir: str | os.PathLike,
        algo: str,
        train_config: TrainConfig,
        algo_config: Any,
        device: Device = "cpu",
    ) -> None:
        self.device = resolve_device(device)
        entry = algorithm(algo)
        if not isinstance(algo_config, entry.config_class):
            raise ValueError(
                f"algorithm {algo!r} takes a {entry.config_class.__name__}, "
                f"got {type(algo_config).__name__}."
            )
        self.algo = algo
        self.train_config = train_config
        self.algo_config = algo_config
        self.run_dir = Path(run_dir)
        self.dataset_path = Path(dataset_path)
        self.fingerprint = file_fingerprint(dataset_path)
        self.dataset = data_tools.load(dataset_path)
        entry.learner_class.check_dataset(algo_config, self.dataset)
        self.task = EnvInfo.from_dataset(self.dataset)
        mean, std = observation_statistics(self.dataset.observations)
        self.observation_statistics = (mean, std)
        torch.set_num_threads(train_config.torch_threads)
        keep_freed_memory()
        self.learner = entry.learner_class(
            algo_config, self.task, mean, std, train_config.seed, device=self.device
        )
        self._device_arrays = self._arrays_on_device()
        self.rng = np.random.default_rng(train_config.seed)
        self.step = 0
        self.train_seconds = 0.0
        self.window = LossWindow()
        self.last_evaluation: dict[str, Any] | None = None
        self.stop_signal: int | None = None
        """The signal (SIGINT or SIGTERM) that stopped the last :meth:`train` early, if any."""
        self._eval_env = self._make_eval_env() if train_config.eval_every else None

    @classmethod
    def resume(
        cls,
        dataset_path: str | os.PathLike,
        run_dir: str | os.PathLike,
        steps: int | None = None,
        device: Device = "cpu",
        checkpoint: Mapping[str, Any] | None = None,
    ) -> Trainer:
        """The trainer of ``run_dir``'s checkpoint, ready to continue (up to ``steps`` if given)
        on ``device``; ``checkpoint`` is that checkpoint where the caller has read it already
        (it is read and hashed once).

        Raises:
            FileNotFoundError: no checkpoint in ``run_dir``.
            ValueError: ``dataset_path`` is not the dataset the run was trained on, or
                ``device`` is CUDA where torch finds none.
        """
        resolve_device(device)
        checkpoint = load_checkpoint(run_dir) if checkpoint is None else checkpoint
        fingerprint = file_fingerprint(dataset_path)
        with rebuilding_from(run_dir):
            stored = {key: str(checkpoint["dataset"][key]) for key in ("path", "sha256")}
            entry = algorithm(checkpoint["algo"])
            train_config = TrainConfig(**checkpoint["train_config"])
            algo_config = stored_config(entry.config_class, checkpoint["algo_config"])
        if fingerprint != stored["sha256"]:
            raise ValueError(
                f"'{run_dir}' was trained on '{stored['path']}' (SHA-256 "
                f"{stored['sha256'][:16]}...), but '{dataset_path}' has SHA-256 "
                f"{fingerprint[:16]}...; resume with the original dataset or train into a new "
                "--out directory."
            )
        if steps is not None:
            train_config = dataclasses.replace(train_config, steps=steps)
        trainer = cls(
            dataset_path, run_dir, checkpoint["algo"], train_config, algo_config, device=device
        )
        with rebuilding_from(run_dir):
            trainer.learner.load_state_dict(checkpoint["learner"])
            trainer.rng.bit_generator.state = checkpoint["batch_rng"]
            trainer.step = int(checkpoint["step"])
            trainer.train_seconds = float(checkpoint.get("train_seconds", 0.0))
            trainer.window = LossWindow(**checkpoint["loss_window"])
        trainer._truncate_progress()
        return trainer

    def train(self, progress: bool = True) -> bool:
        """Trains up to ``train_config.steps``; writes a checkpoint at the end.

        Returns:
            ``True`` if it reached the step count, ``False`` if Ctrl-C or SIGTERM stopped it
            first (:attr:`stop_signal` then says which).
        """
        return train_together(
            [self], lambda: [self.learner.update(self.batch())], lambda: None, progress
        )

    def prepare_run_dir(self) -> None:
        """Creates the run directory and writes ``config.json``; a run at step 0 starts a new
        ``progress.jsonl``."""
        self.run_dir.mkdir(parents=True, exist_ok=True)
        config_text = json.dumps(
            flat_config(self.train_config, self.algo_config, algo=self.algo), indent=2
        )
        write_atomically(
            self.run_dir / CONFIG_NAME, lambda temporary: temporary.write_text(config_text)
        )
        if self.step == 0:
            (self.run_dir / PROGRESS_NAME).unlink(missing_ok=True)

    def evaluate(self) -> dict[str, Any]:
        """Runs ``eval_episodes`` episodes of the current policy and logs their team returns."""
        seed = self.train_config.seed + EVAL_SEED_OFFSET
        if self._eval_env is None:
            self._eval_env = self._make_eval_env()
        policy = self.learner.make_policy(seed)
        returns = run_episodes(self._eval_env, policy.act, seed=seed).returns
        record = {
            "kind": "eval",
            "return_mean": float(returns.mean()),
            "return_std": float(returns.std()),
        }
        self.log(record)
        self.last_evaluation = record
        return record

    def _make_eval_env(self):
        """The evaluation worlds: built up front, so an unusable env fails before training."""
        return mcgd_envs.vector_env(
            self.task.env_id,
            self.train_config.eval_episodes,
            seed=self.train_config.seed + EVAL_SEED_OFFSET,
            **self.task.env_kwargs,
        )

    def save_checkpoint(self) -> Path:
        """Writes the resumable state to ``run_dir/checkpoint.pt`` and the training time so far
        to ``run_dir/timing.json``."""
        self.run_dir.mkdir(parents=True, exist_ok=True)
        timing = json.dumps({"train_seconds": round(self.train_seconds, 3)}) + "\n"
        write_atomically(self.run_dir / TIMING_NAME, lambda temporary: temporary.write_text(timing))
        return save_checkpoint(
            self.run_dir,
            {
                "algo": self.algo,
                "train_config": dataclasses.asdict(self.train_config),
                "algo_config": dataclasses.asdict(self.algo_config),
                "task": self.task.to_dict(),
                "dataset": {"path": str(self.dataset_path), "sha256": self.fingerprint},
                "step": self.step,
                "train_seconds": self.train_seconds,
                "learner": self.learner.state_dict(),
                "batch_rng": self.rng.bit_generator.state,
                "loss_window": self.window.state(),
            },
        )

    def batch(self) -> dict[str, torch.Tensor]:
        """The next batch of this run's data stream: float tensors of the learner's
        ``batch_keys``, ``(B, ...)``, on the device."""
        keys = self.learner.batch_keys
        if self._device_arrays is not None:
            size = self.train_config.batch_size
            indices = self.rng.integers(0, self.dataset.num_transitions, size=size)
            rows = torch.from_numpy(indices).to(self.device)
            return {key: self._device_arrays[key][rows] for key in keys}
        batch = self.dataset.sample(self.train_config.batch_size, self.rng, keys=keys)
        return {key: torch.as_tensor(batch[key], dtype=torch.float32) for key in keys}

    def _arrays_on_device(self) -> dict[str, torch.Tensor] | None:
        """Off the CPU: the dataset's arrays of the learner's batch keys as float32 tensors on
        the device, moved once (``_batch`` draws the indices as ``OfflineDataset.sample`` does);
        on the CPU ``None``, and batches come from the dataset."""
        if self.device.type == "cpu":
            return None
        keys = self.learner.batch_keys
        arrays = self.dataset.gather(np.arange(self.dataset.num_transitions), keys=keys)
        return {
            key: torch.as_tensor(arrays[key], dtype=torch.float32).to(self.device) for key in keys
        }

    def log(self, record: Mapping[str, Any]) -> None:
        """Appends ``record`` at the current step to ``progress.jsonl``."""
        path = self.run_dir / PROGRESS_NAME
        with no_space_as_error(path), open(path, "a") as log:
            log.write(json.dumps({"step": self.step, **record}) + "\n")

    def _truncate_progress(self) -> None:
        """Drops progress lines written after the checkpoint (by a run that then crashed)."""
        path = self.run_dir / PROGRESS_NAME
        if path.is_file():
            kept = [record for record in read_progress(path) if record["step"] <= self.step]
            text = "".join(json.dumps(record) + "\n" for record in kept)
            write_atomically(path, lambda temporary: temporary.write_text(text))


def train_together(
    trainers: Sequence[Trainer],
    update: Callable[[], Sequence[Mapping[str, torch.Tensor]]],
    settle: Callable[[], None],
    progress: bool,
) -> bool:
    """The training loop of runs that step together: one run, or the seeds of a stack
    (:mod:`mcgd_agent.training.seed_stack_trainer`).

    Args:
        trainers: the runs, at one step, with one ``train_config`` but for the seed.
        update: one training step of every run; returns each run's losses.
        settle: brings each run's learner up to date before it is evaluated or saved.
        progress: whether to show a progress bar.

    Each run logs its own losses and evaluations and writes its own checkpoints; its
    ``train_seconds`` grows by its share of the wall time (the time over ``len(trainers)``).

    Returns:
        ``True`` if they reached the step count, ``False`` if Ctrl-C or SIGTERM stopped them
        first (each trainer's :attr:`Trainer.stop_signal` then says which).
    """
    first, config = trainers[0], trainers[0].train_config
    for trainer in trainers:
        trainer.prepare_run_dir()
    seeds = ", ".join(str(trainer.train_config.seed) for trainer in trainers)
    description = f"{first.algo} {first.task.env_id}" + (f" seeds {seeds}" if trainers[1:] else "")
    bar = tqdm(
        total=config.steps, initial=first.step, disable=not progress, desc=description, unit="step"
    )
    started = time.perf_counter()
    seconds_before = [trainer.train_seconds for trainer in trainers]

    def save() -> None:
        settle()
        share = (time.perf_counter() - started) / len(trainers)
        for trainer, before in zip(trainers, seconds_before, strict=True):
            trainer.train_seconds = before + share
            trainer.save_checkpoint()

    with _StopRequest() as stop:
        while first.step < config.steps and not stop.requested:
            losses_of_runs = update()
            for trainer, losses in zip(trainers, losses_of_runs, strict=True):
                trainer.step += 1
                trainer.window.add(losses)
            step = first.step
            if step % config.log_every == 0:
                for trainer in trainers:
                    trainer.log({"kind": "train", **trainer.window.flush()})
                shown = losses_of_runs[0].items()
                bar.set_postfix({name: f"{float(value):.3g}" for name, value in shown})
            if config.eval_every and step % config.eval_every == 0:
                settle()
                evaluations = [trainer.evaluate() for trainer in trainers]
                bar.set_postfix(eval_return=f"{evaluations[0]['return_mean']:.1f}")
            if step % config.checkpoint_every == 0:
                save()
            bar.update(1)
    bar.close()
    save()
    for trainer in trainers:
        trainer.stop_signal = stop.signal
    return not stop.requested


def read_progress(path: str | os.PathLike) -> list[dict[str, Any]]:
    """The records of a ``progress.jsonl``, in order (blank lines skipped).

    Raises:
        ValueError: a line is not a JSON object with an integer ``step`` (naming the file and
            the line).
    """
    records = []
    for number, line in enumerate(Path(path).read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as error:
            record, problem = None, f"is not JSON ({error})"
        else:
            problem = "has no integer 'step'"
        if not isinstance(record, dict) or type(record.get("step")) is not int:
            raise ValueError(
                f"'{path}' line {number} {problem}; the file is damaged: remove the line, or "
                "train again into another --out."
            )
        records.append(record)
    return records


SIGNALS = (signal.SIGINT, signal.SIGTERM)
"""The signals that stop training after the current step, with a checkpoint."""


class _StopRequest:
    """While active, the first Ctrl-C (SIGINT) or SIGTERM asks the loop to stop instead of
    raising (:attr:`signal` says which); a second one raises as usual. Outside the main thread
    it does nothing."""

    def __init__(self) -> None:
        self.signal: int | None = None
        self._previous: dict[int, Any] = {}

    @property
    def requested(self) -> bool:
        """Whether a signal asked the loop to stop."""
        return self.signal is not None

    def __enter__(self) -> _StopRequest:
        if threading.current_thread() is threading.main_thread():
            self._previous = {number: signal.signal(number, self._handle) for number in SIGNALS}
        return self

    def __exit__(self, *exc_info: object) -> None:
        self._restore()

    def _handle(self, signum: int, frame: object) -> None:
        self.signal = signum
        self._restore()

    def _restore(self) -> None:
        for number, handler in self._previous.items():
            signal.signal(number, handler)
        self._previous = {}
