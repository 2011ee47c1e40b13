"""The clearance the live scene shows is the safety monitor's, drawn from the arm to the body."""

from __future__ import annotations

import numpy as np

from app.body.capsules import capsule_body
from app.body.person import PersonModel, Placement
from app.engine.safety import ArmClearance
from app.robot.model import default_baxter
from app.ui.scene.clearance import label_text, nearest_clearance, zone


def _arms(q_right: np.ndarray) -> dict:
    baxter = default_baxter()
    out = {}
    for arm in ("left", "right"):
        a = ArmClearance(baxter, arm)
        q = q_right if arm == "right" else baxter.arm(arm).home
        out[arm] = (a.centres(q), a.radii)
    return out


def test_the_distance_is_the_monitors_and_the_line_joins_the_nearest_points():
    baxter = default_baxter()
    joints = PersonModel(1.7, False).skeleton(Placement(0.75, -0.1, 0.0))
    q = baxter.arm("right").home.copy()
    q[1] += 0.6  # the right arm reaching forward and down, towards the person
    arms = _arms(q)
    c = nearest_clearance(arms, joints)
    body = capsule_body(joints, margin=0.0)
    monitor = min(float(np.min(body.distance(cs) - r)) for cs, r in arms.values())  # SafetyMonitor's rule
    assert abs(c.distance_m - monitor) < 1e-9
    assert 0.0 < c.distance_m < 1.0
    assert abs(np.linalg.norm(c.arm_point - c.body_point) - c.distance_m) < 1e-6
    assert abs(float(body.distance(c.body_point[None])[0])) < 1e-6  # on the body's surface
    assert c.arm in ("left", "right")


def test_a_person_closer_to_the_arm_shows_a_smaller_clearance():
    baxter = default_baxter()
    arms = _arms(baxter.arm("right").home)
    far = nearest_clearance(arms, PersonModel(1.7, False).skeleton(Placement(1.2, 0.0, 0.0)))
    near = nearest_clearance(arms, PersonModel(1.7, False).skeleton(Placement(0.7, 0.0, 0.0)))
    assert near.distance_m < far.distance_m - 0.3


def test_label_says_the_distance_the_arm_and_what_the_monitor_does():
    baxter = default_baxter()
    c = nearest_clearance(
        _arms(baxter.arm("right").home), PersonModel(1.7, False).skeleton(Placement(0.8, 0, 0))
    )
    text = label_text(c, zone(0.4, moving=True))
    assert text.startswith(f"clearance {100 * c.distance_m:.0f} cm") and "slowed" in text
    assert zone(0.0, moving=True) == "stopped"
    assert zone(0.0, moving=False) == zone(1.0, moving=True) == "full speed"


def test_a_moving_clearance_line_is_moved_in_place_and_an_unchanged_one_sends_nothing(sent_messages):
    import viser

    from app.loopback import free_port
    from app.ui.scene.clearance import Clearance, ClearanceFigure

    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    try:
        figure, sent = ClearanceFigure(server.scene), sent_messages(server.scene)
        c = Clearance("right", 0.2, np.array([0.5, -0.3, 1.0]), np.array([0.7, -0.3, 1.0]))
        figure.draw(c, "full speed")
        assert {k for k, _ in sent.take()} >= {"LineSegmentsMessage", "LabelMessage"}
        figure.draw(c, "full speed")
        assert sent.take() == [], "the same clearance sends nothing"
        closer = Clearance("right", 0.15, c.arm_point + [0.05, 0.0, 0.0], c.body_point)
        figure.draw(closer, "full speed")
        kinds = [k for k, _ in sent.take()]
        assert "LineSegmentsMessage" not in kinds and "SceneNodeUpdateMessage" in kinds, "moved in place"
        line = server.scene.get_handle_by_name("/clearance/line")
        assert np.allclose(line.points[0, 0], closer.arm_point)
        figure.draw(closer, "slowed")  # another colour: drawn anew
        assert "LineSegmentsMessage" in [k for k, _ in sent.take()]
    finally:
        server.stop()
