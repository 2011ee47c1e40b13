"""One episode as a self-contained JSON document, and back into a database.

The document (``format: "dressing-episode"``, ``version: 1``) holds the
episode row, its user's record, the user's constraints at the episode's start
and end (as the audit trail has them), every event and every recorded frame.
Importing it into another database gives an equal episode: the same row
values, events, frames (to the stored millimetre) and constraints; the
user is matched by name, or created from the record. The target's own
constraints are never touched: the imported constraints travel in the
episode's ``info["imported"]``, where a later export finds them again.

A file that is not such a document is rejected with a message naming the
field that is wrong and what would be valid; nothing is written then.
"""

from __future__ import annotations

import json
import math
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
from sqlmodel import Session, col, select

from app.engine.events import EVENT_TYPES
from app.errors import ConfigError, InvalidInputError
from app.skeleton import N_JOINTS, SkeletonFrame
from app.storage.episodes import SOURCES, _json_ready, get_episode, read_events
from app.storage.frames import CHUNK_FRAMES, ENCODING, encode_frames, read_frames
from app.storage.models import (
    EVENTS,
    ConstraintEdit,
    ConstraintRow,
    EpisodeRow,
    FrameChunk,
    User,
    row_id,
)
from app.storage.repository import find_user, storage_op

FORMAT, VERSION = "dressing-episode", 1
IMPORTED = "imported"  # key of info that carries an imported episode's constraints


# ------------------------------------------------------------------ export
@storage_op("exporting an episode")
def export_episode(session: Session, episode_id: int) -> dict[str, Any]:
    """The episode as a JSON-ready document."""
    ep = get_episode(session, episode_id)
    user = session.get(User, ep.user_id)
    assert user is not None
    info = dict(ep.info)
    imported = info.pop(IMPORTED, None)
    if imported is not None:
        c0, c1 = imported["constraints_start"], imported["constraints_end"]
    else:
        c0, c1 = constraints_at_start_and_end(session, ep)
    return {
        "format": FORMAT,
        "version": VERSION,
        "episode": {
            "id": ep.id,
            "task": ep.task,
            "policy": ep.policy,
            "seed": ep.seed,
            "simulated": ep.simulated,
            "source": ep.source,
            "started": _iso(ep.started),
            "finished": _iso(ep.finished),
            "outcome": ep.outcome,
            "n_requests": ep.n_requests,
            "duration_s": ep.duration_s,
            "info": info,
        },
        "user": {"name": user.name, "height_m": user.height_m, "seated": user.seated, "notes": user.notes},
        "constraints_start": c0,
        "constraints_end": c1,
        "events": [
            {"seq": e.seq, "t": e.t, "kind": e.kind, "payload": e.payload}
            for e in read_events(session, episode_id)
        ],
        "frames": [_frame_json(f) for f in read_frames(session, episode_id)],
    }


def write_json(doc: dict[str, Any], path: str | Path) -> None:
    try:
        Path(path).write_text(json.dumps(doc, separators=(",", ":"), allow_nan=False))
    except OSError as e:
        raise InvalidInputError(f"cannot write {path}: {e.strerror}") from None


def constraints_at_start_and_end(
    session: Session, ep: EpisodeRow
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """The user's constraints (audit form) as they were at the start and at the end of ``ep``.

    Folded from the audit trail: the start is every edit up to ``started``; the end
    adds the edits up to ``finished`` and those the episode made itself (the learner
    stores them when the episode closes).
    """
    edits = list(
        session.exec(
            select(ConstraintEdit)
            .join(ConstraintRow, col(ConstraintRow.id) == col(ConstraintEdit.constraint_id))
            .where(ConstraintRow.user_id == ep.user_id)
            .order_by(col(ConstraintEdit.id))
        )
    )
    start = _utc(ep.started)
    own = [_utc(e.when) for e in edits if e.episode_id == ep.id]
    end = max([_utc(ep.finished) if ep.finished else start, *own])
    return _fold(edits, start), _fold(edits, end)


def _fold(edits: list[ConstraintEdit], until: datetime) -> list[dict[str, Any]]:
    state: dict[int, dict[str, Any] | None] = {}
    for e in edits:
        if _utc(e.when) <= until:
            state[e.constraint_id] = e.after
    return [c for _, c in sorted(state.items()) if c is not None]


def _frame_json(f: SkeletonFrame) -> dict[str, Any]:
    joints = [[None if not math.isfinite(v) else round(float(v), 4) for v in row] for row in f.joints]
    return {
        "t": f.t,
        "frame": f.frame,
        "joints": joints,
        "confidence": [round(float(c), 5) for c in f.confidence],
    }


def _iso(d: datetime | None) -> str | None:
    return None if d is None else _utc(d).isoformat()


def _utc(d: datetime) -> datetime:
    return d.replace(tzinfo=UTC) if d.tzinfo is None else d.astimezone(UTC)


# ------------------------------------------------------------------ import
def read_json(path: str | Path) -> dict[str, Any]:
    """The document in ``path``; ConfigError for a missing, unreadable or non-JSON file."""
    f = str(path)
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise ConfigError(f, None, f"cannot read the file: {e.strerror}") from None
    except UnicodeDecodeError:
        raise ConfigError(f, None, "not a text file", f"a {FORMAT} JSON export") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as e:
        raise ConfigError(f, None, f"not JSON ({e.msg} at line {e.lineno})", f"a {FORMAT} export") from None
    except (ValueError, RecursionError) as e:  # a number of thousands of digits; nested too deep
        raise ConfigError(f, None, f"not readable JSON ({str(e)[:80]})", f"a {FORMAT} export") from None
    check_document(doc, f)
    checked: dict[str, Any] = doc  # an object with every field checked
    return checked


def check_document(doc: Any, file: str = "episode") -> None:
    """Raise ConfigError naming the first field of ``doc`` that is not a valid export."""
    c = _Checker(file)
    c.dict_(doc, None)
    if doc.get("format") != FORMAT:
        c.fail("format", f"is {doc.get('format')!r}", repr(FORMAT))
    if doc.get("version") != VERSION:
        c.fail("version", f"is {doc.get('version')!r}", str(VERSION))
    ep = c.dict_(doc.get("episode"), "episode")
    for k in ("task", "policy"):
        c.text(ep.get(k), f"episode.{k}")
    c.int_(ep.get("seed"), "episode.seed")
    c.int_(ep.get("n_requests"), "episode.n_requests", lo=0)
    c.bool_(ep.get("simulated"), "episode.simulated")
    if ep.get("source") not in SOURCES:
        c.fail("episode.source", f"is {ep.get('source')!r}", ", ".join(SOURCES))
    c.when(ep.get("started"), "episode.started")
    if ep.get("finished") is not None:
        c.when(ep["finished"], "episode.finished")
    if ep.get("outcome") is not None:
        c.text(ep["outcome"], "episode.outcome")
    if ep.get("duration_s") is not None:
        c.number(ep["duration_s"], "episode.duration_s")
    c.dict_(ep.get("info"), "episode.info")
    user = c.dict_(doc.get("user"), "user")
    c.text(user.get("name"), "user.name")
    if user.get("height_m") is not None:
        c.number(user["height_m"], "user.height_m")
    c.bool_(user.get("seated"), "user.seated")
    if not isinstance(user.get("notes"), str):
        c.fail("user.notes", "must be text")
    for k in ("constraints_start", "constraints_end"):
        for i, x in enumerate(c.list_(doc.get(k), k)):
            c.dict_(x, f"{k}[{i}]")
    last = -math.inf
    for i, e in enumerate(c.list_(doc.get("events"), "events")):
        where = f"events[{i}]"
        c.dict_(e, where)
        seq = c.int_(e.get("seq"), f"{where}.seq")
        if seq <= last:
            c.fail(f"{where}.seq", f"{seq} does not follow {last}", "increasing numbers")
        last = seq
        c.number(e.get("t"), f"{where}.t")
        if e.get("kind") not in EVENT_TYPES:
            c.fail(f"{where}.kind", f"is {e.get('kind')!r}", ", ".join(EVENT_TYPES))
        c.dict_(e.get("payload"), f"{where}.payload")
    for i, f in enumerate(c.list_(doc.get("frames"), "frames")):
        c.frame(f, i)


class _Checker:
    def __init__(self, file: str):
        self.file = file

    def fail(self, field: str | None, problem: str, valid: str | None = None) -> NoReturn:
        raise ConfigError(self.file, field, problem, valid)

    def dict_(self, v: Any, field: str | None) -> dict[str, Any]:
        if not isinstance(v, dict):
            self.fail(field, f"must be an object; got {type(v).__name__}", f"a {FORMAT} export")
        return v

    def list_(self, v: Any, field: str) -> list[Any]:
        if not isinstance(v, list):
            self.fail(field, f"must be a list; got {type(v).__name__}")
        return v

    def text(self, v: Any, field: str) -> None:
        if not isinstance(v, str) or not v:
            self.fail(field, f"must be non-empty text; got {v!r:.40}")

    def int_(self, v: Any, field: str, lo: int | None = None) -> int:
        if isinstance(v, bool) or not isinstance(v, int) or (lo is not None and v < lo):
            self.fail(field, f"must be an integer{'' if lo is None else f' >= {lo}'}; got {v!r:.40}")
        return v

    def bool_(self, v: Any, field: str) -> None:
        if not isinstance(v, bool):
            self.fail(field, f"must be true or false; got {v!r:.40}")

    def number(self, v: Any, field: str) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            self.fail(field, f"must be a finite number; got {v!r:.40}")
        return float(v)

    def when(self, v: Any, field: str) -> None:
        try:
            datetime.fromisoformat(v)
        except (TypeError, ValueError):
            self.fail(field, f"must be an ISO date and time; got {v!r:.40}", "e.g. 2026-12-16T17:20:00+00:00")

    def frame(self, f: Any, i: int) -> None:
        where = f"frames[{i}]"
        self.dict_(f, where)
        self.number(f.get("t"), f"{where}.t")
        if f.get("frame") not in ("camera", "world"):
            self.fail(f"{where}.frame", f"is {f.get('frame')!r}", "camera, world")
        j = f.get("joints")
        if not (
            isinstance(j, list) and len(j) == N_JOINTS and all(isinstance(r, list) and len(r) == 3 for r in j)
        ):
            self.fail(f"{where}.joints", "must be 15 [x, y, z] rows in metres (null for a lost coordinate)")
        if any(
            v is not None and (isinstance(v, bool) or not isinstance(v, int | float)) for r in j for v in r
        ):
            self.fail(f"{where}.joints", "holds something that is not a number or null")
        conf = f.get("confidence")
        ok = isinstance(conf, list) and len(conf) == N_JOINTS
        if not ok or any(
            isinstance(v, bool) or not isinstance(v, int | float) or not 0 <= v <= 1 for v in conf
        ):
            self.fail(f"{where}.confidence", "must be 15 numbers in [0, 1]")


@storage_op("importing an episode")
def import_episode(session: Session, doc: dict[str, Any], file: str = "episode") -> int:
    """Store a checked document as a new episode (one transaction); returns its id."""
    check_document(doc, file)
    ep, u = doc["episode"], doc["user"]
    user = find_user(session, u["name"])
    if user is None:
        if u.get("height_m") is not None and not 0.5 <= u["height_m"] <= 2.5:
            raise ConfigError(file, "user.height_m", f"{u['height_m']} is out of range", "0.5 to 2.5 m")
        user = User(name=u["name"], height_m=u.get("height_m"), seated=u["seated"], notes=u["notes"])
        session.add(user)
        session.flush()
    info = dict(ep["info"])
    info[IMPORTED] = {
        "from_id": ep.get("id"),
        "constraints_start": doc["constraints_start"],
        "constraints_end": doc["constraints_end"],
    }
    row = EpisodeRow(
        user_id=row_id(user),
        task=ep["task"],
        policy=ep["policy"],
        seed=ep["seed"],
        simulated=ep["simulated"],
        source=ep["source"],
        started=_utc(datetime.fromisoformat(ep["started"])),
        finished=None if ep["finished"] is None else _utc(datetime.fromisoformat(ep["finished"])),
        outcome=ep["outcome"],
        n_requests=ep["n_requests"],
        duration_s=ep["duration_s"],
        info=_json_ready(info, "episode info"),
    )
    session.add(row)
    session.flush()
    eid = row_id(row)
    events = [
        {"episode_id": eid, "seq": e["seq"], "t": float(e["t"]), "kind": e["kind"], "payload": e["payload"]}
        for e in doc["events"]
    ]
    if events:
        session.connection().execute(EVENTS.insert(), events)
    for k, chunk in enumerate(_chunks([_frame_value(f, i, file) for i, f in enumerate(doc["frames"])])):
        session.add(
            FrameChunk(
                episode_id=eid,
                seq=k,
                t0=chunk[0].t,
                t1=chunk[-1].t,
                n_frames=len(chunk),
                frame=chunk[0].frame,
                encoding=ENCODING,
                data=encode_frames(chunk),
            )
        )
    session.commit()
    return eid


def _frame_value(f: dict[str, Any], i: int, file: str) -> SkeletonFrame:
    j = np.array([[np.nan if v is None else v for v in r] for r in f["joints"]], dtype=float)
    try:
        return SkeletonFrame(float(f["t"]), j, f["frame"], np.array(f["confidence"], dtype=float))
    except InvalidInputError as e:
        raise ConfigError(file, f"frames[{i}]", str(e)) from None


def _chunks(frames: list[SkeletonFrame]) -> list[list[SkeletonFrame]]:
    """Runs of at most CHUNK_FRAMES frames of one coordinate frame, as the recorder writes them."""
    out: list[list[SkeletonFrame]] = []
    for f in frames:
        if out and out[-1][-1].frame == f.frame and len(out[-1]) < CHUNK_FRAMES:
            if f.t < out[-1][-1].t:
                raise InvalidInputError(
                    f"frames go back in time at t = {f.t:.3f} s (they must be in time order)"
                )
            out[-1].append(f)
        else:
            out.append([f])
    return out
