"""Multi-agent MuJoCo: HalfCheetah 2x3, Ant 2x4 and Ant 4x2, step for step as MaMuJoCo.

Task modules (``halfcheetah_2x3_v0``, ``ant_2x4_v0``, ``ant_4x2_v0``) export ``parallel_env``,
``env`` (AEC), ``raw_env`` and ``vector_env``. The pieces underneath:

* :mod:`~mcgd_envs.mamujoco.tasks`: robots, joint graphs and agent partitions, as data;
* :mod:`~mcgd_envs.mamujoco.index_maps`: observation/state gathers computed once per task;
* :mod:`~mcgd_envs.mamujoco.locomotion`: rewards and termination of ``HalfCheetah-v5``/``Ant-v5``;
* :mod:`~mcgd_envs.mamujoco.attributes`: power, density and friction multipliers;
* :mod:`~mcgd_envs.mamujoco.worlds`: the engine stepping ``B`` worlds (with
  :mod:`~mcgd_envs.mamujoco.world_process` stepping half of them on the second core);
* :mod:`~mcgd_envs.mamujoco.parallel_env` / :mod:`~mcgd_envs.mamujoco.vector_env`: the APIs,
  and :mod:`~mcgd_envs.mamujoco.constructors`, which makes each task module's exports;
* :mod:`~mcgd_envs.mamujoco.rendering`: off-screen pictures.

See ``docs/mamujoco.md``.
"""
