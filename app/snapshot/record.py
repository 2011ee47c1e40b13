"""A stored episode as reducer items, and its snapshots at any times (replay).

Within one engine tick the frames come before the events of that tick
(an event's time is the tick's; a frame's is at most that), so merging the
stored events (in their order) with the frames by episode time, frames first
at equal times, gives after each tick the snapshot the live console showed.
Stored frame times are rounded to microseconds, so a frame sorts as if it
came ``FRAME_LEAD_S`` earlier: it stays before the events of its tick.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from typing import Any

from app.engine import events as ev
from app.skeleton import SkeletonFrame
from app.snapshot.reducer import reduce
from app.snapshot.state import Snapshot, Tick

FRAME_LEAD_S = 1e-4  # [s] far above the storage's rounding (0.5 us), far below a tick (33 ms)


def stored_events(rows: Iterable[Any]) -> list[ev.EpisodeEvent]:
    """Engine events from stored rows (``StoredEvent`` or anything with kind and payload)."""
    out = []
    for r in rows:
        try:
            out.append(ev.event_from_payload(r.kind, r.payload))
        except KeyError:
            continue  # a kind this version does not know: replay shows the rest
    return out


def record_items(
    events: Sequence[ev.EpisodeEvent], frames: Sequence[SkeletonFrame]
) -> list[tuple[float, object]]:
    """(episode time, item) of an episode's events and frames, in the order the live run saw them."""
    start = next((e for e in events if isinstance(e, ev.EpisodeStarted)), None)
    t0 = 0.0 if start is None else start.clock_t0
    keyed: list[tuple[tuple[float, int, int], object]] = [
        ((-1.0, 0, 0) if e is start else (e.t, 1, i), e) for i, e in enumerate(events)
    ]
    keyed += [((f.t - t0 - FRAME_LEAD_S, 0, i), f) for i, f in enumerate(frames)]
    keyed.sort(key=lambda k: k[0])
    return [(k[0], item) for k, item in keyed]


def snapshots_at(items: Sequence[tuple[float, object]], times: Iterable[float]) -> Iterator[Snapshot]:
    """The snapshot at each of ``times`` (episode time [s], increasing): items up to t, then Tick(t)."""
    s, k = Snapshot(), 0
    for t in times:
        while k < len(items) and items[k][0] <= t:
            s = reduce(s, items[k][1])
            k += 1
        s = reduce(s, Tick(t))
        yield s


def final_snapshot(items: Sequence[tuple[float, object]]) -> Snapshot:
    """The snapshot after every item (at the last item's time)."""
    if not items:
        return Snapshot()
    return next(iter(snapshots_at(items, [items[-1][0]])))
