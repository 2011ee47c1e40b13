"""One snapshot stream for live and replay: a frozen Snapshot and a pure reducer (no viser)."""

from app.snapshot.record import final_snapshot, record_items, snapshots_at, stored_events
from app.snapshot.reducer import reduce, reduce_all
from app.snapshot.state import ARMS, ArmMotion, PlannedPath, Snapshot, Tick

__all__ = [
    "ARMS",
    "ArmMotion",
    "PlannedPath",
    "Snapshot",
    "Tick",
    "final_snapshot",
    "record_items",
    "reduce",
    "reduce_all",
    "snapshots_at",
    "stored_events",
]
