"""Body parts B = {head, torso, left_arm, right_arm} from a world skeleton (paper 3.1).

The rule (every frame is right-handed; at yaw 0 a person facing the robot,
standing upright with arms hanging, has every part frame equal to world:
x towards the person's back, which is world +x, y towards the person's
right, world +y, z up):

- **lateral** direction l = unit(r_shoulder - l_shoulder) + unit(r_hip - l_hip)
  (only the pairs whose joints are trusted), normalised: the person's right.
- **user yaw** = atan2(-l_x, l_y): the heading of l turned by -90 degrees
  about z, projected on the floor. 0 when facing the robot, + when turned to
  the user's left (counter-clockwise from above).
- **torso**: position = the ``torso`` joint. z axis = unit(neck - pelvis)
  (pelvis = mid-hips), y axis = l made orthogonal to z, x = y cross z.
- **head**: position = the ``head`` joint; orientation = the torso's, swung by
  the shortest rotation that takes the torso's z axis onto unit(head - neck).
  (15 joints show the head's tilt, not where it looks; its heading is the
  torso's.)
- **arms**: position = the arm's centre of mass from Winter's segment masses
  (upper arm 0.028, forearm + hand 0.022 of body mass; centres at 0.436 of
  shoulder -> elbow and half of elbow -> palm); orientation = the torso's,
  swung by the shortest rotation that takes the torso's -z axis (hanging
  down) onto unit(elbow - shoulder). Hanging arms are ~ aligned with world.

Confidence: a joint with confidence < ``min_confidence`` is not trusted. A
part whose joints are not all trusted keeps its previous pose when a
previous state is given (the torso position falls back to the middle of neck
and pelvis first); with no previous state it is computed from the joints as
they are. The lateral direction uses whichever of the shoulder and hip pairs
is trusted.
"""

from __future__ import annotations

import math

import numpy as np

from app.body.parts import BODY_PARTS, BodyPartName, BodyPartPose, BodyState, check_part
from app.geometry import Pose
from app.skeleton import JOINT_INDEX, SkeletonFrame

MIN_CONFIDENCE = 0.5  # Kinect "inferred" joints (0.5) are used, "not tracked" (0) are not
UPPER_ARM_MASS, FOREARM_HAND_MASS = 0.028, 0.022  # fractions of body mass (Winter, Table 4.1)
UPPER_ARM_COM = 0.436  # fraction of shoulder -> elbow
_W_UPPER = UPPER_ARM_MASS / (UPPER_ARM_MASS + FOREARM_HAND_MASS)

_I = JOINT_INDEX
_HEAD, _NECK, _TORSO = _I["head"], _I["neck"], _I["torso"]
_LS, _RS, _LH, _RH = _I["left_shoulder"], _I["right_shoulder"], _I["left_hip"], _I["right_hip"]
_ARM = {side: (_I[f"{side}_shoulder"], _I[f"{side}_elbow"], _I[f"{side}_hand"]) for side in ("left", "right")}

Vec = tuple[float, float, float]
Quat = tuple[float, float, float, float]


def body_state(
    frame_world: SkeletonFrame, previous: BodyState | None = None, min_confidence: float = MIN_CONFIDENCE
) -> BodyState:
    """The pose of every body part and the user's yaw, by the module's rule.

    Plain float arithmetic on 3-vectors: numpy's per-call overhead would be
    most of the cost at this size (the pipeline runs it on every frame).
    """
    assert frame_world.frame == "world", "body parts are computed from world joints"
    j: list[Vec] = frame_world.joints.tolist()  # rows index like tuples
    ok = (frame_world.confidence >= min_confidence).tolist()
    prev = previous.parts if previous is not None else None
    lateral = _lateral(j, ok, previous)
    fresh: dict[BodyPartName, tuple[Vec, Quat]] = {}
    held: dict[str, BodyPartPose] = {}
    pelvis = _mid(j[_LH], j[_RH])
    if prev is not None and not (ok[_NECK] and ok[_LH] and ok[_RH]):
        held["torso"] = prev["torso"]
        q_torso: Quat = tuple(prev["torso"].quat.tolist())
        up: Vec = tuple(prev["torso"].pose.rotation[:, 2].tolist())
    else:
        up = _unit(_sub(j[_NECK], pelvis))
        y = _unit(_sub(lateral, _scale(up, _dot(lateral, up))))
        q_torso = _quat_from_axes(_cross(y, up), y, up)
        fresh["torso"] = (j[_TORSO] if ok[_TORSO] or prev is None else _mid(j[_NECK], pelvis), q_torso)
    if prev is not None and not (ok[_HEAD] and ok[_NECK]):
        held["head"] = prev["head"]
    else:
        fresh["head"] = (j[_HEAD], _qmul(_swing(up, _unit(_sub(j[_HEAD], j[_NECK]))), q_torso))
    for side, (s, e, h) in _ARM.items():
        name = check_part(f"{side}_arm")
        if prev is not None and not (ok[s] and ok[e] and ok[h]):
            held[name] = prev[name]
        else:
            fresh[name] = _arm(j[s], j[e], j[h], up, q_torso)
    parts = _poses(fresh) | held
    yaw = math.atan2(-lateral[0], lateral[1])
    if previous is not None and math.hypot(lateral[0], lateral[1]) < 0.3:
        yaw = previous.user_yaw  # lateral nearly vertical (lying down): heading undefined
    return BodyState(frame_world.t, {name: parts[name] for name in BODY_PARTS}, yaw)


def _arm(shoulder: Vec, elbow: Vec, hand: Vec, up: Vec, q_torso: Quat) -> tuple[Vec, Quat]:
    """Centre of mass and orientation of one arm (module docstring)."""
    upper = _add(shoulder, _scale(_sub(elbow, shoulder), UPPER_ARM_COM))
    com = _add(_scale(upper, _W_UPPER), _scale(_mid(elbow, hand), 1.0 - _W_UPPER))
    q = _qmul(_swing(_scale(up, -1.0), _unit(_sub(elbow, shoulder))), q_torso)
    return com, q


def _lateral(j: list[Vec], ok: list[bool], previous: BodyState | None) -> Vec:
    """Unit vector towards the person's right, from the trusted shoulder and hip pairs."""
    pairs = [(a, b) for a, b in ((_LS, _RS), (_LH, _RH)) if ok[a] and ok[b]]
    if not pairs:
        if previous is not None:
            return tuple(previous["torso"].pose.rotation[:, 1].tolist())
        pairs = [(_LS, _RS), (_LH, _RH)]
    v = (0.0, 0.0, 0.0)
    for a, b in pairs:
        v = _add(v, _unit(_sub(j[b], j[a])))
    return _unit(v)


def _add(a: Vec, b: Vec) -> Vec:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _sub(a: Vec, b: Vec) -> Vec:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _scale(a: Vec, k: float) -> Vec:
    return (a[0] * k, a[1] * k, a[2] * k)


def _mid(a: Vec, b: Vec) -> Vec:
    return (0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1]), 0.5 * (a[2] + b[2]))


def _dot(a: Vec, b: Vec) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: Vec, b: Vec) -> Vec:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _unit(v: Vec) -> Vec:
    n = math.sqrt(_dot(v, v))
    return (v[0] / n, v[1] / n, v[2] / n) if n > 1e-9 else (0.0, 0.0, 1.0)


def _swing(a: Vec, b: Vec) -> Quat:
    """Quaternion of the shortest rotation taking unit vector a onto unit vector b."""
    c = _dot(a, b)
    if c < -0.999999:  # opposite: a half turn about an axis perpendicular to a
        x = _unit(_cross(a, (1.0, 0.0, 0.0) if abs(a[0]) < 0.9 else (0.0, 1.0, 0.0)))
        return (x[0], x[1], x[2], 0.0)
    v = _cross(a, b)
    n = math.sqrt(_dot(v, v) + (1.0 + c) ** 2)
    return (v[0] / n, v[1] / n, v[2] / n, (1.0 + c) / n)


def _qmul(a: Quat, b: Quat) -> Quat:
    """Hamilton product a * b, (qx, qy, qz, qw)."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    )


def _quat_from_axes(x: Vec, y: Vec, z: Vec) -> Quat:
    """Quaternion (qw >= 0) of the rotation whose columns are the axes x, y, z."""
    m00, m11, m22 = x[0], y[1], z[2]
    tr = m00 + m11 + m22
    if tr > 0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = ((y[2] - z[1]) / s, (z[0] - x[2]) / s, (x[1] - y[0]) / s, 0.25 * s)
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q = (0.25 * s, (y[0] + x[1]) / s, (z[0] + x[2]) / s, (y[2] - z[1]) / s)
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q = ((y[0] + x[1]) / s, 0.25 * s, (z[1] + y[2]) / s, (z[0] - x[2]) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q = ((z[0] + x[2]) / s, (z[1] + y[2]) / s, 0.25 * s, (x[1] - y[0]) / s)
    n = math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2)
    sign = -1.0 if q[3] < 0 else 1.0
    return (sign * q[0] / n, sign * q[1] / n, sign * q[2] / n, sign * q[3] / n)


def _poses(fresh: dict[BodyPartName, tuple[Vec, Quat]]) -> dict[str, BodyPartPose]:
    """BodyPartPoses built in one read-only array, without Pose's checks.

    The values are finite and the quaternions unit by construction; Pose's
    own checks would cost more than computing them.
    """
    if not fresh:
        return {}
    a = np.array([(*p, *q) for p, q in fresh.values()])
    a.setflags(write=False)  # its slices are read-only too
    out: dict[str, BodyPartPose] = {}
    for row, name in zip(a, fresh, strict=True):
        pose = object.__new__(Pose)
        object.__setattr__(pose, "position", row[:3])
        object.__setattr__(pose, "quat", row[3:])
        out[name] = BodyPartPose(name, pose)
    return out
