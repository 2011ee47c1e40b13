"""Cases C and D as the paper defines them: the robot's first pose is one the person cannot reach.

Section 4.1: "In Column C, the user has one constraint, and the robot
initially selects a user-infeasible pose. Thus the robot first makes an
infeasible user-repositioning request and must detect this." With uniform
sampling from P the robot's first pose crosses a limit in only part of the
episodes; the rest never meet the limit and are, in the paper's terms, case B
episodes of a seated person. ``first_pose = "user-infeasible"`` keeps the
paper's definition: a trial whose first pose lies inside the person's limits is
stopped in the tick of that choice (before the person could answer its
first request) and drawn again with the next seed,
up to ``MAX_DRAWS`` times; the result counts the draws discarded.

A pose is user-infeasible when a body part P expects at it (the placement's
values in P for this person's body size) lies beyond one of the person's true
limits by more than a request's tolerance on that axis: the robot can then
detect that the person did not comply (a miss within tolerance is a met
expectation, as in the paper's verify_expectation).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace

import numpy as np

from app.engine.events import EpisodeEvent, PlacementChosen
from app.errors import InfeasibleTaskError
from app.expectation import axis_tolerance
from app.experiments.trial import TrialResult, TrialSpec, run_trial
from app.feasible.placements import BodySize
from app.interaction.planner import DEFAULT_TOLERANCE
from app.session.world import World

FIRST_POSES: tuple[str, ...] = ("any", "user-infeasible")
MAX_DRAWS = 1000  # C keeps about 1 draw in 14 (each stopped about 2 s into the episode)


def user_infeasible(world: World, spec: TrialSpec, placement: Sequence[float]) -> bool:
    """The person, placed at ``placement`` (x, y, yaw), would have a part beyond a limit (and tolerance)."""
    P = world.feasible_sets(spec.template, BodySize.binned(spec.profile.height_m, spec.profile.seated))
    d = P.placements - np.asarray(placement, dtype=float)
    d[:, 2] = (d[:, 2] + np.pi) % (2 * np.pi) - np.pi
    i = int(np.argmin(np.einsum("ij,ij->i", d, d)))
    tol = np.asarray(DEFAULT_TOLERANCE, dtype=float)
    return any(
        lim.excess(float(P.values(lim.part, lim.axis)[i])) > axis_tolerance(tol, lim.axis)
        for lim in spec.profile.limits
    )


def run_case(world: World, spec: TrialSpec, max_duration_s: float = 400.0) -> TrialResult:
    """One trial of ``spec``'s case: as drawn, or (``first_pose``) redrawn until the case holds."""
    if spec.first_pose == "any" or not spec.profile.limits:
        return run_trial(world, spec, max_duration_s)
    rng = np.random.default_rng(spec.seed)
    seed = spec.seed
    for discarded in range(MAX_DRAWS):
        wrong = _FirstPose(world, replace(spec, seed=seed))
        r = run_trial(world, replace(spec, seed=seed), max_duration_s, stop_if=wrong)
        if not wrong.stopped:
            return replace(r, discarded_draws=discarded)
        seed = int(rng.integers(2**31))
    raise InfeasibleTaskError(
        f"{spec.profile.name}: no first pose crossed a limit in {MAX_DRAWS} draws (case {spec.case})"
    )


class _FirstPose:
    """``stop_if`` for run_trial: stop at the first pose chosen when the person could reach it."""

    def __init__(self, world: World, spec: TrialSpec):
        self.world, self.spec = world, spec
        self.judged = False
        self.stopped = False

    def __call__(self, events: Sequence[EpisodeEvent]) -> bool:
        if self.judged:
            return False
        chosen = next((e for e in events if isinstance(e, PlacementChosen)), None)
        if chosen is None:
            return False
        self.judged = True
        self.stopped = not user_infeasible(self.world, self.spec, chosen.placement)
        return self.stopped
