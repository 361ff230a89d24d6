"""The suite's six tasks as a BenchMARL task family (``McgdTask``), shifts in their config."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import asdict
from typing import Any

import yaml
from benchmarl.environments.common import Task
from benchmarl.environments.pettingzoo.common import PettingZooClass
from benchmarl.utils import DEVICE_TYPING
from torchrl.envs import EnvBase

import mcgd_envs
from mcgd_envs.integrations.benchmarl.config import McgdTaskConfig
from mcgd_envs.integrations.benchmarl.environment import torchrl_env
from mcgd_envs.registration import BASE_TASKS


def member_name(env_id: str) -> str:
    """The ``McgdTask`` member of a base id, e.g. ``"HALFCHEETAH_2X3"`` for
    ``"mcgd/HalfCheetah-2x3-v0"``."""
    task = env_id.removeprefix("mcgd/").rsplit("-v", 1)[0]
    return task.replace("-", "_").upper()


BASE_ENV_IDS: dict[str, str] = {member_name(spec.env_id): spec.env_id for spec in BASE_TASKS}
"""``McgdTask`` member name -> the base id it trains on."""


SHIFT_SUFFIXES = {"attribute": "ATTRIBUTESHIFT", "dropout": "DROPOUT"}
"""What a task's name gains under each shift, as the ids (``-AttributeShift-v0``,
``-Dropout-v0``)."""


def shifted_name(member: str, config: McgdTaskConfig) -> str:
    """``member`` with the shift of ``config`` and its severity, e.g. ``SPREAD_DROPOUT``."""
    if config.shift in (None, "none"):
        return member
    name = f"{member}_{SHIFT_SUFFIXES.get(config.shift, str(config.shift).upper())}"
    severity = (config.shift_options or {}).get("severity")
    return name if severity is None else f"{name}_SEVERITY{severity:g}"


class McgdTaskClass(PettingZooClass):
    """One suite task with its config, as BenchMARL's ``Experiment`` takes it.

    The env is TorchRL's ``PettingZooWrapper`` around ``mcgd_envs.make_parallel``, so the spec
    methods are those of BenchMARL's PettingZoo tasks; this class says how to build it
    (:func:`~mcgd_envs.integrations.benchmarl.environment.torchrl_env`) and what it supports:
    continuous actions only, a global state, no rendering during evaluation.

    Its ``name``, which BenchMARL writes into its folders and JSON, carries the shift and its
    severity as the ids do: ``SPREAD``, ``SPREAD_DROPOUT``, ``SPREAD_DROPOUT_SEVERITY2``,
    ``HALFCHEETAH_2X3_ATTRIBUTESHIFT``.

    Args:
        name: the ``McgdTask`` member's name, e.g. ``"SPREAD"``.
        config: entries of :class:`McgdTaskConfig`; missing ones take their defaults.
    """

    def __init__(self, name: str, config: Mapping[str, Any] | None):
        task_config = McgdTaskConfig(**(config or {}))
        super().__init__(name=shifted_name(name, task_config), config=asdict(task_config))
        self.member = name

    @property
    def env_id(self) -> str:
        """The base id this task builds, e.g. ``"mcgd/Spread-v0"``."""
        return BASE_ENV_IDS[self.member]

    def get_env_fun(
        self,
        num_envs: int,
        continuous_actions: bool,
        seed: int | None,
        device: DEVICE_TYPING,
    ) -> Callable[[], EnvBase]:
        """A constructor of one env (BenchMARL batches ``num_envs`` of them itself)."""
        env_id, config = self.env_id, McgdTaskConfig(**self.config)
        return lambda: torchrl_env(env_id, config, seed=seed, device=device)

    def supports_continuous_actions(self) -> bool:
        return True

    def supports_discrete_actions(self) -> bool:
        return False

    def has_render(self, env: EnvBase) -> bool:
        return False

    def max_steps(self, env: EnvBase) -> int:
        """The episode length of ``env``: the ``max_cycles`` of its world (TorchRL's and
        PettingZoo's wrappers hand the attribute through)."""
        return env.max_cycles

    @staticmethod
    def env_name() -> str:
        return "mcgd"


class McgdTask(Task):
    """The suite's base tasks; ``get_task({"shift": "dropout"})`` gives a shifted world.

    >>> task = McgdTask.SPREAD.get_from_yaml()
    >>> shifted = McgdTask.HALFCHEETAH_2X3.get_task({"shift": "attribute"})
    """

    SPREAD = None
    TAG = None
    WORLD = None
    HALFCHEETAH_2X3 = None
    ANT_2X4 = None
    ANT_4X2 = None

    @staticmethod
    def associated_class() -> type[McgdTaskClass]:
        return McgdTaskClass

    @classmethod
    def for_env_id(cls, env_id: str, config: Mapping[str, Any] | None = None) -> McgdTaskClass:
        """The task of any registered id (``mcgd envs`` lists them), shifted ids included:
        ``for_env_id("mcgd/Spread-Dropout-v0")`` is ``SPREAD.get_task({"shift": "dropout"})``.

        Raises:
            UnknownEnvironmentError: for an id that is not registered.
            ValueError: for a ``shift`` in ``config`` other than the one the id fixes.
        """
        env_spec = mcgd_envs.spec(env_id)
        config = dict(config or {})
        fixed_shift = env_spec.kwargs.get("shift")
        if fixed_shift is not None and config.setdefault("shift", fixed_shift) != fixed_shift:
            raise ValueError(
                f"{env_id!r} is the {fixed_shift} shift and cannot take "
                f"shift={config['shift']!r}; use its base id with that shift."
            )
        base_id = next(base.env_id for base in BASE_TASKS if base.module == env_spec.module)
        return cls[member_name(base_id)].get_task(config)

    def get_from_yaml(self, path: str | None = None) -> McgdTaskClass:
        """This task with the config in the yaml file at ``path`` (a mapping of
        :class:`McgdTaskConfig` entries), or with the defaults when ``path`` is ``None``."""
        if path is None:
            return self.get_task({})
        with open(path, encoding="utf-8") as file:
            return self.get_task(yaml.safe_load(file) or {})
