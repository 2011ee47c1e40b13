"""Screen text of repositioning requests: from the user's side, cm and degrees, rounded to 5."""

import math

import pytest

from app.errors import UnknownNameError
from app.interaction.phrasing import phrase, round_to_step


@pytest.mark.parametrize(
    ("action", "amount", "part", "text"),
    [
        ("forwards", 0.30, "torso", "Please move 30 cm towards me"),
        ("backwards", 0.20, "torso", "Please move 20 cm back"),
        ("left", 0.15, "torso", "Please move 15 cm to your left"),
        ("right", 0.25, "torso", "Please move 25 cm to your right"),
        ("up", 0.20, "left_arm", "Please raise your left arm 20 cm"),
        ("down", 0.10, "right_arm", "Please lower your right arm 10 cm"),
        ("turn_left", math.radians(20), "torso", "Please turn 20 degrees to your left"),
        ("turn_right", math.radians(30), "torso", "Please turn 30 degrees to your right"),
        ("forwards", 0.10, "head", "Please move your head 10 cm towards me"),
        ("turn_left", math.radians(15), "head", "Please turn your head 15 degrees to your left"),
        ("up", 0.10, "torso", "Please raise yourself 10 cm"),
        ("down", 0.10, "torso", "Please lower yourself 10 cm"),
    ],
)
def test_each_action_reads_from_the_users_side(action, amount, part, text):
    assert phrase(action, amount, part) == text


def test_amounts_round_to_5_and_never_show_0():
    assert phrase("forwards", 0.287) == "Please move 30 cm towards me"
    assert phrase("forwards", 0.012) == "Please move 5 cm towards me"
    assert phrase("turn_left", math.radians(1.0)) == "Please turn 5 degrees to your left"
    assert phrase("left", 0.175) == "Please move 20 cm to your left"  # half a step rounds up
    assert [round_to_step(v, 5) for v in (0.0, 2.4, 7.4, 7.5, 102.0)] == [5, 5, 5, 10, 100]


def test_unknown_action_or_part_lists_the_valid_ones():
    with pytest.raises(UnknownNameError, match="forwards"):
        phrase("jump", 0.1)
    with pytest.raises(UnknownNameError, match="left_arm"):
        phrase("up", 0.1, "leg")


def test_constraints_in_words_for_a_therapist():
    from app.interaction.phrasing import describe_constraint

    assert (
        describe_constraint("head", "x", ">", 0.9) == "head cannot come closer to the robot than x = 0.90 m"
    )
    assert (
        describe_constraint("head", "y", ">", -0.2)
        == "head cannot move further to the user's left than y = -0.20 m"
    )
    assert describe_constraint("left_arm", "z", "<", 1.5) == "left arm cannot go higher than 1.50 m"
    assert (
        describe_constraint("torso", "yaw", "<", math.radians(30))
        == "torso cannot turn further left than 30 degrees"
    )
