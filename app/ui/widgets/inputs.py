"""Setting a GUI input's value, typed.

viser's ``value`` property has a setter (it sends the value to the browser and runs the
input's update callbacks), but viser 1.1 defines it a method after its getter, so mypy
reads the property as read-only. Every assignment of an input's value goes through
:func:`set_value`, which does exactly ``handle.value = value``.
"""

from __future__ import annotations

from typing import TypeVar

import viser

T = TypeVar("T")


def set_value(handle: viser.GuiInputHandle[T], value: T) -> None:
    """``handle.value = value``: sent to the browser, the update callbacks run (viser's setter)."""
    handle.value = value  # type: ignore[misc]  # viser's setter is not next to its getter: mypy sees no setter
