"""Test helper: one therapist's process editing a constraint in lock step with another
(tests/workspace/test_concurrency.py). Importable by spawned processes."""

from __future__ import annotations

from app.auth.policy import Principal
from app.auth.service import AuthService
from app.learning.constraints import ConstraintChange
from app.storage import ConstraintConflictError, create_engine_for, save_constraint_changes
from app.workspace.service import Workspace


def edit_in_rounds(url: str, name: str, offset: float, rounds: int, barrier, results) -> None:
    """Each round: read the constraint, wait for the other process, both edit it from the same
    version, count a stop as the learner does, wait again. Puts (round, outcome, bound, version)."""
    engine = create_engine_for(url)
    ws = Workspace(engine, AuthService(engine))
    me = Principal(name, "therapist", f"{name}-process")
    out = []
    for r in range(rounds):
        seen = ws.constraints(me, "ann")[0].constraint
        barrier.wait(timeout=60)
        try:
            c = ws.set_bound(me, seen.uid, seen.version, 90.0 + r + offset, f"{name}, round {r}")
            out.append((r, "won", c.bound, c.version))
        except ConstraintConflictError as e:
            out.append((r, "refused", e.current.bound, e.current.version))
        with ws._session() as s:  # the learner's counting of a stop, from the same stale read
            save_constraint_changes(
                s, "ann", [ConstraintChange("confidence_changed", seen, seen.replace(ns=seen.ns + 1), "stop")]
            )
        barrier.wait(timeout=60)
    results.put((name, out))
    engine.dispose()
