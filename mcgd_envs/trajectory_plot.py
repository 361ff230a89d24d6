"""The picture of one MPE episode in the standard, attribute-shifted and dropout worlds.

The three panels start from the same initial state (same seed) and run the same policy; each
shows the learners' paths (a dot per step, fading in), the landmarks, and, under dropout, the
dropped agent's frozen position ringed in red.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from mcgd_envs.evaluation import SHIFTS
from mcgd_envs.registry import make_parallel, spec
from mcgd_envs.rollout import ActFunction

TITLES = {"none": "standard", "attribute": "attribute shift", "dropout": "agent dropout"}


def record_episode(
    env_id: str, act: ActFunction, seed: int, shift: str, shift_options: dict | None = None
) -> tuple[np.ndarray, dict, object]:
    """Plays one episode; returns entity positions ``(T + 1, E, 2)``, the shift report and the
    raw env (for sizes and colours)."""
    if spec(env_id).family != "mpe":
        raise ValueError(f"trajectory pictures are drawn for MPE tasks; {env_id} is not one.")
    options = {"shift_options": shift_options} if shift != "none" and shift_options else {}
    env = make_parallel(env_id, shift=shift, info_format="nested", **options)
    observations, infos = env.reset(seed=seed)
    world = env.unwrapped
    positions = [world.entity_positions]
    agents = env.possible_agents
    while env.agents:
        batch = np.stack([observations[a] for a in agents])[None]
        actions = act(batch, env.state()[None])[0]
        observations, *_ = env.step(dict(zip(agents, actions)))
        positions.append(world.entity_positions)
    return np.array(positions), infos[agents[0]].get("shift", {}), world


def plot_shift_trajectories(
    env_id: str,
    act: ActFunction,
    seed: int,
    path: Path,
    shifts: Sequence[str] = SHIFTS,
    policy_name: str = "",
    shift_options: dict | None = None,
) -> Path:
    """Draws one panel per shift into ``path`` (PNG) and returns it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, len(shifts), figsize=(4.2 * len(shifts), 4.4))
    for axis, shift in zip(np.atleast_1d(axes), shifts):
        positions, report, world = record_episode(
            env_id, act, seed, shift, (shift_options or {}).get(shift)
        )
        _draw_panel(axis, positions, report, world)
        axis.set_title(f"{TITLES.get(shift, shift)}\n{describe(report, world)}", fontsize=10)
    suffix = f" - {policy_name}" if policy_name else ""
    figure.suptitle(f"{env_id}, seed {seed}{suffix}")
    figure.tight_layout(rect=(0, 0, 1, 0.95))
    path = Path(path)
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def describe(report: dict, world) -> str:
    """One line on what a shift changed: speeds in force, or who dropped out when."""
    if report.get("name") == "dropout":
        return f"{report['dropout_agent']} stops at step {report['dropout_step']}"
    speeds = ", ".join(f"{value:.2f}" for value in world.attributes["speed"])
    return f"speeds {speeds}"


def _draw_panel(axis, positions: np.ndarray, report: dict, world) -> None:
    bodies, colors = world.scenario.bodies, world.scenario.colors
    learners = world.scenario.num_learners
    steps = len(positions)
    for entity in range(bodies.num_agents, bodies.num_entities):
        axis.add_patch(_circle(positions[0, entity], bodies.sizes[entity], colors[entity], 0.6))
    for entity in range(bodies.num_agents):
        fade = np.linspace(0.15, 1.0, steps)
        axis.scatter(
            positions[:, entity, 0],
            positions[:, entity, 1],
            s=10,
            color=colors[entity],
            alpha=fade,
            linewidths=0,
        )
        axis.plot(
            positions[:, entity, 0],
            positions[:, entity, 1],
            color=colors[entity],
            lw=0.8,
            alpha=0.5,
        )
        axis.add_patch(_circle(positions[-1, entity], bodies.sizes[entity], colors[entity], 0.35))
        if entity < learners:
            axis.annotate(str(entity), positions[-1, entity], ha="center", va="center", fontsize=8)
    dropped = report.get("dropout_agent")
    if dropped is not None:
        index = world.possible_agents.index(dropped)
        axis.add_patch(
            _circle(positions[-1, index], bodies.sizes[index] * 1.3, "red", 1.0, fill=False)
        )
    axis.set_xlim(-1.3, 1.3)
    axis.set_ylim(-1.3, 1.3)
    axis.set_aspect("equal")
    axis.set_xticks([])
    axis.set_yticks([])


def _circle(centre, radius, color, alpha, fill=True):
    from matplotlib.patches import Circle

    return Circle(tuple(centre), radius, color=color, alpha=alpha, fill=fill, lw=1.5)
