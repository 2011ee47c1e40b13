"""Skeleton sources behind one interface: files, UDP, WebSocket; and recording.

A source is an iterable of :class:`Received` items: the raw frame as it came
(JSON text or bytes, a parsed dict, or a SkeletonFrame) and when it came.
Sources never judge frames: validation (and counting bad ones, e.g. a
datagram that is not JSON) is the pipeline's job, so every bad frame is
counted in one place (``VisionPipeline.rejected``).

- :class:`FileSource`: JSON Lines (one frame per line) or the Kinect v2 CSV
  of ``data/kinect2`` (mapped to the 15 OpenNI joints, camera frame, a
  malformed row becomes a frame without joints: rejected "bad_field"),
  played as fast as possible (``t_received`` None) or at the recorded rate.
- :class:`UdpSource`, :class:`WebSocketSource`: listen on localhost by
  default (port 0 picks a free one, see ``.port``), one frame per datagram or
  message, received on a background thread into a bounded queue. For a
  tracker the newest frame matters: when a burst fills the queue the OLDEST
  frames are dropped (``dropped`` counts them), so the engine never reads
  stale frames. A WebSocket message over ``MAX_MESSAGE_BYTES`` is dropped and
  counted (``oversized``) and the connection keeps serving; one over
  ``WS_HARD_MAX_BYTES`` makes the WebSocket library close that connection
  (code 1009, counted too); the listener goes on. ``stats`` has the counts;
  ``poll(timeout)`` drains the queue; iterating blocks until ``close()``.
- :class:`Recorder`: writes any source's items to JSON Lines.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import socket
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Protocol, Self

from app import jsonout
from app.errors import InvalidInputError
from app.skeleton import JOINT_NAMES, SkeletonFrame
from app.vision.frames import frame_to_json
from app.vision.joint_sets import KINECT2_JOINTS, from_kinect2

if TYPE_CHECKING:
    from websockets.asyncio.server import ServerConnection

Clock = Callable[[], float]
"""Seconds, monotonic (``time.monotonic``, or a simulated clock in tests)."""

FORMATS = ("jsonl", "kinect2-csv")
MAX_MESSAGE_BYTES = 2**20  # a frame is ~2 kB; anything above 1 MiB is not a frame
WS_HARD_MAX_BYTES = 2**24  # the WebSocket library buffers at most this much of one message
RawFrame = dict[str, Any] | str | bytes | SkeletonFrame


@dataclass(frozen=True)
class Received:
    """One raw frame and when it arrived."""

    raw: RawFrame
    """As delivered: JSON text or bytes, a parsed object, or a SkeletonFrame."""
    t_received: float | None = None
    """Arrival time [s] on the source's clock; None when a file is played as fast as possible."""


class SkeletonSource(Protocol):
    def __iter__(self) -> Iterator[Received]: ...

    def close(self) -> None: ...


def format_of(path: Path | str, format: str | None = None) -> str:
    """The file format: given, or from the suffix (.csv -> kinect2-csv, else jsonl)."""
    if format is None:
        return "kinect2-csv" if str(path).lower().endswith(".csv") else "jsonl"
    if format not in FORMATS:
        raise InvalidInputError(f"unknown skeleton file format {format!r} (valid: {', '.join(FORMATS)})")
    return format


class FileSource:
    """Frames of a recorded file; ``realtime`` paces them by their ``t``."""

    def __init__(
        self,
        path: Path | str,
        format: str | None = None,
        realtime: bool = False,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ):
        self.path = Path(path)
        self.format = format_of(path, format)
        self.realtime, self.clock, self.sleep = realtime, clock, sleep
        if not self.path.is_file():
            raise InvalidInputError(f"skeleton file {str(self.path)!r} does not exist or is not a file")

    def close(self) -> None:
        pass

    def __iter__(self) -> Iterator[Received]:
        frames = kinect2_csv_frames(self.path) if self.format == "kinect2-csv" else jsonl_frames(self.path)
        start: tuple[float, float] | None = None  # (wall clock, frame t) of the first frame
        for raw in frames:
            if not self.realtime:
                yield Received(raw)
                continue
            t = raw.get("t") if isinstance(raw, dict) else None
            if isinstance(t, (int, float)) and not isinstance(t, bool):
                if start is None:
                    start = (self.clock(), float(t))
                delay = start[0] + (float(t) - start[1]) - self.clock()
                if 0 < delay < 10.0:  # a huge jump in t is not worth waiting for
                    self.sleep(delay)
            yield Received(raw, self.clock())


def jsonl_frames(path: Path) -> Iterator[dict[str, Any] | str]:
    """Each non-empty line, parsed if it is JSON, else as text (the validator rejects it)."""
    with open(path, encoding="utf-8", errors="replace") as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            try:
                yield json.loads(line)
            except (ValueError, RecursionError):  # RecursionError: nested too deep to parse
                yield line


def kinect2_csv_frames(path: Path) -> Iterator[dict[str, Any]]:
    """Kinect v2 CSV rows (timestamp in 100 ns ticks, 25 x (x, y, z, state)) as wire-format frames."""
    import numpy as np

    n = 1 + 4 * len(KINECT2_JOINTS)
    t0: float | None = None
    with open(path, encoding="utf-8", errors="replace") as f:
        for number, line in enumerate(f, start=1):
            cells = [c for c in line.strip().rstrip(",").split(",")]
            if cells == [""]:
                continue
            try:
                values = np.array(cells, dtype=float)
                if values.shape != (n,):
                    raise InvalidInputError(f"{values.shape[0]} values, expected {n}")
            except ValueError as e:
                yield {"t": None, "joints": None, "error": f"{path.name} row {number}: {e}"}
                continue
            t0 = values[0] if t0 is None else t0
            rows = values[1:].reshape(len(KINECT2_JOINTS), 4)
            joints, conf = from_kinect2(rows[:, :3], rows[:, 3])
            yield {
                "t": float((values[0] - t0) / 1e7),
                "frame": "camera",
                "units": "m",
                "joints": {name: joints[i].tolist() for i, name in enumerate(JOINT_NAMES)},
                "confidence": {name: float(conf[i]) for i, name in enumerate(JOINT_NAMES)},
            }


class _QueueSource:
    """A background receiver feeding a bounded queue that drops its oldest item when full."""

    def __init__(self, host: str, port: int, max_queue: int, clock: Callable[[], float]):
        if max_queue < 1:
            raise InvalidInputError(f"max_queue must be >= 1; got {max_queue}")
        self.host, self.port = host, port
        self.clock = clock
        self.received = 0
        """Messages received (including those dropped or oversized)."""
        self.dropped = 0
        """Oldest frames dropped because a burst filled the queue."""
        self.oversized = 0
        """Messages over MAX_MESSAGE_BYTES, dropped unread."""
        self.errors = 0
        """Socket or connection failures (the listener goes on)."""
        self._queue: deque[Received] = deque()
        self._max_queue = max_queue
        self._ready_items = threading.Condition()
        self._closed = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def stats(self) -> dict[str, int]:
        """The counts, for the console: received, dropped, oversized, errors, queued."""
        return {
            "received": self.received,
            "dropped": self.dropped,
            "oversized": self.oversized,
            "errors": self.errors,
            "queued": len(self._queue),
        }

    def _put(self, raw: str | bytes) -> None:
        self.received += 1
        if len(raw) > MAX_MESSAGE_BYTES:
            self.oversized += 1
            return
        with self._ready_items:
            if len(self._queue) >= self._max_queue:
                self._queue.popleft()  # the newest frame matters: drop the oldest
                self.dropped += 1
            self._queue.append(Received(raw, self.clock()))
            self._ready_items.notify()

    def poll(self, timeout: float = 0.0) -> list[Received]:
        """Everything received so far, oldest first, waiting up to ``timeout`` [s] for the first item."""
        with self._ready_items:
            if not self._queue and timeout > 0:
                self._ready_items.wait(timeout)
            out = list(self._queue)
            self._queue.clear()
        return out

    def __iter__(self) -> Iterator[Received]:
        while not (self._closed.is_set() and not self._queue):
            yield from self.poll(0.05)

    def close(self) -> None:
        raise NotImplementedError  # each source closes its own socket or server

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class UdpSource(_QueueSource):
    """Frames as UDP datagrams, one JSON object each."""

    def __init__(
        self, host: str = "127.0.0.1", port: int = 0, max_queue: int = 1000, clock: Clock = time.monotonic
    ):
        super().__init__(host, port, max_queue, clock)
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, port))
        except OSError as e:
            self._sock.close()
            raise InvalidInputError(f"cannot listen for UDP on {host}:{port}: {e}") from None
        self.port = self._sock.getsockname()[1]
        self._sock.settimeout(0.05)
        self._thread = threading.Thread(target=self._run, name=f"udp-skeleton-{self.port}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._closed.is_set():
            try:
                data, _ = self._sock.recvfrom(65535)
            except TimeoutError:
                continue
            except OSError:
                if self._closed.is_set():
                    return
                self.errors += 1
                continue
            self._put(data)

    def close(self) -> None:
        self._closed.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self._sock.close()


class WebSocketSource(_QueueSource):
    """Frames as WebSocket messages (text or binary), one JSON object each."""

    def __init__(
        self, host: str = "127.0.0.1", port: int = 0, max_queue: int = 1000, clock: Clock = time.monotonic
    ):
        super().__init__(host, port, max_queue, clock)
        self._ready = threading.Event()
        self._startup_error: Exception | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._stop: asyncio.Event | None = None
        self._thread = threading.Thread(target=self._run, name="ws-skeleton", daemon=True)
        self._thread.start()
        self._ready.wait(timeout=10.0)
        if self._startup_error is not None:
            raise InvalidInputError(f"cannot listen for WebSocket on {host}:{port}: {self._startup_error}")

    def _run(self) -> None:
        asyncio.run(self._serve())

    async def _serve(self) -> None:
        from websockets.asyncio.server import serve

        self._loop = asyncio.get_running_loop()
        self._stop = asyncio.Event()
        try:
            server = await serve(self._handle, self.host, self.port, max_size=WS_HARD_MAX_BYTES)
        except OSError as e:
            self._startup_error = e
            self._ready.set()
            return
        self.port = server.sockets[0].getsockname()[1] if server.sockets else self.port
        self._ready.set()
        async with server:
            await self._stop.wait()

    async def _handle(self, websocket: ServerConnection) -> None:
        from websockets.exceptions import ConnectionClosed

        try:
            async for message in websocket:
                self._put(message)
        except ConnectionClosed as e:
            if e.sent is not None and e.sent.code == 1009:  # over WS_HARD_MAX_BYTES: the library closed
                self.received += 1
                self.oversized += 1
        except Exception:  # one client's failure must not stop the listener
            self.errors += 1

    def close(self) -> None:
        self._closed.set()
        if self._loop is not None and self._stop is not None and not self._loop.is_closed():
            with contextlib.suppress(RuntimeError):  # the loop already ended
                self._loop.call_soon_threadsafe(self._stop.set)
        if self._thread is not None:
            self._thread.join(timeout=5.0)


class Recorder:
    """Writes frames to a JSON Lines file; text that is not a JSON object is skipped and counted."""

    def __init__(self, path: Path | str):
        self.path = Path(path)
        self.written = 0
        self.skipped = 0
        self._f: IO[str] = open(self.path, "w", encoding="utf-8")  # noqa: SIM115 (closed by close())

    def write(self, item: Received | RawFrame) -> None:
        raw, t_received = (item.raw, item.t_received) if isinstance(item, Received) else (item, None)
        obj = _as_object(raw)
        if obj is None:
            self.skipped += 1
            return
        if t_received is not None:
            obj = {**obj, "t_received": t_received}
        self._f.write(jsonout.dumps(obj, separators=(",", ":")) + "\n")
        self.written += 1

    def tee(self, source: Iterable[Received]) -> Iterator[Received]:
        """The source's items, each written as it passes."""
        for item in source:
            self.write(item)
            yield item

    def close(self) -> None:
        self._f.close()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _as_object(raw: RawFrame) -> dict[str, Any] | None:
    if isinstance(raw, SkeletonFrame):
        return frame_to_json(raw)
    if isinstance(raw, dict):
        return raw
    try:
        obj = json.loads(raw)
    except (ValueError, RecursionError):
        return None
    return obj if isinstance(obj, dict) else None
