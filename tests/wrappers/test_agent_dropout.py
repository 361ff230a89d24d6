"""AgentDropout: a dropped agent keeps observing and acting, and its actions move nothing."""

import numpy as np
import pytest

import mcgd_envs
from mcgd_envs.wrappers import AgentDropout

FULL_SCALE = np.ones(2, dtype=np.float32)


def own_position(observation: np.ndarray) -> np.ndarray:
    """MPE observations start with the agent's velocity (2) and position (2)."""
    return observation[2:4]


@pytest.mark.parametrize("env_id", ["mcgd/Spread-v0", "mcgd/Tag-v0", "mcgd/World-v0"])
def test_dropped_mpe_agent_never_moves_after_its_dropout_step(env_id):
    base = mcgd_envs.make_parallel(env_id)
    dropped = base.possible_agents[1]
    env = AgentDropout(base, agent=dropped, dropout_step=(3, 8))
    for seed in range(5):
        observations, infos = env.reset(seed=seed)
        drop_step = infos[dropped]["shift"]["dropout_step"]
        assert 3 <= drop_step <= 8
        positions = []
        for _ in range(25):
            observations, *_ = env.step({agent: FULL_SCALE for agent in env.agents})
            positions.append(own_position(observations[dropped]).copy())
        positions = np.array(positions)
        # the position after step t is positions[t]; from the dropout step on it is frozen
        frozen = positions[drop_step:]
        assert np.array_equal(frozen, np.broadcast_to(positions[drop_step - 1], frozen.shape))
        moving = np.linalg.norm(np.diff(positions[:drop_step], axis=0), axis=1)
        assert (moving > 0).all()


def test_dropout_from_the_first_step_freezes_the_start_position():
    env = AgentDropout(mcgd_envs.make_parallel("mcgd/Spread-v0"), agent="agent_0")
    observations, infos = env.reset(seed=3)
    start = own_position(observations["agent_0"]).copy()
    assert infos["agent_0"]["attributes"]["speed"][0] == 0.0
    for _ in range(25):
        observations, *_ = env.step({agent: FULL_SCALE for agent in env.agents})
        assert np.array_equal(own_position(observations["agent_0"]), start)


def test_random_dropped_agent_is_drawn_from_the_env_generator_reproducibly():
    def dropped(seed):
        env = AgentDropout(mcgd_envs.make_parallel("mcgd/Spread-v0"), dropout_step=(0, 20))
        _, infos = env.reset(seed=seed)
        report = infos["agent_0"]["shift"]
        return report["dropout_agent"], report["dropout_step"]

    draws = [dropped(seed) for seed in range(30)]
    assert draws == [dropped(seed) for seed in range(30)]
    assert {agent for agent, _ in draws} == {"agent_0", "agent_1", "agent_2"}
    assert len({step for _, step in draws}) > 5


def test_vector_dropout_matches_single_envs_world_by_world():
    vector = mcgd_envs.vector_env(
        "mcgd/Spread-v0", 4, seed=10, shift="dropout", shift_options={"dropout_step": (2, 20)}
    )
    singles = [
        mcgd_envs.make_parallel("mcgd/Spread-Dropout-v0", shift_options={"dropout_step": (2, 20)})
        for _ in range(4)
    ]
    batch_obs, batch_infos = vector.reset(seed=10)
    single_obs = [env.reset(seed=10 + b)[0] for b, env in enumerate(singles)]
    rng = np.random.default_rng(0)
    for _ in range(60):
        for b in range(4):
            np.testing.assert_array_equal(batch_obs[b], np.stack(list(single_obs[b].values())))
        actions = rng.uniform(-1, 1, (4, 3, 2))
        batch_obs, _, _, truncated, batch_infos = vector.step(actions)
        for b, env in enumerate(singles):
            single_obs[b], *_, single_truncated, _ = env.step(
                dict(zip(env.possible_agents, actions[b]))
            )
            if single_truncated["agent_0"]:
                single_obs[b], _ = env.reset()
            assert truncated[b] == single_truncated["agent_0"]
