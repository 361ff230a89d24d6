"""The peers these tests compare against (Gymnasium's HalfCheetah-v5, ``mamujoco_v1``) compile
``half_cheetah.xml`` with the deprecated ``settotalmass``, and MuJoCo then appends its warning
to ``./MUJOCO_LOG.TXT``: every test here runs in a folder of its own."""

import pytest


@pytest.fixture(autouse=True)
def in_temporary_folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
