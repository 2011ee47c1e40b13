"""Shared by the crash tests: a live recording session in its own process, and a wait on its record."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from sqlalchemy import text

from app.storage.db import create_engine_for

ROOT = Path(__file__).resolve().parents[2]
LIVE = [sys.executable, "-m", "tests.support.live_session"]  # URL PROFILE: records until killed


@contextmanager
def live_session(url: str, profile: str) -> Iterator[subprocess.Popen[str]]:
    """A session recording into ``url`` until killed; SIGKILLed on leaving, also when the test fails."""
    proc = subprocess.Popen(
        [*LIVE, url, profile], cwd=ROOT, stdout=subprocess.PIPE, text=True, env=os.environ
    )
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "recording"
        yield proc
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGKILL)
        proc.wait(30)
        if proc.stdout is not None:
            proc.stdout.close()


def wait_for_event(url: str, kind: str, proc: subprocess.Popen[str], timeout_s: float = 300.0) -> None:
    """Until the record holds one more event of ``kind`` than when called (commits come within 0.5 s)."""
    engine = create_engine_for(url)
    deadline = time.monotonic() + timeout_s
    query = text("SELECT count(*) FROM events WHERE kind = :k")
    try:
        with engine.connect() as c:
            before = c.execute(query, {"k": kind}).scalar() or 0
        while time.monotonic() < deadline:
            assert proc.poll() is None, "the session ended before it could be killed"
            with engine.connect() as c:
                if (c.execute(query, {"k": kind}).scalar() or 0) > before:
                    return
            time.sleep(0.2)
        raise AssertionError(f"no {kind} event was recorded in {timeout_s:.0f} s")
    finally:
        engine.dispose()
