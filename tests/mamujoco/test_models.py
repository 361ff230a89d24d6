"""The robots' models are built without MuJoCo's deprecated ``settotalmass`` and equal the
models the attribute gave, bit for bit; building them prints nothing and writes no log."""

from __future__ import annotations

import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from mcgd_envs.mamujoco.models import ASSETS_DIR, load_model

HALF_CHEETAH_BODY_MASSES = [
    0.0,
    6.25020920502092,
    1.5435146443514645,
    1.5874476987447697,
    1.0953974895397491,
    1.4380753138075317,
    1.200836820083682,
    0.8845188284518829,
]
"""HalfCheetah's body masses (kg) as ``settotalmass="14"`` made them under mujoco 3.x-4.1."""


def test_half_cheetah_weighs_its_14_kg_body_by_body() -> None:
    model = load_model("half_cheetah.xml")
    np.testing.assert_allclose(model.body_mass, HALF_CHEETAH_BODY_MASSES, rtol=0, atol=1e-12)
    assert model.body_mass.sum() == pytest.approx(14.0, abs=1e-12)


@pytest.mark.parametrize("xml_file", ["half_cheetah.xml", "ant.xml"])
def test_model_equals_the_one_settotalmass_compiled(xml_file, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # MuJoCo logs the deprecation to ./MUJOCO_LOG.TXT
    try:
        reference = mujoco.MjModel.from_xml_path(os.path.join(ASSETS_DIR, xml_file))
    except ValueError as error:
        pytest.skip(f"this MuJoCo no longer compiles the original XML ({error})")
    model = load_model(xml_file)
    for name in dir(reference):
        expected = getattr(reference, name)
        if isinstance(expected, np.ndarray):
            np.testing.assert_array_equal(getattr(model, name), expected, err_msg=name)


def test_building_every_robot_prints_no_warning_and_writes_no_log(tmp_path) -> None:
    script = (
        "import mcgd_envs\n"
        "for env_id in ('mcgd/HalfCheetah-2x3-v0', 'mcgd/Ant-2x4-v0'):\n"
        "    mcgd_envs.make_parallel(env_id).reset(seed=0)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, check=True
    )
    assert "deprecated" not in result.stdout + result.stderr
    assert list(tmp_path.iterdir()) == []
