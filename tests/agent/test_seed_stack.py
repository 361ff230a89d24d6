"""Seeds trained as one stack: every seed of a stack follows its run alone, update by update,
with its own batches, noise, optimiser state and gradient clipping; the stack's run
directories load, evaluate and resume like single runs."""

import dataclasses
import json

import pytest
import torch
from torch import nn

from mcgd_agent.base.learning import gradient_step
from mcgd_agent.base.noise import SeedStreams, integers, standard_normal, uniform
from mcgd_agent.base.seed_stack import SeedStack, stack_learners, unstack_learners
from mcgd_agent.commands.cli import main
from mcgd_agent.mcgd.learner import MCGDLearner
from mcgd_agent.training.algorithms import ALGORITHMS, load_policy
from mcgd_agent.training.seed_stack_trainer import SeedStackTrainer
from mcgd_agent.training.trainer import Trainer

from .agent_testing import (
    TINY,
    TINY_TRAIN,
    interrupt_at_step,
    random_batch,
    random_task,
    write_scripted_spread,
)
from .baselines.baseline_testing import TINY_CONFIGS

SEEDS = (0, 1, 2)
CLIP = {"mcgd": 0.5, "omar": 0.5, "diffusion-ql": 0.5}
"""A gradient clip that binds in the first updates, so each seed's clipping is tested."""


def tiny_config(algo: str):
    config = TINY if algo == "mcgd" else TINY_CONFIGS[algo]
    return dataclasses.replace(config, grad_clip=CLIP[algo]) if algo in CLIP else config


def make(algo: str, seed: int, task):
    mean = torch.zeros(task.obs_dim, dtype=torch.get_default_dtype())
    std = torch.ones(task.obs_dim, dtype=torch.get_default_dtype())
    learner_class = MCGDLearner if algo == "mcgd" else ALGORITHMS[algo].learner_class
    return learner_class(tiny_config(algo), task, mean, std, seed)


def network_tensors(learner) -> dict[str, torch.Tensor]:
    """Every float tensor of the learner's networks and optimiser states, by name."""
    found = {}
    for name in learner.state_names:
        state = getattr(learner, name).state_dict()
        if "state" in state:  # an optimiser
            state = {
                f"{key}.{field}": value
                for key, entry in state["state"].items()
                for field, value in entry.items()
            }
        found |= {
            f"{name}.{key}": value
            for key, value in state.items()
            if torch.is_tensor(value) and value.is_floating_point()
        }
    return found


@pytest.fixture
def float64():
    before = torch.get_default_dtype()
    torch.set_default_dtype(torch.float64)
    yield
    torch.set_default_dtype(before)


@pytest.mark.parametrize("algo", sorted(ALGORITHMS))
def test_each_seed_of_a_stack_equals_its_run_alone_for_50_updates(algo, float64):
    task, updates = random_task(), 50
    batches = {
        seed: [
            {key: value.double() for key, value in random_batch(task, 16, 100 * seed + i).items()}
            for i in range(updates)
        ]
        for seed in SEEDS
    }
    alone = {seed: make(algo, seed, task) for seed in SEEDS}
    alone_losses = {seed: [alone[seed].update(batch) for batch in batches[seed]] for seed in SEEDS}
    own = [make(algo, seed, task) for seed in SEEDS]
    stack = stack_learners(own)
    for step in range(updates):
        batch = {key: torch.stack([batches[s][step][key] for s in SEEDS]) for key in batches[0][0]}
        losses = stack.update(batch)
        for index, seed in enumerate(SEEDS):
            expected = alone_losses[seed][step]
            assert set(losses) == set(expected)
            for name, value in expected.items():
                assert float(losses[name][index]) == pytest.approx(
                    float(value), rel=1e-9, abs=1e-12
                ), (step, seed, name)
    unstack_learners(stack, own)
    for index, seed in enumerate(SEEDS):
        assert own[index].updates == alone[seed].updates == updates
        expected, found = network_tensors(alone[seed]), network_tensors(own[index])
        assert expected.keys() == found.keys()
        for name, value in expected.items():
            torch.testing.assert_close(found[name], value, rtol=1e-9, atol=1e-12, msg=name)
    if algo in CLIP:  # the clip bound, so each seed was clipped by its own norm
        assert max(float(losses["critic_grad_norm"]) for losses in alone_losses[0]) > CLIP[algo]


@pytest.mark.parametrize("algo", ["mcgd", "matd3bc"])
def test_a_stack_of_trained_learners_continues_each_seeds_run(algo, float64):
    """Stacking learners that have stepped already (a resumed stack) stacks their optimiser
    moments too, the 0-dim parameters' (MCGD's edge weights) among them."""
    task = random_task()

    def batch(seed, step):
        return {k: v.double() for k, v in random_batch(task, 16, 100 * seed + step).items()}

    alone = {seed: make(algo, seed, task) for seed in SEEDS}
    own = [make(algo, seed, task) for seed in SEEDS]
    for seed, learner in zip(SEEDS, own, strict=True):
        for step in range(3):
            learner.update(batch(seed, step))
            alone[seed].update(batch(seed, step))
    stack = stack_learners(own)
    for step in range(3, 8):
        stack.update(
            {key: torch.stack([batch(s, step)[key] for s in SEEDS]) for key in batch(0, 0)}
        )
        for seed in SEEDS:
            alone[seed].update(batch(seed, step))
    unstack_learners(stack, own)
    for index, seed in enumerate(SEEDS):
        expected, found = network_tensors(alone[seed]), network_tensors(own[index])
        for name, value in expected.items():
            torch.testing.assert_close(found[name], value, rtol=1e-9, atol=1e-12, msg=name)


def test_a_stack_clips_each_seeds_gradient_by_its_own_norm():
    torch.manual_seed(0)
    modules = [nn.Linear(3, 2) for _ in range(2)]
    stacked = nn.Linear(3, 2)
    stacked.weight.data = torch.stack([m.weight.detach() for m in modules])
    stacked.bias.data = torch.stack([m.bias.detach() for m in modules])
    stack = SeedStack([stacked], SeedStreams([torch.Generator(), torch.Generator()]))
    targets = torch.tensor([[0.0], [50.0]])  # a small gradient for seed 0, a large one for seed 1
    inputs = torch.ones(4, 3)

    def loss(target):
        value = (stacked(inputs) - target).square().sum()
        return value, {"loss": value.detach()}

    optimizer = torch.optim.SGD([stacked.weight, stacked.bias], lr=0.1)  # Adam hides a scale
    logs, norms = gradient_step(optimizer, stacked, 10.0, loss, targets, stack=stack)
    for index, module in enumerate(modules):
        value = (module(inputs) - targets[index]).square().sum()
        alone_logs, alone_norm = gradient_step(
            torch.optim.SGD(module.parameters(), lr=0.1),
            module,
            10.0,
            lambda loss: (loss, {"loss": loss.detach()}),
            value,
        )
        assert float(norms[index]) == pytest.approx(float(alone_norm), rel=1e-6)
        assert float(logs["loss"][index]) == pytest.approx(float(alone_logs["loss"]), rel=1e-6)
        torch.testing.assert_close(stacked.weight[index], module.weight)
        torch.testing.assert_close(stacked.bias[index], module.bias)
    assert float(norms[0]) < 10.0 < float(norms[1])  # only seed 1's gradient was clipped


def test_each_seed_draws_its_own_noise_in_the_order_of_its_run_alone():
    streams = SeedStreams([torch.Generator().manual_seed(seed) for seed in (3, 4)])
    draws = [
        standard_normal((2, 3), streams),
        uniform((5,), streams),
        integers(1, 9, (4,), streams),
    ]
    for index, seed in enumerate((3, 4)):
        alone = torch.Generator().manual_seed(seed)
        assert torch.equal(draws[0][index], torch.randn(2, 3, generator=alone))
        assert torch.equal(draws[1][index], torch.rand(5, generator=alone))
        assert torch.equal(draws[2][index], torch.randint(1, 9, (4,), generator=alone))


def test_a_stack_refuses_learners_of_other_configs_or_steps():
    task = random_task()
    with pytest.raises(ValueError, match="at least 2 learners"):
        stack_learners([make("bc", 0, task)])
    other = make("bc", 1, task)
    other.config = dataclasses.replace(other.config, actor_lr=1.0)
    with pytest.raises(ValueError, match="one algorithm and config"):
        stack_learners([make("bc", 0, task), other])
    ahead = make("bc", 1, task)
    ahead.update(random_batch(task, 8, 0))
    with pytest.raises(ValueError, match="one update count, got 0 and 1"):
        stack_learners([make("bc", 0, task), ahead])


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    return write_scripted_spread(tmp_path_factory.mktemp("data") / "spread.h5", 20, seed=0)


def progress(run_dir):
    return [json.loads(line) for line in (run_dir / "progress.jsonl").read_text().splitlines()]


def assert_same_progress(found, expected):
    assert [record["step"] for record in found] == [record["step"] for record in expected]
    for mine, theirs in zip(found, expected, strict=True):
        assert mine.keys() == theirs.keys()
        for key, value in theirs.items():
            assert mine[key] == pytest.approx(value, rel=1e-4, abs=1e-5), (mine["step"], key)


@pytest.mark.parametrize("algo", ["matd3bc", "mcgd"])
def test_stacked_runs_write_the_run_directories_of_their_seeds_alone(dataset, tmp_path, algo):
    config = dataclasses.replace(TINY_TRAIN, steps=8, log_every=2, eval_every=4, eval_episodes=2)
    algo_config = tiny_config(algo)
    trainers = [
        Trainer(
            dataset, tmp_path / f"stack-{s}", algo, dataclasses.replace(config, seed=s), algo_config
        )
        for s in (0, 1)
    ]
    stack = SeedStackTrainer(trainers)
    assert stack.train(progress=False) and stack.step == 8
    observations = torch.randn(3, 3, trainers[0].task.obs_dim)
    for seed in (0, 1):
        alone = Trainer(
            dataset,
            tmp_path / f"alone-{seed}",
            algo,
            dataclasses.replace(config, seed=seed),
            algo_config,
        )
        alone.train(progress=False)
        assert_same_progress(
            progress(tmp_path / f"stack-{seed}"), progress(tmp_path / f"alone-{seed}")
        )
        stacked_actions = load_policy(tmp_path / f"stack-{seed}", seed=5).act(observations)
        alone_actions = load_policy(tmp_path / f"alone-{seed}", seed=5).act(observations)
        torch.testing.assert_close(
            torch.as_tensor(stacked_actions), torch.as_tensor(alone_actions), rtol=1e-4, atol=1e-4
        )


def train_command(dataset, out, *options):
    return [
        "train",
        "--dataset",
        str(dataset),
        "--algo",
        "bc",
        "--out",
        str(out),
        "--actor-hidden-dim",
        "16",
        "--batch-size",
        "16",
        "--eval-every",
        "0",
        "--log-every",
        "2",
        "--no-progress",
        *options,
    ]


def test_mcgd_train_seeds_trains_resumes_and_refuses_a_mixed_request(dataset, tmp_path, capsys):
    out, alone = tmp_path / "runs", tmp_path / "alone"
    assert main(train_command(dataset, out, "--seeds", "0-1", "--steps", "4")) == 0
    assert "4 steps done" in capsys.readouterr().out
    assert main(train_command(dataset, out, "--seeds", "0-1", "--steps", "6", "--resume")) == 0
    for seed in (0, 1):
        records = progress(out / f"seed-{seed}")
        assert [record["step"] for record in records] == [2, 4, 6]
        assert json.loads((out / f"seed-{seed}" / "config.json").read_text())["seed"] == seed
    assert main(train_command(dataset, alone, "--seed", "1", "--steps", "6")) == 0
    assert_same_progress(progress(out / "seed-1"), progress(alone))
    assert main(train_command(dataset, out, "--seeds", "0-1", "--seed", "3")) == 2
    assert "--seed trains one seed and --seeds several" in capsys.readouterr().err


def test_ctrl_c_stops_a_stack_after_the_step_with_every_seeds_checkpoint(dataset, tmp_path):
    import signal

    from mcgd_agent.base.checkpoint import load_checkpoint

    config = dataclasses.replace(TINY_TRAIN, steps=50)
    trainers = [
        Trainer(
            dataset,
            tmp_path / f"seed-{s}",
            "bc",
            dataclasses.replace(config, seed=s),
            TINY_CONFIGS["bc"],
        )
        for s in (0, 1)
    ]
    stack = SeedStackTrainer(trainers)
    interrupt_at_step(stack, 4)
    assert stack.train(progress=False) is False and stack.stop_signal == signal.SIGINT
    for seed in (0, 1):
        assert load_checkpoint(tmp_path / f"seed-{seed}")["step"] == 4
        resumed = Trainer.resume(dataset, tmp_path / f"seed-{seed}")
        assert resumed.step == 4 and resumed.learner.updates == 4


def test_a_stack_refuses_runs_that_differ_in_more_than_their_seed(dataset, tmp_path):
    def trainer(name, **changes):
        config = dataclasses.replace(TINY_TRAIN, **changes)
        return Trainer(dataset, tmp_path / name, "bc", config, TINY_CONFIGS["bc"])

    with pytest.raises(ValueError, match=r"differ in training config \(batch_size\)"):
        SeedStackTrainer([trainer("a", seed=0), trainer("b", seed=1, batch_size=8)])
    with pytest.raises(ValueError, match=r"the seeds of a stack must differ, got \[2, 2\]"):
        SeedStackTrainer([trainer("c", seed=2), trainer("d", seed=2)])
