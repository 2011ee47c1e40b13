"""How far a simulated user can go: limits as vision sees them, the robot's base, the arm's range."""

from __future__ import annotations

import numpy as np
import pytest

from app.body.person import HANGING, PersonModel, Placement
from app.simuser.bodyview import body_state_of, part_values
from app.simuser.limits import parse_limit
from app.simuser.motion import YAW, X, make_state
from app.simuser.occlusion import Dropouts, occludes
from app.simuser.reach import BodyKinematics, arm_pose_for_height, arm_state_for_height, furthest_allowed

KIN = BodyKinematics(PersonModel(1.83))
START = make_state(Placement(1.4, 0.0, 0.2), HANGING, HANGING)


def test_part_values_are_what_vision_computes():
    rng = np.random.default_rng(0)
    states = np.repeat(START[None], 5, axis=0)
    states[:, 4:10] += rng.uniform(0, 1.0, (5, 6))  # the arms (app.simuser.motion.ARMS)
    joints = KIN.joints(states)
    keys = tuple((p, a) for p in ("head", "torso", "left_arm", "right_arm") for a in ("x", "y", "z", "yaw"))
    values = part_values(joints, keys)
    for i in range(5):
        state = body_state_of(joints[i])
        assert values[i] == pytest.approx([state.value(p, a) for p, a in keys], abs=1e-12)


def test_a_move_stops_where_the_limit_is_as_vision_sees_it():
    target = START.copy()
    target[X] -= 0.8
    stop = furthest_allowed(KIN, START, target, (parse_limit("head.x > 0.9"),))
    assert stop.blocked_by == "head.x > 0.9"
    end = START + stop.fraction * (target - START)
    head_x = body_state_of(KIN.joints(end)[0]).value("head", "x")
    assert 0.9 < head_x < 0.903  # just before the bound, never past it


def test_a_move_away_from_a_limit_or_along_it_is_free():
    back = START.copy()
    back[X] += 0.3
    assert furthest_allowed(KIN, START, back, (parse_limit("head.x > 0.9"),)).fraction == 1.0
    turn = START.copy()
    turn[YAW] -= 0.3
    assert furthest_allowed(KIN, START, turn, (parse_limit("torso.yaw < 0.35"),)).fraction == 1.0


def test_the_robot_base_stops_a_walk_through_it():
    target = START.copy()
    target[X] = -1.0
    stop = furthest_allowed(KIN, START, target, ())
    assert stop.blocked_by == "robot"
    end = START + stop.fraction * (target - START)
    assert KIN.robot_distance(end)[0] == pytest.approx(0.35, abs=2e-3)


def test_raising_an_arm_part_by_flexion_reaches_the_height():
    z0 = part_values(KIN.joints(START), (("right_arm", "z"),))[0, 0]
    up = arm_state_for_height(KIN, START, "right", 0.25)
    assert part_values(KIN.joints(up), (("right_arm", "z"),))[0, 0] == pytest.approx(z0 + 0.25, abs=0.005)
    assert np.array_equal(up[4:7], START[4:7])  # the left arm does not move
    assert arm_pose_for_height(KIN, START, "right", 0.25).flexion == pytest.approx(up[7])
    far = arm_state_for_height(KIN, START, "right", 5.0)  # out of reach: as high as the shoulder allows
    assert part_values(KIN.joints(far), (("right_arm", "z"),))[0, 0] > z0 + 0.4


def test_line_of_sight_and_dropouts():
    cam, head = np.array([0.1, 0.0, 1.8]), np.array([[1.2, 0.0, 1.7]])
    assert occludes(cam, head, np.array([[0.6, 0.02, 1.76]]), 0.1)
    assert not occludes(cam, head, np.array([[0.6, 0.3, 1.76]]), 0.1)
    assert not occludes(cam, head, np.array([[1.3, 0.0, 1.7]]), 0.1)  # behind the person
    assert not occludes(cam, head, np.zeros((0, 3)), 0.1)
    d = Dropouts(np.random.default_rng(0), 1.0, 1.0, 0.0)
    d.update(0.0, True)
    assert d.lost(0.5) and not d.lost(1.01)
    d.update(0.5, True)  # the same occlusion: no new draw
    assert len(d.intervals) == 1
    d.update(1.2, True)  # the dropout ended with the arm still in the way: draw again
    assert len(d.intervals) == 2
