"""Person sources of the live session: a live UDP tracker, a recording at 1x, and their errors."""

from __future__ import annotations

import json
import socket
import time

import numpy as np
import pytest

from app.clock import SimulatedClock
from app.errors import InvalidInputError
from app.session.commands import ChooseSource, StartEpisode
from app.session.runner import SessionRunner
from app.session.sources import SourceSpec, TrackerSide
from app.ui.widgets.text import source_markdown
from tests.support.frames import wire_frame


@pytest.fixture(scope="module")
def _runner(sim_world):
    def _runner(clock=None) -> SessionRunner:
        world = sim_world
        return SessionRunner(world.planner, clock=clock or SimulatedClock(), feasible_params=sim_world.params)

    return _runner


@pytest.fixture
def udp_runner(_runner):
    """A session on a live UDP tracker (any free port) whose episode for "tall" has started."""
    runner = _runner()
    runner.choose_source(SourceSpec("udp", port=0))
    runner.put(StartEpisode(profile="tall"))
    runner.step_for(1 / 30)
    return runner


def test_source_specs_from_the_command_line_and_their_errors():
    assert SourceSpec.parse("simulated:short_wheelchair").profile == "short_wheelchair"
    assert SourceSpec.parse("udp:9100") == SourceSpec("udp", port=9100)
    with pytest.raises(InvalidInputError, match="udp needs a port"):
        SourceSpec.parse("udp:abc")
    with pytest.raises(InvalidInputError, match="valid: simulated"):
        SourceSpec.parse("kinect")
    with pytest.raises(InvalidInputError, match="does not exist"):
        SourceSpec.parse("recording:/no/such/file.jsonl")


def test_a_taken_tracker_port_is_a_notification_not_a_crash(_runner):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        runner = _runner()
        runner.put(ChooseSource(kind="udp", port=taken.getsockname()[1]))
        runner.step_for(0.1)
    notice = runner.state.notices[-1]
    assert notice.level == "error" and "port" in notice.text and "another port" in notice.text
    assert runner.source.kind == "simulated", "the simulated person stays the source"


def test_a_recording_plays_at_1x_on_the_session_clock(kinect2_recording):
    clock = SimulatedClock(100.0)
    side = TrackerSide(SourceSpec("recording", path=str(kinect2_recording("Ges01_wavehand"))), clock)
    first = side.frames_until(100.0)
    assert len(first) == 1 and first[0]["t"] == pytest.approx(100.0)
    one_second = side.frames_until(101.0)
    assert 20 <= len(one_second) <= 40, "about 30 frames per second of recording"
    assert all(100.0 < f["t"] <= 101.0 for f in one_second)


def test_a_live_udp_tracker_drives_the_episode_and_its_rejects_and_loss_are_shown(person_joints, udp_runner):
    runner = udp_runner
    port = runner.source.port
    assert port > 0 and "UDP port" in runner.source.label
    joints = person_joints(x=1.2)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        tx.sendto(b"not a frame", ("127.0.0.1", port))
        for k in range(60):
            tx.sendto(
                json.dumps(wire_frame(joints, 50.0 + k / 30, frame="world")).encode(), ("127.0.0.1", port)
            )
            time.sleep(0.002)  # the receiver thread queues them
            runner.step_for(1 / 30)
    end = time.monotonic() + 20.0  # a busy host: let the receiver thread hand over what it got
    while runner.state.source.accepted + sum(n for _, n in runner.state.source.rejected) < 61:
        assert time.monotonic() < end, f"frames still missing: {runner.state.source}"
        time.sleep(0.05)
        runner.step_for(1 / 30)
    st = runner.state
    assert st.source.accepted == 60 and st.source.fps > 10
    assert dict(st.source.rejected).get("not_json") == 1
    assert st.snapshot.skeleton is not None and abs(st.snapshot.skeleton[:, 0].mean() - 1.2) < 0.1
    assert "rejected: not json 1" in source_markdown(st)
    runner.step_for(1.0)  # the tracker goes quiet: the engine sees it lost, the console says so
    assert runner.state.snapshot.tracking == "lost"
    assert runner.state.source.last_frame_age_s > 0.9
    runner.stop()


def test_a_burst_on_the_live_port_shows_the_dropped_oldest_frames(person_joints, udp_runner):
    runner, port = udp_runner, udp_runner.source.port
    joints = person_joints(x=1.2)
    live = runner._live
    n = live._max_queue + 50  # more than the queue holds before the next tick
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        for k in range(n):
            tx.sendto(
                json.dumps(wire_frame(joints, 50.0 + k / 30, frame="world")).encode(), ("127.0.0.1", port)
            )
            deadline = time.monotonic() + 10
            while k % 50 == 49 and live.received <= k and time.monotonic() < deadline:
                time.sleep(0.005)  # in groups: the kernel's socket buffer must not drop any
    deadline = time.monotonic() + 10
    while live.received < n and time.monotonic() < deadline:
        time.sleep(0.01)
    runner.step_for(1 / 30)
    st = runner.state
    assert dict(st.source.rejected).get("dropped_oldest") == 50
    assert "dropped oldest 50" in source_markdown(st)
    assert st.snapshot.skeleton is not None  # the newest frames arrived
    runner.stop()


def test_hostile_datagrams_on_the_live_port_are_counted_and_the_session_goes_on(person_joints, udp_runner):
    runner, port = udp_runner, udp_runner.source.port
    joints = person_joints(x=1.2)
    hostile = [
        b"[" * 30_000 + b"]" * 30_000,  # nested too deep to parse (one datagram: < 64 kB)
        b'{"t": 1' + b"0" * 400 + b', "joints": {}}',  # an integer beyond float
        b'{"t": NaN, "joints": {}}',  # must not fix the clock offset
    ]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as tx:
        for m in hostile:
            tx.sendto(m, ("127.0.0.1", port))
        runner.step_for(1 / 30)
        for k in range(30):
            tx.sendto(
                json.dumps(wire_frame(joints, 50.0 + k / 30, frame="world")).encode(), ("127.0.0.1", port)
            )
            time.sleep(0.002)
            runner.step_for(1 / 30)
    st = runner.state
    assert dict(st.source.rejected) == {"not_json": 1, "non_finite": 2}
    assert st.source.accepted >= 25 and st.snapshot.skeleton is not None
    runner.stop()


def test_a_seated_user_on_a_live_tracker_gets_the_wheelchair_in_the_grid():
    from app.body.person import PersonModel, Placement
    from app.skeleton import SkeletonFrame

    frame = SkeletonFrame(0.0, PersonModel(1.62, True).skeleton(Placement(1.0, 0.0, 0.0)))

    def wheel_voxels(seated) -> int:  # beside the hips, below the armrests: only a wheel is there
        side = TrackerSide(SourceSpec("udp", port=0), SimulatedClock(), seated=seated)
        pts = side.occupancy_grid(frame).points
        return int(np.sum((np.abs(pts[:, 1]) > 0.27) & (pts[:, 2] < 0.5)))

    assert wheel_voxels(True) > 100, "the user's record says seated: the wheels are obstacles"
    assert wheel_voxels(None) > 100, "no record: the tracked posture is seated"
    assert wheel_voxels(False) == 0
