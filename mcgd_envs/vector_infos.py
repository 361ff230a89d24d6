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

from collections.abc import Mapping, Sequence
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


class FlatVectorInfos:
    """The engine's entries as fixed keys of numeric arrays with a leading world axis, the
    vector form of ``info_format="flat"`` (:mod:`mcgd_envs.info_formats`): the same keys at
    reset and after every step, whatever the shift, so clients that stack infos over steps
    (TorchRL's ``GymWrapper``) take them.

    ==========================  ====================  =====================================
    key                         dtype, shape          value
    ==========================  ====================  =====================================
    ``state``                   float32 ``(B, S)``    the global state
    ``rewards/<agent>``         float32 ``(B,)``      each agent's reward; 0 at reset
    ``attributes/<name>``       float64 ``(B, ...)``  the attributes in force
    ``prey_reward`` (Tag,       float64 ``(B,)``      the prey's reward; 0 at reset
    World)
    ``shift/<key>``             as the flat table,    each world's shift report, flat
                                with ``(B,)`` first
    ==========================  ====================  =====================================

    Args:
        layout: the flat layout of one world of the task
            (:class:`mcgd_envs.info_formats.FlatInfoLayout`).
        num_envs: ``B``.
    """

    def __init__(self, layout: Any, num_envs: int):
        self.layout = layout
        self.num_envs = num_envs
        self._reports: list[Any] = [object()] * num_envs  # the report each row was made from
        self._shift_rows: dict[str, np.ndarray] = {}

    def entries(self, entries: Mapping[str, Any]) -> dict[str, np.ndarray]:
        """The flat keys (the class docstring) of the engine's ``entries`` (``state``,
        ``attributes``, ``rewards`` and ``prey_reward`` after steps, ``shift`` in shifted
        worlds), as new arrays."""
        layout, worlds = self.layout, self.num_envs
        flat = {"state": np.array(entries["state"])}
        rewards = entries.get("rewards", {})
        for agent in layout.agents:
            flat[f"rewards/{agent}"] = np.array(
                rewards.get(agent, np.zeros(worlds, np.float32)), dtype=np.float32
            )
        for name in layout.attribute_shapes:
            flat[f"attributes/{name}"] = np.array(entries["attributes"][name], dtype=np.float64)
        for name, default in layout.step_defaults.items():
            flat[name] = np.array(entries.get(name, np.full(worlds, default)), dtype=np.float64)
        flat.update(self.shift_rows(entries.get("shift", [None] * worlds)))
        return flat

    def ended_entries(self, final: Mapping[str, Any]) -> dict[str, np.ndarray]:
        """``state`` and ``shift/<key>`` of the episodes that ended (the engine's ``final_``
        entries without their prefix; rows of worlds that did not end carry no meaning)."""
        reports = final.get("shift", [None] * self.num_envs)
        return {"state": np.array(final["state"]), **self.shift_rows(reports)}

    def shift_rows(self, reports: Sequence[Any]) -> dict[str, np.ndarray]:
        """``shift/<key>`` of every world's report (``None``: unshifted), new arrays; a row is
        flattened again only where its world's report changed."""
        for world, report in enumerate(reports):
            if report is self._reports[world]:
                continue
            for key, value in self.layout.flat_shift(report).items():
                if key not in self._shift_rows:
                    self._shift_rows[key] = np.empty((self.num_envs, *value.shape), value.dtype)
                self._shift_rows[key][world] = value
            self._reports[world] = report
        return {key: rows.copy() for key, rows in self._shift_rows.items()}
