"""HalfCheetah 2x3: Gymnasium's ``HalfCheetah-v5`` run by two agents (MaMuJoCo ``HalfCheetah 2x3``).

* agents: ``agent_0`` drives the back leg (``bthigh``, ``bshin``, ``bfoot``: actuators 0-2),
  ``agent_1`` the front leg (``fthigh``, ``fshin``, ``ffoot``: actuators 3-5);
  actions ``float32 Box(-1, 1, (3,))``.
* observation ``float64 (12,)``: own joints' angle and velocity, the neighbouring thigh's angle,
  the root's z and pitch, and the root's three velocities; state ``float64 (17,)``.
* reward (shared): forward velocity - 0.1 |action|^2; no termination; 1000-step episodes.

>>> from mcgd_envs.mamujoco import halfcheetah_2x3_v0
>>> env = halfcheetah_2x3_v0.parallel_env()
>>> observations, infos = env.reset(seed=0)
"""

from mcgd_envs.mamujoco.constructors import task_constructors
from mcgd_envs.mamujoco.tasks import HALFCHEETAH_2X3

raw_env, parallel_env, env, vector_env = task_constructors(HALFCHEETAH_2X3, __name__)
