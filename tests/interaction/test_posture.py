"""The posture a task wants of a seated person: parsed from the template, asked for, computed on."""

from __future__ import annotations

import numpy as np
import pytest

from app.body.person import ON_ARMRESTS, PersonModel, Placement
from app.errors import ConfigError
from app.interaction.planner import plan_interactions
from app.skeleton import SkeletonFrame
from app.tasks.loader import load_template
from app.vision.body_parts import body_state

GOAL = """
[[goals]]
name = "g"
arm = "right"
part = "left_arm"
position = [0.0, 0.0, 0.1]
quat = [0.0, 0.0, 0.0, 1.0]
tolerance = [0.02, 0.02, 0.02, 0.05, 0.05, 0.05, 0.05]
"""


def write(tmp_path, text):
    path = tmp_path / "t.toml"
    path.write_text('name = "t"\n' + text)
    return path


def test_shipped_sleeve_and_backpack_lift_the_arms_of_a_seated_person_only():
    sleeve, backpack, hat = (load_template(n) for n in ("jacket_sleeve", "backpack", "hat"))
    assert set(sleeve.posture(True)) == {"left_arm"} and sleeve.posture(False) == {}
    assert set(backpack.posture(True)) == {"left_arm", "right_arm"}
    assert hat.posture(True) == {} and hat.posture(False) == {}
    arm = sleeve.posture(True)["left_arm"]
    assert arm.flexion == pytest.approx(np.radians(75)) and arm.elbow < 0.2  # forwards, nearly straight


def test_lifted_arm_is_well_above_the_armrest_so_an_up_request_can_ask_for_it():
    """The engine asks for the posture by height: it must differ clearly from the resting arm."""
    arm = load_template("jacket_sleeve").posture(True)["left_arm"]
    for h in (1.55, 1.83, 1.95):
        person = PersonModel(h, seated=True)
        rest = body_state(SkeletonFrame(0.0, person.skeleton(Placement(1.0, 0.0, 0.0))))
        lifted = body_state(SkeletonFrame(0.0, person.skeleton(Placement(1.0, 0.0, 0.0), arm)))
        assert lifted.value("left_arm", "z") - rest.value("left_arm", "z") > 0.1


@pytest.mark.parametrize(
    ("posture", "field"),
    [
        (
            "[posture.lying]\nleft_arm = { flexion_deg = 10, abduction_deg = 0, elbow_deg = 0 }",
            "posture.lying",
        ),
        (
            "[posture.seated]\nhead = { flexion_deg = 10, abduction_deg = 0, elbow_deg = 0 }",
            "posture.seated.head",
        ),
        (
            "[posture.seated]\nleft_arm = { flexion_deg = 200, abduction_deg = 0, elbow_deg = 0 }",
            "posture.seated.left_arm.flexion_deg",
        ),
        ("[posture.seated]\nleft_arm = { flexion_deg = 10 }", "posture.seated.left_arm.abduction_deg"),
        ("[posture.seated]\nleft_arm = 3", "posture.seated.left_arm"),
    ],
)
def test_a_bad_posture_names_the_field(tmp_path, posture, field):
    with pytest.raises(ConfigError) as e:
        load_template(write(tmp_path, posture + "\n" + GOAL))
    assert e.value.field == field


def test_up_request_on_an_arm_expects_only_its_height():
    """A lifted arm swings forwards and turns: the check must not call that a failure."""
    person = PersonModel(1.62, seated=True)
    arm = load_template("jacket_sleeve").posture(True)["left_arm"]
    rest = body_state(SkeletonFrame(0.0, person.skeleton(Placement(1.0, 0.0, 0.0))))
    lifted = body_state(SkeletonFrame(0.0, person.skeleton(Placement(1.0, 0.0, 0.0), arm)))
    z = lifted.value("left_arm", "z")
    (req,) = plan_interactions(rest, (1.0, 0.0, 0.0), z_targets={"left_arm": z})
    assert (req.action, req.part) == ("up", "left_arm")
    assert req.text.startswith("Please raise your left arm")
    from app.expectation import verify_expectation

    assert verify_expectation(req.expectations, lifted).met
    assert not verify_expectation(req.expectations, rest).met  # not lifted: not met
    assert ON_ARMRESTS.elbow > 1.0  # the resting forearm lies on the armrest, bent
