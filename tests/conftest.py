"""Test-wide settings: MuJoCo renders through OSMesa unless the caller chose a backend."""

import os

os.environ.setdefault("MUJOCO_GL", "osmesa")
os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")
