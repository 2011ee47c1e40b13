"""The simulated user's ground truth: what really happened, for tests and evaluation."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from app.body.parts import BodyState
from app.body.person import ArmPose, Placement
from app.simuser.bodyview import body_state_of
from app.simuser.limits import Limit
from app.simuser.motion import DZ, arm_of, placement_of
from app.simuser.profile import UserProfile
from app.simuser.reach import BodyKinematics, Stop


@dataclass(frozen=True)
class Response:
    """What the person did with one request on the screen."""

    t_shown: float
    """Time [s] the request appeared."""
    action: str
    part: str
    amount: float
    """[m] or [rad], as requested."""
    followed: bool
    """False: the person ignored it (probability 1 - compliance)."""
    t_start: float
    """Time [s] the person started to move (shown + reaction time)."""
    duration: float
    """Length [s] of the move (0 when ignored or blocked at once)."""
    stop: Stop
    """How much of the move was made and what stopped it."""

    @property
    def stopped_short(self) -> bool:
        return self.followed and self.stop.blocked_by is not None


@dataclass(frozen=True)
class GroundTruth:
    """The true person at one time."""

    t: float
    """Time [s]."""
    placement: Placement
    """True placement on the floor (x, y [m], yaw [rad]) in world."""
    left_arm: ArmPose
    right_arm: ArmPose
    body_dz: float
    """[m] knees bent (< 0) or on the toes (> 0)."""
    limits: tuple[Limit, ...]
    """The hidden true limits."""
    joints_world: np.ndarray
    """(15, 3) noise-free joints [m] in world."""
    moving: bool
    """Some joint moves faster than ``calibration.MOVING_SPEED_MPS`` (5 cm/s): a requested,
    operator or fidget move is under way and not in its last creeping millimetres."""
    fidgeting: bool
    tracked: bool
    """False during a tracking dropout (no frames)."""
    seated: bool
    screen_text: str
    """What Baxter's screen shows."""
    responses: tuple[Response, ...]
    """Every request so far and what the person did."""

    def body_state(self) -> BodyState:
        """Body parts as vision would compute them from the noise-free joints."""
        return body_state_of(self.joints_world, self.t)

    def value(self, part: str, axis: str) -> float:
        return self.body_state().value(part, axis)

    def violated_limits(self) -> tuple[Limit, ...]:
        state = self.body_state()
        return tuple(lim for lim in self.limits if not lim.allows(state.value(lim.part, lim.axis)))


def ground_truth_of(
    t: float,
    state: np.ndarray,
    kin: BodyKinematics,
    profile: UserProfile,
    joints: np.ndarray | None = None,
    **kw: Any,
) -> GroundTruth:
    joints = kin.joints(state)[0] if joints is None else joints
    joints.setflags(write=False)
    return GroundTruth(
        t=t,
        placement=placement_of(state),
        left_arm=arm_of(state, "left"),
        right_arm=arm_of(state, "right"),
        body_dz=float(state[DZ]),
        limits=profile.limits,
        joints_world=joints,
        seated=profile.seated,
        **kw,
    )
