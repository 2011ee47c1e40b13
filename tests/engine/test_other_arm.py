"""Each plan request carries where the other arm really is (the planner plans around it).

The backpack's first three goals move Baxter's right arm (the left strap,
ending over the person's left shoulder); the fourth plans the left arm. That
plan must keep clear of the right arm where it stopped, not of its home pose:
the planner otherwise keeps its last (at first: home) idea of the other arm.
The ports are the engine tests' fakes (tests/engine/conftest.py: each goal is
reached by turning the first joint 0.3 rad, every request kept); the template,
the body parts, the goals and the engine are the real ones.
"""

from __future__ import annotations

import numpy as np

PLACEMENT = (0.7, 0.0, 0.0)  # [m, m, rad] a standing person of 1.75 m, tracked, still
LEFT_REST, RIGHT_REST = np.full(7, 0.1), np.full(7, -0.1)  # [rad] where each arm starts


def test_each_plan_request_carries_the_other_arms_actual_position(
    engine_run, fake_person, fake_robot, fake_sets
):
    r = engine_run(
        "backpack",
        person=fake_person(1.75, PLACEMENT),
        robot=fake_robot({"left": LEFT_REST.copy(), "right": RIGHT_REST.copy()}),
        sets=fake_sets([PLACEMENT], height_m=1.75),
        plan_seconds=0.3,
    )
    r.until_done(120.0)
    assert r.episode.outcome == "success"
    requests = r.planner.requests
    assert [q.arm for q in requests] == ["right"] * 3 + ["left"] * 3
    right_after = requests[2].q_start + np.eye(7)[0] * 0.3  # where the left strap left it
    first_left = requests[3]
    assert first_left.other_arm_q is not None
    np.testing.assert_allclose(first_left.other_arm_q, right_after)  # not its home, not its start
    for q in requests[:3]:  # the left arm had not moved: where it stood from the start
        np.testing.assert_allclose(q.other_arm_q, LEFT_REST)
