"""The screen's fonts and direction icons, loaded from the top-level ``static/`` folder."""

from __future__ import annotations

import json
from functools import lru_cache

from app.errors import ConfigError
from app.paths import STATIC_DIR
from app.requests import ACTIONS

FONT_PATH = STATIC_DIR / "fonts" / "DejaVuSans-Bold.ttf"
ICONS_PATH = STATIC_DIR / "icons" / "arrows.json"
ICON_BOX = 100.0  # icons are polygons in a 100 x 100 box, y down

Polygon = tuple[tuple[float, float], ...]


@lru_cache(maxsize=1)
def icons() -> dict[str, tuple[Polygon, ...]]:
    """Action -> the filled polygons of its icon (checked: every action has one, every point in the box)."""
    try:
        raw = json.loads(ICONS_PATH.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ConfigError(str(ICONS_PATH), None, f"cannot read the screen's icons: {e}") from e
    out: dict[str, tuple[Polygon, ...]] = {}
    for action in ACTIONS:
        polys = raw.get(action)
        if not isinstance(polys, list) or not polys:
            raise ConfigError(str(ICONS_PATH), action, "missing icon", "a list of polygons")
        out[action] = tuple(_polygon(action, p) for p in polys)
    return out


def _polygon(action: str, points: object) -> Polygon:
    try:
        if not isinstance(points, list):
            raise TypeError("not a list")
        poly = tuple((float(x), float(y)) for x, y in points)
    except (TypeError, ValueError) as e:
        raise ConfigError(str(ICONS_PATH), action, "a polygon is not a list of [x, y]") from e
    if len(poly) < 3 or not all(0 <= c <= ICON_BOX for p in poly for c in p):
        raise ConfigError(str(ICONS_PATH), action, "a polygon needs >= 3 points inside the box", "0..100")
    return poly
