"""TorchRL's documented calls on the suite's envs as they come (their default flat infos):
``PettingZooWrapper`` on every id (its spec check, a rollout, and the shift still readable as
numbers in the rollout's tensordict), ``GymEnv`` by id, and ``GymWrapper`` on
``gymnasium.make_vec`` in the same-step autoreset TorchRL asks for."""

import gymnasium
import numpy as np
import pytest

import mcgd_envs
from mcgd_envs.info_formats import SHIFT_NAMES

torchrl_envs = pytest.importorskip(
    "torchrl.envs", reason="TorchRL is not installed: pip install -e '.[torchrl]' in the checkout"
)
from torchrl.envs.utils import check_env_specs  # noqa: E402

pytestmark = pytest.mark.filterwarnings("ignore:PettingZoo in TorchRL is tested")

ROLLOUT_STEPS = 50


def _shift_name(env_id: str) -> str:
    return mcgd_envs.spec(env_id).kwargs.get("shift", "none")


@pytest.mark.parametrize("env_id", mcgd_envs.registered_ids())
def test_every_id_passes_the_spec_check_and_rolls_out_with_its_shift(env_id):
    parallel = mcgd_envs.make_parallel(env_id)
    env = torchrl_envs.PettingZooWrapper(parallel, seed=0)
    check_env_specs(env, seed=0)

    rollout = env.rollout(ROLLOUT_STEPS)

    # MPE episodes end after 25 steps, an Ant may fall over: a shorter rollout ends an episode
    assert rollout.batch_size[0] == ROLLOUT_STEPS or rollout["next", "done"][-1].all()
    assert not rollout["next", "done"][:-1].any()
    (group,) = env.group_map
    info = rollout[group, "info"]  # (steps, agents) per key
    name_index = info["shift/name_index"]
    assert (name_index == SHIFT_NAMES.index(_shift_name(env_id))).all()
    dropped = info["shift/dropout_agent_index"]
    if _shift_name(env_id) == "dropout":
        assert ((dropped >= 0) & (dropped < len(parallel.possible_agents))).all()
    else:
        assert (dropped == -1).all()
    for key in ("speed", "power"):
        if f"attributes/{key}" in info.keys():
            assert info[f"attributes/{key}"].shape[-1] == len(parallel.possible_agents)


def test_rollout_infos_are_the_envs_flat_infos():
    parallel = mcgd_envs.make_parallel("mcgd/Spread-Dropout-v0")
    env = torchrl_envs.PettingZooWrapper(parallel)
    reset = env.reset(seed=5)
    _, infos = mcgd_envs.make_parallel("mcgd/Spread-Dropout-v0").reset(seed=5)
    info = reset["agent", "info"]
    for index, agent in enumerate(parallel.possible_agents):
        for key, value in infos[agent].items():
            np.testing.assert_allclose(info[key][index].numpy(), value, rtol=1e-6)


@pytest.mark.parametrize("env_id", ["mcgd/Tag-Dropout-v0", "mcgd/Ant-4x2-AttributeShift-v0"])
def test_the_aec_face_passes_the_spec_check(env_id):
    aec = mcgd_envs.make_aec(env_id)
    env = torchrl_envs.PettingZooWrapper(aec, use_mask=True, seed=0)
    check_env_specs(env, seed=0)
    rollout = env.rollout(5)
    assert len(env.group_map) == len(aec.possible_agents)  # TorchRL: a group per AEC agent
    for group in env.group_map:
        name_index = rollout[group, "info", "shift/name_index"]
        assert (name_index == SHIFT_NAMES.index(_shift_name(env_id))).all()


@pytest.mark.parametrize("env_id", ["mcgd/Spread-v0", "mcgd/HalfCheetah-2x3-Dropout-v0"])
def test_gym_env_builds_an_id_as_torchrl_documents_it(env_id):
    # GymEnv passes frameskip and drops it on Python's "unexpected keyword argument" TypeError
    env = torchrl_envs.GymEnv(env_id)
    rollout = env.rollout(4)
    assert rollout.batch_size == (4,)


@pytest.mark.parametrize(
    "env_id", ["mcgd/Spread-Dropout-v0", "mcgd/HalfCheetah-2x3-AttributeShift-v0"]
)
def test_gym_wrapper_takes_the_vector_env_across_autoresets(env_id):
    # TorchRL's GymWrapper refuses next-step autoreset (Gymnasium's default): it asks for same-step
    envs = gymnasium.make_vec(env_id, 3, max_cycles=4, autoreset_mode="SameStep")
    env = torchrl_envs.GymWrapper(envs)
    check_env_specs(env, seed=0)
    rollout = env.rollout(10, break_when_any_done=False)
    assert rollout.batch_size == (3, 10)
    assert rollout["next", "truncated"].sum() == 3 * 2  # every world ended two episodes
    name_index = rollout["next", "shift/name_index"]
    assert (name_index == SHIFT_NAMES.index(_shift_name(env_id))).all()
    assert rollout["next", "state"].shape[:2] == (3, 10)
