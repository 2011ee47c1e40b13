"""A stored episode opened for replay: its events, its frames as arrays, snapshots at any time.

Opening reads the episode's events and frame chunks once (the frames decode
to three arrays, ~0.5 MB a minute), then folds them through the snapshot
reducer to a keyframe every ``keyframe_s`` seconds. :meth:`EpisodeReplay.at`
starts from the keyframe before t and folds forward only what lies between.

Folding skips the frames that another frame follows before the next event:
the reducer's frame step overwrites the skeleton and maps a lost or unknown
tracking state to "tracked" (the same after one frame as after many), and no
event step reads the skeleton, so the snapshot equals the one of folding
every frame (tested against :func:`app.snapshot.snapshots_at`). A 10-minute
episode thus folds its few hundred events and as many frames, not 18,000.
Occupancy grids (carried by the instantiation events) are decoded only for
the snapshot asked for, a few kept: a snapshot shows the last one.

An interrupted episode (no outcome) replays up to its last stored item, where
the snapshot's outcome is "interrupted", as the episode list says.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from sqlmodel import Session, col, select

from app.body.occupancy import OccupancyGrid
from app.engine import events as ev
from app.engine.payloads import grid_from_payload
from app.engine.vocabulary import INTERRUPTED
from app.errors import InvalidInputError
from app.skeleton import SkeletonFrame
from app.snapshot import Snapshot, Tick, reduce, stored_events
from app.snapshot.record import FRAME_LEAD_S
from app.storage.episode_list import EpisodeSummary, summary_of
from app.storage.episodes import read_events
from app.storage.frames import decode_arrays
from app.storage.models import FrameChunk

INTERRUPTED_MESSAGE = "the recording ends here: the app was stopped before the episode finished"
KEYFRAME_S = 2.0  # [s] between keyframe snapshots
GRIDS_KEPT = 8  # decoded occupancy grids kept (~1.5 MB each for a seated person at 2 cm)
MARKED = {
    "request_shown": "request",
    "execution_started": "motion",
    "execution_resumed": "motion",
    "execution_halted": "halt",
    "goal_reached": "goal",
    "goal_infeasible": "infeasible",
    "constraint_changed": "constraint",
    "tracker_lost": "tracker",
    "no_placement": "infeasible",
    "mode_changed": "operator",
    "protective_stop": "safety",
    "protective_resume": "safety",
    "episode_finished": "end",
}
"""Event kinds marked on the timeline, and the marker's class."""


@dataclass(frozen=True)
class Marker:
    """One event on the timeline."""

    index: int
    """Position in :attr:`EpisodeReplay.events`."""
    t: float
    """[s] episode time."""
    kind: str
    mark: str
    """Marker class (``MARKED``): request, motion, halt, goal, ..."""
    line: str
    label: str
    """Short text for the event list: the request's text, the goal, the constraint, ..."""


@dataclass(frozen=True)
class _Keyframe:
    t: float
    snapshot: Snapshot
    frame: int
    """Last frame folded in (-1: none)."""
    event: int
    """First event not yet folded in."""


class EpisodeReplay:
    """One stored episode for replay (no viser): :meth:`at` gives the snapshot at any time."""

    def __init__(self, session: Session, episode_id: int, keyframe_s: float = KEYFRAME_S):
        if not keyframe_s > 0:
            raise InvalidInputError(f"keyframe_s must be > 0; got {keyframe_s!r}")
        self.episode_id = episode_id
        self.summary: EpisodeSummary = summary_of(session, episode_id)
        rows = read_events(session, episode_id)
        self.events: list[ev.EpisodeEvent] = stored_events(rows)
        start = next((e for e in self.events if isinstance(e, ev.EpisodeStarted)), None)
        self._frame_t, self._joints, self._conf = _frames(session, episode_id)
        if start is not None:
            self.clock_t0 = float(start.clock_t0)
        else:  # killed before its first events were written: the first frame is the start
            self.clock_t0 = float(self._frame_t[0]) if len(self._frame_t) else 0.0
        self._frame_key = self._frame_t - self.clock_t0 - FRAME_LEAD_S  # as app.snapshot.record orders them
        key = np.array([-1.0 if e is start else e.t for e in self.events])
        order = np.argsort(key, kind="stable")  # the live order (app.snapshot.record): by time, then seq
        self.events = [self.events[i] for i in order]
        self._event_key = key[order]
        # Grids decode only when a snapshot is asked for (~10 ms each; a snapshot shows the last one):
        # the fold sees the instantiations without them, at() puts the right one back.
        self._grid_payload = {
            i: e.grid for i, e in enumerate(self.events) if isinstance(e, ev.GoalsInstantiated)
        }
        self._grid_at = list(self._grid_payload)
        self._fold_events = [
            replace(e, grid=None) if isinstance(e, ev.GoalsInstantiated) else e for e in self.events
        ]
        self._grid_key = self._event_key[self._grid_at] if self._grid_at else np.zeros(0)
        self._original = {id(f): e for f, e in zip(self._fold_events, self.events, strict=True)}
        self.markers = [_marker(i, e) for i, e in enumerate(self.events) if e.kind in MARKED]
        ends = [0.0]
        if len(self.events):
            ends.append(float(self._event_key.max()))
        if len(self._frame_key):
            ends.append(float(self._frame_key[-1] + FRAME_LEAD_S))
        self.duration = max(ends)
        """[s] episode time of the last stored event or frame."""
        self.keyframe_s = keyframe_s
        self._grids: dict[int, OccupancyGrid | None] = {}
        self._keys = self._build_keyframes()
        self._key_t = [k.t for k in self._keys]

    @classmethod
    def open(cls, session_factory: Callable[[], Session], episode_id: int, **kw: Any) -> EpisodeReplay:
        with session_factory() as s:
            return cls(s, episode_id, **kw)

    # ----------------------------------------------------------------- frames
    @property
    def n_frames(self) -> int:
        return len(self._frame_t)

    def frame(self, j: int) -> SkeletonFrame:
        return SkeletonFrame(float(self._frame_t[j]), self._joints[j], "world", self._conf[j])

    def frame_at(self, t: float) -> SkeletonFrame | None:
        """The last frame shown at episode time t (None before the first)."""
        j = int(np.searchsorted(self._frame_key, t, side="right")) - 1
        return None if j < 0 else self.frame(j)

    # ----------------------------------------------------------------- events
    def event_index_at(self, t: float) -> int:
        """Index of the last event at or before t (-1 before the first)."""
        return int(np.searchsorted(self._event_key, t, side="right")) - 1

    def next_marker(self, t: float) -> Marker | None:
        return next((m for m in self.markers if m.t > t + 1e-9), None)

    def previous_marker(self, t: float) -> Marker | None:
        return next((m for m in reversed(self.markers) if m.t < t - 1e-9), None)

    # -------------------------------------------------------------- snapshots
    def at(self, t: float) -> Snapshot:
        """The snapshot at episode time t [s] (clamped to [0, duration]): what the screen showed."""
        if not np.isfinite(t):
            raise InvalidInputError(f"replay time must be finite; got {t!r}")
        t = min(max(float(t), 0.0), self.duration)
        k = self._keys[max(bisect.bisect_right(self._key_t, t) - 1, 0)]
        s, frame, _ = self._fold(k.snapshot, k.frame, k.event, t)
        g = int(np.searchsorted(self._grid_key, t, side="right")) - 1
        if g >= 0:
            back = self._original.get
            s = replace(
                s,
                grid=self._grid(self._grid_at[g]),
                last_event=back(id(s.last_event), s.last_event),
                recent=tuple(back(id(e), e) for e in s.recent),
            )
        s = reduce(s, Tick(t))
        if self.summary.interrupted and s.outcome is None and t >= self.duration:
            s = replace(s, outcome=INTERRUPTED, message=INTERRUPTED_MESSAGE)  # the record's end, as stored
        return s

    def _grid(self, i: int) -> OccupancyGrid | None:
        if i not in self._grids:
            if len(self._grids) >= GRIDS_KEPT:
                self._grids.pop(next(iter(self._grids)))
            self._grids[i] = grid_from_payload(self._grid_payload[i])
        return self._grids[i]

    def _fold(self, s: Snapshot, frame: int, event: int, t: float) -> tuple[Snapshot, int, int]:
        """Fold events with key <= t from ``event`` on, each after the last frame before it."""
        n = len(self.events)
        while event < n and self._event_key[event] <= t:
            s, frame = self._frame_upto(s, frame, self._event_key[event])
            s = reduce(s, self._fold_events[event])
            event += 1
        s, frame = self._frame_upto(s, frame, t)
        return s, frame, event

    def _frame_upto(self, s: Snapshot, frame: int, key: float) -> tuple[Snapshot, int]:
        j = int(np.searchsorted(self._frame_key, key, side="right")) - 1  # frames first at equal keys
        if j > frame:
            s = reduce(s, self.frame(j))
            frame = j
        return s, frame

    def _build_keyframes(self) -> list[_Keyframe]:
        s, frame, event = Snapshot(), -1, 0
        keys: list[_Keyframe] = []
        for kt in np.arange(0.0, self.duration + self.keyframe_s, self.keyframe_s):
            kt = float(min(kt, self.duration))
            s, frame, event = self._fold(s, frame, event, kt)
            keys.append(_Keyframe(kt, s, frame, event))
            if kt >= self.duration:
                break
        return keys


def _frames(session: Session, episode_id: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """All world frames of the episode as arrays (camera-frame chunks are left out: replay draws world)."""
    q = (
        select(FrameChunk.data)
        .where(FrameChunk.episode_id == episode_id, FrameChunk.frame == "world")
        .order_by(col(FrameChunk.seq))
    )
    parts = [decode_arrays(d) for d in session.exec(q)]
    if not parts:
        return np.zeros(0), np.zeros((0, 15, 3)), np.zeros((0, 15))
    t, j, c = (np.concatenate(x) for x in zip(*parts, strict=True))
    for a in (t, j, c):
        a.setflags(write=False)
    return t, j, c


def _marker(i: int, e: ev.EpisodeEvent) -> Marker:
    p = e.to_payload()
    label = {
        "request_shown": p.get("text", ""),
        "execution_started": f"{p.get('goal', '')} ({p.get('arm', '')} arm)",
        "execution_resumed": f"{p.get('goal', '')} resumed",
        "execution_halted": f"halted: {p.get('why', '')}",
        "goal_reached": f"reached {p.get('goal', '')}",
        "goal_infeasible": f"{p.get('goal', '')}: {p.get('reason', '')}",
        "constraint_changed": f"{p.get('change', '')} {p.get('constraint', '')}",
        "tracker_lost": "tracker lost",
        "no_placement": "no placement",
        "mode_changed": f"mode {p.get('mode', '')}",
        "protective_stop": f"protective stop: {p.get('arm', '')} arm {_cm(p.get('clearance_m'))} away",
        "protective_resume": f"clear again: {p.get('arm', '')} arm {_cm(p.get('clearance_m'))} away",
        "episode_finished": f"{p.get('outcome', '')}: {p.get('message', '')}",
    }.get(e.kind, e.kind)
    return Marker(i, float(e.t), e.kind, MARKED[e.kind], e.line, str(label)[:120])


def _cm(m: float | None) -> str:
    return "?" if m is None else f"{100 * float(m):.0f} cm"
