"""The shift-trajectory picture: what it records and that it is written."""

import numpy as np
import pytest

from mcgd_envs.trajectory_plot import plot_shift_trajectories, record_episode


def full_throttle(observations, states):
    return np.ones((*observations.shape[:2], 2))


def test_record_holds_every_step_of_every_entity():
    positions, report, world = record_episode("mcgd/Tag-v0", full_throttle, 0, "none")
    assert positions.shape == (26, world.scenario.bodies.num_entities, 2)
    assert report == {}


def test_recorded_dropout_agent_is_frozen():
    positions, report, world = record_episode(
        "mcgd/Spread-v0", full_throttle, 1, "dropout", {"agent": "agent_2"}
    )
    assert report["dropout_agent"] == "agent_2"
    assert np.array_equal(
        positions[1:, 2], np.broadcast_to(positions[0, 2], positions[1:, 2].shape)
    )


def test_picture_is_written(tmp_path):
    path = plot_shift_trajectories("mcgd/Spread-v0", full_throttle, 0, tmp_path / "shifts.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > 10_000


def test_mujoco_tasks_are_refused_with_a_reason():
    with pytest.raises(ValueError, match="MPE tasks"):
        record_episode("mcgd/HalfCheetah-2x3-v0", full_throttle, 0, "none")
