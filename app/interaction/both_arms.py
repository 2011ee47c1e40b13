"""Both arms lifted in one request: "Please raise both arms 15 cm" (the paper's up(x), two parts).

A task done with both arms held up (the seated backpack: both arms forwards
to 75 degrees) used to be asked one arm at a time, ``up(x)`` on the left arm
and then on the right: two requests before the robot could place anything,
where a person hears one instruction ("raise both arms"). Each request on
Baxter's screen is one turn of the person's (and counts as one in the
episode's requests), so the two heights are joined into one request on both
arms when they go the same way by amounts the screen shows alike (within
``skip_m``, the least move worth a request); each arm keeps its own
expectation, so that a stop short teaches a constraint on the arm that fell
short only (``ConstraintModel.infer``, the shortfall rule).
"""

from __future__ import annotations

from collections.abc import Sequence

Step = tuple[str, float, str, tuple[str, ...]]
"""(action, amount [m or rad], part, further parts moved alike) of one planned request."""

ARM_PARTS = ("left_arm", "right_arm")


def join_arms(heights: Sequence[Step], skip_m: float) -> list[Step]:
    """``heights`` with a left- and a right-arm step of the same action and a like amount
    (within ``skip_m`` [m]) made one step on both arms, by their mean amount, in the first's place."""
    arms = [i for i, (_, _, part, also) in enumerate(heights) if part in ARM_PARTS and not also]
    out = list(heights)
    if len(arms) != 2:
        return out
    (a_act, a_amt, a_part, _), (b_act, b_amt, b_part, _) = (heights[i] for i in arms)
    if a_act != b_act or a_part == b_part or abs(a_amt - b_amt) > skip_m:
        return out  # one up, one down, or heights the screen would show differently: one each
    out[arms[0]] = (a_act, 0.5 * (a_amt + b_amt), a_part, (b_part,))
    del out[arms[1]]
    return out
