"""What a view last drew, so that a value is sent to the browsers again only when it changed.

One memo per view (the live console's :class:`~app.ui.operator.view.OperatorView`, a
replay's :class:`~app.ui.replay.player.ReplayPlayer`): :meth:`Shown.changed` says whether a
value differs from the one drawn under its key, and records it if so.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar, cast

import numpy as np

T = TypeVar("T")
_UNSET = object()
PERSON_REDRAW_M = 0.015  # [m] a joint moved this far since the person was drawn: draw again


def same_pose(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    """Tracker noise and sway are not worth a new mesh; a move (``PERSON_REDRAW_M``) is."""
    if a is None or b is None:
        return a is b
    return bool(np.max(np.abs(a - b)) < PERSON_REDRAW_M)


class Shown:
    """The values a view drew, by key."""

    def __init__(self) -> None:
        self._drawn: dict[str, object] = {}

    def changed(self, key: str, value: T, same: Callable[[T, T], bool] | None = None) -> bool:
        """True (and ``value`` recorded) unless the value drawn under ``key`` is the same one:
        the same object, or ``same(drawn, value)`` when ``same`` is given."""
        old = self._drawn.get(key, _UNSET)
        if old is not _UNSET and (old is value if same is None else same(cast(T, old), value)):
            return False
        self._drawn[key] = value
        return True

    def clear(self) -> None:
        """Forget everything drawn: the next :meth:`changed` of every key is True."""
        self._drawn.clear()
