"""The four constructors every task module exports, made from its :class:`Task`."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from pettingzoo import AECEnv
from pettingzoo.utils.conversions import parallel_to_aec

from mcgd_envs.mamujoco.parallel_env import MaMuJoCoParallelEnv
from mcgd_envs.mamujoco.tasks import Task
from mcgd_envs.mamujoco.vector_env import MaMuJoCoVectorEnv


def task_constructors(
    task: Task, module: str
) -> tuple[type[MaMuJoCoParallelEnv], Callable, Callable, Callable]:
    """``(raw_env, parallel_env, env, vector_env)`` of ``task``, for the module named ``module``.

    ``raw_env`` is the task's parallel-environment class; ``parallel_env(**kwargs)`` builds
    one, ``env(**kwargs)`` wraps one in PettingZoo's AEC conversion, and
    ``vector_env(num_envs, seed=None, **kwargs)`` builds a :class:`MaMuJoCoVectorEnv`; the two
    PettingZoo ones take ``shift=`` and ``shift_options=`` as the registered ids do
    (:mod:`mcgd_envs.wrappers.task_keywords`; ``mcgd_envs.vector_env`` shifts a batch).
    """
    raw_env = type(
        "raw_env",
        (MaMuJoCoParallelEnv,),
        {
            "task": task,
            "metadata": {**MaMuJoCoParallelEnv.metadata, "name": task.name},
            "__module__": module,
            "__qualname__": "raw_env",
            "__doc__": f"The {task.name} task as a PettingZoo parallel environment.",
        },
    )

    from mcgd_envs.wrappers.task_keywords import parallel_constructor

    parallel_env = parallel_constructor(raw_env)

    def env(**kwargs: Any) -> AECEnv:
        return parallel_to_aec(parallel_env(**kwargs))

    def vector_env(num_envs: int, seed: int | None = None, **kwargs: Any) -> MaMuJoCoVectorEnv:
        return MaMuJoCoVectorEnv(task, num_envs, seed=seed, **kwargs)

    return raw_env, parallel_env, env, vector_env
