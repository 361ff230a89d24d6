"""Training and acting on a device: ``--device cpu`` gives exactly the numbers of a run without
the option, ``cuda`` without CUDA is refused at once, and (where CUDA exists) every algorithm
trains and samples on it.

A run's fingerprint is a 6-step run of an algorithm on a 4-episode scripted Spread dataset: the
losses of its two log lines and the actions its reloaded policy takes for fixed observations,
with a SHA-256 of its networks' weights that only two runs of the same test session compare.
``cpu_reference.json`` holds the losses and actions one machine recorded (``python -m
tests.agent.test_device`` writes them anew); another CPU or BLAS build rounds differently in the
last bits, so they are compared with a tolerance.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from mcgd_agent.base.device import resolve_device
from mcgd_agent.base.learning import learner_state, load_learner_state
from mcgd_agent.commands.cli import main
from mcgd_agent.training.algorithms import load_policy
from mcgd_agent.training.config import TrainConfig
from mcgd_agent.training.trainer import Trainer

from .agent_testing import TINY, write_scripted_spread
from .baselines.baseline_testing import TINY_CONFIGS, make_learner

ALGORITHM_CONFIGS = {"mcgd": TINY, **TINY_CONFIGS}
FINGERPRINT_TRAIN = TrainConfig(
    steps=6, batch_size=16, eval_every=0, checkpoint_every=1_000, log_every=3
)
OBSERVATIONS = np.random.default_rng(7).normal(size=(4, 3, 18)).astype(np.float32)
CUDA = pytest.mark.skipif(
    not torch.cuda.is_available(), reason="needs a CUDA device (torch finds none here)"
)

REFERENCE_PATH = Path(__file__).parent / "cpu_reference.json"
CPU_REFERENCE = json.loads(REFERENCE_PATH.read_text())
"""algorithm -> the losses and actions of :func:`run_fingerprint` on one machine's CPU."""
RECORDED_TOLERANCE = {"rel": 1e-3, "abs": 1e-5}
"""How far a recorded number may be from this machine's (last-bit differences that six updates
of a tiny run carry forward)."""


def network_digest(learner) -> str:
    """SHA-256 of the weights and buffers of every network a learner holds, in name order."""
    digest = hashlib.sha256()
    for name in sorted(vars(learner)):
        module = getattr(learner, name)
        if isinstance(module, torch.nn.Module):
            for key, tensor in module.state_dict().items():
                digest.update(f"{name}.{key}".encode())
                digest.update(tensor.detach().cpu().contiguous().numpy().tobytes())
    return digest.hexdigest()


def run_fingerprint(algo: str, dataset, run_dir, **device) -> dict:
    """Trains ``algo`` for :data:`FINGERPRINT_TRAIN` into ``run_dir``: its logged losses, the
    digest of its networks and of its reloaded policy's actions for :data:`OBSERVATIONS`."""
    trainer = Trainer(dataset, run_dir, algo, FINGERPRINT_TRAIN, ALGORITHM_CONFIGS[algo], **device)
    trainer.train(progress=False)
    lines = (run_dir / "progress.jsonl").read_text().splitlines()
    losses = [json.loads(line) for line in lines]
    actions = load_policy(run_dir, seed=0, **device).act_batch(OBSERVATIONS)
    return {
        "losses": losses,
        "networks": network_digest(trainer.learner),
        "actions": actions.tolist(),
    }


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_scripted_spread(tmp_path_factory.mktemp("data") / "spread.h5", 4, seed=0)


@pytest.mark.parametrize("algo", sorted(ALGORITHM_CONFIGS))
def test_cpu_training_gives_exactly_the_numbers_of_a_run_without_the_option(
    algo, dataset, tmp_path
):
    on_cpu = run_fingerprint(algo, dataset, tmp_path / "cpu", device="cpu")
    assert on_cpu == run_fingerprint(algo, dataset, tmp_path / "default")


@pytest.mark.parametrize("algo", sorted(ALGORITHM_CONFIGS))
def test_cpu_training_follows_the_recorded_numbers(algo, dataset, tmp_path):
    fingerprint = run_fingerprint(algo, dataset, tmp_path / algo, device="cpu")
    recorded = CPU_REFERENCE[algo]
    assert [line.keys() for line in fingerprint["losses"]] == [
        line.keys() for line in recorded["losses"]
    ]
    for line, recorded_line in zip(fingerprint["losses"], recorded["losses"]):
        assert line == pytest.approx(recorded_line, **RECORDED_TOLERANCE)
    np.testing.assert_allclose(fingerprint["actions"], recorded["actions"], atol=1e-4, rtol=1e-3)


def test_auto_is_cuda_where_torch_finds_it_and_the_cpu_elsewhere():
    expected = "cuda" if torch.cuda.is_available() else "cpu"
    assert resolve_device("auto").type == expected
    assert resolve_device("cpu") == torch.device("cpu")
    with pytest.raises(ValueError, match="unknown device 'gpu'"):
        resolve_device("gpu")


@pytest.mark.skipif(torch.cuda.is_available(), reason="this machine has CUDA")
@pytest.mark.parametrize("command", ["train", "eval"])
def test_cuda_without_cuda_is_one_error_line_before_any_work(command, dataset, tmp_path, capsys):
    out = tmp_path / "run"
    arguments = {
        "train": ["train", "--dataset", str(dataset), "--out", str(out), "--no-progress"],
        "eval": ["eval", "--policy", str(out), "--no-progress"],
    }[command]
    assert main([*arguments, "--device", "cuda"]) == 2
    error = capsys.readouterr().err.strip()
    assert "\n" not in error
    assert error.startswith(f"mcgd {command}: error: --device cuda: ")
    assert "finds no CUDA device" in error and "pass --device cpu" in error
    assert not out.exists()


def test_a_resume_on_another_device_type_restarts_the_noise_at_seed_plus_updates():
    learner = make_learner("bc", seed=5)
    state = learner_state(learner, learner.state_names) | {"updates": 7}
    load_learner_state(learner, state | {"generator_device": "cuda"})
    assert learner.updates == 7
    assert torch.equal(learner.generator.get_state(), torch.Generator().manual_seed(12).get_state())
    continued = learner_state(make_learner("bc", seed=5), learner.state_names)
    load_learner_state(learner, continued)  # same device type: the stream itself
    assert torch.equal(learner.generator.get_state(), continued["generator"])


def test_a_state_without_a_generator_device_was_written_on_the_cpu():
    learner = make_learner("bc", seed=5)
    state = learner_state(learner, learner.state_names)
    del state["generator_device"]
    torch.rand(3, generator=learner.generator)
    load_learner_state(learner, state)
    assert torch.equal(learner.generator.get_state(), state["generator"])


@CUDA
@pytest.mark.parametrize("algo", sorted(ALGORITHM_CONFIGS))
def test_every_algorithm_trains_and_samples_on_cuda(algo, dataset, tmp_path):
    trainer = Trainer(
        dataset, tmp_path, algo, FINGERPRINT_TRAIN, ALGORITHM_CONFIGS[algo], device="cuda"
    )
    assert trainer.train(progress=False)
    assert trainer.batch()["observations"].device.type == "cuda"
    records = [json.loads(line) for line in (tmp_path / "progress.jsonl").read_text().splitlines()]
    losses = [value for record in records for key, value in record.items() if key != "kind"]
    assert len(records) == 2 and np.isfinite(losses).all()
    for policy in (trainer.learner.make_policy(seed=0), load_policy(tmp_path, 0, device="cuda")):
        assert policy.device.type == "cuda"
        actions = policy.act_batch(OBSERVATIONS)
        assert actions.shape == (4, 3, 2) and actions.dtype == np.float32
        assert np.isfinite(actions).all() and np.abs(actions).max() <= 1


@CUDA
def test_behaviour_cloning_on_cuda_follows_the_cpu_losses(dataset, tmp_path):
    cuda = run_fingerprint("bc", dataset, tmp_path / "cuda", device="cuda")
    for on_cuda, on_cpu in zip(cuda["losses"], CPU_REFERENCE["bc"]["losses"]):
        assert on_cuda["action_loss"] == pytest.approx(on_cpu["action_loss"], rel=1e-4)


@CUDA
def test_a_cpu_run_resumes_on_cuda_and_back(dataset, tmp_path):
    config = dataclasses.replace(FINGERPRINT_TRAIN, steps=3)
    Trainer(dataset, tmp_path, "mcgd", config, TINY).train(progress=False)
    on_cuda = Trainer.resume(dataset, tmp_path, steps=6, device="cuda")
    assert on_cuda.train(progress=False) and on_cuda.step == 6
    on_cpu = Trainer.resume(dataset, tmp_path, steps=8, device="cpu")
    assert on_cpu.train(progress=False) and on_cpu.step == 8
    assert np.isfinite(load_policy(tmp_path, 0).act_batch(OBSERVATIONS)).all()


def test_train_resume_and_eval_take_a_device_that_may_change_between_them(dataset, tmp_path):
    out, options = tmp_path / "run", ["--no-progress", "--steps", "2", "--eval-every", "0"]
    train = ["train", "--dataset", str(dataset), "--out", str(out), "--algo", "bc", *options]
    assert main([*train, "--device", "auto"]) == 0
    assert main([*train, "--resume", "--steps", "4", "--device", "cpu"]) == 0
    evaluate = ["eval", "--policy", str(out), "--shift", "none", "--episodes", "2", "--seeds", "0"]
    assert main([*evaluate, "--no-progress", "--device", "auto"]) == 0


def record_reference(path: Path = REFERENCE_PATH) -> None:
    """Writes this machine's losses and actions of every algorithm's fingerprint run."""
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        data = write_scripted_spread(Path(folder) / "spread.h5", 4, seed=0)
        reference = {}
        for algo in sorted(ALGORITHM_CONFIGS):
            fingerprint = run_fingerprint(algo, data, Path(folder) / algo, device="cpu")
            reference[algo] = {key: fingerprint[key] for key in ("losses", "actions")}
    path.write_text(json.dumps(reference, indent=1) + "\n")


if __name__ == "__main__":
    record_reference()
