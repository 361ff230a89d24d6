"""Ant 2x4: Gymnasium's ``Ant-v5`` run by two agents of two legs each (MaMuJoCo ``Ant 2x4``).

* agents: ``agent_0`` drives the front legs (``hip1, ankle1, hip2, ankle2``: actuators 2-5),
  ``agent_1`` the back legs (``hip3, ankle3, hip4, ankle4``: actuators 6, 7, 0, 1);
  actions ``float32 Box(-1, 1, (4,))``.
* observation ``float64 (63,)``: own joints' angle and velocity, the clipped contact forces of
  the bodies they move, the other hips' angles, the torso's height, orientation and velocity;
  state ``float64 (105,)``.
* reward (shared): 1 + forward velocity - 0.5 |action|^2 - 5e-4 |contact forces|^2; the
  episode terminates when the torso height leaves [0.2, 1.0]; 1000-step episodes.

>>> from mcgd_envs.mamujoco import ant_2x4_v0
>>> env = ant_2x4_v0.parallel_env()
>>> observations, infos = env.reset(seed=0)
"""

from mcgd_envs.mamujoco.constructors import task_constructors
from mcgd_envs.mamujoco.tasks import ANT_2X4

raw_env, parallel_env, env, vector_env = task_constructors(ANT_2X4, __name__)
