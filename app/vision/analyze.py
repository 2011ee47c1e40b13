"""``python -m app vision analyze FILE``: stopped and moving segments of a recording.

Runs the file through the vision pipeline (as fast as possible) and reports,
per body part and for the user (all parts together; its ``mean_position``
is the torso's), the segments between stop transitions: state, start and
end [s from the first accepted frame] and the mean position of the part
over the segment's frames, in world or in camera space (``--frame``). The
first segment of every part is "moving": a part is stopped only after gamma
seconds of stillness. A file with no valid frame is an error (exit 2).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from app import jsonout
from app.body.parts import BODY_PARTS
from app.errors import InvalidInputError
from app.vision.camera import DEFAULT_CAMERA, CameraModel, load_camera
from app.vision.frames import TrackerRange
from app.vision.pipeline import VisionPipeline, VisionSettings
from app.vision.sources import FileSource, format_of
from app.vision.stop import STOP_PARTS, USER

CAMERAS_DIR = DEFAULT_CAMERA.parent


@dataclass
class _Segment:
    state: str
    start: float
    end: float
    positions: list[np.ndarray] = field(default_factory=list)


def analyze(
    path: str,
    format: str | None = None,
    frame: str = "world",
    settings: VisionSettings | None = None,
    camera: CameraModel | None = None,
) -> dict[str, Any]:
    """The report as a JSON-ready dict (see the module docstring)."""
    if frame not in ("world", "camera"):
        raise InvalidInputError(f"--frame must be 'world' or 'camera'; got {frame!r}")
    pipeline = VisionPipeline(camera or load_camera(), settings)
    segments: dict[str, list[_Segment]] = {p: [] for p in STOP_PARTS}
    t0: float | None = None
    t_last = 0.0
    for item in FileSource(path, format):
        upd = pipeline.process(item.raw)
        if upd.body is None:
            continue
        t0 = upd.body.t if t0 is None else t0
        t_last = upd.body.t - t0
        changed = {tr.part: tr.state for tr in upd.transitions}
        for part in STOP_PARTS:
            segs = segments[part]
            if not segs or part in changed:
                if segs:
                    segs[-1].end = t_last
                segs.append(_Segment(changed.get(part, "moving"), t_last, t_last))
            segs[-1].end = t_last
            segs[-1].positions.append(upd.body["torso" if part == USER else part].position)
    if t0 is None:
        rejected = ", ".join(f"{k}: {v}" for k, v in sorted(pipeline.rejected.items())) or "the file is empty"
        raise InvalidInputError(f"{path}: no valid skeleton frame ({rejected})")
    to_frame = (lambda p: p) if frame == "world" else pipeline.camera.to_camera_points
    return {
        "frames": pipeline.accepted,
        "rejected": dict(sorted(pipeline.rejected.items())),
        "duration_s": round(t_last, 4),
        "frame": frame,
        "parts": {p: {"segments": [_segment_json(s, to_frame) for s in segments[p]]} for p in STOP_PARTS},
    }


def _segment_json(s: _Segment, to_frame: Callable[[np.ndarray], np.ndarray]) -> dict[str, Any]:
    mean = to_frame(np.mean(s.positions, axis=0)[None])[0]
    return {
        "state": s.state,
        "start_s": round(s.start, 4),
        "end_s": round(s.end, 4),
        "mean_position": [round(float(v), 4) for v in mean],
    }


RECORDING_CAMERAS = {"kinect2-csv": "kinect_v2"}
"""The camera a recording format comes from, when ``--camera`` does not say (JSON lines: the
app's own frames, checked as the live pipeline checks them)."""


def camera_for(path: str, format: str | None, camera: str | None) -> CameraModel | None:
    """``--camera`` (a name under models/camera or a TOML path), else the format's own camera.

    The recording is then checked against that camera's depth range (measured
    joints only): a Kinect v2 sees from 0.5 m, the head Kinect v1 from 0.8 m.
    """
    if camera is None:
        camera = RECORDING_CAMERAS.get(format_of(path, format))
        if camera is None:
            return None
    p = Path(camera)
    if p.suffix != ".toml":
        p = CAMERAS_DIR / f"{camera}.toml"
        if not p.is_file():
            known = ", ".join(sorted(f.stem for f in CAMERAS_DIR.glob("*.toml")))
            raise InvalidInputError(f"unknown camera {camera!r} (valid: {known}, or a .toml file)")
    return load_camera(p)


def main(args: argparse.Namespace) -> int:
    settings = VisionSettings()
    if args.gamma is not None:
        settings = replace(settings, gamma_s=args.gamma)
    if args.epsilon is not None:  # the threshold asked for, not raised with the measured noise
        settings = replace(settings, epsilon_m=args.epsilon)
        if settings.stillness is not None:
            settings = replace(settings, stillness=replace(settings.stillness, epsilon_max_m=args.epsilon))
    try:
        settings.stop_detector()  # validates gamma and epsilon
    except InvalidInputError as e:
        raise InvalidInputError(f"--gamma/--epsilon: {e}") from None
    camera = camera_for(args.file, args.format, getattr(args, "camera", None))
    if camera is not None:
        settings = replace(settings, tracker_range=TrackerRange.for_camera(camera))
    report = analyze(args.file, args.format, args.frame, settings, camera)
    if args.json:
        print(jsonout.dumps(report))
    else:
        print(_text(report, settings))
    return 0


def _text(report: dict[str, Any], settings: VisionSettings) -> str:
    lines = [
        f"{report['frames']} frames over {report['duration_s']:.2f} s; rejected: "
        + (", ".join(f"{k} {v}" for k, v in report["rejected"].items()) or "none"),
        f"stop detection: gamma {settings.gamma_s} s, epsilon {settings.epsilon_m} m / "
        f"{math.degrees(settings.epsilon_rad):.0f} deg; positions in {report['frame']} [m]",
    ]
    for part in (*BODY_PARTS, USER):
        lines.append(f"{part}:")
        for s in report["parts"][part]["segments"]:
            x, y, z = s["mean_position"]
            span = f"{s['start_s']:7.2f} - {s['end_s']:7.2f} s"
            lines.append(f"  {s['state']:8s} {span}   mean ({x:+.3f}, {y:+.3f}, {z:+.3f})")
    return "\n".join(lines)
