"""Where the project's own files live: the checkout's root, its ``models/`` and ``static/`` folders,
and the cache of computed tables (with the one way to write a file there)."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parents[1]
MODELS_DIR = PROJECT_ROOT / "models"
"""Robot, camera, task and user model files."""
STATIC_DIR = PROJECT_ROOT / "static"
"""Web assets: the person's screen page, its fonts and icons."""


def cache_dir() -> Path:
    """The cache of computed tables (IK seeds, feasible sets, benchmark answers): ``DRESSING_CACHE_DIR``,
    else ``.cache/`` in the checkout."""
    return Path(os.environ.get("DRESSING_CACHE_DIR", PROJECT_ROOT / ".cache"))


@contextmanager
def atomic_write(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; moved onto ``path`` in one step when the block ends.

    A process killed while writing leaves the old file (or none), never half a file; several
    processes sharing a cache each write their own temporary file (named with the process id) and
    the last to finish wins. On an error the temporary file is removed and the error raised. The
    temporary name keeps ``path``'s suffix (``np.savez`` adds ``.npz`` to a name without it).
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(f".{os.getpid()}.tmp{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def write_text_atomic(path: Path, text: str) -> None:
    """``path.write_text(text)`` through :func:`atomic_write`."""
    with atomic_write(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
