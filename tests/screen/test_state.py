"""The screen's state: what the person sees, validated where it is made."""

from __future__ import annotations

import pytest

from app.errors import InvalidInputError
from app.screen import ScreenState

FORWARDS_ALONE = ScreenState(text="Please move 30 cm towards me", action="forwards", step=1, steps=1)


def test_step_words_only_when_there_are_several_requests():
    assert ScreenState(
        text="Please move 30 cm towards me", action="forwards", step=1, steps=2
    ).step_words == ("Step 1 of 2")
    assert FORWARDS_ALONE.step_words == ""
    assert ScreenState(text="Please stay still").step_words == ""


def test_json_carries_what_the_page_draws():
    s = ScreenState(text="Please turn 20 degrees to your left", action="turn_left", step=2, steps=3).with_seq(
        7
    )
    assert s.to_json() == {
        "text": "Please turn 20 degrees to your left",
        "action": "turn_left",
        "part": "",
        "amount": 0.0,
        "step": 2,
        "steps": 3,
        "step_words": "Step 2 of 3",
        "seq": 7,
    }


@pytest.mark.parametrize(
    ("kwargs", "words"),
    [
        ({"action": "jump"}, "unknown action 'jump'"),
        ({"step": 3, "steps": 2}, "past the last step"),
        ({"step": -1}, "integer >= 0"),
        ({"text": 5}, "must be a string"),
    ],
)
def test_bad_states_are_refused_with_what_is_valid(kwargs, words):
    with pytest.raises(InvalidInputError, match=words):
        ScreenState(**kwargs)
