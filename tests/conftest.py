"""Fixtures shared by the test modules."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import time

import pytest

from app.bench.screen import CHROMIUM, CHROMIUM_ARGS  # one list of Chromium flags for tests and benches


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def end_group(proc: subprocess.Popen) -> None:
    """End a process started with ``start_new_session`` and everything it started."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        time.sleep(0.3)


@pytest.fixture
def browser_page(tmp_path):
    """A Playwright page in Debian's Chromium, run in its own process group and ended after the test."""
    if not CHROMIUM.exists():
        pytest.skip("Debian's chromium is not installed (apt-get install -y chromium)")
    sync_api = pytest.importorskip("playwright.sync_api")
    port = free_port()
    proc = subprocess.Popen(
        [
            str(CHROMIUM),
            *CHROMIUM_ARGS,
            f"--remote-debugging-port={port}",
            f"--user-data-dir={tmp_path / 'p'}",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    try:
        with sync_api.sync_playwright() as p:
            end = time.monotonic() + 120  # a loaded machine starts Chromium slowly
            while True:
                try:
                    browser = p.chromium.connect_over_cdp(f"http://127.0.0.1:{port}", timeout=120_000)
                    break
                except Exception:
                    if time.monotonic() > end:
                        raise
                    time.sleep(0.3)
            page = browser.contexts[0].new_page() if browser.contexts else browser.new_page()
            yield page
            browser.close()
    finally:
        end_group(proc)


@pytest.fixture
def downgrade_db():
    """``alembic downgrade base`` on an engine: every migration's downgrade, newest first."""
    from alembic import command
    from alembic.config import Config

    from app.storage.db import ALEMBIC_INI, MIGRATIONS_DIR, foreign_keys_off

    def downgrade(engine) -> None:
        cfg = Config(str(ALEMBIC_INI))
        cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
        with engine.connect() as conn, foreign_keys_off(conn), conn.begin():
            cfg.attributes["connection"] = conn
            command.downgrade(cfg, "base")

    return downgrade
