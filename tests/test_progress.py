"""Progress bars start no thread: a process forked after them (``simulate --workers``) must not
inherit a lock held by tqdm's monitor thread, which does not exist in the child."""

from __future__ import annotations

import io
import threading

from tqdm import tqdm

from app.progress import progress_bar


def _monitors() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name == "tqdm_monitor" and t.is_alive()]


def test_a_progress_bar_stops_tqdms_monitor_and_starts_none(monkeypatch):
    monkeypatch.setattr(tqdm, "monitor_interval", 10)  # tqdm's default
    plain = tqdm(total=2, file=io.StringIO())  # a bar made the plain way: it starts the monitor
    plain.close()
    assert _monitors(), "tqdm no longer starts its monitor thread: this test shows nothing"
    for disable in (False, True):
        bar = progress_bar(total=3, file=io.StringIO(), disable=disable)
        bar.update(3)
        bar.close()
        assert not _monitors()
    assert tqdm.monitor is None
