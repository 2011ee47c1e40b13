"""The feasible set P: built with the real robot, cached on disk, consistent with vision."""

from __future__ import annotations

import numpy as np
import pytest

from app.body.parts import AXES, BODY_PARTS
from app.body.person import PersonModel, Placement
from app.errors import InvalidInputError
from app.experiments.cli import COARSE
from app.feasible.placements import (
    BodySize,
    FeasibleSetParams,
    estimate_body_size,
    feasible_set,
    part_values_at,
    robust_mask,
    set_key,
)
from app.skeleton import SkeletonFrame
from app.vision.body_parts import body_state

SMALL = FeasibleSetParams(
    x_range=(0.5, 1.3), y_range=(-0.4, 0.2), yaw_range_deg=(0, 0), n_x=9, n_y=7, n_yaw=1
)


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("DRESSING_CACHE_DIR", str(tmp_path))
    return tmp_path


def test_part_values_match_the_vision_rule_at_every_placement():
    person = PersonModel(1.7, seated=True)
    placements = np.array([[0.8, -0.2, 0.3], [1.1, 0.4, -0.7], [0.5, 0.0, 0.0]])
    values = part_values_at(person, placements)
    for i, (x, y, yaw) in enumerate(placements):
        state = body_state(SkeletonFrame(0.0, person.skeleton(Placement(x, y, yaw))))
        expected = [[state.value(p, a) for a in AXES] for p in BODY_PARTS]
        np.testing.assert_allclose(values[i], expected, atol=1e-9)


@pytest.mark.slow
def test_hat_is_feasible_in_front_of_the_right_arm_and_not_far_away(cache):
    P = feasible_set("hat", BodySize(1.7, False), SMALL, show_progress=False)
    assert P.feasible.any(), "no placement where Baxter can put a hat on a 1.7 m person"
    far = P.placements[:, 0] >= 1.25
    assert not P.feasible[far].any(), "a head 1.25 m away is beyond Baxter's reach"
    assert np.all(P.feasible[P.robust])
    head_x = P.values("head", "x")
    np.testing.assert_allclose(head_x, P.placements[:, 0], atol=0.05)  # the head is above the feet


@pytest.mark.slow
def test_cache_returns_the_same_set_and_keys_differ_by_body_and_params(cache):
    a = feasible_set("hat", BodySize(1.6, True), SMALL, show_progress=False)
    files = list((cache / "feasible").glob("hat-*.npz"))
    assert len(files) == 1
    b = feasible_set("hat", BodySize(1.6, True), SMALL, show_progress=False)
    np.testing.assert_array_equal(a.feasible, b.feasible)
    np.testing.assert_array_equal(a.placements, b.placements)
    text = "name = 'hat'"
    assert set_key(text, BodySize(1.6, True), SMALL) != set_key(text, BodySize(1.6, False), SMALL)
    assert set_key(text, BodySize(1.6, True), SMALL) != set_key(text, BodySize(1.6, True), COARSE)


def test_a_corrupt_cache_file_is_rebuilt(cache):
    params = FeasibleSetParams(
        x_range=(1.3, 1.4), y_range=(0.0, 0.0), yaw_range_deg=(0, 0), n_x=2, n_y=1, n_yaw=1
    )
    P = feasible_set("hat", BodySize(1.7, False), params, show_progress=False)
    path = next((cache / "feasible").glob("hat-*.npz"))
    path.write_bytes(b"not a numpy file")
    again = feasible_set("hat", BodySize(1.7, False), params, show_progress=False)
    np.testing.assert_array_equal(P.feasible, again.feasible)


def test_robust_cells_have_every_lattice_neighbour_feasible():
    params = FeasibleSetParams(n_x=5, n_y=5, n_yaw=3)
    f = np.zeros((5, 5, 3), dtype=bool)
    f[1:4, 1:4, :] = True
    r = robust_mask(f.ravel(), params).reshape(5, 5, 3)
    assert r[2, 2, 1] and r.sum() == 1  # only the centre: yaw ends are on the lattice's edge


def test_body_size_is_estimated_from_the_tracked_skeleton():
    for h in (1.55, 1.62, 1.83, 1.95):
        for seated in (False, True):
            j = PersonModel(h, seated).skeleton(Placement(0.8, 0.1, 0.2))
            est = estimate_body_size(SkeletonFrame(0.0, j))
            assert est.seated == seated
            assert abs(est.height_m - h) <= 0.03


def test_implausible_body_height_is_refused():
    with pytest.raises(InvalidInputError, match="height"):
        feasible_set("hat", BodySize(0.1, False), SMALL)


def _assert_seated_sleeve_served(P, indices, body: BodySize) -> None:
    """The planner serves every goal of the seated sleeve at each of P's placements ``indices``."""
    from app.body.capsules import skeleton_grid
    from app.body.person import wheelchair
    from app.feasible.placements import posture_arms
    from app.planning.planner import Planner
    from app.planning.types import PlanRequest
    from app.robot.model import default_baxter
    from app.tasks.loader import load_template
    from app.tasks.template import instantiate

    template = load_template("jacket_sleeve")
    person = PersonModel(body.height_m, True)
    baxter = default_baxter()
    planner = Planner(baxter)
    for i in indices:
        pl = Placement(*P.placements[i])
        joints = person.skeleton(pl, *posture_arms(template, True))
        grid = skeleton_grid(joints, 0.02, boxes=wheelchair().boxes, box_frame=pl)
        q = baxter.arm("right").home
        for goal in instantiate(template, body_state(SkeletonFrame(0.0, joints))):
            res = planner.plan(PlanRequest(goal.arm, q, goal, grid, seed=1, time_budget_s=0.5))
            assert res.ok, f"placement {P.placements[i]}: {goal.name}: {res.reason}"
            q = res.path[-1]


@pytest.mark.slow
def test_placements_of_p_are_served_by_the_planner_for_a_seated_sleeve(cache):
    """P and the planner share one collision model: where P says yes, a plan exists.

    (P once used a thinner person than the planner, whose grid is padded by a
    voxel: the seated sleeve's P had 2000 placements and the planner served
    none of them.)
    """
    body = BodySize(1.6, True)
    P = feasible_set("jacket_sleeve", body, COARSE, show_progress=False)
    assert P.feasible.sum() >= 3
    rng = np.random.default_rng(0)
    _assert_seated_sleeve_served(P, rng.choice(np.flatnonzero(P.feasible), 3, replace=False), body)


@pytest.mark.slow
def test_the_tall_seated_person_can_be_served_the_sleeve_facing_the_robot():
    """P of the 1.83 m seated person (sized 1.85 m) has placements facing the robot in front of it.

    They needed a turn of 20-40 degrees besides coming closer and raising the arm (3 requests
    where 2 do): the sleeve's hand goal lay on the planner's padded hand, and facing the robot
    only a narrow elbow branch clear of Baxter's head reached it, which P's 12-attempt IK never
    found (models/tasks/jacket_sleeve.toml). Where P says yes facing the robot, the planner
    serves every goal.
    """
    from app.feasible.placements import neighbour_counts

    body = BodySize(1.85, True)
    P = feasible_set("jacket_sleeve", body, show_progress=False)  # the default lattice, as the engine's
    nb = neighbour_counts(P.feasible, P.params)
    x_axis = np.abs(P.placements[:, 1]) < 0.06  # in front of the robot, facing it
    facing = P.feasible & (nb >= 5) & (np.abs(P.placements[:, 2]) < 1e-9) & x_axis
    assert facing.any(), "no placement facing the robot in front of it: the person must turn as well"
    _assert_seated_sleeve_served(P, np.flatnonzero(facing), body)
