"""The MPE family (Spread, Tag, World) on a vectorised numpy engine, as OMAR's particle envs.

Layout: :mod:`~mcgd_envs.mpe.physics` (the shared physics on ``(B, n_entities, 2)`` arrays),
:mod:`~mcgd_envs.mpe.scenario` (what a task adds), the tasks :mod:`~mcgd_envs.mpe.spread`,
:mod:`~mcgd_envs.mpe.tag` and :mod:`~mcgd_envs.mpe.world` (Tag and World share
:mod:`~mcgd_envs.mpe.predator_prey`), the prey policies :mod:`~mcgd_envs.mpe.prey`, the batch
of worlds both APIs drive (:mod:`~mcgd_envs.mpe.worlds`), the PettingZoo adapter
(:mod:`~mcgd_envs.mpe.parallel`), the vector env (:mod:`~mcgd_envs.mpe.vector`), the numpy
renderer (:mod:`~mcgd_envs.mpe.render`), and one versioned module per registered id:
``spread_v0``, ``tag_v0``, ``world_v0``.
"""
