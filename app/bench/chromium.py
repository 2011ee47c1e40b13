"""Debian's Chromium for the benches and the browser tests: one path, one set of flags, one launch.

Chromium runs headless with a DevTools port in a process group of its own;
Playwright attaches over CDP (:func:`connect`), so the whole group (the
browser and its GPU, renderer and utility processes) is ended together
(:meth:`Chromium.close`) and no orphan keeps reconnecting to a stopped app.
WebGL (viser's 3D view) is drawn in software: there is no GPU.
"""

from __future__ import annotations

import contextlib
import os
import signal
import subprocess
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING

from app.loopback import free_port

if TYPE_CHECKING:
    from playwright.sync_api import Browser, Playwright

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
)
MISSING = "Debian's chromium is not installed (apt-get install -y chromium)"
QUIET_SHARE = 0.10  # of one core: below this over a window, the browser's own start-up is over
QUIET_WINDOW_S = 0.5  # [s]
CONNECT_TIMEOUT_S = 120.0  # [s] a loaded 2-core machine starts Chromium slowly
ATTEMPT_S = 30.0  # [s] one CDP connection attempt


def available() -> bool:
    return CHROMIUM.exists()


def end_group(proc: subprocess.Popen[bytes], grace_s: float = 0.3) -> None:
    """End a process started with ``start_new_session`` and everything it started (TERM, then KILL)."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=grace_s)  # the leader's exit is not the group's: KILL what is left


class Chromium:
    """Debian's Chromium with a DevTools port (``cdp_url``), in its own process group, until closed."""

    def __init__(self, profile_dir: str | Path | None = None) -> None:
        if not available():
            raise FileNotFoundError(MISSING)
        self._tmp: tempfile.TemporaryDirectory[str] | None = None
        if profile_dir:
            profile = Path(profile_dir)
        else:
            self._tmp = tempfile.TemporaryDirectory(prefix="chromium-profile-")
            profile = Path(self._tmp.name)
        port = free_port()
        self.cdp_url = f"http://127.0.0.1:{port}"
        self.proc = subprocess.Popen(
            [str(CHROMIUM), *CHROMIUM_ARGS, f"--remote-debugging-port={port}", f"--user-data-dir={profile}"],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )

    def cpu_seconds(self) -> float:
        """CPU time [s] used so far by the browser's live processes (its process group)."""
        tick = os.sysconf("SC_CLK_TCK")
        total = 0
        for entry in os.scandir("/proc"):
            if not entry.name.isdigit():
                continue
            try:
                with open(f"/proc/{entry.name}/stat") as f:
                    fields = f.read().rsplit(")", 1)[1].split()
            except OSError:  # ended meanwhile
                continue
            if int(fields[2]) == self.proc.pid:  # its process group (field 5 of stat)
                total += int(fields[11]) + int(fields[12])  # utime + stime
        return total / tick

    def settle(self, timeout_s: float = 20.0) -> float:
        """Wait until the browser has finished starting (-> seconds waited).

        Chromium's start-up goes on after its DevTools port answers: its own WebUI (the
        omnibox popup's renderer, ~400 chrome:// resources) took 3.5 s of CPU in the 5 s after
        a page was opened at once, on a 2-core machine half of what that page had. A clinic's
        browser is running before the console is opened, so a page load is timed after this:
        once the browser uses less than ``QUIET_SHARE`` of a core over ``QUIET_WINDOW_S``.
        """
        t0 = time.monotonic()
        used = self.cpu_seconds()
        while time.monotonic() - t0 < timeout_s:
            time.sleep(QUIET_WINDOW_S)
            now = self.cpu_seconds()
            if now - used < QUIET_SHARE * QUIET_WINDOW_S:
                break
            used = now
        return time.monotonic() - t0

    def close(self) -> None:
        end_group(self.proc)
        if self._tmp is not None:
            self._tmp.cleanup()

    def __enter__(self) -> Chromium:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def connect(playwright: Playwright, cdp_url: str, timeout_s: float = CONNECT_TIMEOUT_S) -> Browser:
    """Playwright's Browser attached over CDP, retried until Chromium listens.

    Each attempt has at most ``ATTEMPT_S``: an attempt that hangs (seen once at low load) is
    retried instead of spending the whole ``timeout_s``.
    """
    end = time.monotonic() + timeout_s
    while True:
        attempt_s = max(1.0, min(ATTEMPT_S, end - time.monotonic()))
        try:
            return playwright.chromium.connect_over_cdp(cdp_url, timeout=attempt_s * 1000)
        except Exception:
            if time.monotonic() > end:
                raise
            time.sleep(0.2)
