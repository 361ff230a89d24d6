"""The BenchMARL task family: every id's env as BenchMARL reads it, and one training iteration
of an off-policy algorithm through BenchMARL's own ``Experiment``."""

from __future__ import annotations

import pytest

pytest.importorskip(
    "benchmarl",
    reason="BenchMARL is not installed: pip install -e '.[benchmarl]' in the checkout "
    "(docs/integrations.md keeps the CPU torch)",
)

import torch  # noqa: E402
from benchmarl.algorithms import IddpgConfig, MaddpgConfig  # noqa: E402
from benchmarl.experiment import Experiment, ExperimentConfig  # noqa: E402
from benchmarl.models.mlp import MlpConfig  # noqa: E402

import mcgd_envs  # noqa: E402
from mcgd_envs.info_formats import SHIFT_NAMES  # noqa: E402
from mcgd_envs.integrations.benchmarl import McgdTask, McgdTaskClass  # noqa: E402
from mcgd_envs.registration import BASE_TASKS  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore:PettingZoo in TorchRL is tested:UserWarning")

ROLLOUT_STEPS = 3


def built_env(task: McgdTaskClass):
    """The env BenchMARL builds for ``task`` (one world, seeded, on the CPU)."""
    return task.get_env_fun(num_envs=1, continuous_actions=True, seed=0, device="cpu")()


def test_members_are_the_base_ids():
    built_ids = {member.get_task().env_id for member in McgdTask}
    assert built_ids == {spec.env_id for spec in BASE_TASKS}
    assert len(McgdTask) == len(BASE_TASKS)


@pytest.mark.parametrize("env_id", mcgd_envs.registered_ids())
def test_every_id_builds_with_the_specs_benchmarl_reads(env_id):
    task = McgdTask.for_env_id(env_id)
    env = built_env(task)
    parallel = mcgd_envs.make_parallel(env_id)
    agents = list(parallel.possible_agents)
    observation_dim = parallel.observation_space(agents[0]).shape[0]
    action_dim = parallel.action_space(agents[0]).shape[0]

    assert task.group_map(env) == {"agents": agents}
    observation = task.observation_spec(env)["agents", "observation"]
    assert observation.dtype == torch.float32
    assert observation.shape == (len(agents), observation_dim)
    assert task.state_spec(env)["state"].dtype == torch.float32
    action = task.action_spec(env)["agents", "action"]
    assert action.shape == (len(agents), action_dim)
    assert torch.all(action.space.low == -1) and torch.all(action.space.high == 1)
    assert task.max_steps(env) == parallel.unwrapped.max_cycles
    assert task.action_mask_spec(env) is None

    rollout = env.rollout(ROLLOUT_STEPS)
    assert rollout["agents", "observation"].dtype == torch.float32
    assert rollout["next", "agents", "reward"].shape == (ROLLOUT_STEPS, len(agents), 1)
    assert torch.isfinite(rollout["next", "agents", "observation"]).all()
    shift_index = rollout["next", "agents", "info", "shift/name_index"]
    expected_shift = mcgd_envs.spec(env_id).kwargs.get("shift", "none")
    assert torch.all(shift_index == SHIFT_NAMES.index(expected_shift))


def test_config_sets_the_shift_and_its_options():
    task = McgdTask.SPREAD.get_task({"shift": "dropout", "shift_options": {"agent": "agent_1"}})
    rollout = built_env(task).rollout(ROLLOUT_STEPS)
    info = rollout["next", "agents", "info"]
    assert torch.all(info["shift/name_index"] == SHIFT_NAMES.index("dropout"))
    assert torch.all(info["shift/dropout_agent_index"] == 1)
    assert torch.all(info["attributes/speed"][..., 1] == 0)


def test_max_cycles_truncates_episodes_and_bounds_evaluation():
    task = McgdTask.HALFCHEETAH_2X3.get_task({"max_cycles": ROLLOUT_STEPS})
    env = built_env(task)
    rollout = env.rollout(ROLLOUT_STEPS + 5, break_when_any_done=True)
    assert task.max_steps(env) == ROLLOUT_STEPS
    assert rollout.shape == (ROLLOUT_STEPS,)
    assert rollout["next", "truncated"][-1].item()


def test_get_from_yaml_reads_a_config_file(tmp_path):
    path = tmp_path / "ant.yaml"
    path.write_text("shift: attribute\nmax_cycles: 50\n")
    task = McgdTask.ANT_4X2.get_from_yaml(str(path))
    assert task.config == {"max_cycles": 50, "shift": "attribute", "shift_options": None}
    assert McgdTask.ANT_4X2.get_from_yaml().config == {
        "max_cycles": None,
        "shift": None,
        "shift_options": None,
    }


def test_bad_configs_are_refused():
    with pytest.raises(TypeError, match="speed"):
        McgdTask.SPREAD.get_task({"speed": 1.0})
    with pytest.raises(ValueError, match="dropout shift"):
        McgdTask.for_env_id("mcgd/Tag-Dropout-v0", {"shift": "attribute"})
    with pytest.raises(mcgd_envs.UnknownEnvironmentError):
        McgdTask.for_env_id("mcgd/Spreadd-v0")


def one_iteration_config(save_folder) -> ExperimentConfig:
    """BenchMARL's default experiment cut to one small off-policy iteration on the CPU, with no
    evaluation, logger or checkpoint."""
    config = ExperimentConfig.get_from_yaml()
    config.max_n_iters = 1
    config.max_n_frames = None
    config.off_policy_collected_frames_per_batch = 60
    config.off_policy_n_envs_per_worker = 2
    config.off_policy_n_optimizer_steps = 2
    config.off_policy_train_batch_size = 16
    config.off_policy_memory_size = 1_000
    config.evaluation = False
    config.render = False
    config.loggers = []
    config.create_json = False
    config.save_folder = str(save_folder)
    return config


@pytest.mark.slow
@pytest.mark.parametrize(
    "task, algorithm_config",
    [
        (McgdTask.SPREAD.get_from_yaml(), IddpgConfig),
        (McgdTask.HALFCHEETAH_2X3.get_task({"max_cycles": 20, "shift": "dropout"}), MaddpgConfig),
    ],
    ids=["iddpg-spread", "maddpg-halfcheetah-2x3-dropout"],
)
def test_one_training_iteration_runs(task, algorithm_config, tmp_path):
    config = one_iteration_config(tmp_path)
    experiment = Experiment(
        task=task,
        algorithm_config=algorithm_config.get_from_yaml(),
        model_config=MlpConfig.get_from_yaml(),
        critic_model_config=MlpConfig.get_from_yaml(),
        seed=0,
        config=config,
    )
    experiment.run()
    assert experiment.n_iters_performed == 1
    assert experiment.total_frames == config.off_policy_collected_frames_per_batch


def test_a_shifted_task_carries_its_shift_in_the_names_benchmarl_writes():
    assert McgdTask.SPREAD.get_task().name == "SPREAD"
    assert McgdTask.for_env_id("mcgd/Spread-Dropout-v0").name == "SPREAD_DROPOUT"
    graded = McgdTask.ANT_4X2.get_task({"shift": "dropout", "shift_options": {"severity": 2}})
    assert graded.name == "ANT_4X2_DROPOUT_SEVERITY2" and graded.env_id == "mcgd/Ant-4x2-v0"
    attribute = McgdTask.for_env_id("mcgd/HalfCheetah-2x3-AttributeShift-v0")
    assert attribute.name == "HALFCHEETAH_2X3_ATTRIBUTESHIFT"
    assert built_env(graded).rollout(2).batch_size == (2,)
