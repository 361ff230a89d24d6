"""Throughput of the multi-agent MuJoCo tasks against MaMuJoCo and raw physics, in one process.

Every number is the median of ``repeats`` timed runs of random actions drawn beforehand, so the
timing covers the environments only; resets are included. For each task:

* our parallel env (PettingZoo API) against Gymnasium-Robotics' ``mamujoco_v1`` parallel env;
* our parallel env against raw ``mujoco.mj_step(model, data, 5)`` on the same model with the
  same controls (no observations, rewards or resets: the physics alone);
* the floor of any PettingZoo step in Python against the same raw physics: ``mj_step``, the
  joint state copied out, one gather per agent of its observation's size and the five per-agent
  dicts, with no action checks, rewards or terminations. A parallel env cannot be faster than
  this row, so its ratio bounds what the PettingZoo API can reach on this machine;
* ``vector_env`` at B = 1, 16, 64 (two stepping threads where B > 1), counting env-steps
  (worlds x steps) per second, against our single parallel env.

Run from the repository root: ``python -m benchmarks.envs_mamujoco``
"""

from __future__ import annotations

import warnings
from collections.abc import Callable

import mujoco
import numpy as np

from benchmarks.envs_mpe import HEADER, parallel_run, vector_run
from benchmarks.timing import median_rate, print_table
from mcgd_envs.mamujoco import ant_2x4_v0, ant_4x2_v0, halfcheetah_2x3_v0
from mcgd_envs.mamujoco.worlds import load_model

TASKS = (
    ("HalfCheetah 2x3", halfcheetah_2x3_v0, ("HalfCheetah", "2x3"), 3000),
    ("Ant 2x4", ant_2x4_v0, ("Ant", "2x4"), 600),
    ("Ant 4x2", ant_4x2_v0, ("Ant", "4x2"), 600),
)
"""(label, task module, mamujoco_v1 (scenario, agent_conf), steps per timed single-env run)."""
BATCH_SIZES = (1, 16, 64)
VECTOR_ENV_STEPS = 6
"""A timed vector-env run lasts about this many single-env runs' worth of env-steps."""


def raw_physics_run(xml_file: str, ctrl: np.ndarray) -> Callable[[], int]:
    """A timed run of ``mj_step(model, data, 5)`` with ``ctrl[t]`` (``(T, nu)``), nothing else."""
    model = load_model(xml_file)
    data = mujoco.MjData(model)

    def run() -> int:
        mujoco.mj_resetData(model, data)
        for step_ctrl in ctrl:
            data.ctrl[:] = step_ctrl
            mujoco.mj_step(model, data, 5)
        return len(ctrl)

    return run


def api_floor_run(
    xml_file: str, ctrl: np.ndarray, agents: list[str], obs_dim: int
) -> Callable[[], int]:
    """A timed run of the least a PettingZoo step does besides the physics (see the module
    docs), with ``ctrl[t]`` (``(T, nu)``)."""
    model = load_model(xml_file)
    data = mujoco.MjData(model)
    joint_state = np.zeros(model.nq + model.nv)
    gathers = [np.arange(obs_dim) % len(joint_state) for _ in agents]

    def run() -> int:
        mujoco.mj_resetData(model, data)
        for step_ctrl in ctrl:
            data.ctrl[:] = step_ctrl
            mujoco.mj_step(model, data, 5)
            joint_state[: model.nq] = data.qpos
            joint_state[model.nq :] = data.qvel
            observations = {agent: joint_state[gather] for agent, gather in zip(agents, gathers)}
            _returned = (observations, *(dict.fromkeys(agents, 0.0) for _ in range(4)))
        return len(ctrl)

    return run


def rows(repeats: int = 3) -> list[tuple]:
    """``(name, our steps/s, peer name, peer steps/s, ratio)`` for the three tasks."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gymnasium_robotics warns about Adroit versions
        from gymnasium_robotics import mamujoco_v1

    rng = np.random.default_rng(0)
    table = []
    for label, module, reference_config, steps in TASKS:
        env = module.parallel_env()
        num_agents, act_dim = len(env.possible_agents), env.action_space("agent_0").shape[0]
        actions = rng.uniform(-1, 1, (steps, num_agents, act_dim)).astype(np.float32)
        ours = median_rate(parallel_run(env, actions), repeats)
        reference = mamujoco_v1.parallel_env(*reference_config)
        peer = median_rate(parallel_run(reference, actions), repeats)
        table.append((f"{label} parallel_env", ours, "mamujoco_v1", peer, ours / peer))

        ctrl = np.empty((steps, env.model.nu))
        ctrl[:, env.agent_actuators.reshape(-1)] = actions.reshape(steps, -1)
        raw = median_rate(raw_physics_run(env.task.robot.xml_file, ctrl), repeats)
        table.append((f"{label} parallel_env", ours, "raw mj_step(m, d, 5)", raw, ours / raw))
        obs_dim = env.observation_space("agent_0").shape[0]
        floor_run = api_floor_run(env.task.robot.xml_file, ctrl, env.possible_agents, obs_dim)
        floor = median_rate(floor_run, repeats)
        table.append((f"{label} PettingZoo floor", floor, "raw mj_step(m, d, 5)", raw, floor / raw))

        for size in BATCH_SIZES:
            batch_steps = max(VECTOR_ENV_STEPS * steps // size, 20)
            batch_actions = rng.uniform(-1, 1, (batch_steps, size, num_agents, act_dim))
            batch = module.vector_env(size, seed=0)
            rate = median_rate(vector_run(batch, batch_actions.astype(np.float32)), repeats)
            batch.close()
            name = f"{label} vector_env B={size}"
            table.append((name, rate, "our parallel_env", ours, rate / ours))
    return table


if __name__ == "__main__":
    print_table(HEADER, rows())
