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

A request never begun is not met either, however near the person stands:
the planner asks a move once it is above ``skip_m`` (5 cm), the check allows
``TOL`` (6 cm), so a 5 cm lift the person cannot make at all was "met" by the
tracker's noise, and a person held at an arm limit where they stand was asked
it round after round (``round_limit`` after 12 requests, the jacket sleeve for
``short_wheelchair`` with ``left_arm.z < 0.92``). The check needs the move.

What follows, ``Variants.no_answer``:

- ``"ask-again"`` (ours): one unanswered round is no evidence of a limit (the
  person may not have seen the screen): nothing is learned; the check says "no
  answer"; the engine selects again (a new round), avoiding, for this episode
  only, the placements that need the unanswered move (:attr:`Unanswered.avoid`: a
  bound at where the part was, widened by the request planner's skip
  tolerance), so that a person held where they stand is served by another
  placement if P has one; when every placement needs that move, it asks
  again. A move of that kind answered later drops the avoidance. When the
  *same* move (part, axis, direction: :func:`asked_before`) goes unanswered in a
  second round, that is the paper's evidence (stopped, and not where asked):
  the limit is learned where the person stands, on every asked part
  (:func:`no_move_reason`: "no move seen, asked in two rounds"), and the
  episode goes on as after any learned limit (a new selection; none left:
  ``no_placement`` with the therapist advice). ``no_response``
  (:func:`no_response_message`) is left for what teaches nothing:
  ``unanswered_rounds`` rounds in a row with no answer to *different* moves (a
  person who follows no request, not one held at one limit), or a second
  round that learns nothing new.
- ``"infer"`` (the paper's): learned at once as a stop short, with a reason that says
  no move was seen (:func:`no_move_reason`); a ``no_placement`` that such a
  limit causes says so in its advice (:func:`no_placement_advice`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from app.body.parts import BodyState
from app.expectation import shortfall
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
    key = move_key(request)
    return [u for u in pending if u.key != key]


def move_key(request: RepositioningRequest) -> tuple[str, str, str]:
    """The move ``request`` asks: (body part, axis, direction as the constraint's op)."""
    return request.part, request.axis, op_of_action(request.action)


def asked_before(pending: Sequence[Unanswered], request: RepositioningRequest) -> bool:
    """Was the move of ``request`` already unanswered in an earlier round (and not answered since)?"""
    return any(u.key == move_key(request) for u in pending)


def no_move_reason(request: RepositioningRequest, rounds: int = 1) -> str:
    """Why a constraint was inferred from no answer at all, asked in ``rounds`` rounds: for the record."""
    what = f"{request.action}({request.amount:.2f})"
    if rounds >= 2:
        return f"no move seen, asked in two rounds: {what}, each time with its repeat"
    return f"did not move at all for {what}, asked 2 times"


def no_move_shortfall(request: RepositioningRequest, body: BodyState) -> dict[str, dict[str, float]]:
    """part -> {axis: shortfall} of a request never begun: every asked part, within TOL or not."""
    return {e.part: {request.axis: shortfall(request, e, body)} for e in request.expectations}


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
        f'came from no movement at all for "{asked}" (and its repeat): the person may not have '
        "seen or understood it, or cannot make that move. Please check with them, and ask a "
        "therapist to review these limits."
    )
