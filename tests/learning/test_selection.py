"""Pose selection: the paper's uniform policy and fewest-requests, on a hand-made P."""

import numpy as np
import pytest

from app.errors import UnknownNameError
from app.feasible.placements import BodySize, FeasibleSet, FeasibleSetParams, robust_mask
from app.learning.selection import SelectionSettings, select_placement


class C:  # the constraint fields selection reads
    def __init__(self, part, axis, op, bound):
        self.part, self.axis, self.op, self.bound = part, axis, op, bound


def make_set(feasible_fn):
    params = FeasibleSetParams(
        x_range=(0.3, 1.3), y_range=(-0.5, 0.5), yaw_range_deg=(-30, 30), n_x=21, n_y=21, n_yaw=7
    )
    pl = params.candidates()
    feas = np.array([feasible_fn(*p) for p in pl])
    values = np.zeros((len(pl), 4, 4))
    values[:, :, 0] = pl[:, [0]]  # every part at the placement's x (enough for these tests)
    values[:, :, 1] = pl[:, [1]]
    values[:, :, 2] = 1.7
    values[:, :, 3] = pl[:, [2]]
    return FeasibleSet("hat", BodySize(1.7, False), params, pl, feas, robust_mask(feas, params), values)


P = make_set(lambda x, y, yaw: 0.5 <= x <= 0.8 and -0.3 <= y <= 0.1)


def test_fewest_requests_moves_only_the_axis_that_is_off():
    sel = select_placement(P, (1.2, 0.0, 0.0), [], SelectionSettings(), np.random.default_rng(0))
    x, y, yaw = sel.placement
    assert sel.requests == 1
    assert abs(y) < 1e-9 and abs(yaw) < 1e-9
    assert 0.5 < x <= 0.8  # robust: not on the edge of P


def test_fewest_requests_keeps_a_margin_from_constraints():
    s = SelectionSettings(margin_m=0.04)
    sel = select_placement(P, (1.2, 0.0, 0.0), [C("head", "x", ">", 0.7)], s, np.random.default_rng(0))
    assert sel.placement[0] >= 0.7 + 0.04


def test_no_placement_when_constraints_exclude_all_of_P():
    sel = select_placement(
        P, (1.2, 0.0, 0.0), [C("head", "x", ">", 0.9)], SelectionSettings(), np.random.default_rng(0)
    )
    assert sel.placement is None and sel.candidates == 0


def test_paper_policy_is_uniform_over_satisfying_placements_and_seeded():
    s = SelectionSettings(policy="paper")
    picks = [
        select_placement(P, (1.2, 0, 0), [C("torso", "y", "<", 0.0)], s, np.random.default_rng(i)).placement
        for i in range(200)
    ]
    xs = np.array(picks)
    assert np.all(xs[:, 1] < 0.0)
    assert len({tuple(p) for p in picks}) > 50  # spread over P, not one favourite
    again = select_placement(P, (1.2, 0, 0), [], s, np.random.default_rng(5)).placement
    assert again == select_placement(P, (1.2, 0, 0), [], s, np.random.default_rng(5)).placement


def test_unknown_policy_lists_the_valid_ones():
    with pytest.raises(UnknownNameError, match="fewest-requests"):
        SelectionSettings(policy="random")


def test_robust_mask_drops_the_rim_of_the_feasible_region():
    assert P.robust.sum() < P.feasible.sum()
    assert np.all(P.feasible[P.robust])
