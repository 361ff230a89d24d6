"""The robots' MuJoCo models: Gymnasium's installed MuJoCo assets, compiled once per process.

``half_cheetah.xml`` asks the compiler for a total mass of 14 with the ``settotalmass``
attribute, which MuJoCo deprecated (and will remove, which would change the robot's masses
silently). The attribute is taken out of the XML before compiling and its total mass set on the
compiled model instead (``mj_setTotalmass``, then ``mj_setConst``, as MuJoCo advises): every
array of the model equals the one the attribute gave, bit for bit (tested), and MuJoCo prints no
warning nor writes a ``MUJOCO_LOG.TXT``.
"""

from __future__ import annotations

import copy
import functools
import os
from xml.etree import ElementTree

import gymnasium
import mujoco

from mcgd_envs.mamujoco.tasks import Task

ASSETS_DIR = os.path.join(os.path.dirname(gymnasium.__file__), "envs", "mujoco", "assets")


def load_model(xml_file: str) -> mujoco.MjModel:
    """A fresh copy of ``xml_file`` (e.g. ``"ant.xml"``) from :data:`ASSETS_DIR`."""
    return copy.copy(_compiled_model(xml_file))


def bytes_per_world(task: Task) -> int:
    """Memory one world of ``task`` takes, estimated (:mod:`mcgd_envs.sizes`): twice its
    model's and data's buffers."""
    model = _compiled_model(task.robot.xml_file)
    return 2 * (model.nbuffer + _data_buffer_size(task.robot.xml_file))


@functools.cache
def _data_buffer_size(xml_file: str) -> int:
    return mujoco.MjData(_compiled_model(xml_file)).nbuffer


@functools.cache
def _compiled_model(xml_file: str) -> mujoco.MjModel:
    """``xml_file`` compiled without ``settotalmass`` and brought to its total mass after."""
    root = ElementTree.parse(os.path.join(ASSETS_DIR, xml_file)).getroot()
    total_mass = None
    for compiler in root.iter("compiler"):
        value = compiler.attrib.pop("settotalmass", None)
        if value is not None:
            total_mass = float(value)
    model = mujoco.MjModel.from_xml_string(ElementTree.tostring(root, encoding="unicode"))
    if total_mass is not None and total_mass > 0:  # the attribute's own rule: <= 0 is off
        mujoco.mj_setTotalmass(model, total_mass)
        mujoco.mj_setConst(model, mujoco.MjData(model))
    return model
