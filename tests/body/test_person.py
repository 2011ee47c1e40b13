"""The vectorised person model agrees with the scalar one, and crouching moves the body, not the feet."""

from __future__ import annotations

import numpy as np

from app.body.person import (
    ArmPose,
    PersonModel,
    Placement,
    placements_to_world,
    skeletons_person_frame,
)
from app.skeleton import JOINT_INDEX


def test_batch_skeletons_equal_the_scalar_model():
    rng = np.random.default_rng(0)
    for model in (PersonModel(1.83), PersonModel(1.62, seated=True)):
        left, right = rng.uniform(0, 2.5, (20, 3)), rng.uniform(0, 2.5, (20, 3))
        left[0] = (np.pi / 2, 0.0, 0.3)  # arm straight ahead: the degenerate elbow case
        batch = skeletons_person_frame(model, left, right)
        for i in range(20):
            one = model.skeleton_person_frame(ArmPose(*left[i]), ArmPose(*right[i]))
            np.testing.assert_allclose(batch[i], one, atol=1e-12)


def test_batch_placements_equal_placement_to_world():
    model = PersonModel(1.75)
    pts = model.skeleton_person_frame()[None].repeat(3, axis=0)
    x, y, yaw = np.array([1.0, 0.8, 1.2]), np.array([0.0, -0.3, 0.2]), np.array([0.0, 0.5, -1.0])
    world = placements_to_world(pts, x, y, yaw)
    for i in range(3):
        np.testing.assert_allclose(world[i], Placement(x[i], y[i], yaw[i]).to_world(pts[i]), atol=1e-12)


def test_bending_the_knees_lowers_the_head_but_not_the_feet():
    model = PersonModel(1.83)
    rest = np.zeros((1, 3)) + (0.0, 0.12, 0.15)
    j = skeletons_person_frame(model, rest, rest, np.array([-0.2]))[0]
    j0 = skeletons_person_frame(model, rest, rest)[0]
    assert np.isclose(j[JOINT_INDEX["head"], 2], j0[JOINT_INDEX["head"], 2] - 0.2)
    assert np.isclose(j[JOINT_INDEX["left_foot"], 2], j0[JOINT_INDEX["left_foot"], 2])
    assert np.isclose(j[JOINT_INDEX["left_knee"], 2], j0[JOINT_INDEX["left_knee"], 2] - 0.1)
