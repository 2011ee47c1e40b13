"""Templates: the shipped task files, instantiation into world, and bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.body.parts import BodyPartPose, BodyState
from app.errors import ConfigError, InvalidInputError, UnknownNameError
from app.geometry import Pose, quat_angle, quat_from_axis_angle, quat_from_yaw, quat_to_matrix
from app.tasks import Template, TemplateGoal, instantiate, list_templates, load_template

GOOD_GOAL = """
[[goals]]
name = "g"
arm = "right"
part = "head"
position = [0.0, 0.0, 0.1]
quat = [0.0, 0.0, 0.0, 1.0]
tolerance = [0.02, 0.02, 0.02, 0.05, 0.05, 0.05, 0.05]
"""


def write(tmp_path: Path, body: str, stem: str = "t") -> Path:
    p = tmp_path / f"{stem}.toml"
    p.write_text(body)
    return p


def test_shipped_templates_load_with_the_paper_hat():
    assert {"hat", "backpack", "jacket_sleeve"} <= set(list_templates())
    hat = load_template("hat")
    assert len(hat.goals) == 1
    g = hat.goals[0]
    assert (g.arm, g.part) == ("right", "head")
    x, y, z = g.T_part_gripper.position
    assert x == 0 and y == 0 and 0.18 <= z <= 0.25  # 10 cm above the crown: the head joint is its centre
    # pointing straight out: the gripper's z axis along +x (towards the user), fingers' x axis down
    R = g.T_part_gripper.rotation
    np.testing.assert_allclose(R[:, 2], [1, 0, 0], atol=1e-6)
    np.testing.assert_allclose(R[:, 0], [0, 0, -1], atol=1e-6)


def test_backpack_has_both_straps_and_sleeve_follows_one_arm():
    bp = load_template("backpack")
    assert len(bp.goals) >= 3 and set(bp.arms) == {"left", "right"}
    assert any("left strap" in g.name for g in bp.goals) and any("right strap" in g.name for g in bp.goals)
    sl = load_template("jacket_sleeve")
    assert len(sl.goals) >= 3 and len(sl.parts) == 1 and sl.parts[0].endswith("_arm")
    # hand -> elbow -> shoulder: each goal higher along the arm than the previous
    heights = [g.T_part_gripper.position[2] for g in sl.goals]
    assert heights == sorted(heights)


def test_hat_instantiated_about_1_9m_high_for_a_1_8m_person(person_body):
    body = person_body(height=1.8, x=0.7)  # the paper's example (section 1): 1.9 m from the ground
    (goal,) = instantiate(load_template("hat"), body)
    head = body["head"].position
    np.testing.assert_allclose(goal.pose.position[:2], head[:2], atol=1e-9)
    assert 1.87 <= goal.pose.position[2] <= 1.93
    assert goal.arm == "right" and goal.name == "above the head"
    np.testing.assert_allclose(goal.tolerance, [0.02, 0.02, 0.02, 0.05, 0.05, 0.05, 0.05])


def test_goals_turn_with_a_turned_user(person_body):
    yaw = 0.5
    goal_tpl = TemplateGoal("g", "right", "torso", Pose([-0.2, 0.1, 0.0], [0, 0, 0, 1]), np.full(7, 0.05))
    body = person_body(yaw=yaw)
    (goal,) = instantiate(Template("t", "", (goal_tpl,)), body)
    torso = body["torso"].position
    expected = torso + quat_to_matrix(quat_from_yaw(yaw)) @ np.array([-0.2, 0.1, 0.0])
    np.testing.assert_allclose(goal.pose.position, expected, atol=1e-9)
    assert quat_angle(goal.pose.quat, quat_from_yaw(yaw)) < 1e-9


def test_pose_reference_tilts_with_the_part_upright_does_not(person_body):
    tilt = quat_from_axis_angle([0, 1, 0], 0.4)  # head pitched
    base = person_body()
    parts = dict(base.parts)
    parts["head"] = BodyPartPose("head", Pose(base["head"].position, tilt))
    body = BodyState(0.0, parts, 0.0)
    off = Pose([0, 0, 0.1], [0, 0, 0, 1])
    tol = np.full(7, 0.05)
    pose_goal = TemplateGoal("a", "right", "head", off, tol, "pose").instantiate(body)
    upright_goal = TemplateGoal("b", "right", "head", off, tol, "upright").instantiate(body)
    np.testing.assert_allclose(upright_goal.pose.position, base["head"].position + [0, 0, 0.1], atol=1e-9)
    assert np.linalg.norm(pose_goal.pose.position - upright_goal.pose.position) > 0.03
    assert quat_angle(pose_goal.pose.quat, tilt) < 1e-9


def test_unknown_template_name_lists_the_valid_ones():
    with pytest.raises(UnknownNameError) as e:
        load_template("scarf")
    assert "hat" in str(e.value) and "scarf" in str(e.value)


@pytest.mark.parametrize(
    ("body", "field", "valid"),
    [
        ('name = "t"\ncolour = 1\n' + GOOD_GOAL, "colour", "goals"),
        ('name = "t"\n', "goals", "at least one"),
        ('name = "other"\n' + GOOD_GOAL, "name", "'t'"),
        ('name = "t"\n' + GOOD_GOAL.replace('"head"', '"knee"'), "goals[0].part", "left_arm"),
        ('name = "t"\n' + GOOD_GOAL.replace('"right"', '"middle"'), "goals[0].arm", "left, right"),
        ('name = "t"\n' + GOOD_GOAL.replace("[0.0, 0.0, 0.0, 1.0]", "[0, 0, 0, 2]"), "goals[0].quat", "unit"),
        ('name = "t"\n' + GOOD_GOAL.replace("[0.0, 0.0, 0.0, 1.0]", "[0, 0, 1]"), "goals[0].quat", "4"),
        ('name = "t"\n' + GOOD_GOAL.replace("0.02, 0.02, 0.02", "0.02, 0, 0.02"), "goals[0].tolerance", "7"),
        (
            'name = "t"\n' + GOOD_GOAL.replace("0.02, 0.02, 0.02", "-1, 1, 1"),
            "goals[0].tolerance",
            "positive",
        ),
        (
            'name = "t"\n' + GOOD_GOAL.replace("position = [0.0, 0.0, 0.1]", 'position = "up"'),
            "goals[0].position",
            "3 numbers",
        ),
        ('name = "t"\n' + GOOD_GOAL.replace('name = "g"\n', ""), "goals[0].name", "non-empty"),
        ('name = "t"\n' + GOOD_GOAL.replace("arm =", "hand ="), "goals[0].hand", "arm"),
        ('name = "t"\n' + GOOD_GOAL + GOOD_GOAL, "goals[1].name", "unique"),
        (
            'name = "t"\n' + GOOD_GOAL.replace('part = "head"', 'part = "head"\nreference = "tilted"'),
            "goals[0].reference",
            "upright",
        ),
    ],
)
def test_bad_template_names_file_field_and_valid_values(tmp_path, body, field, valid):
    path = write(tmp_path, body)
    with pytest.raises(ConfigError) as e:
        load_template(path)
    assert e.value.file == str(path)
    assert e.value.field == field
    assert valid in str(e.value)
    assert str(path) in str(e.value)


def test_missing_tolerance_falls_back_to_the_top_level_one(tmp_path):
    goal = GOOD_GOAL.replace("tolerance = [0.02, 0.02, 0.02, 0.05, 0.05, 0.05, 0.05]\n", "")
    with pytest.raises(ConfigError, match="tolerance"):
        load_template(write(tmp_path, 'name = "t"\n' + goal))
    t = load_template(write(tmp_path, 'name = "t"\ntolerance = [0.1, 0.1, 0.1, 0.2, 0.2, 0.2, 0.2]\n' + goal))
    np.testing.assert_allclose(t.goals[0].tolerance, [0.1] * 3 + [0.2] * 4)


def test_unreadable_or_malformed_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="template file not found"):
        load_template(tmp_path / "absent.toml")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_template(write(tmp_path, "name = [unclosed"))


def test_values_reject_bad_input_directly():
    with pytest.raises(InvalidInputError, match="no goals"):
        Template("t", "", ())
    with pytest.raises(InvalidInputError):
        TemplateGoal("g", "right", "head", Pose(), np.zeros(7))
    with pytest.raises(UnknownNameError):
        TemplateGoal("g", "right", "hip", Pose(), np.ones(7))


@pytest.mark.parametrize(
    ("task", "x", "y"), [("hat", 0.75, 0.0), ("backpack", 0.75, 0.0), ("jacket_sleeve", 0.85, 0.1)]
)
def test_shipped_goals_are_reachable_by_baxter_for_a_1_7m_user(task, x, y, person_body):
    """Collision-aware IK (the robot's own solver) reaches every goal at a comfortable placement."""
    ik = pytest.importorskip("app.robot.ik")
    from app.body.capsules import skeleton_grid
    from app.body.person import PersonModel, Placement
    from app.robot.collision import CollisionChecker
    from app.robot.model import default_baxter

    baxter = default_baxter()
    grid = skeleton_grid(PersonModel(1.7).skeleton(Placement(x, y)))
    for goal in instantiate(load_template(task), person_body(1.7, x, y)):
        checker = CollisionChecker(baxter, goal.arm)
        checker.set_environment(grid)
        solver = ik.IKSolver(baxter.arm(goal.arm), checker)
        results = [solver.solve(goal, seed=s) for s in range(3)]  # the planner, too, tries again
        result = next((r for r in results if r.ok), results[0])
        assert result.ok, f"{task}: {goal.name}: {result.status} {result.message}"
        assert goal.is_satisfied_by(baxter.arm(goal.arm).gripper_pose(result.q))


@pytest.mark.parametrize("height_m", [1.55, 1.62, 1.83, 1.95])
@pytest.mark.parametrize("seated", [False, True])
def test_the_sleeve_is_held_as_far_from_the_hand_as_from_the_arm(height_m, seated):
    """The gripper holding the sleeve is 13-16 cm from the limb under it at every goal.

    The offsets are written from the upper arm's line; the forearm, bent about 9 degrees
    towards the gripper, is nearer to it: at 14 cm from the line the hand goal was 11 cm from
    the forearm, on the planner's padded hand, and the tracker's noise made it collide.
    """
    from app.body.person import PersonModel, Placement
    from app.feasible.placements import posture_arms
    from app.skeleton import JOINT_NAMES, SkeletonFrame
    from app.vision.body_parts import body_state

    template = load_template("jacket_sleeve")
    person = PersonModel(height_m, seated)
    joints = person.skeleton(Placement(1.0, 0.0, 0.0), *posture_arms(template, seated))
    j = dict(zip(JOINT_NAMES, joints, strict=True))

    def from_segment(p: np.ndarray, a: str, b: str) -> float:
        ab = j[b] - j[a]
        u = np.clip((p - j[a]) @ ab / (ab @ ab), 0.0, 1.0)
        return float(np.linalg.norm(p - (j[a] + u * ab)))

    hand, elbow, shoulder = instantiate(template, body_state(SkeletonFrame(0.0, joints)))
    clear = {
        "hand": min(
            from_segment(hand.pose.position, "left_elbow", "left_hand"),
            float(np.linalg.norm(hand.pose.position - j["left_hand"])),
        ),  # fmt: skip
        "elbow": from_segment(elbow.pose.position, "left_shoulder", "left_elbow"),
        "shoulder": from_segment(shoulder.pose.position, "left_shoulder", "left_elbow"),
    }
    assert all(0.13 <= d <= 0.16 for d in clear.values()), clear
