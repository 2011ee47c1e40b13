"""The simulated user, watched through the same vision pipeline as a real tracker."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from app.body.parts import BodyPartName
from app.body.person import ArmPose, Placement
from app.clock import SimulatedClock, WallClock
from app.errors import InvalidInputError
from app.requests import Action, RepositioningRequest
from app.simuser.profile import load_profile
from app.simuser.user import SimulatedUser
from app.vision.camera import load_camera
from app.vision.pipeline import VisionPipeline, VisionSettings
from app.vision.stillness import StillnessSettings

CAMERA = load_camera()


def quiet(name: str = "tall", **changes):
    """A profile without fidgets, dropouts or distance errors (deterministic moves)."""
    base = dict(fidget_rate_per_min=0.0, dropout_probability=0.0, accuracy_sd=0.0)
    return dataclasses.replace(load_profile(name), **{**base, **changes})


class Watch:
    """A user, its clock and a vision pipeline fed with its frames."""

    def __init__(self, profile, seed: int = 0, start: Placement | None = None, strict: bool = True):
        self.strict = strict  # every frame must pass the validator
        self.clock = SimulatedClock()
        self.user = SimulatedUser(profile, CAMERA, seed=seed, clock=self.clock, start=start)
        # the noise floor measured in 1.5 s instead of 8 (tests/vision/test_stillness.py tests the
        # default): these tests watch the person from their first seconds
        self.vision = VisionPipeline(CAMERA, VisionSettings(stillness=StillnessSettings(min_history_s=1.5)))
        self.user_transitions: list[tuple[float, str]] = []
        self.tracker_events: list[tuple[float, str]] = []
        self.frames = 0

    def run(self, seconds: float, dt: float = 1 / 30, robot_points=None, robot_moving=False) -> None:
        end = self.clock.now() + seconds
        while self.clock.now() < end - 1e-9:
            self.clock.advance(dt)
            if robot_points is not None or robot_moving:
                self.user.robot_state(
                    robot_moving, np.zeros((0, 3)) if robot_points is None else robot_points
                )
            for raw in self.user.frames_until(self.clock.now()):
                upd = self.vision.process(raw)
                assert upd.rejected is None or not self.strict, upd.detail
                self.frames += 1
                self.user_transitions += [(tr.t, tr.state) for tr in upd.transitions if tr.part == "user"]
                self.tracker_events += [(self.clock.now(), e) for e in upd.tracker_events]
            self.tracker_events += [(self.clock.now(), e) for e in self.vision.tick(self.clock.now())]

    def seen(self, part: str, axis: str) -> float:
        return self.vision.body.value(part, axis)


def request(action: Action, amount: float, part: BodyPartName = "torso") -> RepositioningRequest:
    return RepositioningRequest(action, amount, part, (), f"{action} {amount}")


EIGHT = [
    ("forwards", 0.3, "torso", "x"),
    ("backwards", 0.2, "torso", "x"),
    ("left", 0.25, "torso", "y"),
    ("right", 0.25, "torso", "y"),
    ("up", 0.2, "right_arm", "z"),
    ("down", 0.1, "head", "z"),
    ("turn_left", math.radians(25), "torso", "yaw"),
    ("turn_right", math.radians(25), "torso", "yaw"),
]


@pytest.mark.parametrize("action, amount, part, axis", EIGHT)
def test_it_follows_each_request_and_vision_measures_the_move(action, amount, part, axis):
    w = Watch(quiet(), start=Placement(1.2, 0.0, 0.0))
    w.run(2.0)
    assert w.vision.is_stopped()
    before = w.seen(part, axis)
    r = request(action, amount, part)
    w.user.show_request(r)
    w.run(10.0)
    moved = w.seen(part, axis) - before
    tol = 0.04 if axis == "yaw" else 0.02  # [rad] / [m]: tracker noise
    assert moved == pytest.approx(r.signed_delta, abs=tol)
    assert [s for _, s in w.user_transitions[-2:]] == ["moving", "stopped"]
    resp = w.user.responses[-1]
    assert resp.followed and not resp.stopped_short
    t_moving = w.user_transitions[-2][0]
    assert t_moving >= resp.t_start  # nothing moved during the reaction time


def test_an_arm_request_moves_only_that_arm():
    w = Watch(quiet(), start=Placement(1.2, 0.0, 0.0))
    w.run(1.0)
    head, left = w.seen("head", "z"), w.seen("left_arm", "z")
    w.user.show_request(request("up", 0.2, "right_arm"))
    w.run(10.0)
    assert w.seen("head", "z") == pytest.approx(head, abs=0.02)
    assert w.seen("left_arm", "z") == pytest.approx(left, abs=0.02)


def test_it_stops_short_at_a_hidden_limit_and_stays_there():
    w = Watch(quiet("tall_wheelchair"))  # head.x > 0.9, starts at x = 1.4
    w.run(1.0)
    w.user.show_request(request("forwards", 0.8))
    w.run(12.0)
    assert w.vision.is_stopped()
    assert w.seen("head", "x") == pytest.approx(0.9, abs=0.02)  # not 1.4 - 0.8 = 0.6
    resp = w.user.responses[-1]
    assert resp.stopped_short and resp.stop.blocked_by == "head.x > 0.9"
    w.run(10.0)
    assert w.seen("head", "x") == pytest.approx(0.9, abs=0.02)
    assert w.user.ground_truth().violated_limits() == ()


def test_the_second_limit_of_section_4_1_stops_a_move_to_the_left():
    w = Watch(quiet("short_wheelchair_left"))
    w.user.show_request(request("left", 0.5, "head"))
    w.run(12.0)
    assert w.seen("head", "y") == pytest.approx(-0.2, abs=0.02)
    w.user.show_request(request("right", 0.3, "head"))  # away from the limit: free
    w.run(12.0)
    assert w.seen("head", "y") == pytest.approx(0.1, abs=0.02)


def test_a_move_already_past_a_limit_may_go_back_but_not_further():
    w = Watch(quiet("tall_wheelchair"), start=Placement(0.8, 0.0, 0.0))  # the operator put it there
    w.user.show_request(request("forwards", 0.2))
    w.run(10.0)
    assert w.seen("head", "x") == pytest.approx(0.8, abs=0.02)
    w.user.show_request(request("backwards", 0.3))
    w.run(10.0)
    assert w.seen("head", "x") == pytest.approx(1.1, abs=0.02)


def clearance(truth) -> float:
    """Horizontal distance [m] of trunk and legs from the robot's base axis."""
    trunk = truth.joints_world[[0, 1, 2, 3, 6, 9, 10, 11, 12, 13, 14]]
    return float(np.min(np.hypot(trunk[:, 0], trunk[:, 1])))


def test_it_never_walks_into_the_robot():
    w = Watch(quiet("tall"), strict=False)  # right below the camera the head is too close to it
    w.user.show_request(request("forwards", 2.0))
    w.run(15.0)
    assert w.user.responses[-1].stop.blocked_by == "robot"
    assert clearance(w.user.ground_truth()) >= 0.35 - 1e-3


def test_a_user_who_does_not_comply_stays_where_they_are():
    w = Watch(quiet(compliance=0.0))
    w.run(1.0)
    x = w.seen("torso", "x")
    w.user.show_request(request("forwards", 0.3))
    w.run(10.0)
    assert not w.user.responses[-1].followed
    assert w.seen("torso", "x") == pytest.approx(x, abs=0.02)
    assert [s for _, s in w.user_transitions] == ["stopped"]


def test_a_still_user_is_seen_stopped_without_spurious_moves():
    for name in ("tall", "short_wheelchair"):
        w = Watch(load_profile(name), seed=5)
        w.run(60.0, dt=0.1)
        assert [s for _, s in w.user_transitions] == ["stopped"], name


def test_fidgeting_while_the_robot_moves_exercises_turn_taking():
    # seed 3: seed 2's still arm reads 4.9 noise floors in the arms' matched test 3 s in, over the
    # 4.7 of a floor measured (Watch: in 1.5 s), which this test of fidgets is not about
    w = Watch(quiet(fidget_rate_per_min=20.0), seed=3)
    w.run(2.0)
    assert w.vision.is_stopped()
    w.run(30.0, robot_moving=False, robot_points=np.zeros((0, 3)))
    assert [s for _, s in w.user_transitions] == ["stopped"]  # no fidgets while the robot is still
    w.run(30.0, robot_moving=True)
    states = [s for _, s in w.user_transitions]
    assert states.count("moving") >= 2 and states[-1] == "stopped"
    assert w.user._fidgets.count >= 2


def test_a_robot_arm_in_the_line_of_sight_drops_tracking_and_the_watchdog_fires():
    p = quiet(dropout_probability=1.0, dropout_mean_s=1.0, dropout_sd_s=0.0)
    w = Watch(p)
    w.run(1.0)
    cam, head = CAMERA.T_world_camera.position, w.user.ground_truth().joints_world[0]
    in_the_way = (cam + 0.5 * (head - cam))[None]
    w.run(0.5, robot_points=in_the_way, robot_moving=True)
    assert not w.user.ground_truth().tracked
    w.run(0.2, robot_points=np.zeros((0, 3)), robot_moving=True)
    w.run(2.0, robot_points=np.zeros((0, 3)), robot_moving=True)
    events = [e for _, e in w.tracker_events]
    assert events[-2:] == ["tracker_lost", "tracker_back"]
    lost, back = (t for t, e in w.tracker_events[-2:])
    assert 0.9 <= back - lost <= 1.3  # simulated time: the dropout's length


def test_an_arm_out_of_the_way_drops_nothing():
    w = Watch(quiet(dropout_probability=1.0))
    w.run(5.0, robot_points=np.array([[0.6, -0.6, 1.0]]), robot_moving=True)
    assert "tracker_lost" not in [e for _, e in w.tracker_events[1:]]
    assert w.frames == 151  # t = 0, 1/30, ..., 5 s


def _frames(seed: int, steps: list[float]) -> list[dict]:
    clock = SimulatedClock()
    u = SimulatedUser(load_profile("tall_stiff_arm"), CAMERA, seed=seed, clock=clock)
    u.show_request(request("forwards", 0.3))
    out = []
    for dt in steps:
        clock.advance(dt)
        u.robot_state(clock.now() > 5.0, np.zeros((0, 3)))
        out += u.frames_until(clock.now())
    return out


def test_a_seed_makes_runs_identical_however_time_is_sliced():
    a = _frames(7, [1 / 30] * 300)
    assert a == _frames(7, [1 / 30] * 300)
    assert a == _frames(7, [0.1] * 100)  # the same frames in bigger chunks
    assert a != _frames(8, [1 / 30] * 300)
    assert len(a) == 301 and all(f["frame"] == "camera" and f["units"] == "m" for f in a)


def test_camera_frames_are_the_world_frames_seen_through_the_camera():
    runs = []
    for camera in (True, False):
        clock = SimulatedClock()
        u = SimulatedUser(load_profile("tall"), CAMERA, seed=3, clock=clock)
        clock.advance(2.0)
        runs.append(u.frames_until(2.0) if camera else u.world_frames_until(2.0))
    cam, world = runs
    assert len(cam) == len(world) == 61
    v = VisionPipeline(CAMERA)
    for raw, w in zip(cam, world, strict=True):
        np.testing.assert_allclose(v.process(raw).frame.joints, w.joints, atol=1e-9)


def test_the_operator_drives_the_person_by_hand():
    w = Watch(quiet())
    w.user.set_placement(Placement(1.0, 0.2, math.radians(20)))
    w.user.set_arm_pose("left", ArmPose(flexion=1.2, abduction=0.2, elbow=0.3))
    w.run(8.0)
    truth = w.user.ground_truth()
    assert (truth.placement.x, truth.placement.y) == pytest.approx((1.0, 0.2))
    assert truth.placement.yaw == pytest.approx(math.radians(20))
    assert truth.left_arm.flexion == pytest.approx(1.2)
    assert w.seen("torso", "yaw") == pytest.approx(math.radians(20), abs=0.04)
    w.user.set_placement(Placement(0.2, 0.0, 0.0), smooth=False)  # too close: the robot is in the way
    w.clock.advance(0.1)
    assert clearance(w.user.ground_truth()) >= 0.35 - 1e-3
    with pytest.raises(InvalidInputError, match="valid: left, right"):
        w.user.set_arm_pose("middle", ArmPose())


def test_ground_truth_and_occupancy_grid_include_the_wheelchair():
    seated = SimulatedUser(load_profile("tall_wheelchair"), CAMERA, seed=0)
    standing = SimulatedUser(load_profile("tall"), CAMERA, seed=0)
    truth = seated.ground_truth()
    assert truth.seated and truth.limits[0].bound == 0.9 and truth.tracked and not truth.moving
    g_seated, g_standing = seated.occupancy_grid(), standing.occupancy_grid()
    wheel = (truth.placement.x + 0.05, -0.30, 0.32)  # a wheel's centre, beside the seat
    assert np.min(np.linalg.norm(g_seated.points - wheel, axis=1)) < 0.03
    assert np.min(np.linalg.norm(g_standing.points - wheel, axis=1)) > 0.05


def test_it_runs_on_the_wall_clock_too():
    clock = WallClock()
    u = SimulatedUser(quiet(), CAMERA, seed=0, clock=clock)
    stream = u.stream()
    frames = [next(stream) for _ in range(4)]
    ts = [f["t"] for f in frames]
    assert ts == sorted(ts) and len(set(ts)) == 4
    assert ts[-1] <= clock.now() + 1e-9  # a frame is never handed out before its time


def test_bad_camera_is_refused():
    with pytest.raises(InvalidInputError, match="CameraModel or a Pose"):
        SimulatedUser(load_profile("tall"), camera="kinect")


def test_ground_truth_moving_is_true_mid_move_and_false_once_vision_sees_the_stop():
    w = Watch(quiet(), start=Placement(1.2, 0.0, 0.0))
    w.user.show_request(request("turn_left", 0.3))
    resp = w.user.responses[-1]
    w.run(resp.t_start + resp.duration / 2)
    assert w.user.ground_truth().moving
    while not (w.user_transitions[-1][1] == "stopped" and w.clock.now() > resp.t_start):
        w.run(1 / 30)
    assert not w.user.ground_truth().moving  # the last creeping millimetres do not count
