"""The ids this package registers. Imported once by ``mcgd_envs/__init__.py``."""

from __future__ import annotations

from types import MappingProxyType

from mcgd_envs.registry import EnvSpec, register

BASE_TASKS: tuple[EnvSpec, ...] = (
    EnvSpec(
        "mcgd/Spread-v0",
        "mcgd_envs.mpe.spread_v0",
        "mpe",
        "3 agents cover 3 landmarks without colliding (OMAR's simple_spread)",
    ),
    EnvSpec(
        "mcgd/Tag-v0",
        "mcgd_envs.mpe.tag_v0",
        "mpe",
        "3 predators catch a prey among 2 obstacles (OMAR's simple_tag)",
    ),
    EnvSpec(
        "mcgd/World-v0",
        "mcgd_envs.mpe.world_v0",
        "mpe",
        "3 predators hunt a prey that eats food and hides in forests (OMAR's simple_world)",
    ),
    EnvSpec(
        "mcgd/HalfCheetah-2x3-v0",
        "mcgd_envs.mamujoco.halfcheetah_2x3_v0",
        "mamujoco",
        "HalfCheetah run by 2 agents, back and front leg, 3 joints each (MaMuJoCo 2x3)",
    ),
    EnvSpec(
        "mcgd/Ant-2x4-v0",
        "mcgd_envs.mamujoco.ant_2x4_v0",
        "mamujoco",
        "Ant run by 2 agents with 2 legs (4 joints) each (MaMuJoCo 2x4)",
    ),
    EnvSpec(
        "mcgd/Ant-4x2-v0",
        "mcgd_envs.mamujoco.ant_4x2_v0",
        "mamujoco",
        "Ant run by 4 agents with 1 leg (2 joints) each (MaMuJoCo 4x2)",
    ),
)

SHIFTS = (
    ("AttributeShift", "attribute", "agent attributes redrawn from Table 5's ranges"),
    ("Dropout", "dropout", "one random agent (MPE) or joint (MuJoCo) drops out"),
)


def shifted_spec(base: EnvSpec, suffix: str, shift: str, summary: str) -> EnvSpec:
    """``mcgd/<Task>-<suffix>-v0``: ``base`` with ``shift`` fixed."""
    name, version = base.env_id.rsplit("-v", 1)
    return EnvSpec(
        f"{name}-{suffix}-v{version}",
        base.module,
        base.family,
        f"{base.description}; {summary}",
        MappingProxyType({"shift": shift}),
    )


for _task in BASE_TASKS:
    register(_task)
for _task in BASE_TASKS:
    for _suffix, _shift, _summary in SHIFTS:
        register(shifted_spec(_task, _suffix, _shift, _summary))
