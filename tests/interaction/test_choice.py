"""The placement whose request plan asks least, the posture and a head lowering counted."""

from __future__ import annotations

import numpy as np
import pytest

from app.body.person import PersonModel, Placement
from app.feasible.placements import BodySize, FeasibleSet, FeasibleSetParams, part_values_at, robust_mask
from app.interaction.choice import Option, choose_placement, feasible_neighbours, plan_counts
from app.interaction.planner import POSTURE_LAST, plan_interactions
from app.learning.constraints import Constraint
from app.learning.selection import SelectionSettings, select_placement
from app.skeleton import SkeletonFrame
from app.vision.body_parts import body_state

PARAMS = FeasibleSetParams(
    n_x=5, n_y=5, n_yaw=5, x_range=(0.8, 1.2), y_range=(-0.2, 0.2), yaw_range_deg=(-20, 20)
)


def lattice_set(feasible: np.ndarray) -> FeasibleSet:
    pts = PARAMS.candidates()
    values = part_values_at(PersonModel(1.7, False), pts)
    f = feasible.ravel().astype(bool)
    return FeasibleSet("hat", BodySize(1.7, False), PARAMS, pts, f, robust_mask(f, PARAMS), values)


def cell(ix: int, iy: int, iw: int) -> int:
    return int(np.ravel_multi_index((ix, iy, iw), (5, 5, 5)))


def test_the_fewest_requests_win_over_a_placement_whose_six_neighbours_are_all_feasible():
    # A = (x 1.0, y 0.1, yaw 0), all six neighbours feasible: two moves from (1.2, 0, 0), closer and
    # sideways. B = (x 1.0, y 0, yaw 0), five of six (not x = 1.1): one move, closer.
    f = np.zeros((5, 5, 5), dtype=bool)
    f[1:4, 2:5, 1:4] = True
    f[3, 2, 2] = False
    f[2, 1, 2] = True
    P = lattice_set(f)
    old = select_placement(P, (1.2, 0.0, 0.0), [], SelectionSettings(), np.random.default_rng(0))
    assert old.placement == pytest.approx(tuple(P.placements[cell(2, 3, 2)]))  # the rule before: A
    nb = feasible_neighbours(P)
    a, b = cell(2, 3, 2), cell(2, 2, 2)
    assert nb[a] == 6 and nb[b] == 5
    c = choose_placement([Option(P)], (1.2, 0.0, 0.0), [])
    assert c.placement == pytest.approx(tuple(P.placements[b])) and c.requests == 1


def test_plan_counts_are_the_requests_plan_interactions_makes():
    rng = np.random.default_rng(3)
    P = lattice_set(np.ones((5, 5, 5), dtype=bool))
    model = PersonModel(1.7, False)
    for _ in range(20):
        x, y, yaw = rng.uniform((0.8, -0.2, -0.4), (1.3, 0.2, 0.4))
        body = body_state(SkeletonFrame(0.0, model.skeleton(Placement(x, y, yaw)), "world"))
        cur = (float(body["torso"].position[0]), float(body["torso"].position[1]), float(body.user_yaw))
        counts = plan_counts(P, cur, fixed=1)
        for i in rng.choice(len(P.placements), 10):
            plan = plan_interactions(body, P.placements[i], settings=POSTURE_LAST, z_targets={"head": 0.0})
            assert counts[i] == len(plan)


def test_a_head_lowering_is_weighed_against_a_placement_change_and_taken_when_it_asks_less():
    f_far = np.zeros((5, 5, 5), dtype=bool)
    f_far[0:3, 0:3, 0:3] = True  # the placement needs x, y and a turn from where the person is
    here = np.zeros((5, 5, 5), dtype=bool)
    here[3:5, 1:4, 1:4] = True  # with the head 10 cm lower: a placement where the person is
    far, low = lattice_set(f_far), lattice_set(here)
    cur = (1.2, 0.0, 0.0)
    c = choose_placement([Option(far), Option(low, head_z=1.5)], cur, [])
    assert c.option is not None and c.option.head_z == 1.5 and c.requests == 1
    assert c.placement == pytest.approx(cur)
    near = np.zeros((5, 5, 5), dtype=bool)
    near[2:5, 1:4, 1:4] = True  # unlowered, one step closer: as few requests, no lowering
    c = choose_placement([Option(lattice_set(near)), Option(low, head_z=1.5)], (1.3, 0.0, 0.0), [])
    assert c.option is not None and c.option.head_z is None and c.requests == 1


def test_active_constraints_and_failed_placements_rule_placements_out():
    P = lattice_set(np.ones((5, 5, 5), dtype=bool))
    cur = (1.2, 0.0, 0.0)
    keep_back = Constraint("head", "x", ">", 1.25)  # no placement is beyond it
    assert choose_placement([Option(P)], cur, [keep_back]).placement is None
    c = choose_placement([Option(P)], cur, [], excluded=[cur])
    assert c.placement is not None and c.requests == 1 and c.placement != pytest.approx(cur)
