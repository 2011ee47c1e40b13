"""An episode as an MCAP file that opens in Foxglove, with Foxglove's published schemas.

Topics (every message carries its episode time as an explicit timestamp:
the wall clock of the episode's start plus the event's or frame's episode
time, never the time of the export):

=======================  ===============  ====================================================
topic                    schema           what
=======================  ===============  ====================================================
``/tf``                  FrameTransforms  ``world -> <link>`` of every Baxter link (pinocchio FK
                                          of the joint motion rebuilt from the events), 30 Hz
                                          while an arm moves, once at the start
``/robot/joint_states``  JointStates      both arms' 14 joints at the same times
``/robot/model``         SceneUpdate      Baxter's meshes, once at the start: one entity per URDF
                                          link (a GLB, ``app.replay.robot_meshes``) in the link's
                                          frame, frame-locked, so the robot moves with ``/tf``
``/skeleton``            SceneUpdate      the tracked person: joints as spheres, bones as lines
``/goals``               SceneUpdate      goal poses (arrow along the gripper's approach) when
                                          instantiated
``/constraints``         SceneUpdate      the constraint planes (``head.x > 0.9`` is the plane
                                          x = 0.9), at the start and after every change
``/events``              Log              every event: line of the algorithm, kind, details
``/screen``              CompressedImage  Baxter's screen (PNG) whenever it changes
=======================  ===============  ====================================================
"""

from __future__ import annotations

from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import cv2
import numpy as np
import pinocchio as pin
from sqlmodel import Session

from app.arms import ARMS
from app.errors import InvalidInputError
from app.replay.arm_motion import ArmMotion
from app.replay.robot_meshes import MEDIA_TYPE, LinkModel, link_models
from app.robot.model import BaxterModel, default_baxter
from app.skeleton import BONES, JOINT_INDEX, SkeletonFrame
from app.storage.episode_io import IMPORTED, constraints_at_start_and_end
from app.storage.episodes import StoredEvent, get_episode, read_events
from app.storage.frames import read_frames

if TYPE_CHECKING:
    from foxglove.messages import Color, Pose, SceneEntity, SpherePrimitive, Timestamp

TOPICS = (
    "/tf",
    "/robot/joint_states",
    "/robot/model",
    "/skeleton",
    "/goals",
    "/constraints",
    "/events",
    "/screen",
)
SCREEN_SCALE = 0.5  # the screen image at half Baxter's 1024 x 600 (text stays legible, files stay small)
_PLANE_SIZE = 1.6  # [m] side of a drawn constraint plane
_LEVELS = {"episode_finished": "Info", "goal_infeasible": "Warning", "execution_halted": "Warning"}


def export_mcap(
    session: Session, episode_id: int, path: str | Path, baxter: BaxterModel | None = None
) -> dict[str, int]:
    """Write the episode to ``path``; returns messages written per topic."""
    import foxglove

    ep = get_episode(session, episode_id)
    events = read_events(session, episode_id)
    frames = read_frames(session, episode_id)
    imported = ep.info.get(IMPORTED)
    c0 = imported["constraints_start"] if imported else constraints_at_start_and_end(session, ep)[0]
    baxter = baxter or default_baxter()
    start = ep.started if ep.started.tzinfo else ep.started.replace(tzinfo=UTC)
    w = _Writer(start)
    ctx = foxglove.Context()
    try:
        writer = foxglove.open_mcap(str(path), allow_overwrite=True, context=ctx)
    except Exception as e:  # the SDK raises its own error types for an unwritable path
        raise InvalidInputError(f"cannot write {path}: {e}") from None
    try:
        w.open(ctx)
        motion = ArmMotion(baxter, [(ev.t, ev.kind, ev.payload) for ev in events])
        w.robot_model(0.0, link_models())
        _robot(w, baxter, motion)
        t_offset = frame_time_offset(events, frames)
        for f in frames:
            w.skeleton(f.t - t_offset, f)
        _constraints(w, c0, events)
        for ev in events:
            w.log(ev.t, ev.kind, ev.payload)
            if ev.kind == "goals_instantiated":
                w.goals(ev.t, ev.payload.get("goals") or [])
        _screen(w, events)
    finally:
        writer.close()
    return dict(w.counts)


def frame_time_offset(events: Sequence[StoredEvent], frames: list[SkeletonFrame]) -> float:
    """Clock time [s] of episode time 0 (frames carry clock times).

    The ``episode_started`` event's ``clock_t0``; for episodes stored before it
    carried one, the first recorded frame's time (the engine's first tick).
    """
    start = next((e for e in events if e.kind == "episode_started"), None)
    if start is not None and "clock_t0" in start.payload:
        return float(start.payload["clock_t0"])
    return frames[0].t if frames else 0.0


def screen_texts(events: Sequence[StoredEvent]) -> list[tuple[float, str]]:
    """(episode time, text) of every change of Baxter's screen that the events record."""
    out: list[tuple[float, str]] = [(0.0, "")]
    if any(e.kind == "screen_shown" for e in events):
        return out + [(e.t, e.payload.get("text", "")) for e in events if e.kind == "screen_shown"]
    for e in events:  # episodes stored before the screen had events of its own
        if e.kind == "request_shown":
            out.append((e.t, e.payload.get("text", "")))
        elif e.kind == "episode_finished":
            done = e.payload.get("outcome") == "success"
            out.append((e.t, "All done, thank you!" if done else "Please wait for the staff."))
        elif e.kind == "goals_instantiated" and out[-1][1]:
            out.append((e.t, ""))  # the robot's turn: the request is no longer shown
    return out


def _robot(w: _Writer, baxter: BaxterModel, motion: ArmMotion) -> None:
    model = baxter.model
    data = model.createData()
    links = [(i, f.name) for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY]
    T = baxter.T_world_base
    oMbase = pin.SE3(T.rotation, T.position)
    for t in motion.sample_times():
        qs: dict[str, np.ndarray] = {a: motion.q(a, float(t)) for a in ARMS}
        pin.framesForwardKinematics(model, data, baxter.full_configuration(qs))
        poses: list[tuple[str, np.ndarray, np.ndarray]] = []
        for fid, name in links:
            M = oMbase * data.oMf[fid]
            poses.append((name, M.translation, pin.Quaternion(M.rotation).coeffs()))  # (x, y, z, w)
        w.transforms(float(t), poses)
        w.joints(
            float(t),
            [(n, float(v)) for a in ARMS for n, v in zip(baxter.arm(a).joint_names, qs[a], strict=True)],
        )


def _constraints(w: _Writer, start: list[dict[str, Any]], events: Sequence[StoredEvent]) -> None:
    state = {_key(c): c for c in start}
    w.constraints(0.0, list(state.values()))
    for e in events:
        if e.kind != "constraint_changed":
            continue
        before, after = e.payload.get("before"), e.payload.get("after")
        if before is not None:
            state.pop(_key(before), None)
        if after is not None:
            state[_key(after)] = after
        w.constraints(e.t, list(state.values()))


def _key(c: dict[str, Any]) -> str:
    return str(c.get("uid") or f"{c.get('part')}.{c.get('axis')}{c.get('op')}")


def _screen(w: _Writer, events: Sequence[StoredEvent]) -> None:
    from app.screen.render import render_prompt

    last = None
    for t, text in screen_texts(events):
        if text == last:
            continue
        last = text
        img = render_prompt(text)
        small = cv2.resize(img, None, fx=SCREEN_SCALE, fy=SCREEN_SCALE, interpolation=cv2.INTER_AREA)
        ok, png = cv2.imencode(".png", cv2.cvtColor(small, cv2.COLOR_RGB2BGR))
        assert ok
        w.image(t, png.tobytes())


class _Writer:
    """Foxglove messages on typed channels, stamped with episode time."""

    def __init__(self, started: datetime) -> None:
        self.t0_ns = int(round(started.timestamp() * 1e9))
        self.counts: dict[str, int] = dict.fromkeys(TOPICS, 0)

    def open(self, ctx: Any) -> None:
        from foxglove import channels as ch

        self.ch: dict[str, Any] = {  # channels of eight message types, each with its log()
            "/tf": ch.FrameTransformsChannel("/tf", context=ctx),
            "/robot/joint_states": ch.JointStatesChannel("/robot/joint_states", context=ctx),
            "/robot/model": ch.SceneUpdateChannel("/robot/model", context=ctx),
            "/skeleton": ch.SceneUpdateChannel("/skeleton", context=ctx),
            "/goals": ch.SceneUpdateChannel("/goals", context=ctx),
            "/constraints": ch.SceneUpdateChannel("/constraints", context=ctx),
            "/events": ch.LogChannel("/events", context=ctx),
            "/screen": ch.CompressedImageChannel("/screen", context=ctx),
        }

    def _ns(self, t: float) -> int:
        return self.t0_ns + int(round(t * 1e9))  # a frame just before the start keeps its time

    def _stamp(self, t: float) -> Timestamp:
        from foxglove.messages import Timestamp

        ns = self._ns(t)
        return Timestamp(ns // 1_000_000_000, ns % 1_000_000_000)

    def _send(self, topic: str, t: float, msg: Any) -> None:
        self.ch[topic].log(msg, log_time=self._ns(t))
        self.counts[topic] += 1

    def transforms(self, t: float, poses: Sequence[tuple[str, np.ndarray, np.ndarray]]) -> None:
        from foxglove.messages import FrameTransform, FrameTransforms, Quaternion, Vector3

        ts = self._stamp(t)
        msg = FrameTransforms(
            transforms=[
                FrameTransform(
                    timestamp=ts,
                    parent_frame_id="world",
                    child_frame_id=name,
                    translation=Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                    rotation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])),
                )
                for name, p, q in poses
            ]
        )
        self._send("/tf", t, msg)

    def robot_model(self, t: float, models: tuple[LinkModel, ...]) -> None:
        from foxglove.messages import ModelPrimitive, SceneEntity, SceneUpdate, Vector3

        ts = self._stamp(t)
        entities = [
            SceneEntity(
                timestamp=ts,
                frame_id=m.link,
                id=f"baxter/{m.link}",
                frame_locked=True,
                models=[
                    ModelPrimitive(
                        pose=_pose((0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0)),
                        scale=Vector3(x=1.0, y=1.0, z=1.0),
                        data=m.glb,
                        media_type=MEDIA_TYPE,
                    )
                ],
            )
            for m in models
        ]
        self._send("/robot/model", t, SceneUpdate(entities=entities))

    def joints(self, t: float, values: list[tuple[str, float]]) -> None:
        from foxglove.messages import JointState, JointStates

        msg = JointStates(
            timestamp=self._stamp(t), joints=[JointState(name=n, position=v) for n, v in values]
        )
        self._send("/robot/joint_states", t, msg)

    def skeleton(self, t: float, f: SkeletonFrame) -> None:
        from foxglove.messages import LinePrimitive, LinePrimitiveLineType, Point3, SceneEntity, SceneUpdate

        ok = np.isfinite(f.joints).all(axis=1)
        spheres = [_sphere(p, 0.06, _GREEN) for p in f.joints[ok]]
        pts = []
        for a, b in BONES:
            i, j = JOINT_INDEX[a], JOINT_INDEX[b]
            if ok[i] and ok[j]:
                pts += [
                    Point3(x=float(v[0]), y=float(v[1]), z=float(v[2])) for v in (f.joints[i], f.joints[j])
                ]
        lines = [LinePrimitive(type=LinePrimitiveLineType.LineList, thickness=0.02, points=pts, color=_GREEN)]
        ent = SceneEntity(
            timestamp=self._stamp(t), frame_id="world", id="skeleton", spheres=spheres, lines=lines
        )
        self._send("/skeleton", t, SceneUpdate(entities=[ent]))

    def goals(self, t: float, goals: list[dict[str, Any]]) -> None:
        from foxglove.messages import ArrowPrimitive, SceneEntity, SceneUpdate, TextPrimitive

        ents = []
        for g in goals:
            pose = g.get("pose") or []
            if len(pose) != 7:
                continue
            arrow = ArrowPrimitive(
                pose=_pose(pose[:3], pose[3:]),
                shaft_length=0.12,
                shaft_diameter=0.015,
                head_length=0.04,
                head_diameter=0.035,
                color=_ORANGE,
            )
            label = TextPrimitive(
                pose=_pose([pose[0], pose[1], pose[2] + 0.08], [0, 0, 0, 1]),
                billboard=True,
                font_size=14.0,
                scale_invariant=True,
                color=_ORANGE,
                text=f"{g.get('name', '')} ({g.get('arm', '')})",
            )
            ents.append(
                SceneEntity(
                    timestamp=self._stamp(t),
                    frame_id="world",
                    id=f"goal:{g.get('name', '')}",
                    arrows=[arrow],
                    texts=[label],
                )
            )
        self._send("/goals", t, SceneUpdate(entities=ents))

    def constraints(self, t: float, cs: list[dict[str, Any]]) -> None:
        from foxglove.messages import SceneEntityDeletion, SceneEntityDeletionType, SceneUpdate

        ents = [e for e in (_plane(self._stamp(t), c) for c in cs) if e is not None]
        clear = SceneEntityDeletion(timestamp=self._stamp(t), type=SceneEntityDeletionType.All)
        self._send("/constraints", t, SceneUpdate(deletions=[clear], entities=ents))

    def log(self, t: float, kind: str, payload: dict[str, Any]) -> None:
        from foxglove.messages import Log, LogLevel

        bulky = ("t", "line", "waypoints", "timings_ms", "trajectory", "grid", "known", "q0", "goals")
        details = {k: v for k, v in payload.items() if k not in bulky}
        text = f"{payload.get('line', '')} {kind}: " + ", ".join(
            f"{k}={_short(v)}" for k, v in details.items()
        )
        level = getattr(LogLevel, _LEVELS.get(kind, "Info"))
        msg = Log(
            timestamp=self._stamp(t), level=level, message=text, name=kind, file=str(payload.get("line", ""))
        )
        self._send("/events", t, msg)

    def image(self, t: float, png: bytes) -> None:
        from foxglove.messages import CompressedImage

        self._send(
            "/screen",
            t,
            CompressedImage(timestamp=self._stamp(t), frame_id="display", data=png, format="png"),
        )


def _color(r: float, g: float, b: float, a: float = 1.0) -> Color:
    from foxglove.messages import Color

    return Color(r=r, g=g, b=b, a=a)


_GREEN = _color(0.2, 0.8, 0.3)
_ORANGE = _color(1.0, 0.55, 0.1)


def _pose(p: Sequence[float] | np.ndarray, q: Sequence[float] | np.ndarray) -> Pose:
    from foxglove.messages import Pose, Quaternion, Vector3

    return Pose(
        position=Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
        orientation=Quaternion(x=float(q[0]), y=float(q[1]), z=float(q[2]), w=float(q[3])),
    )


def _sphere(p: Sequence[float] | np.ndarray, d: float, color: Color) -> SpherePrimitive:
    from foxglove.messages import SpherePrimitive, Vector3

    return SpherePrimitive(pose=_pose(p, [0, 0, 0, 1]), size=Vector3(x=d, y=d, z=d), color=color)


def _plane(stamp: Timestamp, c: dict[str, Any]) -> SceneEntity:
    """A thin translucent box on ``part.axis = bound`` (yaw limits have no plane: a label only)."""
    from foxglove.messages import CubePrimitive, SceneEntity, TextPrimitive, Vector3

    axis, b = c.get("axis"), float(c.get("bound", 0.0))
    planes: dict[object, tuple[list[float], list[float] | None]] = {
        "x": ([b, 0.0, 1.0], [0.004, _PLANE_SIZE, _PLANE_SIZE]),
        "y": ([0.9, b, 1.0], [_PLANE_SIZE, 0.004, _PLANE_SIZE]),
        "z": ([0.9, 0.0, b], [_PLANE_SIZE, _PLANE_SIZE, 0.004]),
    }
    centre, size = planes.get(axis, ([0.9, 0.0, 2.0], None))  # an angle's bound: a label, no plane
    therapist = c.get("source") == "therapist"
    rgb = (0.2, 0.45, 1.0) if therapist else (0.9, 0.2, 0.2)
    color = _color(*rgb, 0.25)
    text = f"{c.get('part')}.{axis} {c.get('op')} {b:.3f}"
    cubes = (
        []
        if size is None
        else [
            CubePrimitive(
                pose=_pose(centre, [0, 0, 0, 1]), size=Vector3(x=size[0], y=size[1], z=size[2]), color=color
            )
        ]
    )
    label = TextPrimitive(
        pose=_pose([centre[0], centre[1], centre[2] + _PLANE_SIZE / 2 + 0.05], [0, 0, 0, 1]),
        billboard=True,
        font_size=14.0,
        scale_invariant=True,
        color=_color(*rgb, 1.0),
        text=text,
    )
    return SceneEntity(
        timestamp=stamp, frame_id="world", id=f"constraint:{_key(c)}", cubes=cubes, texts=[label]
    )


def _short(v: Any) -> str:
    s = str(v)
    return s if len(s) <= 80 else s[:77] + "..."
