"""The cache's atomic write: a process killed while writing leaves the old file or none, never half."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest

from app.paths import PROJECT_ROOT, atomic_write, cache_dir, write_text_atomic

# Writes half of a new file through atomic_write, says so, then waits to be killed.
HALF_WRITTEN = """
import sys, time
from pathlib import Path
from app.paths import atomic_write
with atomic_write(Path(sys.argv[1])) as tmp:
    with open(tmp, "w") as f:
        f.write("new " * 100_000)
        f.flush()
        print("half written", flush=True)
        time.sleep(60)
        f.write("end")
"""


def _kill_mid_write(path) -> None:
    proc = subprocess.Popen(
        [sys.executable, "-c", HALF_WRITTEN, str(path)],
        cwd=PROJECT_ROOT,
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(PROJECT_ROOT)},
    )
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "half written"
        os.kill(proc.pid, signal.SIGKILL)
        assert proc.wait(timeout=30) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            proc.kill()


def test_a_writer_killed_mid_write_leaves_the_old_file_whole(tmp_path):
    path = tmp_path / "table.json"
    path.write_text("old table")
    _kill_mid_write(path)
    assert path.read_text() == "old table"


def test_a_writer_killed_mid_write_leaves_no_file_where_there_was_none(tmp_path):
    path = tmp_path / "sub" / "table.json"
    _kill_mid_write(path)
    assert not path.exists()
    assert not any(p.name == "table.json" for p in path.parent.iterdir())  # only its own temporary file


def test_the_new_file_appears_whole_when_the_block_ends(tmp_path):
    path = tmp_path / "a" / "b.npz"
    with atomic_write(path) as tmp:
        assert tmp.parent == path.parent and tmp.suffix == ".npz" and tmp != path
        tmp.write_text("new")
        assert not path.exists()  # nothing at the path until the block ends
    assert path.read_text() == "new"
    assert list(path.parent.iterdir()) == [path]


def test_an_error_while_writing_keeps_the_old_file_and_removes_the_temporary(tmp_path):
    path = tmp_path / "rows.json"
    write_text_atomic(path, "old rows")
    with pytest.raises(ValueError, match="bad row"), atomic_write(path) as tmp:
        tmp.write_text("half")
        raise ValueError("bad row")
    assert path.read_text() == "old rows"
    assert list(tmp_path.iterdir()) == [path]


def test_the_cache_folder_comes_from_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("DRESSING_CACHE_DIR", str(tmp_path))
    assert cache_dir() == tmp_path
    monkeypatch.delenv("DRESSING_CACHE_DIR")
    assert cache_dir() == PROJECT_ROOT / ".cache"
