"""MCAP export read back with the ``mcap`` reader: channels, Foxglove schemas, counts and times."""

from __future__ import annotations

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from sqlmodel import Session

from app.cli import main
from app.engine import events as ev
from app.replay.arm_motion import ArmMotion
from app.replay.mcap_export import TOPICS, export_mcap, frame_time_offset, screen_texts
from app.robot.model import default_baxter
from app.snapshot import record_items, snapshots_at, stored_events
from app.storage import create_engine_for, init_db, memory_engine
from app.storage.episodes import get_episode, read_events
from app.storage.frames import read_frames

pytestmark = pytest.mark.slow
SCHEMAS = {
    "/tf": "foxglove.FrameTransforms",
    "/robot/joint_states": "foxglove.JointStates",
    "/robot/model": "foxglove.SceneUpdate",
    "/skeleton": "foxglove.SceneUpdate",
    "/goals": "foxglove.SceneUpdate",
    "/constraints": "foxglove.SceneUpdate",
    "/events": "foxglove.Log",
    "/screen": "foxglove.CompressedImage",
}


@pytest.fixture(scope="module")
def exported(tmp_path_factory, store_trial):
    engine = memory_engine()
    eid = store_trial(engine)
    path = tmp_path_factory.mktemp("mcap") / "ep.mcap"
    with Session(engine) as s:
        counts = export_mcap(s, eid, path)
        ep, events, frames = get_episode(s, eid), read_events(s, eid), read_frames(s, eid)
    return path, counts, ep, events, frames


def _read(path, topics=None):
    with open(path, "rb") as f:
        return [
            (ch.topic, msg.log_time, dec)
            for _, ch, msg, dec in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=topics
            )
        ]


def test_channels_use_foxglove_protobuf_schemas_with_the_expected_counts(exported):
    path, counts, ep, events, frames = exported
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    by_topic = {c.topic: (summary.schemas[c.schema_id], cid) for cid, c in summary.channels.items()}
    assert set(by_topic) == set(TOPICS)
    n = {t: summary.statistics.channel_message_counts[cid] for t, (_, cid) in by_topic.items()}
    for topic, (schema, _) in by_topic.items():
        assert (schema.name, schema.encoding) == (SCHEMAS[topic], "protobuf")
    kinds = [e.kind for e in events]
    assert n["/skeleton"] == len(frames) > 300
    assert n["/events"] == len(events)
    assert n["/goals"] == kinds.count("goals_instantiated")
    assert n["/constraints"] == 1 + kinds.count("constraint_changed") == 5
    assert n["/screen"] == len(screen_texts(events)) >= 5  # blank, two requests, thanks, "All done"
    assert n["/tf"] == n["/robot/joint_states"] > 30  # 30 Hz while the arm moves
    assert n == counts


def test_messages_carry_episode_time_from_the_start_not_the_export_clock(exported):
    path, _, ep, events, frames = exported
    t0 = int(ep.started.timestamp() * 1e9)
    msgs = _read(path, ["/events", "/skeleton"])
    ev_times = [(lt - t0) / 1e9 for topic, lt, _ in msgs if topic == "/events"]
    assert ev_times == pytest.approx([e.t for e in events], abs=1e-6)
    off = frame_time_offset(events, frames)
    sk = [(lt, d) for topic, lt, d in msgs if topic == "/skeleton"]
    assert [(lt - t0) / 1e9 for lt, _ in sk] == pytest.approx([f.t - off for f in frames], abs=1e-6)
    stamp = sk[10][1].entities[0].timestamp
    assert stamp.seconds * 10**9 + stamp.nanos == sk[10][0]
    head = sk[10][1].entities[0].spheres[0].pose.position
    assert (head.x, head.y, head.z) == pytest.approx(tuple(frames[10].joints[0]), abs=1e-9)


def test_log_messages_name_the_line_and_the_request_text(exported):
    path, _, _, events, _ = exported
    logs = [d for _, _, d in _read(path, ["/events"])]
    shown = [lg for lg in logs if lg.name == "request_shown"]
    texts = [e.payload["text"] for e in events if e.kind == "request_shown"]
    assert len(shown) == len(texts) == 2
    for lg, text in zip(shown, texts, strict=True):
        assert lg.message.startswith("A1.8 request_shown") and text in lg.message


def test_link_transforms_follow_the_arm_to_the_goal_reached(exported):
    path, _, ep, events, _ = exported
    baxter = default_baxter()
    reached = next(e for e in events if e.kind == "goal_reached")
    arm = next(e.payload["arm"] for e in events if e.kind == "execution_started")
    t0 = int(ep.started.timestamp() * 1e9)
    tfs = [(lt, d) for _, lt, d in _read(path, ["/tf"])]
    last_lt, last = tfs[-1]
    assert (last_lt - t0) / 1e9 == pytest.approx(reached.t, abs=0.05)
    gripper = next(tr for tr in last.transforms if tr.child_frame_id == f"{arm}_gripper")
    want = baxter.arm(arm).gripper_pose(np.array(reached.payload["q"])).position
    got = np.array([gripper.translation.x, gripper.translation.y, gripper.translation.z])
    assert np.allclose(got, want, atol=1e-4)


def test_arm_motion_rebuilt_from_events_matches_the_stored_motion(exported):
    _, _, _, events, _ = exported
    motion = ArmMotion(default_baxter(), [(e.t, e.kind, e.payload) for e in events])
    start = next(e for e in events if e.kind == "execution_started")
    reached = next(e for e in events if e.kind == "goal_reached")
    arm = start.payload["arm"]
    assert np.allclose(motion.q(arm, start.t), start.payload["waypoints"][0], atol=1e-9)
    old = ArmMotion(default_baxter(), [(e.t, e.kind, e.payload | {"trajectory": {}}) for e in events])
    for t in np.linspace(
        start.t, reached.t, 20
    ):  # the path timed again (older episodes) gives the same motion
        assert np.allclose(old.q(arm, t), motion.q(arm, t), atol=1e-9)
    # the safety monitor slowed this motion near the person: the record holds every scale change, and
    # the rebuilt motion ends when the goal was reached, later than the trajectory's own duration
    assert any(e.kind == "speed_scaled" and e.payload["arm"] == arm for e in events)
    assert reached.t - start.t > start.payload["duration_s"] + 0.1
    ends = [t1 for t0, t1 in motion.motion_spans() if start.t <= t0 < reached.t]
    assert max(ends) == pytest.approx(reached.t, abs=0.04)
    # an episode stored before the scale changes were recorded replays at full speed
    unscaled = ArmMotion(
        default_baxter(), [(e.t, e.kind, e.payload) for e in events if e.kind != "speed_scaled"]
    )
    (t0, t1), *_ = unscaled.motion_spans()
    assert t1 - t0 == pytest.approx(start.payload["duration_s"], abs=1e-9)
    assert np.allclose(motion.q(arm, reached.t), reached.payload["q"], atol=1e-6)
    assert np.allclose(motion.q(arm, 0.0), default_baxter().arm(arm).home)


def test_cli_exports_mcap(tmp_path, capsys, store_trial):
    db = f"sqlite:///{tmp_path / 'd.sqlite'}"
    engine = create_engine_for(db)
    init_db(engine)
    store_trial(engine)
    out = tmp_path / "ep.mcap"
    assert main(["episodes", "export", "1", "--format", "mcap", "-o", str(out), "--db", db]) == 0
    assert "/skeleton:" in capsys.readouterr().out and out.stat().st_size > 10_000
    assert (
        main(
            ["episodes", "export", "1", "--format", "mcap", "-o", str(tmp_path / "no" / "x.mcap"), "--db", db]
        )
        == 2
    )
    assert "does not exist" in capsys.readouterr().err


def test_replay_puts_the_arm_where_the_robot_was_at_every_goal_and_halt(exported):
    """The snapshot reducer (live console and replay) folds the safety monitor's scale changes in."""
    _, _, _, rows, frames = exported
    events = stored_events(rows)
    checked = []  # (event time, arm, the robot's joints then)
    arm = "right"
    for e in events:
        if isinstance(e, ev.ExecutionStarted | ev.ExecutionResumed):
            arm = e.arm or arm
        elif isinstance(e, ev.GoalReached | ev.ExecutionHalted) and len(e.q) == 7:
            checked.append((e.t, arm, np.array(e.q)))
    assert checked and any(isinstance(e, ev.SpeedScaled) for e in events)

    def misses(evs) -> int:
        """Goals and halts where the arm is not where the robot was, or was at rest a tick before."""
        times = [x for t, _, _ in checked for x in (t - 0.04, t)]  # the engine sees the end within a tick
        snaps = list(snapshots_at(record_items(evs, frames), times))
        return sum(
            (not before.robot_moving) + (not np.allclose(at.q[a], q, atol=1e-6))
            for (_, a, q), before, at in zip(checked, snaps[::2], snaps[1::2], strict=True)
        )

    assert misses(events) == 0
    assert misses([e for e in events if not isinstance(e, ev.SpeedScaled)]) > 0  # without them: at rest
    # the MCAP's joint motion and the replay's snapshots agree all along the slowed motion
    motion = ArmMotion(default_baxter(), [(e.t, e.kind, e.payload) for e in rows])
    times = motion.sample_times()
    for t, snap in zip(times, snapshots_at(record_items(events, frames), times), strict=True):
        for a in ("left", "right"):
            assert np.allclose(snap.q[a], motion.q(a, float(t)), atol=1e-6), (t, a)


def test_baxters_meshes_are_in_the_file_in_the_frames_tf_moves(exported):
    """Foxglove draws the robot from the file alone: a GLB per link, frame-locked to its /tf frame."""
    import io

    import trimesh

    path, counts, ep, _, _ = exported
    assert counts["/robot/model"] == 1
    ((_, log_time, update),) = _read(path, ["/robot/model"])
    assert log_time == int(round(ep.started.timestamp() * 1e9))  # at the start
    tf_frames = {tr.child_frame_id for _, _, d in _read(path, ["/tf"])[:1] for tr in d.transforms}
    links = {e.frame_id: e for e in update.entities}
    assert {"torso", "pedestal", "right_upper_shoulder", "left_wrist", "right_gripper_base_link"} <= set(
        links
    )
    assert set(links) <= tf_frames and all(e.frame_locked for e in update.entities)
    faces = 0
    for e in update.entities:
        (model,) = e.models
        assert model.media_type == "model/gltf-binary" and model.data[:4] == b"glTF"
        mesh = trimesh.load(io.BytesIO(model.data), file_type="glb", force="mesh")
        faces += len(mesh.faces)
    assert faces > 50_000  # decimated, still Baxter's shapes
    torso = trimesh.load(io.BytesIO(links["pedestal"].models[0].data), file_type="glb", force="mesh")
    assert 0.4 < torso.extents.max() < 1.2  # [m] the pedestal, in metres


def test_the_replay_page_says_when_the_safety_monitor_slowed_the_arm(store_trial):
    from app.replay.loader import EpisodeReplay
    from app.ui.replay.player import _safety_words

    engine = memory_engine()
    eid = store_trial(engine)
    with Session(engine) as s:
        replay = EpisodeReplay(s, eid)
    words = {_safety_words(replay.at(t)) for t in np.arange(0.0, replay.duration, 0.25)}
    assert "" in words and any("right arm at" in w and "% speed" in w for w in words), words
