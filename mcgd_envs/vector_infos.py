"""Gymnasium's layout of vector infos, built from the batched engine's infos.

A Gymnasium vector env returns one dict for all ``B`` worlds: every entry ``key`` holds an array
with a leading world axis (a nested dict holds such arrays in turn) and sits next to a mask
``_key``, ``bool (B,)``, that says which worlds have the entry. The engine's entries hold every
world already (arrays ``(B, ...)``, lists of ``B`` items); lists become object arrays, and
arrays are copied, so that infos a caller keeps never change.

The engine reports the end of an episode in entries named ``final_<name>`` (``final_obs``,
``final_state``, ``final_shift``), whose rows carry meaning only for the worlds that ended.
Gymnasium's same-step autoreset puts them in ``infos["final_obs"]`` (object array ``(B,)``, the
last observation of each ended world, ``None`` elsewhere) and ``infos["final_info"]`` (here
``{"state": ..., "shift": ...}``), masked by the worlds that ended, and only on steps where at
least one did.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

FINAL_PREFIX = "final_"


def world_mask(worlds: np.ndarray) -> np.ndarray:
    """A read-only copy of ``worlds``, ``bool (B,)``, to be shared by many keys' masks."""
    mask = np.array(worlds, dtype=bool)
    mask.flags.writeable = False
    return mask


def masked(entries: Mapping[str, Any], mask: np.ndarray) -> dict[str, Any]:
    """``entries`` in Gymnasium's layout, each key (nested dicts' keys included) next to
    ``mask``, ``bool (B,)`` (one array for all of them: pass a :func:`world_mask`)."""
    infos: dict[str, Any] = {}
    for key, value in entries.items():
        infos[key] = masked(value, mask) if isinstance(value, dict) else world_array(value)
        infos[f"_{key}"] = mask
    return infos


def world_array(value: Any) -> np.ndarray:
    """A new array of an entry with a leading world axis: lists of ``B`` items become object
    arrays ``(B,)`` (one item per world), arrays are copied."""
    if isinstance(value, list):
        items = np.empty(len(value), dtype=object)
        items[:] = value
        return items
    return np.array(value)


def split_final(engine_infos: Mapping[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
    """``(current, final)``: the engine's entries about the coming step, and its
    ``final_<name>`` entries keyed by ``<name>``."""
    current, final = {}, {}
    for key, value in engine_infos.items():
        if key.startswith(FINAL_PREFIX):
            final[key.removeprefix(FINAL_PREFIX)] = value
        else:
            current[key] = value
    return current, final
