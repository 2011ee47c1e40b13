"""Baxter's message types (``baxter_core_msgs``), generated with genpy on first use.

The project carries the two ``.msg`` definitions it uses (``msg/baxter_core_msgs``:
``JointCommand``, ``AssemblyState``, as Rethink's SDK defines them). genpy turns
them into a Python package under ``$DRESSING_CACHE_DIR/ros_msgs/<hash>/`` (never
committed); the hash of the definitions names the folder, so an edit regenerates.
"""

from __future__ import annotations

import hashlib
import importlib
import os
import sys
import threading
from pathlib import Path
from types import ModuleType

from app import paths
from app.errors import ModelError
from app.ros.install import require_ros

PACKAGE = "baxter_core_msgs"
MSG_DIR = Path(__file__).resolve().parent / "msg" / PACKAGE
_lock = threading.Lock()


def cache_dir() -> Path:
    return paths.cache_dir() / "ros_msgs"


def _digest(files: list[Path]) -> str:
    h = hashlib.sha256()
    for f in files:
        h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()[:16]


def generate(out_root: Path | None = None) -> Path:
    """Generate the package (if not there yet); returns the folder to put on ``sys.path``."""
    require_ros()
    import genpy.generate_initpy
    import genpy.generator

    files = sorted(MSG_DIR.glob("*.msg"))
    root = (out_root or cache_dir()) / _digest(files)
    done = root / PACKAGE / "msg" / ".complete"
    if done.exists():
        return root
    tmp = root.with_name(root.name + f".tmp{os.getpid()}")
    out = tmp / PACKAGE / "msg"
    out.mkdir(parents=True, exist_ok=True)
    search = {PACKAGE: [str(MSG_DIR)]}
    rc = genpy.generator.MsgGenerator().generate_messages(PACKAGE, [str(f) for f in files], str(out), search)
    if rc:
        raise ModelError(f"genpy failed ({rc}) on {MSG_DIR}: the ROS message definitions did not build")
    genpy.generate_initpy.write_modules(str(out))
    (tmp / PACKAGE / "__init__.py").write_text("")
    (out / ".complete").write_text("")
    try:
        tmp.rename(root)  # atomic: a concurrent generator may have won, which is fine
    except OSError:
        import shutil

        shutil.rmtree(tmp, ignore_errors=True)
    return root


def baxter_msgs() -> ModuleType:
    """The generated ``baxter_core_msgs.msg`` module (JointCommand, AssemblyState)."""
    with _lock:
        if f"{PACKAGE}.msg" in sys.modules:
            return sys.modules[f"{PACKAGE}.msg"]
        root = str(generate())
        if root not in sys.path:
            sys.path.append(root)
        return importlib.import_module(f"{PACKAGE}.msg")
