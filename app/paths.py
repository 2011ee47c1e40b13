"""Where the project's own files live: the checkout's root and its ``models/`` and ``static/`` folders."""

from __future__ import annotations

from pathlib import Path

PROJECT_ROOT = Path(__file__).resolve().parents[1]
MODELS_DIR = PROJECT_ROOT / "models"
"""Robot, camera, task and user model files."""
STATIC_DIR = PROJECT_ROOT / "static"
"""Web assets: the person's screen page, its fonts and icons."""
