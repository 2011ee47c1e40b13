"""Read-only values for the frozen dataclasses that cross modules (events, snapshots, checks).

A frozen dataclass stops its fields being rebound, not a list or dict in one
being changed: :func:`freeze` makes the contents read-only too, so a value one
module hands on cannot be changed under another.
"""

from __future__ import annotations

from typing import Any, NoReturn

import numpy as np


class ReadOnlyDict(dict[str, Any]):
    """A dict that refuses changes: a frozen value's mappings are shared by everyone who holds it.

    A ``dict`` still (JSON, ``==`` with a dict, ``isinstance`` hold), so payload code needs no change.
    """

    def _refuse(self, *_: object, **__: object) -> NoReturn:
        raise TypeError("a frozen value's mappings are read-only: copy one (dict(...)) to change it")

    __setitem__ = __delitem__ = _refuse
    clear = pop = popitem = setdefault = update = __ior__ = _refuse

    def __reduce__(self) -> tuple[type[ReadOnlyDict], tuple[dict[str, Any]]]:
        return ReadOnlyDict, (dict(self),)  # pickling would otherwise refill it item by item


def freeze(v: Any) -> Any:
    """A read-only deep copy: lists become tuples, dicts ReadOnlyDicts, arrays read-only arrays."""
    if isinstance(v, np.ndarray):
        a = v.copy()
        a.flags.writeable = False
        return a
    if isinstance(v, dict):
        return v if isinstance(v, ReadOnlyDict) else ReadOnlyDict({str(k): freeze(x) for k, x in v.items()})
    if isinstance(v, list | tuple):
        return tuple(freeze(x) for x in v)
    return v
