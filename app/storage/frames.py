"""Recorded skeleton frames, compact and chunked (encoding ``frm1``).

A chunk holds up to a few hundred consecutive frames of one episode. Each is
stored losslessly to the precision a tracker has: times as integer
microseconds, joints as integer millimetres (int16, +-32.7 m), confidences as
1/255 steps (uint8). Every series is delta-coded along time (modulo 2^16 or
2^8, which is exact) and the whole chunk zlib-compressed: a still or slowly
moving person costs about one byte per joint coordinate. Ten minutes at
30 Hz take well under 2 MB. Non-finite coordinates are kept as NaN.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from sqlalchemy.exc import SQLAlchemyError
from sqlmodel import Session, col, select

from app.errors import InvalidInputError, StorageError, check_name
from app.skeleton import FRAME_NAMES, N_JOINTS, SkeletonFrame
from app.storage.batch import BatchWriter
from app.storage.db import error_reason, safe_url
from app.storage.models import FrameChunk

ENCODING = "frm1"
_HEADER = struct.Struct("<4sId")  # magic, n frames, t0 [s]
_MISSING = np.int16(-32768)  # a non-finite coordinate
CHUNK_FRAMES = 300  # 10 s at 30 Hz


def encode_frames(frames: Sequence[SkeletonFrame]) -> bytes:
    """One chunk's bytes for frames of a single ``frame`` (camera or world), in time order."""
    if not frames:
        raise InvalidInputError("a frame chunk needs at least one frame")
    if len({f.frame for f in frames}) != 1:
        raise InvalidInputError("a frame chunk holds frames of one coordinate frame only")
    n = len(frames)
    t0 = frames[0].t
    us = np.round((np.array([f.t for f in frames]) - t0) * 1e6)
    if np.any(np.diff(us) < 0) or us[-1] >= 2**32:
        raise InvalidInputError("frames of a chunk must be in time order and span less than an hour")
    joints = np.stack([f.joints for f in frames]).reshape(n, N_JOINTS * 3)  # (n, 45) [m]
    mm = np.where(np.isfinite(joints), np.clip(np.round(joints * 1000.0), -32767, 32767), _MISSING)
    conf = np.round(np.clip(np.stack([f.confidence for f in frames]), 0.0, 1.0) * 255.0)
    body = b"".join(
        (
            _delta(us.astype(np.uint32)).tobytes(),
            _delta(mm.astype(np.int16).T.view(np.uint16)).tobytes(),  # time-contiguous per coordinate
            _delta(conf.astype(np.uint8).T).tobytes(),
        )
    )
    return _HEADER.pack(ENCODING.encode(), n, t0) + zlib.compress(body, 6)


def decode_frames(data: bytes, frame: str = "world") -> list[SkeletonFrame]:
    """The frames of one chunk (inverse of :func:`encode_frames`)."""
    t, joints, c = decode_arrays(data)
    name = check_name("frame of a chunk", frame, FRAME_NAMES)
    return [SkeletonFrame(float(t[i]), joints[i], name, c[i]) for i in range(len(t))]


def decode_arrays(data: bytes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One chunk as arrays: times (n,) [s], joints (n, 15, 3) [m] (NaN where lost), confidences (n, 15)."""
    try:
        magic, n, t0 = _HEADER.unpack_from(data)
        if magic != ENCODING.encode():
            raise InvalidInputError(f"unknown encoding {magic!r}")
        body = zlib.decompress(data[_HEADER.size :])
        us = _undelta(np.frombuffer(body, np.uint32, n, 0))
        off = 4 * n
        mm = _undelta(np.frombuffer(body, np.uint16, n * N_JOINTS * 3, off).reshape(N_JOINTS * 3, n))
        off += 2 * n * N_JOINTS * 3
        conf = _undelta(np.frombuffer(body, np.uint8, n * N_JOINTS, off).reshape(N_JOINTS, n))
    except (ValueError, struct.error, zlib.error) as e:
        raise StorageError(f"a recorded frame chunk is damaged: {e}") from None
    mm = mm.view(np.int16).T.astype(float)
    joints = np.where(mm == _MISSING, np.nan, mm / 1000.0).reshape(n, N_JOINTS, 3)
    t = t0 + us.astype(float) / 1e6
    return t, joints, conf.T.astype(float) / 255.0


def _delta(a: np.ndarray) -> np.ndarray:
    """Differences along the last axis, modulo the dtype's range (exact with :func:`_undelta`)."""
    out = a.copy()
    out[..., 1:] = a[..., 1:] - a[..., :-1]  # unsigned arithmetic wraps
    return out


def _undelta(d: np.ndarray) -> np.ndarray:
    return np.cumsum(d, axis=-1, dtype=d.dtype)


class FrameRecorder(BatchWriter[SkeletonFrame]):
    """Buffers an episode's frames and writes a chunk every ``chunk_frames`` (and on flush).

    ``session_factory`` makes a short-lived Session per write (e.g.
    ``lambda: Session(engine)``), so a recorder can live as long as an episode.
    Database failures: see :class:`~app.storage.batch.BatchWriter` (about 30
    minutes at 30 Hz wait in the backlog).
    """

    def __init__(
        self,
        session_factory: Callable[[], Session],
        episode_id: int,
        chunk_frames: int = CHUNK_FRAMES,
        on_error: Callable[[StorageError], None] | None = None,
        max_age_s: float | None = None,
    ):
        super().__init__(chunk_frames, on_error, max_backlog=60_000, max_age_s=max_age_s)
        self.session_factory = session_factory
        self.episode_id = episode_id
        self._seq = 0
        self.frames_written = 0
        self.bytes_written = 0

    def add(self, frame: SkeletonFrame) -> None:
        if self._buffer and frame.frame != self._buffer[-1].frame:
            self.flush()  # a chunk holds one coordinate frame
        self._push(frame)

    def _write(self, batch: list[SkeletonFrame]) -> int:
        kinds = [f.frame for f in batch]
        n = kinds.index("camera" if kinds[0] == "world" else "world") if len(set(kinds)) > 1 else len(batch)
        frames = batch[:n]  # one coordinate frame per chunk (batches mix only after an outage)
        data = encode_frames(frames)
        chunk = FrameChunk(
            episode_id=self.episode_id,
            seq=self._seq,
            t0=frames[0].t,
            t1=frames[-1].t,
            n_frames=len(frames),
            frame=frames[0].frame,
            encoding=ENCODING,
            data=data,
        )
        with self.session_factory() as session:
            session.add(chunk)
            try:
                session.commit()
            except SQLAlchemyError as e:
                session.rollback()
                url = safe_url(session.get_bind().engine.url)
                raise StorageError(f"recording frames failed on {url}: {error_reason(e)}") from None
        self._seq += 1
        self.frames_written += len(frames)
        self.bytes_written += len(data)
        return n


def read_frames(
    session: Session, episode_id: int, t0: float | None = None, t1: float | None = None
) -> list[SkeletonFrame]:
    """An episode's recorded frames in time order, optionally only those in [t0, t1] [s]."""
    q = select(FrameChunk).where(FrameChunk.episode_id == episode_id)
    if t0 is not None:
        q = q.where(FrameChunk.t1 >= t0)
    if t1 is not None:
        q = q.where(FrameChunk.t0 <= t1)
    frames: list[SkeletonFrame] = []
    for chunk in session.exec(q.order_by(col(FrameChunk.seq))):
        frames += decode_frames(chunk.data, chunk.frame)
    lo = -np.inf if t0 is None else t0
    hi = np.inf if t1 is None else t1
    return [f for f in frames if lo <= f.t <= hi]


@dataclass(frozen=True)
class ChunkInfo:
    """Where a stored chunk sits in time, without its bytes (for seeking)."""

    seq: int
    t0: float
    """[s] first frame's time."""
    t1: float
    """[s] last frame's time."""
    n_frames: int
    frame: str


def frame_index(session: Session, episode_id: int) -> list[ChunkInfo]:
    """The episode's chunks in order, read without their data."""
    q = (
        select(  # type: ignore[call-overload]  # sqlmodel types select() for up to 4 columns
            FrameChunk.seq, FrameChunk.t0, FrameChunk.t1, FrameChunk.n_frames, FrameChunk.frame
        )
        .where(FrameChunk.episode_id == episode_id)
        .order_by(col(FrameChunk.seq))
    )
    return [ChunkInfo(int(s), float(a), float(b), int(n), str(f)) for s, a, b, n, f in session.exec(q)]


def read_chunk(session: Session, episode_id: int, seq: int) -> list[SkeletonFrame]:
    """The frames of one chunk (``seq`` from :func:`frame_index`)."""
    row = session.exec(
        select(FrameChunk.data, FrameChunk.frame).where(
            FrameChunk.episode_id == episode_id, FrameChunk.seq == seq
        )
    ).first()
    if row is None:
        raise InvalidInputError(f"episode {episode_id} has no frame chunk {seq}")
    return decode_frames(row[0], row[1])
