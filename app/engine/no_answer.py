"""A request the person did not answer at all (Algorithm 1 line 8; beyond the paper).

The paper infers a constraint whenever "the vision module detects that the user
has stopped, and is not in the expected position" (section 3.5). A person who
never began to move is stopped and not there, so the paper's rule learns a
limit at where they stand. Traced on ``tall_stiff_arm`` (90 % compliance, seed
1033071480, the hat and the backpack alike): the person ignored "Please move
50 cm towards me" and its repeat 15 s later, the rule learned ``torso.x >
1.400`` at confidence 1 where they stood, P's lattice ends at 1.40 m, and the
episode ended ``no_placement`` with the therapist advice. The same limit in the
person's record would have been active in every later episode (confidence 1
is always drawn active), so never asked past, so never relaxed.

No answer is judged as the stop-short rule judges an answer begun
(``app/engine/response.py``): after the request and its repeat, no asked part
is displaced in the direction asked by ``k_start`` of its own noise floor from
where it was when the request was *first* shown. A person who moved a little
and stopped (held at a limit near the start) has answered: the paper's rule
learns at where they stopped, as before.

What follows, ``Variants.no_answer``:

- ``"ask-again"`` (ours): nothing is learned; the check says "no answer";
  the engine selects again (a new round), avoiding, for this episode only,
  the placements that need the unanswered move (:attr:`Unanswered.avoid`: a
  bound at where the part was, widened by the request planner's skip
  tolerance), so that a person held where they stand is served by another
  placement if P has one; when every placement needs that move, it asks
  again. A move of that kind answered later drops the avoidance. After
  ``unanswered_rounds`` rounds in a row with no answer the episode ends
  ``no_response`` (:func:`no_response_message`): the robot cannot tell a
  person who did not see the screen from one who cannot move, the staff can.
- ``"infer"`` (the paper's): learned as a stop short, with a reason that says
  no move was seen (:func:`no_move_reason`); a ``no_placement`` that such a
  limit causes says so in its advice (:func:`no_placement_advice`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from app.body.parts import BodyState
from app.interaction.planner import InteractionSettings
from app.learning.constraints import Constraint, op_of_action
from app.requests import RepositioningRequest


@dataclass(frozen=True)
class Unanswered:
    """One request (and its repeat) the person did not begin to answer."""

    request: RepositioningRequest
    avoid: Constraint
    """Placements this episode does not ask for while a move of this kind is unanswered: the
    asked part's value where it was, on the request's axis, not to be asked past (never stored)."""

    @property
    def key(self) -> tuple[str, str, str]:
        return self.avoid.key


def unanswered(request: RepositioningRequest, asked_from: BodyState, skip: InteractionSettings) -> Unanswered:
    """The unanswered ``request``, its avoidance from ``asked_from`` (the body when first shown)."""
    op = op_of_action(request.action)
    tol = skip.skip_rad if request.axis == "yaw" else skip.skip_m  # a placement this near needs no request
    v = asked_from.value(request.part, request.axis)
    bound = v - tol if op == ">" else v + tol
    note = f"no answer to {request.action}({request.amount:.2f}): this episode only, not learned"
    return Unanswered(request, Constraint(request.part, request.axis, op, bound, note=note))


def answered(pending: Sequence[Unanswered], request: RepositioningRequest) -> list[Unanswered]:
    """``pending`` without the moves of ``request``'s kind: it was answered (met or stopped short)."""
    key = (request.part, request.axis, op_of_action(request.action))
    return [u for u in pending if u.key != key]


def no_move_reason(request: RepositioningRequest, asked: int) -> str:
    """Why a constraint was inferred from no answer (the paper's rule): for the record."""
    return f"did not move at all for {request.action}({request.amount:.2f}), asked {asked} times"


def no_response_message(request: RepositioningRequest, rounds: int, asked: int) -> str:
    """The operator's explanation of a ``no_response`` end."""
    return (
        f'the person did not move at all for "{request.text}" ({asked} requests in {rounds} rounds); '
        "nothing was learned from it: please check that they can see and follow the screen, or "
        "whether they cannot make that move (a therapist can record the limit)"
    )


def no_placement_advice(active: Sequence[Constraint], learned: Mapping[str, str]) -> str:
    """The therapist advice of a ``no_placement`` under the ``active`` limits; ``learned``: uid ->
    the request's text, of the limits the paper's rule learned from no answer at all (said so)."""
    texts = [c.text for c in active if c.uid in learned]
    if not texts:
        return (
            "No placement the robot can reach satisfies this user's limits: "
            "please ask a therapist to review them."
        )
    asked = next(learned[c.uid] for c in active if c.uid in learned)
    return (
        f"No placement the robot can reach satisfies this user's limits; {', '.join(texts)} "
        f'came from no movement at all for "{asked}" (asked twice): the person may not have '
        "seen or understood it. Please check with them, and ask a therapist to review these limits."
    )
