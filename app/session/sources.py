"""Where the person's skeleton comes from: the simulated person, a live tracker, or a recording.

The engine sees a person only through the ``UserSide`` port
(:mod:`app.engine.ports`). The simulated person implements it itself
(:class:`~app.simuser.user.SimulatedUser`); :class:`TrackerSide` implements it
for a live tracker (UDP or WebSocket on a localhost port, the DESIGN section 4
frames) and for a recording (JSON Lines or Kinect v2 CSV) played as live at
1x. Their frames keep the tracker's time steps (so "time going back" is still
seen) but are shifted onto the session's clock at the first frame, so the
engine's watchdog and stop test run on one clock. Frames are judged by the
engine's vision pipeline: rejects are counted there, with their reasons.
"""

from __future__ import annotations

import json
import math
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from app.body.occupancy import OccupancyGrid
from app.body.person import Placement
from app.clock import Clock
from app.errors import InvalidInputError
from app.requests import RepositioningRequest
from app.skeleton import SkeletonFrame
from app.vision.sources import (
    Received,
    UdpSource,
    WebSocketSource,
    format_of,
    jsonl_frames,
    kinect2_csv_frames,
)

SOURCE_KINDS = ("simulated", "udp", "websocket", "recording", "ros")
ALIASES = {"sim": "simulated", "ws": "websocket", "file": "recording"}  # --tracker's short forms
FPS_WINDOW_S = 2.0  # [s] frames per second over this window


@dataclass(frozen=True)
class SourceSpec:
    """A person source as the operator chose it."""

    kind: str = "simulated"
    profile: str = "tall"
    """The simulated person's profile (kind "simulated")."""
    port: int = 0
    """Localhost port of a live tracker (kinds "udp", "websocket")."""
    path: str = ""
    """Recording file (kind "recording")."""
    format: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in SOURCE_KINDS:
            raise InvalidInputError(f"unknown person source {self.kind!r} (valid: {', '.join(SOURCE_KINDS)})")
        if self.kind in ("udp", "websocket") and not 0 <= int(self.port) <= 65535:
            raise InvalidInputError(f"a tracker port must be in 0 .. 65535; got {self.port!r}")
        if self.kind == "recording":
            if not Path(self.path).is_file():
                raise InvalidInputError(f"recording {self.path!r} does not exist or is not a file")
            format_of(self.path, self.format)

    @property
    def label(self) -> str:
        if self.kind == "simulated":
            return f"simulated person ({self.profile})"
        if self.kind == "recording":
            return f"recording {Path(self.path).name} at 1x"
        if self.kind == "ros":
            return "OpenNI tracker on ROS /tf"
        return f"live tracker, {self.kind.upper()} port {self.port}"

    @staticmethod
    def parse(text: str, profile: str = "tall") -> SourceSpec:
        """``simulated``, ``ros``, ``udp:PORT``, ``websocket:PORT`` or ``recording:PATH`` (command line)."""
        kind, _, rest = text.partition(":")
        kind = ALIASES.get(kind, kind)
        if kind == "ros" and not rest:
            return SourceSpec("ros")
        if kind == "simulated":
            return SourceSpec("simulated", profile=rest or profile)
        if kind in ("udp", "websocket"):
            try:
                return SourceSpec(kind, port=int(rest))
            except ValueError:
                raise InvalidInputError(
                    f"{kind} needs a port: {kind}:PORT (e.g. {kind}:9100); got {text!r}"
                ) from None
        if kind == "recording":
            return SourceSpec("recording", path=rest)
        raise InvalidInputError(
            f"unknown person source {text!r} (valid: simulated[:PROFILE], ros, udp:PORT, websocket:PORT, "
            "recording:PATH)"
        )


@dataclass(frozen=True)
class SourceStats:
    """What the panel shows of the person source."""

    label: str = ""
    fps: float = 0.0
    """Accepted frames per second over the last ``FPS_WINDOW_S``."""
    accepted: int = 0
    rejected: tuple[tuple[str, int], ...] = ()
    """(reason, count) of frames the vision pipeline rejected."""
    last_frame_age_s: float | None = None
    """Clock time since the last accepted frame [s], None before one."""


class LiveSource(Protocol):
    """A listening tracker the runner keeps across episodes: a UDP or WebSocket port, ROS /tf."""

    dropped: int
    """Oldest frames dropped because a burst filled the queue."""
    oversized: int
    """Messages too large to read, dropped unread."""

    def poll(self, timeout: float = 0.0) -> list[Received]: ...

    def close(self) -> None: ...


class FrameRate:
    """Accepted frames per second and the last one's time, on the session clock."""

    def __init__(self) -> None:
        self._times: deque[float] = deque(maxlen=400)

    def add(self, t: float) -> None:
        self._times.append(t)

    def stats(self, now: float) -> tuple[float, float | None]:
        if not self._times:
            return 0.0, None
        recent = [t for t in self._times if t > now - FPS_WINDOW_S]
        return len(recent) / FPS_WINDOW_S, max(0.0, now - self._times[-1])


def _as_dict(raw: Any) -> Any:
    """A dict frame as a dict of its own; anything else as it came (the validator rejects it)."""
    if isinstance(raw, dict):
        return dict(raw)
    try:
        obj: Any = json.loads(raw)
    except (ValueError, TypeError, RecursionError):  # RecursionError: nested too deep to parse
        return raw  # the validator rejects it ("not_json"), counted with its reason
    return obj if isinstance(obj, dict) else raw


def _finite_time(t: object) -> float | None:
    """A frame's ``t`` as a finite float, or None (NaN, inf, a huge integer, not a number).

    Such a frame is rejected by the validator; it must not fix the clock offset,
    or every later frame would be shifted by NaN or inf and rejected too.
    """
    if isinstance(t, bool) or not isinstance(t, int | float):
        return None
    try:
        v = float(t)
    except OverflowError:
        return None
    return v if math.isfinite(v) else None


class TrackerSide:
    """The ``UserSide`` of a real person: frames from a live port or a recording, no simulation.

    ``show`` only remembers the text (Baxter's screen follows the engine's
    ScreenShown events); the occupancy grid is the tracked skeleton's capsules, plus the
    wheelchair's boxes at the tracked placement for a seated person (``seated``: the chosen
    user's record; None: judged from each frame's posture, as the safety monitor does).
    """

    def __init__(
        self,
        spec: SourceSpec,
        clock: Clock,
        live: LiveSource | None = None,
        seated: bool | None = None,
    ) -> None:
        self.spec, self.clock, self.seated = spec, clock, seated
        self.live = live  # an open UdpSource / WebSocketSource (kept by the runner across episodes)
        self.text = ""
        self._offset: float | None = None
        self._file: Iterator[dict[str, Any] | str] | None = None
        self._next: dict[str, Any] | str | None = None
        self._t_start = clock.now()
        if spec.kind == "recording":
            fmt = format_of(spec.path, spec.format)
            path = Path(spec.path)
            self._file = kinect2_csv_frames(path) if fmt == "kinect2-csv" else jsonl_frames(path)

    def show(self, request: RepositioningRequest | None, text: str) -> None:
        self.text = text

    def robot_state(self, moving: bool, gripper_positions: np.ndarray) -> None:
        pass

    def occupancy_grid(self, frame: SkeletonFrame) -> OccupancyGrid:
        from app.body.capsules import skeleton_grid
        from app.body.person import wheelchair
        from app.feasible.placements import estimate_body_size
        from app.vision.body_parts import body_state

        seated = estimate_body_size(frame).seated if self.seated is None else self.seated
        if not seated:
            return skeleton_grid(frame.joints, 0.02)
        body = body_state(frame)
        torso = body["torso"].position
        place = Placement(float(torso[0]), float(torso[1]), float(body.user_yaw))
        return skeleton_grid(frame.joints, 0.02, boxes=wheelchair().boxes, box_frame=place)

    def set_placement(self, placement: Placement) -> None:
        pass  # a real person is moved by asking them, not by a slider

    def _shift(self, raw: Any, t_now: float) -> Any:
        """Frame times moved onto the session clock (offset fixed at the first frame)."""
        d = _as_dict(raw)
        if isinstance(d, dict):
            t = _finite_time(d.get("t"))
            if t is not None:
                if self._offset is None:
                    self._offset = t_now - t
                d["t"] = t + self._offset
        return d

    def frames_until(self, t: float) -> list[Any]:
        """The raw frames due by ``t``, bad ones too (the validator rejects them with a reason)."""
        if self.live is not None:
            return [self._shift(r.raw, t) for r in self.live.poll()]
        out: list[Any] = []
        while self._file is not None:
            if self._next is None:
                self._next = next(self._file, None)
                if self._next is None:
                    self._file = None  # the recording ended: the tracker goes quiet
                    break
            raw = self._next
            ft = _finite_time(raw.get("t")) if isinstance(raw, dict) else None
            if ft is not None and isinstance(raw, dict):
                if self._offset is None:
                    self._offset = self._t_start - ft
                if ft + self._offset > t:
                    break  # not yet: played at 1x
                raw = {**raw, "t": ft + self._offset}
            out.append(raw)
            self._next = None
        return out


def open_live(spec: SourceSpec) -> UdpSource | WebSocketSource:
    """The listening UDP or WebSocket source of a spec; a taken port raises with what to do."""
    try:
        if spec.kind == "udp":
            return UdpSource("127.0.0.1", int(spec.port))
        return WebSocketSource("127.0.0.1", int(spec.port))
    except (OSError, InvalidInputError) as e:
        raise InvalidInputError(
            f"the tracker's {spec.kind.upper()} port {spec.port} cannot be opened ({e}): is another program "
            "using it? Choose another port, or 0 for any free one"
        ) from None
