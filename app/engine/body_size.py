"""The person's body size over an episode: the size of P the engine uses, kept while the tracker agrees.

P is computed per body size, heights binned to 5 cm (``BodySize.binned``); the
engine sizes the person from the frames since they last stopped. A person
whose height lies near the boundary of two bins was sized now in one, now in
the other: the tracker's noise is correlated over about a second (as a real
tracker's), so the median of a second of frames still wanders. Measured on
the simulated 1.62 m person in a wheelchair (bins 1.60 and 1.65 meet at
1.625 m): the median over the frames of one stop, 1.610-1.635 m from one stop
to the next within an episode. The robot then picked a placement from one
set and asked for the arm height of the other: asked for the 1.65 m person's
arm height, the 1.62 m person lifted the arm to 80 degrees where P's posture
is 75, and the shoulder goal failed at every placement the 1.60 m set offered
after it (8 requests where 2 do: ``tests/engine/test_body_size.py``).

The engine keeps the episode's size (:func:`kept_size`) while the measured
height stays within ``change_m`` of the mean of the heights that sized it (the
posture unchanged): the wander between two stops stays inside that (2.5 cm
at most above), a real change does not (a head lowered on request by 5 cm
moves the estimate 5.3 cm standing, 12 cm seated; sitting down or standing
up changes the posture).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from app.errors import InvalidInputError
from app.feasible.placements import BodySize
from app.interaction.head_height import measured_height
from app.skeleton import SkeletonFrame

CHANGE_M = 0.035  # [m] a measured height this far from the kept mean is a new size


@dataclass(frozen=True)
class KeptSize:
    """The size the engine uses and the mean of the measured heights [m] that agreed with it."""

    size: BodySize
    height_m: float
    n: int = 1


def kept_size(kept: KeptSize | None, frames: Iterable[SkeletonFrame], change_m: float = CHANGE_M) -> KeptSize:
    """The size to use now: ``kept`` (its mean updated) while the frames' height is within
    ``change_m`` [m] of its mean and the posture is the same; else the frames' own size, the bin
    of the same measured height (``measured_height``: the one rule a head lowering was asked by,
    so the size it predicted is the one used). The engine calls it once per stop it reads: each
    call adds one sample to the mean."""
    if not change_m > 0:
        raise InvalidInputError(f"the change of height must be a distance > 0 [m]; got {change_m!r}")
    height, seated = measured_height(frames)
    if kept is not None and kept.size.seated == seated and abs(height - kept.height_m) <= change_m:
        n = kept.n + 1
        return KeptSize(kept.size, kept.height_m + (height - kept.height_m) / n, n)
    return KeptSize(BodySize.binned(height, seated), height)
