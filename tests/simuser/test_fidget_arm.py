"""The simulated person keeps its own moves clear of the robot's whole arm, not only of the grippers.

`simulate table1 --as-paper` counted a tall person's body against Baxter's
upper shoulder link during a halt: the fidget's keep-away knew only the
grippers. Here the right arm is halted with its elbow forwards and its
gripper tucked in by the pedestal; the person stands in front of the elbow.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.body.person import Placement
from app.clock import SimulatedClock
from app.robot.arm_body import ArmBody
from app.robot.collision import CollisionChecker
from app.robot.model import default_baxter
from app.simuser import calibration as cal
from app.simuser.fidget import Fidgets
from app.simuser.motion import STATE_SIZE, X
from app.simuser.profile import load_profile
from app.simuser.user import SimulatedUser
from app.vision.camera import load_camera

ELBOW_OUT = np.array([0.0, -0.2, 0.0, 2.4, 0.0, 0.0, 0.0])  # upper arm forwards, forearm folded back down


@pytest.fixture(scope="module")
def arms():
    baxter = default_baxter()
    body = ArmBody({a: CollisionChecker(baxter, a) for a in ("left", "right")})
    halted = {"left": baxter.arm("left").home, "right": ELBOW_OUT}
    grippers = np.array([baxter.arm(a).gripper_se3(q).translation for a, q in halted.items()])
    return body, halted, grippers, {a: baxter.arm(a).home for a in ("left", "right")}


def _person(x: float):
    user = SimulatedUser(load_profile("tall"), load_camera(), seed=0, clock=SimulatedClock(),
                         start=Placement(x, -0.5, 0.0))  # fmt: skip
    return user, Fidgets(np.random.default_rng(0), user.kin, user.profile), user._base.at(0.0)


def _gap(fidgets: Fidgets, state: np.ndarray, spheres) -> float:
    centres, radii = spheres
    joints = fidgets.kin.joints(state[None])[0]
    return float((np.linalg.norm(joints[:, None] - centres[None], axis=-1) - radii).min())


def test_a_step_towards_a_halted_arms_elbow_is_not_made_though_no_gripper_is_near(arms):
    body, halted, grippers, _ = arms
    spheres = body.spheres(halted)
    _, fidgets, held = _person(0.85)
    step = np.zeros(STATE_SIZE)
    step[X] = -cal.FIDGET_AMPLITUDE_M  # a fidget's shift straight towards the robot
    assert _gap(fidgets, held, spheres) > cal.FIDGET_KEEP_AWAY_M  # clear of the arm where it stands
    assert _gap(fidgets, held + step, spheres) < cal.FIDGET_KEEP_AWAY_M  # the step brings it near
    fidgets.grippers = grippers
    g = np.linalg.norm(fidgets.kin.joints((held + step)[None])[0][:, None] - grippers[None], axis=-1).min()
    assert g > cal.FIDGET_KEEP_AWAY_M, "no gripper near: the grippers alone allow the step"
    assert not fidgets._towards_robot(held, step)
    fidgets.arm_body = lambda: spheres
    assert fidgets._towards_robot(held, step)  # the whole arm refuses it
    assert not fidgets._towards_robot(held, -step)  # a step away is still made


def test_a_fidgets_return_waits_while_the_arm_has_come_into_its_way(arms):
    body, halted, _, home = arms
    user, fidgets, held = _person(0.73)
    arm_at = {"now": body.spheres(home)}  # both arms at home: far from the person
    fidgets.arm_body = lambda: arm_at["now"]
    away = np.zeros(STATE_SIZE)
    away[X] = cal.FIDGET_AMPLITUDE_M  # the fidget: a step back, away from the robot
    out, t_back = 0.6, 1.8
    fidgets.timeline.add(0.0, out, away)
    fidgets.timeline.add(t_back, out, np.zeros(STATE_SIZE))
    fidgets._back = (t_back, out)
    # meanwhile the engine re-planned and the arm halted with its elbow where the person stood
    arm_at["now"] = body.spheres(halted)
    assert _gap(fidgets, held + away, arm_at["now"]) > _gap(fidgets, held, arm_at["now"])
    assert _gap(fidgets, held, arm_at["now"]) < cal.FIDGET_KEEP_AWAY_M
    assert fidgets.hold_back(0.0, 1.0, held) == np.inf  # not yet time to go back: nothing changes
    assert fidgets.hold_back(1.7, 1.8 + 1 / 30, held) == pytest.approx(t_back)  # held out there
    np.testing.assert_allclose(fidgets.timeline.at(t_back + 0.4), away)  # was half way back by then
    arm_at["now"] = body.spheres(home)  # the arm moved away: the person goes back
    t_retry = fidgets._back[0]
    assert fidgets.hold_back(t_retry - 0.01, t_retry + 0.01, held) == np.inf
    np.testing.assert_allclose(fidgets.timeline.at(t_retry + out + 0.01), np.zeros(STATE_SIZE), atol=1e-9)


def test_the_simulated_episode_shows_the_person_the_whole_arm():
    from app.engine.simulated_robot import SimulatedBaxter
    from app.session.world import World

    world = World.__new__(World)  # only what arm_spheres_of needs: the robot model and the checkers
    world.baxter, world._audit, world._arm_body = default_baxter(), {}, None
    robot = SimulatedBaxter(world.baxter, {"left": world.baxter.arm("left").home, "right": ELBOW_OUT})
    centres, radii = world.arm_spheres_of(robot)(0.0)
    assert len(centres) == len(radii) > 20  # every link of both arms, not two gripper points
    assert centres[:, 0].max() > 0.3 and (radii > 0).all()
