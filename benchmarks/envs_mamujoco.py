"""Throughput of the multi-agent MuJoCo tasks against MaMuJoCo and raw physics, in one process.

Every number is the median of ``repeats`` timed runs of random actions drawn beforehand, so the
timing covers the environments only; resets are included. The runs of a task take turns, so a
slow spell of the machine slows every row alike. For each task:

* our parallel env (PettingZoo API) against Gymnasium-Robotics' ``mamujoco_v1`` parallel env;
* our parallel env against raw ``mujoco.mj_step(model, data, 5)`` on the same model with the
  same controls from the same episode starts, so on the same trajectory (no observations,
  rewards or checks: the physics alone);
* the floor of any PettingZoo step in Python against the same raw physics: ``mj_step``, the
  joint state copied out, one gather per agent of its observation's size and the five per-agent
  dicts, with no action checks, rewards or terminations. A parallel env cannot be faster than
  this row, so its ratio bounds what the PettingZoo API can reach on this machine;
* ``vector_env`` at B = 1, 16, 64 (two stepping processes by default from 32 HalfCheetah or 8
  Ant worlds on), counting env-steps (worlds x steps) per second, against our single parallel
  env.

Run from the repository root: ``python -m benchmarks.envs_mamujoco``
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np

from benchmarks.envs_mpe import HEADER, parallel_run, vector_run
from benchmarks.timing import interleaved_median_rates, print_table
from mcgd_envs.mamujoco import ant_2x4_v0, ant_4x2_v0, halfcheetah_2x3_v0
from mcgd_envs.mamujoco.models import load_model

TASKS = (
    ("HalfCheetah 2x3", halfcheetah_2x3_v0, ("HalfCheetah", "2x3"), 3000),
    ("Ant 2x4", ant_2x4_v0, ("Ant", "2x4"), 600),
    ("Ant 4x2", ant_4x2_v0, ("Ant", "4x2"), 600),
)
"""(label, task module, mamujoco_v1 (scenario, agent_conf), steps per timed single-env run)."""
BATCH_SIZES = (1, 16, 64)
VECTOR_ENV_STEPS = 6
"""A timed vector-env run lasts about this many single-env runs' worth of env-steps."""


EpisodeStarts = dict[int, tuple[np.ndarray, np.ndarray]]
"""Step index -> ``(qpos, qvel)`` the world starts from before that step."""


def episode_starts(env: Any, actions: np.ndarray) -> EpisodeStarts:
    """Where the episodes of ``parallel_run(env, actions)`` start: the raw runs below replay
    the same trajectory (same starts, same controls, so the same contacts and the same cost of
    physics), terminations included."""
    names = list(env.possible_agents)
    env.reset(seed=0)
    starts = {0: (env.data.qpos.copy(), env.data.qvel.copy())}
    for step, action in enumerate(actions):
        env.step(dict(zip(names, action)))
        if not env.agents:
            env.reset()
            starts[step + 1] = (env.data.qpos.copy(), env.data.qvel.copy())
    return starts


def raw_physics_run(xml_file: str, ctrl: np.ndarray, starts: EpisodeStarts) -> Callable[[], int]:
    """A timed run of ``mj_step(model, data, 5)`` with ``ctrl[t]`` (``(T, nu)``) from
    ``starts``, nothing else."""
    return _physics_run(xml_file, ctrl, starts, None)


def api_floor_run(
    xml_file: str, ctrl: np.ndarray, starts: EpisodeStarts, agents: list[str], obs_dim: int
) -> Callable[[], int]:
    """A timed run of the least a PettingZoo step does besides the physics (see the module
    docs), with ``ctrl[t]`` (``(T, nu)``) from ``starts``."""
    model = load_model(xml_file)
    nq = model.nq
    joint_state = np.zeros(nq + model.nv)
    gathers = [np.arange(obs_dim) % len(joint_state) for _ in agents]

    def pettingzoo_returns(data: mujoco.MjData) -> None:
        joint_state[:nq] = data.qpos
        joint_state[nq:] = data.qvel
        observations = {agent: joint_state[gather] for agent, gather in zip(agents, gathers)}
        _returned = (observations, *(dict.fromkeys(agents, 0.0) for _ in range(4)))

    return _physics_run(xml_file, ctrl, starts, pettingzoo_returns)


def _physics_run(
    xml_file: str,
    ctrl: np.ndarray,
    starts: EpisodeStarts,
    after_step: Callable[[mujoco.MjData], None] | None,
) -> Callable[[], int]:
    """Steps from ``starts`` with ``ctrl``, calling ``after_step(data)`` after each step."""
    model = load_model(xml_file)
    data = mujoco.MjData(model)

    def run() -> int:
        for step, step_ctrl in enumerate(ctrl):
            start = starts.get(step)
            if start is not None:
                mujoco.mj_resetData(model, data)
                data.qpos[:], data.qvel[:] = start
            data.ctrl[:] = step_ctrl
            mujoco.mj_step(model, data, 5)
            if after_step is not None:
                after_step(data)
        return len(ctrl)

    return run


def peer_env(mamujoco_v1: Any, config: tuple[str, str]) -> Any:
    """``mamujoco_v1.parallel_env(*config)``, with the warnings MuJoCo prints while
    compiling it silenced: the peer compiles ``half_cheetah.xml`` with the deprecated
    ``settotalmass``, and MuJoCo would print that and append it to ``./MUJOCO_LOG.TXT``."""
    previous = mujoco.get_mju_user_warning()
    mujoco.set_mju_user_warning(lambda text: None)
    try:
        return mamujoco_v1.parallel_env(*config)
    finally:
        mujoco.set_mju_user_warning(previous)


def rows(repeats: int = 3, scale: float = 1.0) -> list[tuple]:
    """``(name, our steps/s, peer name, peer steps/s, ratio)`` for the three tasks; ``scale``
    shortens every timed run (the smoke test of the script runs 0.02)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gymnasium_robotics warns about Adroit versions
        from gymnasium_robotics import mamujoco_v1

    rng = np.random.default_rng(0)
    table = []
    for label, module, reference_config, full_steps in TASKS:
        steps = max(int(full_steps * scale), 10)
        env = module.parallel_env()
        num_agents, act_dim = len(env.possible_agents), env.action_space("agent_0").shape[0]
        obs_dim = env.observation_space("agent_0").shape[0]
        actions = rng.uniform(-1, 1, (steps, num_agents, act_dim)).astype(np.float32)
        ctrl = np.empty((steps, env.model.nu))
        ctrl[:, env.agent_actuators.reshape(-1)] = actions.reshape(steps, -1)
        xml_file = env.task.robot.xml_file
        starts = episode_starts(env, actions)
        runs = {
            "raw": raw_physics_run(xml_file, ctrl, starts),
            "ours": parallel_run(env, actions),
            "floor": api_floor_run(xml_file, ctrl, starts, env.possible_agents, obs_dim),
            "mamujoco_v1": parallel_run(peer_env(mamujoco_v1, reference_config), actions),
        }
        batches = {size: module.vector_env(size, seed=0) for size in BATCH_SIZES}
        for size, batch in batches.items():
            batch_steps = max(VECTOR_ENV_STEPS * steps // size, 20)
            batch_actions = rng.uniform(-1, 1, (batch_steps, size, num_agents, act_dim))
            runs[size] = vector_run(batch, batch_actions.astype(np.float32))
        rates = interleaved_median_rates(runs, repeats)
        for batch in batches.values():
            batch.close()
        ours, raw = rates["ours"], rates["raw"]
        table.append((f"{label} parallel_env", ours, "mamujoco_v1", rates["mamujoco_v1"]))
        table.append((f"{label} parallel_env", ours, "raw mj_step(m, d, 5)", raw))
        table.append((f"{label} PettingZoo floor", rates["floor"], "raw mj_step(m, d, 5)", raw))
        for size in BATCH_SIZES:
            table.append((f"{label} vector_env B={size}", rates[size], "our parallel_env", ours))
    return [(*row, row[1] / row[3]) for row in table]


if __name__ == "__main__":
    print_table(HEADER, rows())
