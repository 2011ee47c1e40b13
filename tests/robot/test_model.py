"""Baxter's kinematic model: FK against the URDF itself, and the home configurations."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest

from app.body.capsules import skeleton_grid
from app.body.person import PersonModel, Placement, wheelchair
from app.geometry import rot_z
from app.robot.collision import CollisionChecker
from app.robot.model import default_baxter

MIRROR = np.array([-1.0, 1.0, -1.0, 1.0, -1.0, 1.0, -1.0])  # left arm = right arm seen in a mirror


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp = np.cos(r), np.sin(r), np.cos(p), np.sin(p)
    Rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    Ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    return rot_z(y) @ Ry @ Rx


def _urdf_chain_at_zero(urdf: str, tip: str) -> np.ndarray:
    """T_base_tip at q = 0 by composing the URDF joints' origins (independent of pinocchio)."""
    joints = {j.find("child").get("link"): j for j in ET.parse(urdf).getroot().findall("joint")}
    T = np.eye(4)
    link = tip
    while link in joints:
        j = joints[link]
        o = j.find("origin")
        xyz = [float(v) for v in (o.get("xyz", "0 0 0").split())] if o is not None else [0, 0, 0]
        rpy = [float(v) for v in (o.get("rpy", "0 0 0").split())] if o is not None else [0, 0, 0]
        Tj = np.eye(4)
        Tj[:3, :3], Tj[:3, 3] = _rpy(*rpy), xyz
        T = Tj @ T
        link = j.find("parent").get("link")
    assert link == "base"
    return T


def test_base_is_on_the_pedestal_0_924_m_above_the_floor():
    b = default_baxter()
    assert np.allclose(b.T_world_base.position, [0.0, 0.0, 0.924])
    assert np.allclose(b.arm("right").T_world_base.position, [0.0, 0.0, 0.924])


@pytest.mark.parametrize("arm", ["left", "right"])
def test_gripper_at_q0_matches_the_urdf_chain(arm):
    b = default_baxter()
    T = _urdf_chain_at_zero(str(b.assets.urdf), f"{arm}_gripper")
    pose = b.arm(arm).gripper_pose(np.zeros(7))
    assert np.allclose(pose.position, T[:3, 3] + [0.0, 0.0, 0.924], atol=1e-6)
    assert np.allclose(pose.rotation, T[:3, :3], atol=1e-6)


def test_gripper_z_axis_is_the_approach_axis_along_the_fingers():
    a = default_baxter().arm("right")
    q = np.zeros(7)
    grip, hand = a.gripper_pose(q), a.frame_pose(q, "right_hand_link")
    z = grip.rotation[:, 2]
    along = grip.position - hand.position
    assert np.dot(z, along / np.linalg.norm(along)) > 0.99  # the gripper frame lies ahead along +z


@pytest.mark.parametrize("arm", ["left", "right"])
def test_home_is_within_limits_self_collision_free_and_tucked(arm):
    b = default_baxter()
    a = b.arm(arm)
    assert a.within_limits(a.home)
    assert np.all(a.home - a.lower > 0.05) and np.all(a.upper - a.home > 0.05)
    c = CollisionChecker(b, arm)
    assert c.is_valid(a.home), c.collisions(a.home)
    assert a.gripper_pose(a.home).position[0] < 0.45
    for frame in (f"{arm}_{j}" for j in ("upper_elbow", "lower_forearm", "wrist", "hand_link")):
        assert a.frame_pose(a.home, frame).position[0] < 0.45, frame


def test_left_home_mirrors_right_home():
    b = default_baxter()
    assert np.allclose(b.arm("left").home, b.arm("right").home * MIRROR)
    pr, pl = (b.arm(a).gripper_pose(b.arm(a).home).position for a in ("right", "left"))
    assert np.allclose(pr * [1, -1, 1], pl, atol=0.01)


@pytest.mark.parametrize("height", [1.55, 1.95])
def test_homes_are_clear_of_a_person_standing_at_half_a_metre(height, person_grid):
    b = default_baxter()
    grid = person_grid(height, x=0.5)
    for arm in ("left", "right"):
        c = CollisionChecker(b, arm)
        c.set_environment(grid)
        assert c.is_valid(b.arm(arm).home)
        assert c.clearance(b.arm(arm).home) > 0.03


def test_homes_are_clear_of_a_wheelchair_user():
    b = default_baxter()
    pl = Placement(0.75, 0.0)
    grid = skeleton_grid(PersonModel(1.75, seated=True).skeleton(pl), boxes=wheelchair().boxes, box_frame=pl)
    for arm in ("left", "right"):
        c = CollisionChecker(b, arm)
        c.set_environment(grid)
        assert c.is_valid(b.arm(arm).home)
