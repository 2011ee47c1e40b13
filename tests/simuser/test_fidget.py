"""A simulated person's fidget never sweeps a body part through the robot's gripper (issue 12)."""

from __future__ import annotations

import numpy as np

from app.body.person import Placement
from app.clock import SimulatedClock
from app.simuser.fidget import Fidgets
from app.simuser.profile import load_profile
from app.simuser.reach import arm_state_for_height
from app.simuser.user import SimulatedUser
from app.skeleton import JOINT_INDEX
from app.vision.camera import load_camera


def test_an_arm_raise_whose_hand_would_pass_through_a_gripper_is_not_made():
    user = SimulatedUser(load_profile("tall"), load_camera(), seed=0, clock=SimulatedClock(),
                         start=Placement(1.0, 0.0, 0.0))  # fmt: skip
    kin, held = user.kin, user._base.at(0.0)
    fidgets = Fidgets(np.random.default_rng(0), kin, user.profile)
    raised = kin.clamp(arm_state_for_height(kin, held, "left", 0.12))
    offset = raised - held
    path = kin.joints(held + np.linspace(0, 1, 41)[:, None] * offset)[:, JOINT_INDEX["left_hand"]]
    start, end = path[0], path[-1]
    # a gripper on the hand's way, mid-raise, further from the hand's end than from its start
    mid = path[np.argmax(np.linalg.norm(path - start, axis=1) > 0.5 * np.linalg.norm(end - start))]
    gripper = mid + 0.02 * (mid - (start + end) / 2) / max(np.linalg.norm(mid - (start + end) / 2), 1e-9)
    fidgets.grippers = gripper[None]
    d = lambda p: float(np.linalg.norm(p - gripper))  # noqa: E731
    assert d(end) >= d(start) or d(end) > 0.3  # its end alone would not count as towards the robot
    assert fidgets._towards_robot(held, offset)  # its path does
    fidgets.grippers = (gripper + np.array([0.0, 0.0, 1.5]))[None]  # a gripper far above: free to fidget
    assert not fidgets._towards_robot(held, offset)
