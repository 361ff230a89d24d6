"""The policy protocol: the seeded random policy, 'module:factory' specs and their errors, and
the act function the harness steps worlds with."""

import sys

import numpy as np
import pytest

from mcgd_envs.policies import (
    BatchedPolicy,
    EnvInfo,
    Policy,
    RandomPolicy,
    batched_act,
    resolve_policy,
)

SPREAD = EnvInfo.of("mcgd/Spread-v0")
OBSERVATIONS = np.zeros((4, 3, SPREAD.obs_dim))
STATES = np.zeros((4, SPREAD.state_dim))


class DictOnly:
    """A random policy that only has the one-environment form."""

    def __init__(self, env):
        self.random = RandomPolicy(env)

    def reset(self, seed=None):
        self.random.reset(seed)

    def act(self, observations):
        return self.random.act(observations)


@pytest.fixture
def user_module(tmp_path, monkeypatch):
    """An importable module ``user_policies`` with a good and a bad factory."""
    (tmp_path / "user_policies.py").write_text(
        "import numpy as np\n\n"
        "class Zeros:\n"
        "    def __init__(self, env):\n"
        "        self.env = env\n"
        "    def reset(self, seed=None):\n"
        "        pass\n"
        "    def act(self, observations):\n"
        "        return {agent: np.zeros(self.env.act_dim) for agent in observations}\n\n"
        "def make_nothing(env):\n"
        "    return 42\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "user_policies", raising=False)


def test_env_info_reads_the_sizes_of_the_env():
    assert SPREAD.agents == ("agent_0", "agent_1", "agent_2")
    assert (SPREAD.obs_dim, SPREAD.act_dim, SPREAD.state_dim) == (18, 2, 54)


def test_the_random_policy_repeats_itself_after_a_reset_with_the_same_seed():
    policy = resolve_policy("random", SPREAD)
    policy.reset(seed=3)
    first = policy.act_batch(OBSERVATIONS)
    policy.reset(seed=3)
    assert np.array_equal(policy.act_batch(OBSERVATIONS), first)
    policy.reset(seed=4)
    assert not np.allclose(policy.act_batch(OBSERVATIONS), first)
    assert first.shape == (4, 3, 2) and np.abs(first).max() <= 1.0


def test_a_reset_without_seed_restarts_at_the_last_seed():
    policy = RandomPolicy(SPREAD)
    policy.reset(seed=7)
    first = policy.act({agent: None for agent in SPREAD.agents})
    policy.reset()
    again = policy.act({agent: None for agent in SPREAD.agents})
    assert all(np.array_equal(first[agent], again[agent]) for agent in SPREAD.agents)


def test_the_random_policy_follows_both_protocols():
    policy = RandomPolicy(SPREAD)
    assert isinstance(policy, Policy) and isinstance(policy, BatchedPolicy)


def test_a_module_factory_spec_builds_the_policy_for_the_env(user_module):
    policy = resolve_policy("user_policies:Zeros", SPREAD)
    assert type(policy).__name__ == "Zeros" and policy.env is SPREAD


@pytest.mark.parametrize(
    ("spec", "message"),
    [
        ("nosuchmodule:make", "cannot import module 'nosuchmodule'"),
        ("os:nothing", "os.nothing does not exist"),
        ("os:sep", "os.sep is not callable"),
        ("user_policies:make_nothing", "its int object lacks reset and act"),
        ("runs/spread", "neither 'random' nor 'module:factory'"),
        ("os:", "neither 'random' nor 'module:factory'"),
    ],
)
def test_a_bad_spec_is_a_value_error_that_names_the_problem(user_module, spec, message):
    with pytest.raises(ValueError, match=message):
        resolve_policy(spec, SPREAD)


def test_the_per_world_fallback_acts_like_the_batched_form():
    batched, one_at_a_time = RandomPolicy(SPREAD), DictOnly(SPREAD)
    batched.reset(seed=5)
    one_at_a_time.reset(seed=5)
    expected = batched_act(batched, SPREAD, "batched")(OBSERVATIONS, STATES)
    found = batched_act(one_at_a_time, SPREAD, "dict")(OBSERVATIONS, STATES)
    assert np.array_equal(found, expected)


class Returning:
    """A policy whose actions are ``actions``, whatever it observes."""

    def __init__(self, actions):
        self.actions = actions

    def reset(self, seed=None):
        pass

    def act_batch(self, observations, states=None):
        return self.actions


@pytest.mark.parametrize(
    ("actions", "message"),
    [
        (np.zeros((4, 3, 5)), r"shape \(4, 3, 5\), expected \(4, 3, 2\)"),
        (np.full((4, 3, 2), np.nan), "NaN"),
    ],
)
def test_bad_actions_are_an_error_that_names_the_policy(actions, message):
    act = batched_act(Returning(actions), SPREAD, "mine:Bad")
    with pytest.raises(ValueError, match=f"policy 'mine:Bad' returned bad actions: .*{message}"):
        act(OBSERVATIONS, STATES)


def test_a_dict_without_every_agent_is_an_error():
    class TwoAgents(DictOnly):
        def act(self, observations):
            return {"agent_0": np.zeros(2), "agent_1": np.zeros(2)}

    act = batched_act(TwoAgents(SPREAD), SPREAD, "two")
    with pytest.raises(ValueError, match="exactly the agents"):
        act(OBSERVATIONS, STATES)


def test_out_of_range_actions_are_clipped():
    act = batched_act(Returning(np.full((4, 3, 2), 3.0)), SPREAD, "loud")
    assert np.array_equal(act(OBSERVATIONS, STATES), np.ones((4, 3, 2)))


def test_env_info_round_trips_through_a_checkpoints_plain_values():
    info = EnvInfo.of("mcgd/Tag-v0", prey_policy="evader")
    assert EnvInfo.from_dict(info.to_dict()) == info
    assert info.num_agents == 3


def test_a_task_stored_without_state_dim_gets_its_environments():
    stored = {"agents": ["agent_0", "agent_1"], "obs_dim": 12, "act_dim": 3}
    stored |= {"env_id": "mcgd/HalfCheetah-2x3-v0", "env_kwargs": {}}
    assert EnvInfo.from_dict(stored).state_dim == 17
