"""Pictures drawn with numpy: size, colours where the entities are, translucent agents."""

from __future__ import annotations

import numpy as np
import pytest

from mcgd_envs.mpe import spread_v0, world_v0
from mcgd_envs.mpe.render import IMAGE_SIZE, VIEW_HALF_WIDTH, draw_arena


def pixel_of(x: float, y: float) -> tuple[int, int]:
    """(row, column) of the arena point (x, y)."""
    scale = IMAGE_SIZE / (2 * VIEW_HALF_WIDTH)
    return int((VIEW_HALF_WIDTH - y) * scale), int((x + VIEW_HALF_WIDTH) * scale)


def test_discs_show_their_colours_and_agents_are_translucent():
    positions = np.array([[0.5, 0.5], [-0.5, -0.5], [5.0, 5.0]])
    sizes = np.array([0.1, 0.2, 0.1])
    colors = np.array([[0.2, 0.2, 0.8], [0.25, 0.25, 0.25], [1.0, 0.0, 0.0]])
    image = draw_arena(positions, sizes, colors, num_agents=1)
    assert image.shape == (IMAGE_SIZE, IMAGE_SIZE, 3) and image.dtype == np.uint8
    np.testing.assert_array_equal(image[0, 0], [255, 255, 255])
    np.testing.assert_array_equal(image[pixel_of(-0.5, -0.5)], [64, 64, 64])
    # The agent is drawn at alpha 0.5 over white.
    np.testing.assert_array_equal(image[pixel_of(0.5, 0.5)], [153, 153, 230])
    # A disc's edge: inside at 0.9 radius, outside at 1.1 radius.
    np.testing.assert_array_equal(image[pixel_of(-0.5 + 0.18, -0.5)], [64, 64, 64])
    np.testing.assert_array_equal(image[pixel_of(-0.5 + 0.22, -0.5)], [255, 255, 255])


def test_small_landmarks_stay_visible_on_large_ones():
    positions = np.array([[0.9, 0.9], [0.0, 0.0], [0.0, 0.0]])
    sizes = np.array([0.05, 0.03, 0.3])
    colors = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]])
    image = draw_arena(positions, sizes, colors, num_agents=1)
    np.testing.assert_array_equal(image[pixel_of(0.0, 0.0)], [0, 0, 255])
    np.testing.assert_array_equal(image[pixel_of(0.2, 0.0)], [0, 255, 0])


def test_env_renders_its_current_state():
    env = world_v0.parallel_env(render_mode="rgb_array")
    env.reset(seed=0)
    first = env.render()
    for _ in range(5):
        env.step(dict.fromkeys(env.possible_agents, np.ones(2, np.float32)))
    moved = env.render()
    assert first.shape == (IMAGE_SIZE, IMAGE_SIZE, 3)
    assert (first != moved).any()
    assert len(np.unique(first.reshape(-1, 3), axis=0)) >= 5


def test_render_without_a_render_mode_warns_and_returns_none():
    env = spread_v0.parallel_env()
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode"):
        assert env.render() is None
