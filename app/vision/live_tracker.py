"""A live skeleton tracker chosen on the command line, with its frames on the engine's clock.

``--tracker`` takes ``sim`` (the simulated user), ``ros`` (an OpenNI tracker on
ROS ``/tf``, :mod:`app.ros.tracker`), ``udp:PORT``, ``ws:PORT`` (the network
sources of :mod:`app.vision.sources`, listening on 127.0.0.1) or
``file:PATH`` (a recording played at its recorded rate).

:class:`LiveTracker` drains any of those sources without blocking and puts
each frame's ``t`` on the engine's clock (the arrival time), because a
sender's own clock means nothing to the engine's stop detector and watchdog.
Sources that already stamp frames on the engine's clock (``engine_time``
True: the ROS source) pass through unchanged.
"""

from __future__ import annotations

import json
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass

from app.errors import InvalidInputError
from app.vision.sources import FileSource, Received, UdpSource, WebSocketSource

TRACKER_FORMS = "sim, ros, udp:PORT, ws:PORT, file:PATH"


@dataclass(frozen=True)
class TrackerChoice:
    kind: str
    """"sim", "ros", "udp", "ws" or "file"."""
    port: int | None = None
    path: str | None = None


def parse_tracker(spec: str) -> TrackerChoice:
    """``--tracker`` text -> TrackerChoice; a bad one names the valid forms."""
    kind, _, arg = spec.partition(":")
    if kind in ("sim", "ros") and not arg:
        return TrackerChoice(kind)
    if kind in ("udp", "ws"):
        if arg.isdigit() and 0 < int(arg) < 65536:
            return TrackerChoice(kind, port=int(arg))
        raise InvalidInputError(f"--tracker {spec!r}: {kind} needs a port 1-65535 (valid: {TRACKER_FORMS})")
    if kind == "file" and arg:
        return TrackerChoice(kind, path=arg)
    raise InvalidInputError(f"unknown --tracker {spec!r} (valid: {TRACKER_FORMS})")


class LiveTracker:
    """Frames of a live source up to now, on the engine's clock; ``frames_until`` never blocks."""

    def __init__(self, source, clock: Callable[[], float], engine_time: bool = False):
        self.source, self.clock, self.engine_time = source, clock, engine_time
        self._queue: queue.Queue[Received] | None = None
        if not hasattr(source, "poll"):  # an iterator (a file): drain it on a thread of its own
            self._queue = queue.Queue(maxsize=1000)
            threading.Thread(target=self._drain, name="tracker-file", daemon=True).start()

    def _drain(self) -> None:
        assert self._queue is not None
        for item in self.source:
            self._queue.put(item)

    def _poll(self) -> list[Received]:
        if self._queue is None:
            return self.source.poll(0.0)
        out = []
        while True:
            try:
                out.append(self._queue.get_nowait())
            except queue.Empty:
                return out

    def frames_until(self, t: float) -> list:
        """The raw frames received so far (a frame the pipeline cannot read passes as it came)."""
        items = self._poll()
        if self.engine_time:
            return [i.raw for i in items]
        return [self._restamp(i) for i in items]

    def _restamp(self, item: Received):
        raw = item.raw
        if isinstance(raw, str | bytes):
            try:
                raw = json.loads(raw)
            except (ValueError, UnicodeDecodeError):
                return item.raw  # the validator rejects and counts it
        if not isinstance(raw, dict):
            return raw
        return {**raw, "t": self.clock() if item.t_received is None else item.t_received}

    def close(self) -> None:
        self.source.close()


def open_tracker(choice: TrackerChoice, clock: Callable[[], float]) -> LiveTracker:
    """The network or file tracker of ``choice`` (``ros`` is opened by :mod:`app.ros`)."""
    if choice.kind == "udp":
        return LiveTracker(UdpSource(port=choice.port or 0, clock=clock), clock)
    if choice.kind == "ws":
        return LiveTracker(WebSocketSource(port=choice.port or 0, clock=clock), clock)
    if choice.kind == "file":
        return LiveTracker(FileSource(choice.path or "", realtime=True, clock=clock), clock)
    raise InvalidInputError(f"open_tracker cannot open {choice.kind!r} (valid here: udp, ws, file)")
