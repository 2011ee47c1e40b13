"""The person as they stand still: the mean of the tracked frames since they stopped (Algorithm 1 line 3).

The goals follow the tracked arm's full pose and the planner's grid is built
from the tracked joints. Taken from the one latest frame, both carry the
tracker's noise (6 mm on the trunk, more on elbows and hands): enough to put
a goal held 14 cm from the arm inside the planner's padded model of it
("all solutions collide") at a placement P checked on the noise-free
posture. Measured on the jacket sleeve with the simulated person: with the
tracker's noise switched off no goal failed at a placement of P; with it, 2
in 5 of the tall seated person's episodes asked one request more.

The robot starts only after the person has been stopped for the settle time
(1 s), so the frames since they stopped show one still posture: their mean
has the noise divided by the square root of their number (about 5 for
30 frames) and no lag. At most ``window_s`` of frames are used, and only
those since the person stopped (a move before is not this posture).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from app.body.parts import BodyState
from app.errors import InvalidInputError
from app.skeleton import SkeletonFrame
from app.vision.body_parts import body_state

WINDOW_S = 1.0  # [s] of frames averaged at most (the engine's settle time)


def steady_frame(
    frames: Sequence[SkeletonFrame], since_t: float, window_s: float = WINDOW_S
) -> SkeletonFrame:
    """The mean world frame of ``frames`` taken at or after ``since_t`` and within ``window_s`` of the last.

    The last frame alone when no other qualifies; its time and confidence are the result's.
    """
    if not frames:
        raise InvalidInputError("a steady frame needs at least one tracked frame")
    last = frames[-1]
    if last.frame != "world":
        raise InvalidInputError(f"a steady frame is made of world frames; got {last.frame!r}")
    t0 = max(since_t, last.t - window_s)
    use = [f for f in frames if f.t >= t0 - 1e-9 and f.frame == "world"] or [last]
    if len(use) == 1:
        return use[0]
    joints = np.mean([f.joints for f in use], axis=0)
    return SkeletonFrame(last.t, joints, "world", last.confidence)


def steady_body(
    frames: Sequence[SkeletonFrame], since_t: float, window_s: float = WINDOW_S
) -> tuple[SkeletonFrame, BodyState]:
    """:func:`steady_frame` and its body parts (the vision module's rule)."""
    frame = steady_frame(frames, since_t, window_s)
    return frame, body_state(frame)
