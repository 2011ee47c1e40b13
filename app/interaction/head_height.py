"""When a goal on the head is too high for every placement: ask the paper's ``down(x)`` on the head.

The feasible set P holds placements on the floor (x, y, yaw) for one body
size; a placement moves the person sideways, never down. For a person tall
enough that the robot's arm cannot reach above their head anywhere (a hat
10 cm above the head of a 2 m person), P is empty and no repositioning on
the floor can help, but a lower head can: "Please lower your head 10 cm"
(the person bends the knees or, seated, slumps and leans forwards;
``app.simuser.reach.head_state_for_height``).

The engine sizes a person from the tracked head (:func:`measured_height`:
head height when standing, head above hips when seated), so a person who has
lowered the head by d is served by P of the size estimated from the same
frames with the head d lower (:func:`body_size_of`). This module finds the
smallest d in ``STEPS_M`` for which that P is not empty and returns the head
height to ask for; ``None`` when P already serves the body,
the template has no goal on the head, or no lowering within reach helps (the
engine then says ``no_placement`` before any request, as before). A stop
short teaches ``head.z > where it stopped`` as any other down request
(``app.learning.constraints``), and a later episode asks no lower than that.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import replace

import numpy as np

from app.body.parts import BodyState
from app.errors import InvalidInputError
from app.feasible.placements import BodySize, FeasibleSet, estimate_height
from app.learning.constraints import Constraint
from app.skeleton import JOINT_INDEX, SkeletonFrame
from app.tasks.template import Template

STEPS_M = (0.05, 0.10, 0.15)  # [m] head lowerings tried, least first (a person bends the knees ~25 cm)
_HEAD = JOINT_INDEX["head"]


def measured_height(frames: Iterable[SkeletonFrame], head_dz: float = 0.0) -> tuple[float, bool]:
    """(height [m], seated) of the person in the recent frames: the engine's one sizing rule.

    Seated by majority; the height is the median of the frames' estimates of that posture
    (``estimate_height``: one frame is noisy), *not binned*: the bin is taken of the median
    (:func:`body_size_of`), never the median of binned frames. Binning is a step, so a median of
    bins can fall between two bins (an even count straddling an edge: 1.60 and 1.65 give 1.625,
    rounded half to even to 1.60) where the median height (1.627 m) lies in the 1.65 m bin;
    and the engine's kept size (``app.engine.body_size``) compares and averages the measured
    heights themselves, so its bin must be the bin of that same number. ``head_dz`` [m]: as it
    would be with the head that much higher (lower if < 0), which is all a lowering changes in
    the estimate (the head's height standing, its height above the hips seated).
    """
    est = [estimate_height(_head_moved(f, head_dz) if head_dz else f) for f in frames]
    if not est:
        raise InvalidInputError("a body size needs at least one tracked frame")
    seated = sum(s for _, s in est) * 2 > len(est)
    return float(np.median([h for h, s in est if s == seated])), seated


def body_size_of(frames: Iterable[SkeletonFrame], head_dz: float = 0.0) -> BodySize:
    """The engine's body size: the bin of :func:`measured_height` (``head_dz`` as there)."""
    return BodySize.binned(*measured_height(frames, head_dz))


def _head_moved(frame: SkeletonFrame, dz: float) -> SkeletonFrame:
    j = frame.joints.copy()
    j[_HEAD, 2] += dz
    return replace(frame, joints=j)


def head_target(
    template: Template,
    feasible_sets: Callable[[str, BodySize], FeasibleSet],  # the engine's FeasibleSets port
    frames: Sequence[SkeletonFrame],
    body: BodyState,
    constraints: Iterable[Constraint] = (),
    steps_m: tuple[float, ...] = STEPS_M,
    size: BodySize | None = None,
) -> float | None:
    """Head height [m] to ask for, or None (see the module docstring).

    ``frames``: the recent world frames the engine sizes the person from.
    Every known ``head.z >`` constraint (learned or a therapist's) bounds the
    lowering: no step below it is asked, whatever its confidence (a person is
    not asked twice to lower the head beyond where it stopped). ``size``: the engine's size
    of the person now (``app.engine.body_size``), if not the frames' own.
    """
    if not any(g.part == "head" for g in template.goals):
        return None
    if len(feasible_sets(template.name, size or body_size_of(frames))):
        return None
    z = body.value("head", "z")
    floor = max((c.bound for c in constraints if head_floor(c)), default=float("-inf"))
    for d in steps_m:
        if not d > 0:
            raise InvalidInputError(f"a head lowering must be a positive distance [m]; got {d!r}")
        if z - d < floor:
            return None
        if len(feasible_sets(template.name, body_size_of(frames, -d))):
            return z - d
    return None


def head_floor(c: Constraint) -> bool:
    """A known lower bound on the head's height (``head.z >``): no lowering is asked below it."""
    return c.part == "head" and c.axis == "z" and c.op == ">"
