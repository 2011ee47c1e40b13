"""The skeleton frame wire format (DESIGN section 4) and its validation.

A frame is one JSON object::

    {"t": 12.034, "frame": "camera", "units": "m",
     "joints": {"head": [x, y, z], ..., "right_foot": [x, y, z]},
     "confidence": {"head": 1.0, ...}}

- ``t`` [s] is required and must increase from frame to frame.
- ``frame`` is "camera" (the tracker's space, the default) or "world".
- ``units`` is "m" or "mm"; when absent it is detected from the first frame
  (a head, neck or torso coordinate above 20 would be 20 m away: so it is
  millimetres) and later undeclared frames must agree.
- ``joints`` maps each of the 15 OpenNI names to ``[x, y, z]``; all 15 are
  required. With ``"joint_set": "kinect2"`` or ``"azure_kinect"`` the joints
  are named as in those SDKs and mapped (``app.vision.joint_sets``).
- ``confidence`` (optional) maps names to [0, 1]; a missing name is 1.
- Other top-level keys are ignored (e.g. ``t_received`` of a recording).

Rejections (:class:`FrameRejected`, ``.reason``), checked in this order:

================== =========================================================
``not_json``       text that does not parse as JSON (also JSON nested too deep
                   to parse, or a number with thousands of digits)
``bad_field``      not an object; ``t``, ``frame``, ``joints`` or a
                   confidence missing or of the wrong type; unknown joints
``non_finite``     NaN or infinite ``t``, coordinate or confidence
``missing_joint``  one of the 15 joints absent or null
``bad_units``      units not "m"/"mm", or values that contradict them
``out_of_range``   a joint outside the tracker's range (camera: depth z in
                   [0.4, 5.0] m, |x|, |y| <= 4 m; world: |x|, |y| <= 10 m,
                   z in [-0.5, 3.0] m)
``implausible_bone`` a bone (``app.skeleton.BONES``) shorter than 3 cm or
                   longer than 1.6 x its length for a 2.3 m person
``time_not_increasing`` ``t`` not after the last accepted frame's
``time_jump``      ``t`` more than ``max_time_jump_s`` after the last accepted
                   frame's: one bad timestamp must not become the reference
                   that every later frame is measured against. When
                   ``REANCHOR_FRAMES`` frames in a row agree with each other
                   (each within ``max_time_jump_s`` of the one before) but not
                   with the old reference, the stream's clock really did jump
                   (a long gap, a restarted tracker): the last of them is
                   accepted and becomes the reference (``reanchored`` counts
                   it; a jump back means the tracker restarted).
================== =========================================================
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from app.body import person as anthro
from app.errors import InvalidInputError
from app.skeleton import BONES, JOINT_INDEX, JOINT_NAMES, FrameName, SkeletonFrame
from app.vision.joint_sets import (  # noqa: F401  (re-exported: the mappings belong to the format)
    AZURE_KINECT_JOINTS,
    JOINT_SETS,
    KINECT2_JOINTS,
    from_azure_kinect,
    from_kinect2,
    map_joint_set,
)

if TYPE_CHECKING:
    from app.vision.camera import CameraModel

REASONS: tuple[str, ...] = (
    "not_json",
    "bad_field",
    "non_finite",
    "missing_joint",
    "bad_units",
    "out_of_range",
    "implausible_bone",
    "time_not_increasing",
    "time_jump",
)
MM_THRESHOLD = 20.0  # a head, neck or torso coordinate above this is millimetres
MAX_TIME_JUMP_S = 5.0  # [s] far beyond 30 Hz and the simulated dropouts; a longer gap costs 2 frames
REANCHOR_FRAMES = 3  # consistent frames after which a jumped clock is believed
_JOINT_SET_NAMES = ("openni", *JOINT_SETS)
_NAME_SETS = {JOINT_NAMES: frozenset(JOINT_NAMES)} | {v[0]: frozenset(v[0]) for v in JOINT_SETS.values()}


class FrameRejected(InvalidInputError):
    """A skeleton frame that failed validation; ``reason`` is one of ``REASONS``."""

    def __init__(self, reason: str, detail: str):
        assert reason in REASONS, reason
        self.reason = reason
        self.detail = detail
        super().__init__(f"frame rejected ({reason}): {detail}")


@dataclass(frozen=True)
class TrackerRange:
    """Where a tracker can see joints [m] (Kinect v1 0.8-4 m, v2 0.5-4.5 m, both with slack)."""

    camera_depth: tuple[float, float] = (0.4, 5.0)
    camera_lateral: float = 4.0
    world_xy: float = 10.0
    world_z: tuple[float, float] = (-0.5, 3.0)
    measured_only: bool = False
    """Check the camera depth of measured joints only (confidence 1): a joint the tracker marks
    as inferred (Kinect v2 state 1, confidence 0.5) is its guess, not a depth measurement, and
    may lie anywhere, even behind the sensor (a foot below a person 0.6 m away)."""

    @staticmethod
    def for_camera(camera: CameraModel, slack_m: float = 0.1) -> TrackerRange:
        """The range of one camera model: its depth range with ``slack_m``, measured joints only."""
        return TrackerRange(
            camera_depth=(max(0.0, camera.min_depth_m - slack_m), camera.max_depth_m + slack_m),
            measured_only=True,
        )


def _bone_limits() -> np.ndarray:
    """(14, 2) [min, max] bone lengths [m] from app.body.person's ratios."""
    ref = anthro.PersonModel(1.75).skeleton_person_frame() / 1.75  # joints of a 1 m person
    frac = np.linalg.norm(ref[_BONE_A] - ref[_BONE_B], axis=1)
    return np.column_stack([np.full(len(BONES), 0.03), 1.6 * frac * anthro.MAX_HEIGHT])


_BONE_A = np.array([JOINT_INDEX[a] for a, _ in BONES])
_BONE_B = np.array([JOINT_INDEX[b] for _, b in BONES])
BONE_LIMITS = _bone_limits()
"""(14, 2) [min, max] length [m] of each bone of BONES."""
_BONE_LO2, _BONE_HI2 = BONE_LIMITS[:, 0] ** 2, BONE_LIMITS[:, 1] ** 2
_BONE_MATRIX = np.zeros((len(BONES), len(JOINT_NAMES)))  # @ joints: the (14, 3) bone vectors
_BONE_MATRIX[np.arange(len(BONES)), _BONE_A] = 1.0
_BONE_MATRIX[np.arange(len(BONES)), _BONE_B] = -1.0


class FrameValidator:
    """Validates frames of one stream: time order and units are remembered.

    ``rejected`` counts rejections by reason; ``accepted`` counts the rest.
    Nothing a stream sends raises anything but :class:`FrameRejected`.
    """

    def __init__(self, tracker_range: TrackerRange | None = None, max_time_jump_s: float = MAX_TIME_JUMP_S):
        if not (math.isfinite(max_time_jump_s) and max_time_jump_s > 0):
            raise InvalidInputError(f"max_time_jump_s must be > 0; got {max_time_jump_s!r}")
        self.range = tracker_range or TrackerRange()
        self.max_time_jump_s = max_time_jump_s
        self.rejected: dict[str, int] = {}
        self.accepted = 0
        self.last_t: float | None = None
        self.detected_units: str | None = None
        self.reanchored = 0
        """Times the stream's clock was believed to have jumped (see ``time_jump``)."""
        self._jumped: list[float] = []  # times of the frames in a row rejected as a jump

    def validate(self, obj: dict[str, Any] | str | bytes | SkeletonFrame) -> SkeletonFrame:
        """The frame as a SkeletonFrame, or raises FrameRejected (and counts it)."""
        try:
            frame = self._check(obj)
        except FrameRejected as e:
            self.rejected[e.reason] = self.rejected.get(e.reason, 0) + 1
            raise
        self.accepted += 1
        self.last_t = frame.t
        return frame

    def _check(self, obj: Any) -> SkeletonFrame:
        if isinstance(obj, SkeletonFrame):
            joints, conf, t, frame = obj.joints, obj.confidence, obj.t, obj.frame
            if not (np.all(np.isfinite(joints)) and np.all(np.isfinite(conf)) and math.isfinite(t)):
                raise FrameRejected("non_finite", "a joint, confidence or t is NaN or infinite")
        else:
            obj = _parse(obj)
            t, frame = _time(obj), _frame_name(obj)
            joints, conf = _joints(obj)
            scale = self._scale(obj.get("units"), joints)
            if scale != 1.0:
                joints = joints * scale
        self._check_range(joints, frame, conf)
        _check_bones(joints)
        self._check_time(t)
        if isinstance(obj, SkeletonFrame):
            return obj
        return checked_frame(t, joints, frame, conf)

    def _check_time(self, t: float) -> None:
        """Time order against the last accepted frame, or a believed jump (module docstring).

        Checked after everything else, so that only frames good in every other way
        count towards believing a jump.
        """
        last, jumped = self.last_t, self._jumped
        d = math.inf if last is None else t - last
        if last is None or 0.0 < d <= self.max_time_jump_s:
            jumped.clear()
            return
        if -self.max_time_jump_s <= d <= 0.0:  # repeated or a little late: never a new clock
            jumped.clear()
            raise FrameRejected("time_not_increasing", f"t = {t!r} s is not after {last!r} s")
        if jumped and 0.0 < t - jumped[-1] <= self.max_time_jump_s:
            jumped.append(t)
        else:
            jumped[:] = [t]
        if len(jumped) >= REANCHOR_FRAMES:
            jumped.clear()
            self.reanchored += 1
            return
        if d < 0.0:
            raise FrameRejected("time_not_increasing", f"t = {t!r} s is {-d:.3g} s before {last!r} s")
        raise FrameRejected(
            "time_jump",
            f"t = {t!r} s is {d:.3g} s after the last frame ({last!r} s); "
            f"valid: at most {self.max_time_jump_s:g} s",
        )

    def _scale(self, units: Any, joints: np.ndarray) -> float:
        """1 for metres, 1e-3 for millimetres."""
        head_neck_torso = joints[:3].ravel().tolist()
        looks = "mm" if max(map(abs, head_neck_torso)) > MM_THRESHOLD else "m"
        if units is None:
            if self.detected_units is None:
                self.detected_units = looks
            elif looks != self.detected_units:
                raise FrameRejected(
                    "bad_units", f"values look like {looks}; the stream was in {self.detected_units}"
                )
            units = looks
        elif units not in ("m", "mm"):
            raise FrameRejected("bad_units", f"units must be 'm' or 'mm'; got {units!r}")
        elif units != looks:
            raise FrameRejected("bad_units", f"declared {units!r} but the values look like {looks}")
        return 1.0 if units == "m" else 1e-3

    def _check_range(self, joints: np.ndarray, frame: str, conf: np.ndarray | None = None) -> None:
        r = self.range
        if frame == "camera" and r.measured_only and conf is not None:
            measured = np.asarray(conf, dtype=float) >= 1.0
            depth = joints[measured, 2] if measured.any() else joints[:, 2]
            lateral = float(np.abs(joints[:, :2]).max())
            ok = depth.min() >= r.camera_depth[0] and depth.max() <= r.camera_depth[1]
            if not (ok and lateral <= r.camera_lateral):
                self._range_error(joints, frame, measured if measured.any() else None)
            return
        (x0, y0, z0), (x1, y1, z1) = joints.min(axis=0).tolist(), joints.max(axis=0).tolist()
        lateral = max(-x0, x1, -y0, y1)
        if frame == "camera":
            ok = r.camera_depth[0] <= z0 and z1 <= r.camera_depth[1] and lateral <= r.camera_lateral
        else:
            ok = r.world_z[0] <= z0 and z1 <= r.world_z[1] and lateral <= r.world_xy
        if not ok:
            self._range_error(joints, frame)

    def _range_error(self, joints: np.ndarray, frame: str, measured: np.ndarray | None = None) -> None:
        r = self.range
        z = joints[:, 2]
        lateral = np.abs(joints[:, :2]).max(axis=1)
        if frame == "camera":
            deep = (z < r.camera_depth[0]) | (z > r.camera_depth[1])
            bad = (deep if measured is None else deep & measured) | (lateral > r.camera_lateral)
            lo, hi = r.camera_depth
            where = f"camera depth in [{lo}, {hi}] m, |x|, |y| <= {r.camera_lateral} m"
        else:
            bad = (lateral > r.world_xy) | (z < r.world_z[0]) | (z > r.world_z[1])
            where = f"world |x|, |y| <= {r.world_xy} m, z in [{r.world_z[0]}, {r.world_z[1]}] m"
        i = int(np.argmax(bad))
        raise FrameRejected(
            "out_of_range", f"{JOINT_NAMES[i]} at {np.round(joints[i], 3).tolist()} m (valid: {where})"
        )


def _parse(obj: Any) -> dict[str, Any]:
    if isinstance(obj, (str, bytes, bytearray)):
        try:
            obj = json.loads(obj)
        except (ValueError, RecursionError) as e:  # RecursionError: nested too deep to parse
            raise FrameRejected("not_json", f"{type(e).__name__}: {str(e)[:80]}") from None
    if not isinstance(obj, dict):
        raise FrameRejected("bad_field", f"a frame is a JSON object; got {type(obj).__name__}")
    return obj


def _time(obj: dict[str, Any]) -> float:
    t = obj.get("t")
    if isinstance(t, bool) or not isinstance(t, (int, float)):
        raise FrameRejected("bad_field", f"'t' must be a number of seconds; got {t!r}")
    try:
        t = float(t)
    except OverflowError:  # an integer beyond float
        raise FrameRejected("non_finite", f"'t' is an integer of {len(str(t))} digits") from None
    if not math.isfinite(t):
        raise FrameRejected("non_finite", f"'t' is {t!r}")
    return t


def _frame_name(obj: dict[str, Any]) -> FrameName:
    frame = obj.get("frame", "camera")
    if frame == "camera" or frame == "world":
        return "camera" if frame == "camera" else "world"
    raise FrameRejected("bad_field", f"'frame' must be 'camera' or 'world'; got {frame!r}")


def _joints(obj: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(15, 3) joints in the frame's units and (15,) confidences."""
    joints = obj.get("joints")
    if not isinstance(joints, dict):
        raise FrameRejected("bad_field", "'joints' must be an object: joint name -> [x, y, z]")
    joint_set = obj.get("joint_set", "openni")
    if joint_set not in _JOINT_SET_NAMES:
        raise FrameRejected("bad_field", f"'joint_set' must be one of {', '.join(_JOINT_SET_NAMES)}")
    names = JOINT_NAMES if joint_set == "openni" else JOINT_SETS[joint_set][0]
    pos = _named_values(joints, names, "joints", (3,))
    conf_obj = obj.get("confidence")
    if conf_obj is None:
        conf = np.ones(len(names))
    elif isinstance(conf_obj, dict):
        conf = _named_values(conf_obj, names, "confidence", (), default=1.0)
        if np.any((conf < 0) | (conf > 1)):
            raise FrameRejected("bad_field", "confidences must be in [0, 1]")
    else:
        raise FrameRejected("bad_field", "'confidence' must be an object: joint name -> [0, 1]")
    if joint_set == "openni":
        return pos, conf
    if joint_set == "azure_kinect":
        pos = pos @ np.diag([-1.0, -1.0, 1.0])  # Azure x right, y down -> Kinect x left, y up
    return map_joint_set(joint_set, pos, conf)


def _named_values(
    values: dict[str, Any],
    names: tuple[str, ...],
    what: str,
    shape: tuple[int, ...],
    default: float | None = None,
) -> np.ndarray:
    unknown = values.keys() - _NAME_SETS[names]
    if unknown:
        raise FrameRejected("bad_field", f"unknown {what} {sorted(unknown)[:3]} (valid: {', '.join(names)})")
    rows = [values.get(n, default) for n in names]
    if default is None and None in rows:
        missing = [n for n, r in zip(names, rows, strict=True) if r is None]
        raise FrameRejected("missing_joint", f"missing {', '.join(missing)} (all {len(names)} are required)")
    try:
        a = np.array(rows, dtype=float)
    except OverflowError:  # an integer beyond float
        raise FrameRejected("non_finite", f"{what} hold an integer too large for a number") from None
    except (TypeError, ValueError):
        raise FrameRejected("bad_field", f"{what} values must be numbers, [x, y, z] per joint") from None
    if a.shape != (len(names), *shape):
        raise FrameRejected("bad_field", f"{what} values must be {'[x, y, z]' if shape else 'numbers'}")
    if not math.isfinite(float(a.sum())):  # a NaN or inf anywhere makes the sum one
        i = int(np.argmax(~np.isfinite(a).reshape(len(names), -1).all(axis=1)))
        raise FrameRejected("non_finite", f"{what} of {names[i]} is {a[i].tolist()}")
    return a


def _check_bones(joints: np.ndarray) -> None:
    d = _BONE_MATRIX @ joints
    length2 = (d * d).sum(axis=1)
    bad = (length2 < _BONE_LO2) | (length2 > _BONE_HI2)
    if bad.any():
        i = int(np.argmax(bad))
        a, b = BONES[i]
        lo, hi = BONE_LIMITS[i]
        raise FrameRejected(
            "implausible_bone", f"{a}-{b} is {np.sqrt(length2[i]):.3f} m (valid: {lo:.2f} to {hi:.2f} m)"
        )


def checked_frame(t: float, joints: np.ndarray, frame: str, confidence: np.ndarray) -> SkeletonFrame:
    """A SkeletonFrame of values already checked here (shapes, finiteness): skips re-checking.

    SkeletonFrame's own checks cost as much as the rest of validation; the
    per-frame pipeline builds two frames per sample (camera, then world).
    """
    assert joints.shape == (15, 3) and confidence.shape == (15,)
    out = object.__new__(SkeletonFrame)
    for a in (joints, confidence):
        if a.flags.writeable:
            a.setflags(write=False)
    object.__setattr__(out, "t", float(t))
    object.__setattr__(out, "joints", joints)
    object.__setattr__(out, "frame", frame)
    object.__setattr__(out, "confidence", confidence)
    return out


def frame_to_json(frame: SkeletonFrame) -> dict[str, Any]:
    """The wire format of a SkeletonFrame (metres), e.g. for recording."""
    return {
        "t": frame.t,
        "frame": frame.frame,
        "units": "m",
        "joints": {n: [float(v) for v in frame.joints[i]] for i, n in enumerate(JOINT_NAMES)},
        "confidence": {n: float(frame.confidence[i]) for i, n in enumerate(JOINT_NAMES)},
    }
