"""A person model in the 15-joint OpenNI set, from anthropometric ratios.

Segment lengths and joint heights are fractions of body height H from
Drillis & Contini (1966), as tabulated in D. A. Winter, *Biomechanics and
Motor Control of Human Movement*, 4th ed., Fig. 4.1: shoulder (acromion)
0.818 H, chin 0.870 H, greater trochanter (hip) 0.530 H, knee 0.285 H, ankle
0.039 H, shoulder width 0.259 H, upper arm 0.186 H, forearm 0.146 H, hand
0.108 H, thigh 0.245 H, shank 0.246 H. OpenNI's joints are not landmarks:
its ``head`` is the centre of the head (between chin and crown), its ``neck``
sits just above the shoulder line, ``torso`` is mid-trunk, ``hand`` the palm
centre (wrist + half a hand), ``foot`` the ankle.

Person frame: origin on the floor below the pelvis; at yaw 0 the person faces
the robot, i.e. looks along world -x, with their left towards world -y and
their right towards +y (DESIGN section 2). A :class:`Placement` maps it to
world: rotation ``yaw`` about +z, then translation ``(x, y, 0)``.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from app.errors import InvalidInputError
from app.geometry import rot_z
from app.skeleton import JOINT_INDEX, N_JOINTS

# Fractions of height (Drillis & Contini 1966 via Winter, see module docstring).
HEAD_CENTRE = (1.0 + 0.870) / 2.0
NECK = 0.835
SHOULDER = 0.818
TORSO = 0.670
HIP = 0.530
KNEE = 0.285
ANKLE = 0.039
SHOULDER_HALF_WIDTH = 0.259 / 2.0
HIP_HALF_WIDTH = 0.05  # hip joint centres, narrower than the 0.191 H hip breadth
UPPER_ARM = 0.186
FOREARM_TO_PALM = 0.146 + 0.108 / 2.0
THIGH = 0.245
SHANK = 0.246

# Wheelchair (ISO 7176-5 typical adult chair): seat surface 0.50 m high.
SEAT_HEIGHT = 0.50  # [m]
HIP_ABOVE_SEAT = 0.08  # [m] hip joint centre above the seat surface
MIN_HEIGHT, MAX_HEIGHT = 1.0, 2.3  # [m] heights the model accepts


@dataclass(frozen=True)
class Placement:
    """Where the person is on the floor: position [m] and yaw [rad] in world."""

    x: float
    y: float
    yaw: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x", "y", "yaw"):
            v = getattr(self, name)
            if not np.isfinite(v):
                raise InvalidInputError(f"placement {name} must be finite; got {v!r}")

    def as_array(self) -> np.ndarray:
        return np.array([self.x, self.y, self.yaw])

    def to_world(self, pts_person: np.ndarray) -> np.ndarray:
        """Map (N, 3) points from the person frame to world."""
        return np.asarray(np.asarray(pts_person) @ rot_z(self.yaw).T + np.array([self.x, self.y, 0.0]))


@dataclass(frozen=True)
class ArmPose:
    """One arm's pose: angles [rad] of the upper arm and the elbow.

    ``flexion`` raises the arm forwards (0: hanging, pi/2: pointing ahead),
    ``abduction`` raises it sideways away from the body, ``elbow`` bends the
    forearm forwards from the upper arm's line.
    """

    flexion: float = 0.0
    abduction: float = 0.12
    elbow: float = 0.15


HANGING = ArmPose()
ON_ARMRESTS = ArmPose(flexion=0.25, abduction=0.2, elbow=1.35)


@dataclass(frozen=True)
class Wheelchair:
    """Boxes of a wheelchair in the person frame: (centre (3,), half extents (3,))."""

    boxes: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...]


def wheelchair() -> Wheelchair:
    """A standard manual wheelchair around a seated person (person frame)."""
    s = SEAT_HEIGHT
    return Wheelchair(
        boxes=(
            ((-0.05, 0.0, s - 0.03), (0.23, 0.23, 0.03)),  # seat
            ((0.20, 0.0, s + 0.25), (0.03, 0.23, 0.25)),  # backrest
            ((0.05, -0.30, 0.32), (0.30, 0.02, 0.30)),  # left wheel
            ((0.05, 0.30, 0.32), (0.30, 0.02, 0.30)),  # right wheel
            ((-0.42, 0.0, 0.10), (0.08, 0.20, 0.02)),  # footrest
        )
    )


@dataclass(frozen=True)
class PersonModel:
    """Body size and posture: the parts of a person that a placement moves."""

    height_m: float
    seated: bool = False

    def __post_init__(self) -> None:
        if not (MIN_HEIGHT <= self.height_m <= MAX_HEIGHT):
            raise InvalidInputError(
                f"height_m must be in [{MIN_HEIGHT}, {MAX_HEIGHT}] m; got {self.height_m!r}"
            )

    @property
    def hip_height(self) -> float:
        return SEAT_HEIGHT + HIP_ABOVE_SEAT if self.seated else HIP * self.height_m

    def skeleton_person_frame(
        self, left_arm: ArmPose | None = None, right_arm: ArmPose | None = None
    ) -> np.ndarray:
        """(15, 3) joints [m] in the person frame."""
        H = self.height_m
        default = ON_ARMRESTS if self.seated else HANGING
        left_arm = left_arm or default
        right_arm = right_arm or default
        dz = self.hip_height - HIP * H  # seated: the trunk drops onto the seat
        j = np.zeros((N_JOINTS, 3))

        def put(name: str, x: float, y: float, z: float) -> None:
            j[JOINT_INDEX[name]] = (x, y, z)

        put("head", 0.0, 0.0, HEAD_CENTRE * H + dz)
        put("neck", 0.0, 0.0, NECK * H + dz)
        put("torso", 0.0, 0.0, TORSO * H + dz)
        for side, sign in (("left", -1.0), ("right", 1.0)):
            shoulder = np.array([0.0, sign * SHOULDER_HALF_WIDTH * H, SHOULDER * H + dz])
            arm = left_arm if side == "left" else right_arm
            elbow, hand = _arm_joints(shoulder, arm, sign, H)
            put(f"{side}_shoulder", *shoulder)
            put(f"{side}_elbow", *elbow)
            put(f"{side}_hand", *hand)
            hip = np.array([0.0, sign * HIP_HALF_WIDTH * H, self.hip_height])
            put(f"{side}_hip", *hip)
            if self.seated:  # thighs forwards (-x), shanks down
                knee = hip + np.array([-THIGH * H, 0.0, 0.0])
                foot = knee + np.array([0.0, 0.0, -SHANK * H])
                foot[2] = max(foot[2], 0.12)  # on the footrest
            else:
                knee = np.array([0.0, hip[1], KNEE * H])
                foot = np.array([0.0, hip[1], ANKLE * H])
            put(f"{side}_knee", *knee)
            put(f"{side}_foot", *foot)
        return j

    def skeleton(
        self,
        placement: Placement,
        left_arm: ArmPose | None = None,
        right_arm: ArmPose | None = None,
    ) -> np.ndarray:
        """(15, 3) joints [m] in world for a placement."""
        return placement.to_world(self.skeleton_person_frame(left_arm, right_arm))


def _arm_joints(shoulder: np.ndarray, arm: ArmPose, sign: float, H: float) -> tuple[np.ndarray, np.ndarray]:
    """Elbow and palm positions; ``sign`` is -1 for the left arm (towards -y)."""
    f, a = arm.flexion, arm.abduction
    upper = np.array([-np.sin(f) * np.cos(a), sign * np.sin(a), -np.cos(f) * np.cos(a)])
    upper /= np.linalg.norm(upper)
    ahead = np.array([-1.0, 0.0, 0.0])  # the person's forward direction
    perp = ahead - upper * float(ahead @ upper)
    if np.linalg.norm(perp) < 1e-6:  # arm points straight ahead: bend upwards
        perp = np.array([0.0, 0.0, 1.0])
    perp /= np.linalg.norm(perp)
    fore = np.cos(arm.elbow) * upper + np.sin(arm.elbow) * perp
    elbow = shoulder + UPPER_ARM * H * upper
    return elbow, elbow + FOREARM_TO_PALM * H * fore


# --- Vectorised skeletons (the simulated user makes thousands per second) ---

ARM_ANGLES = 3  # flexion, abduction, elbow: the columns of an arm-angle array


def arm_angles(arm: ArmPose) -> np.ndarray:
    """(3,) [rad] flexion, abduction, elbow of an arm pose."""
    return np.array([arm.flexion, arm.abduction, arm.elbow])


def _arm_joints_batch(
    shoulder: np.ndarray, ang: np.ndarray, sign: float, H: float
) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`_arm_joints`: shoulder (N, 3), ang (N, 3) -> elbow, palm (N, 3)."""
    f, a, e = ang[:, 0], ang[:, 1], ang[:, 2]
    ca = np.cos(a)
    upper = np.stack([-np.sin(f) * ca, sign * np.sin(a), -np.cos(f) * ca], axis=1)  # unit already
    # perp = ahead - upper (ahead . upper), ahead = -x, normalised; degenerate -> +z
    perp = -upper * (-upper[:, :1])
    perp[:, 0] -= 1.0
    n = np.linalg.norm(perp, axis=1)
    bad = n < 1e-6
    perp[bad] = (0.0, 0.0, 1.0)
    n[bad] = 1.0
    perp /= n[:, None]
    fore = np.cos(e)[:, None] * upper + np.sin(e)[:, None] * perp
    elbow = shoulder + UPPER_ARM * H * upper
    return elbow, elbow + FOREARM_TO_PALM * H * fore


@functools.lru_cache(maxsize=64)
def _rest_skeleton(height_m: float, seated: bool) -> np.ndarray:
    j = PersonModel(height_m, seated).skeleton_person_frame(HANGING, HANGING)
    j.setflags(write=False)
    return j


def skeletons_person_frame(
    model: PersonModel,
    left: np.ndarray,
    right: np.ndarray,
    body_dz: np.ndarray | None = None,
    lean: np.ndarray | None = None,
) -> np.ndarray:
    """(N, 15, 3) joints [m] in the person frame for N postures at once.

    ``left``, ``right``: (N, 3) arm angles (see :func:`arm_angles`). ``body_dz``
    (N,) [m] lowers (< 0) or raises (> 0) the body above the knees: a standing
    person bends the knees or rises on the toes, a seated one slumps or sits
    up. The knees move by half of it, the feet stay. ``lean`` (N,) [rad]
    pitches the trunk forwards (> 0, towards -x) about the line through the
    hip joints: head, neck, torso and shoulders turn with it, and the arms
    with the shoulders (their angles are the trunk's); hips, knees and feet
    stay. With ``body_dz = lean = 0`` row i
    equals ``model.skeleton_person_frame(ArmPose(*left[i]), ArmPose(*right[i]))``.
    """
    left = np.atleast_2d(np.asarray(left, dtype=float))
    right = np.atleast_2d(np.asarray(right, dtype=float))
    n = left.shape[0]
    j = np.broadcast_to(_rest_skeleton(model.height_m, model.seated), (n, N_JOINTS, 3)).copy()
    for side, sign, ang in (("left", -1.0, left), ("right", 1.0, right)):
        shoulder = j[:, JOINT_INDEX[f"{side}_shoulder"]]
        elbow, hand = _arm_joints_batch(shoulder, ang, sign, model.height_m)
        j[:, JOINT_INDEX[f"{side}_elbow"]] = elbow
        j[:, JOINT_INDEX[f"{side}_hand"]] = hand
    if lean is not None:
        th = np.broadcast_to(np.asarray(lean, dtype=float), (n,))
        if th.any():
            c, s = np.cos(th)[:, None], np.sin(th)[:, None]
            up = j[:, _UPPER_BODY]
            dx, dz_ = up[:, :, 0], up[:, :, 2] - model.hip_height
            up[:, :, 0] = dx * c - dz_ * s
            up[:, :, 2] = model.hip_height + dx * s + dz_ * c
            j[:, _UPPER_BODY] = up
    if body_dz is not None:
        dz = np.broadcast_to(np.asarray(body_dz, dtype=float), (n,))
        j[:, :, 2] += dz[:, None] * BODY_DZ_SHARE
    return j


_UPPER_BODY = np.array([i for n, i in JOINT_INDEX.items() if not n.endswith(("hip", "knee", "foot"))])
"""Joints a lean turns with the trunk: head, neck, torso, shoulders, elbows, hands."""


BODY_DZ_SHARE = np.array(
    [0.0 if n.endswith("foot") else 0.5 if n.endswith("knee") else 1.0 for n in JOINT_INDEX]
)
"""How much of a body height change each joint takes (feet 0, knees 1/2, the rest 1)."""


def placements_to_world(pts_person: np.ndarray, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """Vectorised :meth:`Placement.to_world`: (N, J, 3) points and (N,) placements -> world."""
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    px, py = pts_person[:, :, 0], pts_person[:, :, 1]
    out = np.empty_like(pts_person)
    out[:, :, 0] = c * px - s * py + np.asarray(x)[:, None]
    out[:, :, 1] = s * px + c * py + np.asarray(y)[:, None]
    out[:, :, 2] = pts_person[:, :, 2]
    return out
