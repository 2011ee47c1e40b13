"""Recorded skeleton frames: lossless to tracker precision, small, chunked, read back by time."""

from __future__ import annotations

import numpy as np
import pytest
from sqlmodel import Session

from app.body.person import PersonModel, Placement
from app.errors import InvalidInputError, StorageError
from app.skeleton import SkeletonFrame
from app.storage import (
    FrameRecorder,
    create_engine_for,
    create_user,
    decode_frames,
    encode_frames,
    memory_engine,
    read_frames,
    start_episode,
)


def recording(seconds: float, hz: float = 30.0, seed: int = 0) -> list[SkeletonFrame]:
    """A standing person swaying slowly, with 3 mm of tracker noise."""
    rng = np.random.default_rng(seed)
    base = PersonModel(1.7).skeleton(Placement(0.9, 0.0))
    frames = []
    for i in range(int(seconds * hz)):
        t = 100.0 + i / hz
        sway = np.array([0.05 * np.sin(0.3 * t), 0.03 * np.sin(0.2 * t), 0.0])
        joints = base + sway + rng.normal(0.0, 0.003, base.shape)
        conf = np.clip(1.0 - rng.random(15) * 0.1, 0, 1)
        frames.append(SkeletonFrame(t, joints, "world", conf))
    return frames


def test_round_trip_is_exact_to_a_millimetre_and_a_microsecond():
    frames = recording(3.0)
    back = decode_frames(encode_frames(frames))
    assert len(back) == len(frames)
    for a, b in zip(frames, back, strict=True):
        assert abs(a.t - b.t) < 1e-6
        assert np.max(np.abs(a.joints - b.joints)) <= 0.0005 + 1e-12
        assert np.max(np.abs(a.confidence - b.confidence)) <= 0.5 / 255 + 1e-12
        assert b.frame == "world"


def test_missing_coordinates_and_camera_frames_survive():
    f = recording(0.1)[0]
    j = f.joints.copy()
    j[4] = np.nan
    (back,) = decode_frames(encode_frames([SkeletonFrame(f.t, j, "camera", f.confidence)]), "camera")
    assert np.all(np.isnan(back.joints[4])) and np.all(np.isfinite(back.joints[5]))
    assert back.frame == "camera"


def test_ten_minutes_at_30_hz_stays_under_2_mb():
    frames = recording(600.0)
    size = sum(len(encode_frames(frames[i : i + 300])) for i in range(0, len(frames), 300))
    assert size < 2_000_000
    raw = len(frames) * (15 * 3 * 8 + 15 * 8 + 8)
    assert size < raw / 8  # float64 would be 8 times larger at least


def test_recorder_writes_chunks_and_reads_back_a_time_window():
    engine = memory_engine()
    with Session(engine) as s:
        ep = start_episode(s, create_user(s, "ann"), "hat", "paper")
    rec = FrameRecorder(lambda: Session(engine), ep.id, chunk_frames=30)
    frames = recording(4.0)  # 120 frames -> 4 chunks
    for f in frames[:100]:
        rec.add(f)
    with Session(engine) as s:
        assert len(read_frames(s, ep.id)) == 90  # the last 10 are still buffered
    for f in frames[100:]:
        rec.add(f)
    rec.close()
    assert rec.frames_written == 120 and rec.bytes_written > 0
    with Session(engine) as s:
        everything = read_frames(s, ep.id)
        window = read_frames(s, ep.id, t0=101.0, t1=102.0)
    np.testing.assert_allclose([f.t for f in everything], [f.t for f in frames], atol=2e-6)
    assert len(window) == 31 and all(101.0 <= f.t <= 102.0 for f in window)


def test_bad_chunks_and_frames_give_clear_errors():
    with pytest.raises(InvalidInputError, match="at least one"):
        encode_frames([])
    frames = recording(0.2)
    with pytest.raises(InvalidInputError, match="time order"):
        encode_frames(frames[::-1])
    mixed = [frames[0], SkeletonFrame(frames[1].t, frames[1].joints, "camera")]
    with pytest.raises(InvalidInputError, match="one coordinate frame"):
        encode_frames(mixed)
    data = encode_frames(frames)
    with pytest.raises(StorageError, match="damaged"):
        decode_frames(data[:20] + b"garbage")
    with pytest.raises(StorageError, match="damaged"):
        decode_frames(b"XXXX" + data[4:])


def test_recorder_keeps_frames_through_a_database_outage():
    engine = memory_engine()
    with Session(engine) as s:
        eid = start_episode(s, create_user(s, "ann"), "hat", "paper").id
    down = create_engine_for("postgresql+psycopg2://u:pw@127.0.0.1:1/none")
    target = {"engine": down}
    errors = []
    rec = FrameRecorder(lambda: Session(target["engine"]), eid, chunk_frames=10, on_error=errors.append)
    frames = recording(1.0)
    for f in frames[:25]:
        rec.add(f)
    assert rec.pending == 25 and errors and "recording frames failed" in str(errors[0])
    target["engine"] = engine
    for f in frames[25:]:
        rec.add(f)
    rec.close()
    with Session(engine) as s:
        back = [f.t for f in read_frames(s, eid)]
    np.testing.assert_allclose(back, [f.t for f in frames], atol=2e-6)
    assert rec.dropped == 0
