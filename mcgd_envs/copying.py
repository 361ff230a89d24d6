"""How the suite's environments survive ``copy.deepcopy`` and every kind of pickling.

Clients copy live environments: SuperSuit's vector envs cloudpickle them, Ray ships them to its
workers, users ``deepcopy`` them to branch an episode. A copy must continue exactly like the
original from where it stands and be independent of it. Two things break naive copies:

* views: an array that views another (``positions`` into the kinematics buffer, a row of the
  physics matrix, ``MjData``'s arrays) comes back as a separate array, so writes stop reaching
  the buffer; objects holding views drop them from their pickled state and rebind them;
* read-only arrays: Ray (pickle protocol 5 with out-of-band buffers) hands arrays back as
  read-only views of its object store; objects that write into an array in place take a
  writable copy of it (:class:`WritableWhenUnpickled`).
"""

from __future__ import annotations

from typing import Any

import numpy as np


def writable_arrays(state: dict[str, Any]) -> dict[str, Any]:
    """``state`` (an object's ``__dict__`` as unpickled) with every read-only ``ndarray``
    value replaced by a writable copy; other values are kept as they are."""
    return {
        name: np.array(value)
        if isinstance(value, np.ndarray) and not value.flags.writeable
        else value
        for name, value in state.items()
    }


class WritableWhenUnpickled:
    """Mixin for objects that write into their arrays in place: unpickled, they take writable
    copies of the arrays that came back read-only."""

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(writable_arrays(state))
