"""Pictures of the coordination graph an MCGD policy decided on over one episode (the paper's
Figure 5), from a :class:`~mcgd_agent.pictures.graph_trace.GraphEpisode`.

Columns are evenly spaced steps of the episode. For MPE tasks every panel shows the entities at
the step's decision; the top row draws the learned graph (black: the sampled edges; line width:
the edge probability ``max(p_hat[i, j], p_hat[j, i])``; grey dashes: pairs left unconnected) and
the bottom row the k-NN graph of the observations. MuJoCo tasks have no positions to draw on, so
each row is an ``n x n`` heat-map: the learned adjacency, ``p_hat`` and the k-NN adjacency.

>>> episode = record_graph_episode(policy, "mcgd/Spread-v0", seed=0)  # doctest: +SKIP
>>> plot_graph_episode(episode, "graph.png", num_steps=6)  # doctest: +SKIP
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from mcgd_agent.pictures.graph_trace import GraphEpisode
from mcgd_envs.trajectory_plot import TITLES, describe

PANEL_INCHES = 2.4
"""Width and height of one panel."""
TITLE_INCHES = 0.5
"""Height of the figure's title line."""
DPI = 110
ARENA_HALF_WIDTH = 1.3
"""The least half-width of an MPE panel, in arena units (more when an entity strays further)."""


def chosen_steps(length: int, count: int) -> np.ndarray:
    """``count`` evenly spaced steps of an episode of ``length`` decisions, the first and the
    last included (all of them when the episode is shorter).

    >>> chosen_steps(25, 6).tolist()
    [0, 5, 10, 14, 19, 24]

    Raises:
        ValueError: ``count < 1`` or an empty episode.
    """
    if count < 1:
        raise ValueError(f"the number of steps to draw must be at least 1, got {count}.")
    if length < 1:
        raise ValueError("the episode holds no decisions to draw.")
    return np.unique(np.linspace(0, length - 1, min(count, length)).round().astype(int))


def plot_graph_episode(
    episode: GraphEpisode, path: str | os.PathLike, num_steps: int = 6, policy_name: str = ""
) -> Path:
    """Draws the episode's graphs at ``num_steps`` steps into ``path`` (PNG) and returns it.

    The figure is ``PANEL_INCHES`` per column and per row, plus ``TITLE_INCHES``, at ``DPI``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = chosen_steps(len(episode.adjacency), num_steps)
    spatial = episode.positions is not None
    rows = 2 if spatial else 3
    figure, axes = plt.subplots(
        rows,
        len(steps),
        figsize=(PANEL_INCHES * len(steps), PANEL_INCHES * rows + TITLE_INCHES),
        squeeze=False,
        layout="constrained",
    )
    if spatial:
        _draw_positions(axes, episode, steps)
    else:
        _draw_heat_maps(figure, axes, episode, steps)
    for axis, step in zip(axes[0], steps):
        axis.set_title(f"step {step}", fontsize=9)
    figure.suptitle(_title(episode, policy_name), fontsize=10)
    path = Path(path)
    figure.savefig(path, dpi=DPI)
    plt.close(figure)
    return path


def _title(episode: GraphEpisode, policy_name: str) -> str:
    title = f"{episode.env_id}, {TITLES.get(episode.shift, episode.shift)}, seed {episode.seed}"
    if episode.world is not None:
        title += f" ({describe(episode.report, episode.world)})"
    return title + (f" - {policy_name}" if policy_name else "")


def _draw_positions(axes: np.ndarray, episode: GraphEpisode, steps: np.ndarray) -> None:
    half_width = max(ARENA_HALF_WIDTH, float(np.abs(episode.positions).max()) + 0.2)
    for column, step in enumerate(steps):
        learned, knn = axes[0, column], axes[1, column]
        _draw_edges(learned, episode, step, episode.adjacency[step], episode.edge_probabilities)
        _draw_edges(knn, episode, step, episode.knn_adjacency[step])
        for axis in (learned, knn):
            _draw_entities(axis, episode, step)
            axis.set_xlim(-half_width, half_width)
            axis.set_ylim(-half_width, half_width)
            axis.set_aspect("equal")
            axis.set_xticks([])
            axis.set_yticks([])
    axes[0, 0].set_ylabel("learned graph")
    axes[1, 0].set_ylabel("k-NN graph")


def _draw_edges(
    axis,
    episode: GraphEpisode,
    step: int,
    adjacency: np.ndarray,
    edge_probabilities: np.ndarray | None = None,
) -> None:
    """Lines between the learners ``i < j`` at ``step``: black with opacity ``adjacency[i, j]``;
    with ``edge_probabilities (T, n, n)``, widths from ``p_hat`` and grey dashes for the pairs
    without an edge."""
    points = episode.positions[step]
    num_agents = len(adjacency)
    for i in range(num_agents):
        for j in range(i + 1, num_agents):
            segment = ([points[i, 0], points[j, 0]], [points[i, 1], points[j, 1]])
            width = 2.0
            if edge_probabilities is not None:
                probability = max(edge_probabilities[step, i, j], edge_probabilities[step, j, i])
                width = 0.5 + 4.0 * probability
                if adjacency[i, j] == 0:
                    axis.plot(*segment, color="0.6", lw=width, ls="--", zorder=1)
            if adjacency[i, j] > 0:
                axis.plot(*segment, color="black", lw=width, alpha=adjacency[i, j], zorder=1)


def _draw_entities(axis, episode: GraphEpisode, step: int) -> None:
    """The landmarks and agents at ``step``, learners numbered, a dropped agent ringed red."""
    from matplotlib.patches import Circle

    scenario = episode.world.scenario
    bodies, colors, points = scenario.bodies, scenario.colors, episode.positions[step]
    for entity in range(bodies.num_entities):
        landmark = entity >= bodies.num_agents
        axis.add_patch(
            Circle(tuple(points[entity]), bodies.sizes[entity], color=colors[entity],
                   alpha=0.35 if landmark else 0.85, zorder=2)
        )  # fmt: skip
        if entity < scenario.num_learners:
            axis.annotate(str(entity), points[entity], ha="center", va="center", fontsize=7)
    report = episode.report or {}
    if report.get("name") == "dropout" and step >= report["dropout_step"]:
        index = episode.world.possible_agents.index(report["dropout_agent"])
        ring = Circle(tuple(points[index]), bodies.sizes[index] * 1.4, color="red", fill=False)
        axis.add_patch(ring)


def _draw_heat_maps(figure, axes: np.ndarray, episode: GraphEpisode, steps: np.ndarray) -> None:
    rows = (
        ("learned graph", episode.adjacency),
        ("edge probabilities", episode.edge_probabilities),
        ("k-NN graph", episode.knn_adjacency),
    )
    num_agents = episode.adjacency.shape[-1]
    for row, (label, matrices) in enumerate(rows):
        for column, step in enumerate(steps):
            axis = axes[row, column]
            image = axis.imshow(matrices[step], vmin=0.0, vmax=1.0, cmap="viridis")
            axis.set_xticks(range(num_agents))
            axis.set_yticks(range(num_agents))
            axis.tick_params(labelsize=7)
        axes[row, 0].set_ylabel(label)
    figure.colorbar(image, ax=axes, shrink=0.6)
