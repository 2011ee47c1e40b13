"""Skeleton sources: files, live UDP and WebSocket on loopback, recording; bad input counted."""

from __future__ import annotations

import asyncio
import json
import socket
import time

import numpy as np
import pytest

from app.body.person import PersonModel, Placement
from app.errors import InvalidInputError
from app.vision.camera import load_camera
from app.vision.frames import FrameValidator
from app.vision.pipeline import VisionPipeline
from app.vision.sources import FileSource, Received, Recorder, UdpSource, WebSocketSource, format_of
from tests.support.frames import wire_frame

CAMERA = load_camera()


def _frames(n: int, t0: float = 0.0) -> list[dict]:
    cam = CAMERA.to_camera_points(PersonModel(1.75).skeleton(Placement(1.8, 0.0, 0.0)))
    return [wire_frame(cam, t0 + k / 30) for k in range(n)]


def _collect(source, want: int, timeout_s: float = 10.0) -> list[Received]:
    """Poll until ``want`` items arrived (or give up after timeout_s: the test then fails on the count)."""
    items: list[Received] = []
    deadline = time.monotonic() + timeout_s
    while len(items) < want and time.monotonic() < deadline:
        items += source.poll(0.05)
    return items


def test_jsonl_file_frames_and_bad_lines_reach_the_validator(tmp_path):
    path = tmp_path / "rec.jsonl"
    lines = [json.dumps(f) for f in _frames(5)]
    lines.insert(2, "{broken")
    lines.insert(4, "")
    path.write_text("\n".join(lines) + "\n")
    p = VisionPipeline(CAMERA)
    items = list(FileSource(path))
    assert len(items) == 6 and all(i.t_received is None for i in items)
    for item in items:
        p.process(item.raw)
    assert p.accepted == 5 and p.rejected == {"not_json": 1}


def test_realtime_playback_waits_for_the_recorded_times(tmp_path):
    path = tmp_path / "rec.jsonl"
    path.write_text("\n".join(json.dumps(f) for f in _frames(4, t0=7.0)) + "\n")
    now = [100.0]
    waits: list[float] = []

    def sleep(s: float) -> None:
        waits.append(s)
        now[0] += s

    items = list(FileSource(path, realtime=True, clock=lambda: now[0], sleep=sleep))
    assert waits == pytest.approx([1 / 30] * 3)
    assert [i.t_received for i in items] == pytest.approx([100.0 + k / 30 for k in range(4)])


def test_kinect2_csv_files_import_and_malformed_rows_are_rejected(tmp_path, kinect2_recording):
    real = list(FileSource(kinect2_recording("Ges01_wavehand")))
    assert len(real) == 154 and real[0].raw["t"] == 0.0
    assert real[-1].raw["t"] == pytest.approx(5.167, abs=0.01)
    p = VisionPipeline(CAMERA)
    for item in real:
        p.process(item.raw)
    assert p.accepted == 154
    lines = kinect2_recording("Ges01_wavehand").read_text().splitlines()[:3]
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join([lines[0], "1,2,three", lines[1], lines[2][:50]]) + "\n")
    q = VisionPipeline(CAMERA)
    for item in FileSource(bad):
        q.process(item.raw)
    assert q.accepted == 2 and q.rejected == {"bad_field": 2}


def test_file_formats_and_missing_files():
    assert format_of("a.csv") == "kinect2-csv" and format_of("a.jsonl") == "jsonl"
    assert format_of("a.txt", "kinect2-csv") == "kinect2-csv"
    with pytest.raises(InvalidInputError):
        format_of("a.csv", "bvh")
    with pytest.raises(InvalidInputError):
        FileSource("/nonexistent/frames.jsonl")


def _live_run(source, send) -> None:
    """Send 10 frames and 3 bad ones, stop, check counts and the watchdog, send again."""
    p = VisionPipeline(CAMERA)
    frames = _frames(20)
    send([json.dumps(f).encode() for f in frames[:10]] + [b"\xff\xfe", b"[1, 2]", b"{not json"])
    items = _collect(source, 13)
    assert len(items) == 13
    last = None
    for item in items:
        upd = p.process(item.raw, item.t_received)
        last = item.t_received if upd.body is not None else last
    assert p.accepted == 10 and p.rejected == {"not_json": 2, "bad_field": 1}
    # the frames stop: 100 ms later the watchdog reports the tracker lost (on the source's clock)
    assert p.tick(last + 0.05) == [] and p.tick(last + 0.15) == ["tracker_lost"]
    send([json.dumps(f).encode() for f in frames[10:]])
    events = []
    for item in _collect(source, 10):
        events += p.process(item.raw, item.t_received).tracker_events
    assert events == ["tracker_back"] and p.accepted == 20


def test_udp_source_on_loopback_counts_bad_datagrams_and_the_watchdog_fires():
    with UdpSource(port=0) as source:
        assert source.port > 0
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            _live_run(source, lambda msgs: [tx.sendto(m, ("127.0.0.1", source.port)) for m in msgs])
        finally:
            tx.close()
        assert source.received == 23 and source.dropped == 0


def test_websocket_source_on_loopback_survives_bad_messages_and_clients():
    from websockets.asyncio.client import connect

    async def send_all(port: int, msgs) -> None:
        async with connect(f"ws://127.0.0.1:{port}") as ws:
            for m in msgs:
                await ws.send(m.decode("utf-8", "replace") if m.startswith(b"{") else m)

    with WebSocketSource(port=0) as source:
        # a client that connects and vanishes does not stop the listener
        async def rude(port: int) -> None:
            ws = await connect(f"ws://127.0.0.1:{port}")
            ws.transport.abort()

        asyncio.run(rude(source.port))
        _live_run(source, lambda msgs: asyncio.run(send_all(source.port, msgs)))
        assert source.received == 23


def test_a_busy_port_is_a_clear_error():
    with UdpSource(port=0) as a, pytest.raises(InvalidInputError, match="cannot listen"):
        UdpSource(port=a.port)


def test_recording_a_live_stream_and_playing_it_back_gives_the_same_frames(tmp_path):
    path = tmp_path / "live.jsonl"
    frames = _frames(8)
    with UdpSource(port=0) as source, Recorder(path) as rec:
        tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for m in [json.dumps(f).encode() for f in frames] + [b"\x00garbage"]:
            tx.sendto(m, ("127.0.0.1", source.port))
        tx.close()
        for _ in rec.tee(_collect(source, 9)):
            pass
        assert rec.written == 8 and rec.skipped == 1
    replay = [json.loads(line) for line in path.read_text().splitlines()]
    assert all("t_received" in r for r in replay)
    p = VisionPipeline(CAMERA)
    for item in FileSource(path):
        p.process(item.raw)
    assert p.accepted == 8 and p.rejected == {}
    assert np.allclose(p.frame.joints, CAMERA.to_world(FrameValidator().validate(frames[-1])).joints)
