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
        return np.asarray(pts_person) @ rot_z(self.yaw).T + np.array([self.x, self.y, 0.0])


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
