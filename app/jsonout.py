"""JSON that every reader can parse: non-finite numbers become ``null``, never ``NaN``.

``json.dumps`` writes ``NaN`` and ``Infinity`` by default, which is not JSON
(RFC 8259): ``jq``, browsers and PostgreSQL refuse it. Commands that print
``--json`` and files written for others go through :func:`dumps`.
"""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np


def plain(v: Any) -> Any:
    """``v`` with NaN and inf as None, numpy values as Python numbers and lists, tuples as lists."""
    if isinstance(v, dict):
        return {k if isinstance(k, str) else str(k): plain(x) for k, x in v.items()}
    if isinstance(v, list | tuple | np.ndarray):
        return [plain(x) for x in (v.tolist() if isinstance(v, np.ndarray) else v)]
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def dumps(obj: Any, **kwargs: Any) -> str:
    """``json.dumps`` of :func:`plain` ``(obj)``; raises ValueError rather than write NaN."""
    return json.dumps(plain(obj), allow_nan=False, **kwargs)
