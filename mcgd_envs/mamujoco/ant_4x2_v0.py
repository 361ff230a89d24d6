"""Ant 4x2: Gymnasium's ``Ant-v5`` run by four agents, one leg each (MaMuJoCo ``Ant 4x2``).

* agents: ``agent_0`` front left (``hip1, ankle1``: actuators 2, 3), ``agent_1`` front right
  (4, 5), ``agent_2`` back (6, 7), ``agent_3`` right back (0, 1);
  actions ``float32 Box(-1, 1, (2,))``.
* observation ``float64 (42,)``: own joints' angle and velocity, the clipped contact forces of
  the leg's bodies and the torso, the other hips' angles, the torso's height, orientation and
  velocity; state ``float64 (105,)``.
* reward (shared): 1 + forward velocity - 0.5 |action|^2 - 5e-4 |contact forces|^2; the
  episode terminates when the torso height leaves [0.2, 1.0]; 1000-step episodes.

>>> from mcgd_envs.mamujoco import ant_4x2_v0
>>> env = ant_4x2_v0.parallel_env()
>>> observations, infos = env.reset(seed=0)
"""

from mcgd_envs.mamujoco.constructors import task_constructors
from mcgd_envs.mamujoco.tasks import ANT_4X2

raw_env, parallel_env, env, vector_env = task_constructors(ANT_4X2, __name__)
