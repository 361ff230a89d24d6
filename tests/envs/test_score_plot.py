"""The bar chart of scores under shifts."""

import matplotlib.axes
import numpy as np
import pytest

from mcgd_envs.evaluation import SHIFTS
from mcgd_envs.score_plot import plot_shift_scores

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def results(mean: float) -> dict:
    entry = {"mean": mean, "std": 2.0, "per_seed": [mean - 2.0, mean + 2.0]}
    metadata = {"env_id": "mcgd/Spread-v0", "episodes": 10, "seeds": [0, 1]}
    return {**{shift: entry for shift in SHIFTS}, "metadata": metadata}


def test_the_chart_is_a_png_at_the_given_path(tmp_path):
    path = plot_shift_scores({"random": results(150.0)}, tmp_path / "scores.png")
    assert path == tmp_path / "scores.png"
    assert path.read_bytes()[:8] == PNG_SIGNATURE


def test_several_policies_stand_side_by_side_in_each_shift_group(tmp_path, monkeypatch):
    drawn = []
    draw = matplotlib.axes.Axes.bar

    def recording_bar(axis, x, height, *args, **kwargs):
        drawn.append((list(x), list(height), kwargs["label"]))
        return draw(axis, x, height, *args, **kwargs)

    monkeypatch.setattr(matplotlib.axes.Axes, "bar", recording_bar)
    plot_shift_scores(
        {"a": results(150.0), "b": results(400.0), "c": results(-20.0)}, tmp_path / "three.png"
    )
    assert [label for *_, label in drawn] == ["a", "b", "c"]
    assert [heights for _, heights, _ in drawn] == [[150.0] * 3, [400.0] * 3, [-20.0] * 3]
    first_group = [x[0] for x, *_ in drawn]
    assert first_group == sorted(first_group) and np.mean(first_group) == pytest.approx(0.0)
    assert all(abs(x[0]) < 0.5 for x, *_ in drawn)
