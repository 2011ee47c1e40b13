"""Hostile input to the frame readers: every message is a counted rejection, never a crash.

A Hypothesis fuzz over the parser, the validator and the whole per-frame pipeline (random
bytes, random JSON, deep nesting, huge numbers, NaN/Inf, wrong types), one bad timestamp
amid good frames, and the live sources under bursts and oversized messages.
"""

from __future__ import annotations

import asyncio
import json
import socket
import time

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from app.body.person import PersonModel, Placement
from app.skeleton import JOINT_NAMES
from app.vision.analyze import analyze
from app.vision.camera import load_camera
from app.vision.frames import REASONS, FrameRejected, FrameValidator
from app.vision.pipeline import VisionPipeline
from app.vision.sources import MAX_MESSAGE_BYTES, UdpSource, WebSocketSource
from tests.support.frames import wire_frame

CAMERA = load_camera()
CAM = CAMERA.to_camera_points(PersonModel(1.75).skeleton(Placement(2.0, 0.0, 0.0)))  # a person 2 m away
DEEP = "[" * 100_000 + "]" * 100_000


def _good(t: float) -> dict:
    return wire_frame(CAM, t)


def _frames(n: int, t0: float = 0.0) -> list[dict]:
    return [_good(t0 + k / 30) for k in range(n)]


def _counted(p: VisionPipeline) -> int:
    return p.accepted + sum(p.rejected.values())


# --------------------------------------------------------------------------- nesting, huge numbers
@pytest.mark.parametrize(
    "raw",
    [
        DEEP,
        DEEP.encode(),
        '{"t": ' + "[" * 50_000 + "]" * 50_000 + "}",
        '{"t": 1' + "0" * 400 + ', "joints": {}}',
        '{"t": 1' + "0" * 5000 + "}",
        b"\xff\xfe\x00garbage",
    ],
)
def test_deep_nesting_and_huge_numbers_are_counted_rejections(raw):
    p = VisionPipeline(CAMERA)
    upd = p.process(raw)
    assert upd.frame is None and upd.rejected in REASONS
    assert p.process(_good(0.0)).frame is not None  # the consumer goes on
    assert _counted(p) == 2


def test_a_huge_integer_coordinate_is_rejected_not_raised():
    obj = _good(0.0)
    obj["joints"]["head"] = [10**400, 0, 1]
    p = VisionPipeline(CAMERA)
    assert p.process(obj).rejected == "non_finite"
    obj["joints"]["head"] = [0.0, 0.0, float("nan")]
    assert p.process(json.dumps(obj)).rejected == "non_finite"


def test_vision_analyze_of_a_file_with_a_deeply_nested_line_reports_the_rest(tmp_path):
    path = tmp_path / "rec.jsonl"
    lines = [json.dumps(f) for f in _frames(30)]
    lines.insert(10, DEEP)
    path.write_text("\n".join(lines) + "\n")
    report = analyze(str(path))
    assert report["frames"] == 30 and report["rejected"] == {"not_json": 1}


# --------------------------------------------------------------------------- one bad timestamp
def test_one_frame_jumping_1000_s_ahead_does_not_discard_the_rest(tmp_path):
    frames = _frames(101)
    frames[50] = _good(1000.0 + 50 / 30)
    path = tmp_path / "rec.jsonl"
    path.write_text("\n".join(json.dumps(f) for f in frames) + "\n")
    report = analyze(str(path))
    assert report["frames"] == 100 and report["rejected"] == {"time_jump": 1}
    assert report["duration_s"] == pytest.approx(100 / 30, abs=1e-3)


def test_a_bad_first_timestamp_does_not_become_the_reference():
    v = FrameValidator()
    v.validate(_good(1e6))
    out = []
    for f in _frames(30):
        try:
            out.append(v.validate(f).t)
        except FrameRejected as e:
            assert e.reason == "time_not_increasing"
    assert len(out) == 28 and v.reanchored == 1  # two frames to believe the stream's own clock


def test_a_real_gap_in_the_stream_costs_two_frames_and_the_pipeline_goes_on():
    p = VisionPipeline(CAMERA)
    for f in _frames(30) + _frames(60, t0=60.0):
        p.process(f)
    assert p.stats == {"accepted": 88, "rejected": {"time_jump": 2}, "reanchored": 1}
    assert p.frame.t == pytest.approx(60.0 + 59 / 30)


def test_late_and_repeated_frames_never_move_the_clock_back():
    v = FrameValidator()
    v.validate(_good(10.0))
    for t in (9.9, 9.93, 9.96, 10.0, 9.5):  # late within the jump limit: never a new clock
        with pytest.raises(FrameRejected, match="time_not_increasing"):
            v.validate(_good(t))
    assert v.validate(_good(10.03)).t == 10.03 and v.reanchored == 0


# --------------------------------------------------------------------------- Hypothesis fuzz
_json = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**400), max_value=10**400)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=8),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=6), kids, max_size=4),
    max_leaves=20,
)
_field = st.sampled_from(["t", "frame", "units", "joints", "confidence", "joint_set"])


@st.composite
def _mutated(draw) -> dict:
    """A good frame with a field, a joint or a coordinate replaced by anything."""
    obj = _good(draw(st.floats(0, 100)))
    obj["confidence"] = {n: 1.0 for n in JOINT_NAMES}
    where = draw(st.sampled_from(["field", "joint", "coordinate", "confidence"]))
    name = draw(st.sampled_from(JOINT_NAMES))
    value = draw(_json)
    if where == "field":
        obj[draw(_field)] = value
    elif where == "joint":
        obj["joints"][name] = value
    elif where == "coordinate":
        obj["joints"][name][draw(st.integers(0, 2))] = value
    else:
        obj["confidence"][name] = value
    return obj


def _nested(depth: int, kind: str) -> str:
    open_, close = ("[", "]") if kind == "list" else ('{"a":', "}")
    return open_ * depth + "0" + close * depth


_messages = st.one_of(
    st.binary(max_size=200),
    st.text(max_size=200),
    _json,
    _json.map(lambda v: json.dumps(v, allow_nan=True)),
    _mutated(),
    _mutated().map(lambda v: json.dumps(v, allow_nan=True)),
    _mutated().map(lambda v: json.dumps(v, allow_nan=True).encode()),
    st.builds(_nested, st.integers(1, 200_000), st.sampled_from(["list", "dict"])),
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.lists(_messages, min_size=1, max_size=8))
@example([_good(-5.0)])  # accepted at a negative time: the good frame after it comes 1/30 s later
def test_fuzz_the_pipeline_keeps_running_and_counts_every_message(messages):
    p = VisionPipeline(CAMERA)
    t: float | None = None  # the latest time the validator accepted (negative times too)
    for i, m in enumerate(messages):
        upd = p.process(m)
        assert (upd.frame is None) == (upd.rejected is not None)
        if upd.rejected is not None:
            assert upd.rejected in REASONS and upd.detail
        else:
            assert np.all(np.isfinite(upd.frame.joints)) and np.isfinite(upd.frame.t)
        assert _counted(p) == i + 1
        if p.validator.last_t is not None:
            t = p.validator.last_t if t is None else max(t, p.validator.last_t)
    t_next = (0.0 if t is None else t) + 1 / 30
    if abs(t_next) < 1e9:  # (beyond, 1/30 s is below a float's resolution)
        good = p.process(_good(t_next))  # a good frame after all that is still accepted
        assert good.frame is not None, good.detail


# --------------------------------------------------------------------------- live sources
def _send_udp(port: int, msgs: list[bytes]) -> None:
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for m in msgs:
            tx.sendto(m, ("127.0.0.1", port))
    finally:
        tx.close()


def _wait(cond, timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not cond() and time.monotonic() < deadline:
        time.sleep(0.01)


def test_a_burst_keeps_the_newest_frames_and_counts_the_dropped_oldest():
    frames = _frames(60)
    with UdpSource(port=0, max_queue=10) as source:
        _send_udp(source.port, [json.dumps(f).encode() for f in frames])
        _wait(lambda: source.received == 60)
        items = source.poll()
        assert source.dropped == 50 and source.stats["dropped"] == 50
    ts = [json.loads(i.raw)["t"] for i in items]
    assert ts == [f["t"] for f in frames[-10:]]  # the newest, in order


def test_an_oversized_websocket_message_is_counted_and_the_connection_keeps_serving():
    from websockets.asyncio.client import connect

    frames = [json.dumps(f) for f in _frames(6)]
    huge = json.dumps({"t": 0.1, "pad": "x" * (MAX_MESSAGE_BYTES + 10)})

    async def send(port: int) -> None:
        async with connect(f"ws://127.0.0.1:{port}", max_size=None) as ws:
            for m in [*frames[:3], huge, *frames[3:]]:
                await ws.send(m)
            await ws.ping()  # the connection is still open after the oversized message

    with WebSocketSource(port=0) as source:
        asyncio.run(send(source.port))
        _wait(lambda: source.received == 7)
        items = source.poll()
        assert source.stats == {"received": 7, "dropped": 0, "oversized": 1, "errors": 0, "queued": 0}
    p = VisionPipeline(CAMERA)
    for item in items:
        p.process(item.raw)
    assert p.accepted == 6
