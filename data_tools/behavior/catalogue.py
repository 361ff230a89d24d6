"""Where the shipped behaviour policies lie and what their ``levels.json`` says: one folder per
task under :data:`POLICY_ROOT`, named by :func:`task_slug`."""

from __future__ import annotations

import json
from pathlib import Path

POLICY_ROOT = Path(__file__).parent / "policies"
"""The folder of the shipped behaviour policies, one subfolder per task."""


def task_slug(env_id: str) -> str:
    """Folder name of a task's policies: ``"mcgd/HalfCheetah-2x3-v0"`` -> ``"halfcheetah-2x3"``."""
    base = env_id.split("/")[-1].rsplit("-v", 1)[0]
    return base.lower()


def shipped_levels(env_id: str) -> dict:
    """The ``levels.json`` of ``env_id``'s shipped policies; clear error if none are shipped."""
    path = POLICY_ROOT / task_slug(env_id) / "levels.json"
    if not path.exists():
        raise FileNotFoundError(
            f"no behaviour policies are shipped for {env_id}; train them with "
            f"'mcgd data train-behavior {env_id} --out RUN' and export with "
            f"'mcgd data export-behavior RUN'."
        )
    return json.loads(path.read_text())
