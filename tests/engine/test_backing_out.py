"""A person who came closer to the gripper: the engine's plan backs the arm out of their margin.

The fakes of ``tests/engine/conftest.py`` with the real planner: the right gripper rests where
the person's padded model (their capsule body grown by its 5 cm margin) reaches it, clear of
their body itself, as after the person stepped towards a gripper holding a sleeve at them.
"""

from __future__ import annotations

import numpy as np
import pytest

from app.body.capsules import skeleton_grid
from app.body.occupancy import OccupancyGrid
from app.body.person import PersonModel, Placement
from app.engine import events as ev
from app.skeleton import SkeletonFrame
from tests.engine.conftest import Person, Robot


class BodyPerson(Person):
    """The fake person with their real padded model as the occupancy grid."""

    def occupancy_grid(self, frame: SkeletonFrame) -> OccupancyGrid:
        return skeleton_grid(frame.joints)


@pytest.fixture(scope="module")
def planner():
    from app.planning.planner import Planner

    return Planner()


def _placement_at_the_gripper(planner, q: np.ndarray) -> tuple[float, float, float]:
    arm = planner.baxter.arm("right")
    g = arm.gripper_pose(q).position
    checker = planner.checker("right")
    for x in np.arange(0.45, 0.9, 0.005):
        p = (float(x), float(g[1]) - 0.3, 0.0)
        joints = PersonModel(1.7).skeleton(Placement(*p))
        checker.set_environment(skeleton_grid(joints), None)
        inside = bool(checker.collisions(q)) and all("gripper" in a for a, _ in checker.collisions(q))
        checker.set_environment(skeleton_grid(joints, margin=0.0), None)
        clear = checker.is_valid(q)
        planner._env["right"].grid = None  # the planner sets its padded grid again
        if inside and clear:
            return p
    pytest.skip("no placement put the resting gripper alone inside the person's margin")


def test_the_arm_backs_out_of_the_margin_of_a_person_who_came_closer_and_goes_on(engine_run, planner):
    rest = {a: planner.baxter.arm(a).home for a in ("left", "right")}
    place = _placement_at_the_gripper(planner, rest["right"])
    r = engine_run("hat", person=BodyPerson(placement=place), placements=(place,), robot=Robot(rest))
    r.episode.planner = planner
    r.until_done(60.0)
    plans = r.events(ev.PlanAttempted)
    assert plans[0].status == "ok" and "backed the gripper" in plans[0].reason, plans[0].reason
    assert not any("start configuration is in collision" in p.reason for p in plans)
    assert r.episode.outcome == "success" and r.finished.requests == 0
