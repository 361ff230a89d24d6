"""PettingZoo's own tests on the task modules (``max_cycles_test``, ``render_test``), and the
``"human"`` render mode: a window showing every reset and step."""

from __future__ import annotations

import copy
import pickle
import time

import gymnasium
import matplotlib.pyplot as plt
import numpy as np
import pytest
from pettingzoo.test import max_cycles_test, render_test

import mcgd_envs
from mcgd_envs.human_window import HumanWindow
from mcgd_envs.mpe import spread_v0, tag_v0, world_v0

from ..mamujoco.helpers import MODULES as MUJOCO_MODULES
from ..mamujoco.helpers import needs_rendering
from ..zero_actions import zero_actions

MPE_MODULES = [spread_v0, tag_v0, world_v0]
SMALL_PICTURES = {"width": 64, "height": 48}
"""MuJoCo picture size for these tests: OSMesa renders in software."""


def module_name(module) -> str:
    return module.__name__.rsplit(".", 1)[1]


@pytest.fixture(autouse=True)
def no_windows_on_screen():
    """Draws into figures without windows, even on a desktop, and closes them after."""
    backend = plt.get_backend()
    plt.switch_backend("agg")
    yield
    plt.close("all")
    plt.switch_backend(backend)


@pytest.fixture
def shown_pictures(monkeypatch) -> list[np.ndarray]:
    """Every picture a :class:`HumanWindow` is asked to show, in order (not drawn, not paced)."""
    pictures: list[np.ndarray] = []
    monkeypatch.setattr(HumanWindow, "show", lambda window, picture: pictures.append(picture))
    return pictures


@pytest.mark.parametrize("module", MUJOCO_MODULES, ids=module_name)
def test_mujoco_modules_pass_max_cycles_test(module):
    max_cycles_test(module)


def test_max_cycles_truncates_mujoco_episodes_in_every_face():
    parallel = mcgd_envs.make_parallel("mcgd/Ant-2x4-v0", max_cycles=3)
    parallel.reset(seed=0)
    truncations = [parallel.step(zero_actions(parallel))[3]["agent_0"] for _ in range(3)]
    assert truncations == [False, False, True] and parallel.agents == []
    batch = mcgd_envs.vector_env("mcgd/HalfCheetah-2x3-v0", 2, seed=0, max_cycles=3)
    batch.reset()
    truncated = [batch.step(np.zeros((2, 2, 3)))[3].tolist() for _ in range(4)]
    assert truncated == [[False, False], [False, False], [True, True], [False, False]]
    with pytest.raises(ValueError, match="max_cycles must be a positive integer"):
        mcgd_envs.make_parallel("mcgd/HalfCheetah-2x3-v0", max_cycles=0)


@pytest.mark.parametrize("module", MPE_MODULES, ids=module_name)
def test_mpe_modules_pass_render_test(module):
    render_test(module.env)


@pytest.mark.parametrize(
    "module",
    [MUJOCO_MODULES[0], *(pytest.param(m, marks=pytest.mark.slow) for m in MUJOCO_MODULES[1:])],
    ids=module_name,
)
def test_mujoco_modules_pass_render_test(module):
    # One robot by default: OSMesa renders in software, 5-15 s a module on a loaded machine.
    needs_rendering()
    render_test(lambda render_mode=None: module.env(render_mode=render_mode, **SMALL_PICTURES))


@pytest.mark.parametrize(
    ("module", "options"),
    [(spread_v0, {}), (MUJOCO_MODULES[0], SMALL_PICTURES)],
    ids=["spread_v0", "halfcheetah_2x3_v0"],
)
def test_human_mode_shows_the_rgb_array_picture_after_every_reset_and_step(
    module, options, shown_pictures
):
    if module in MUJOCO_MODULES:
        needs_rendering()
    human = module.parallel_env(render_mode="human", **options)
    pictures = module.parallel_env(render_mode="rgb_array", **options)
    human.reset(seed=3)
    pictures.reset(seed=3)
    expected = [pictures.render()]
    actions = {
        agent: np.full(human.action_space(agent).shape, 0.5, np.float32) for agent in human.agents
    }
    human.step(actions)
    pictures.step(actions)
    expected.append(pictures.render())
    assert len(shown_pictures) == 2
    for shown, picture in zip(shown_pictures, expected):
        np.testing.assert_array_equal(shown, picture)
    assert human.render() is None and len(shown_pictures) == 3
    human.close()
    pictures.close()


def test_window_shows_pictures_pixel_for_pixel_at_its_rate_and_closes():
    window = HumanWindow("Spread", fps=20)
    rng = np.random.default_rng(0)
    pictures = rng.integers(0, 256, (3, 48, 64, 3), dtype=np.uint8)
    start = time.perf_counter()
    for picture in pictures:
        window.show(picture)
    assert time.perf_counter() - start >= 2 / 20  # the second and third waited out a frame
    drawn = np.asarray(window.figure.canvas.buffer_rgba())[..., :3]
    np.testing.assert_array_equal(drawn, pictures[-1])
    assert window.figure.canvas.manager.get_window_title() == "Spread"
    for clone in (copy.deepcopy(window), pickle.loads(pickle.dumps(window))):
        assert clone.figure is None and (clone.title, clone.fps) == ("Spread", 20)
    plt.close(window.figure)  # closed by hand: the next picture opens it again
    window.show(pictures[0])
    assert plt.fignum_exists(window.figure.number)
    figure = window.figure
    window.close()
    assert not plt.fignum_exists(figure.number) and window.figure is None


def test_closing_a_human_mode_env_closes_its_window():
    env = spread_v0.parallel_env(render_mode="human")
    env.reset(seed=0)
    assert len(plt.get_fignums()) == 1
    env.close()
    assert plt.get_fignums() == []


def test_gymnasium_make_takes_human_mode(shown_pictures):
    env = gymnasium.make("mcgd/Tag-v0", render_mode="human")
    env.reset(seed=0)
    env.step(env.action_space.sample())
    assert env.render() is None and len(shown_pictures) == 3
    env.close()
