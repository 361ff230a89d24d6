import argparse
import dataclasses

import pytest

from data_tools.common.config_arguments import (
    add_config_arguments,
    config_from_arguments,
    field_docs,
)
from mcgd_agent.baselines.config import OMARConfig
from mcgd_agent.mcgd.config import MCGDConfig
from mcgd_agent.training.config import TrainConfig, flat_config, split_config


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"num_heads": 5}, "num_heads must be a divisor of hidden_dim"),
        ({"node_update": "euler"}, "node_update must be one of"),
        ({"chains": "all"}, "chains must be one of"),
        ({"candidate_selection": "best"}, "candidate_selection must be one of"),
        (
            {"candidate_selection": "final", "chains": "per_agent"},
            "chains must be 'shared' with candidate_selection 'final'",
        ),
        ({"shrinkage": 0.0}, r"shrinkage must be in \(0, 1\]"),
        ({"diffusion_steps": 3}, "sampling_steps must be in 1..diffusion_steps"),
        ({"target_num_candidates": 0}, "target_num_candidates must be at least 1"),
    ],
)
def test_invalid_agent_settings_name_the_field(change, message):
    with pytest.raises(ValueError, match=message):
        MCGDConfig(**change)


def test_every_field_has_a_documented_command_line_option():
    parser = argparse.ArgumentParser()
    add_config_arguments(parser, TrainConfig)
    add_config_arguments(parser, MCGDConfig)
    for field in (*dataclasses.fields(TrainConfig), *dataclasses.fields(MCGDConfig)):
        action = next(a for a in parser._actions if a.dest == field.name)
        assert len(action.help) > len(" (default: )") + 10, field.name
    args = parser.parse_args(
        ["--no-edge-diffusion", "--isotropic", "--q-weight", "5", "--steps", "7"]
    )
    config = config_from_arguments(MCGDConfig(), args)
    assert (config.edge_diffusion, config.isotropic, config.q_weight) == (False, True, 5.0)
    assert config_from_arguments(TrainConfig(), args).steps == 7


def test_a_flat_config_splits_back_into_its_classes():
    values = flat_config(TrainConfig(seed=4), MCGDConfig(q_weight=3.0), algo="mcgd")
    train, agent = split_config(
        {k: v for k, v in values.items() if k != "algo"}, TrainConfig, MCGDConfig
    )
    assert TrainConfig(**train).seed == 4 and MCGDConfig(**agent).q_weight == 3.0
    with pytest.raises(ValueError, match=r"unknown config field\(s\) \['algo'\]"):
        split_config(values, TrainConfig, MCGDConfig)


def test_inherited_fields_keep_the_docstring_of_the_class_that_declares_them():
    docs = field_docs(OMARConfig)
    assert docs["critic_lr"] == "Adam learning rate of the critics."  # from ActorCriticConfig
    assert docs["cql_alpha"] == "Weight of the conservative (CQL) penalty in the critic loss."
    assert set(docs) == {field.name for field in dataclasses.fields(OMARConfig)}


@pytest.mark.parametrize(
    ("env_id", "quality", "imperfect"),
    [
        ("mcgd/Spread-v0", "expert", False),
        ("mcgd/Spread-v0", "medium-replay", True),
        ("mcgd/Tag-v0", "random", True),
        ("mcgd/HalfCheetah-2x3-v0", "good", False),
        ("mcgd/HalfCheetah-2x3-v0", "medium", True),
        ("mcgd/Ant-4x2-v0", "poor", True),
        ("mcgd/World-v0", None, False),
    ],
)
def test_mcgds_q_weight_follows_the_recorded_quality_of_the_data(env_id, quality, imperfect):
    from mcgd_agent.mcgd.config import IMPERFECT_DATA_Q_WEIGHT
    from mcgd_agent.training.algorithms import algorithm

    config = algorithm("mcgd").default_config(env_id, quality)
    expected = IMPERFECT_DATA_Q_WEIGHT if imperfect else MCGDConfig().q_weight
    assert config == dataclasses.replace(MCGDConfig(), q_weight=expected)
    assert IMPERFECT_DATA_Q_WEIGHT > MCGDConfig().q_weight == 0.1


def test_the_imperfect_data_are_every_level_below_each_familys_best():
    from data_tools.behavior.levels import LEVEL_GAINS, levels_of
    from mcgd_agent.mcgd.config import IMPERFECT_DATA

    for family, env_id in (("mpe", "mcgd/Spread-v0"), ("mamujoco", "mcgd/HalfCheetah-2x3-v0")):
        best = max(LEVEL_GAINS[family], key=LEVEL_GAINS[family].get)
        below = {f"{family}/{level}" for level in levels_of(env_id) if level != best}
        assert below == {kind for kind in IMPERFECT_DATA if kind.startswith(f"{family}/")}
