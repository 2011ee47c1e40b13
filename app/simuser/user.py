"""The simulated user: reads Baxter's screen, moves, stops at hidden limits, is tracked.

What it does (DESIGN section 6; numbers in ``app.simuser.calibration``):

- :meth:`SimulatedUser.show_request` puts a request on the screen. With
  probability ``compliance`` the person follows it: after a reaction time
  (normal, mean and sd from the profile) they move the requested amount
  (with a small relative error) along a min-jerk profile at their speeds.
  forwards/backwards/left/right move the whole body (for any part), turns
  rotate it about the point below the pelvis, up/down on an arm raise or lower
  that arm (shoulder flexion), up/down on the torso bend or stretch the knees
  (a seated person slumps or sits up), up/down on the head do that and then
  lean the trunk forwards at the hips, or undo the lean
  (``app.simuser.reach.head_state_for_height``). A hidden limit or the
  robot's base in the way ends the move short, where the person then stays (``app.simuser.reach``).
- While the robot moves (:meth:`set_robot_moving`) the person fidgets now and
  then (Poisson, ``fidget_rate_per_min``): an arm raised by
  ``fidget_amplitude_m`` or a shift of the body, a pause, and back.
- :meth:`set_robot_gripper_positions`: the robot's arm between the camera and
  head or torso may lose tracking for a while (``app.simuser.occlusion``).
- :meth:`frames_until` returns 30 Hz tracker frames in the camera frame, as
  the raw dicts of DESIGN section 4, with tracker noise, sway and tremor
  (``app.simuser.noise``) and none during dropouts; a real tracker's frames
  would go through the same vision pipeline. :meth:`world_frames_until` is
  the fast path that skips the camera (batch runs that do not test vision).

Time comes from a :class:`~app.clock.Clock`: events happen at ``clock.now()``
(never before the last frame already handed out). Frames are computed in
blocks ahead and cached until the schedule changes, so a frame costs a few
microseconds however the caller slices time. Public methods hold a lock: the
UI's worker threads may drive the person by hand while the engine takes frames.
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any, Concatenate, ParamSpec, TypeVar

import numpy as np

from app.body.occupancy import OccupancyGrid
from app.body.person import (
    FOREARM_TO_PALM,
    HANGING,
    HIP,
    ON_ARMRESTS,
    SHOULDER,
    UPPER_ARM,
    ArmPose,
    PersonModel,
    Placement,
    arm_angles,
    wheelchair,
)
from app.clock import Clock, SimulatedClock
from app.errors import InvalidInputError
from app.geometry import Pose
from app.requests import RepositioningRequest
from app.simuser import calibration as cal
from app.simuser.fidget import Fidgets
from app.simuser.frames import FrameCache
from app.simuser.motion import ARM_SLICE, ARMS, DZ, LEAN, YAW, Timeline, X, Y, make_state
from app.simuser.noise import NoiseStream, joint_noise_sd
from app.simuser.occlusion import Dropouts, occludes
from app.simuser.profile import UserProfile
from app.simuser.reach import (
    BodyKinematics,
    Stop,
    arm_state_for_height,
    furthest_allowed,
    head_state_for_height,
)
from app.simuser.truth import GroundTruth, Response, ground_truth_of
from app.skeleton import JOINT_INDEX, SkeletonFrame

if TYPE_CHECKING:
    from app.vision.camera import CameraModel

_LOS_TARGETS = np.array([JOINT_INDEX["head"], JOINT_INDEX["torso"]])
U = TypeVar("U", bound="SimulatedUser")
P = ParamSpec("P")
R = TypeVar("R")


def _locked(method: Callable[Concatenate[U, P], R]) -> Callable[Concatenate[U, P], R]:
    """Run a method under the user's lock: the UI's worker threads may drive the person by hand."""

    @functools.wraps(method)
    def wrapper(self: U, /, *args: P.args, **kwargs: P.kwargs) -> R:
        with self._lock:
            return method(self, *args, **kwargs)

    return wrapper


def camera_pose(camera: object) -> Pose:
    """T_world_camera of a CameraModel (``.T_world_camera``) or a Pose."""
    if isinstance(camera, Pose):
        return camera
    pose = getattr(camera, "T_world_camera", None)
    if not isinstance(pose, Pose):
        raise InvalidInputError(f"camera must be a CameraModel or a Pose T_world_camera; got {camera!r}")
    return pose


def _joined(stops: list[Stop]) -> Stop:
    """One Stop for a request on several parts: the least fraction made, every part's reason."""
    why = "; ".join(dict.fromkeys(s.blocked_by for s in stops if s.blocked_by is not None))
    return Stop(min(s.fraction for s in stops), why or None)


class SimulatedUser:
    """A person in front of Baxter, driven by screen requests, the operator and time."""

    def __init__(
        self,
        profile: UserProfile,
        camera: CameraModel | Pose | None = None,
        seed: int = 0,
        clock: Clock | None = None,
        start: Placement | None = None,
    ) -> None:
        if camera is None:
            from app.vision.camera import load_camera

            camera = load_camera()
        self._lock = threading.RLock()
        self.profile = profile
        self.model = PersonModel(profile.height_m, profile.seated)
        self.kin = BodyKinematics(self.model)
        self.clock: Clock = clock if clock is not None else SimulatedClock()
        self.T_world_camera = camera_pose(camera)
        self._camera_xyz = tuple(self.T_world_camera.position.tolist())
        behaviour, noise, dropouts = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(3))
        self._rng = behaviour
        sd = joint_noise_sd(profile.noise_sd_m, profile.limb_noise_sd_m, profile.hand_noise_sd_m)
        self._dropouts = Dropouts(
            dropouts, profile.dropout_probability, profile.dropout_mean_s, profile.dropout_sd_s
        )
        arm = ON_ARMRESTS if profile.seated else HANGING
        self._base = Timeline(make_state(start or profile.start, arm, arm))
        self._fidgets = Fidgets(behaviour, self.kin, profile)
        self._frames = FrameCache(
            self.clock.now(),
            self.T_world_camera,
            NoiseStream(noise, sd, profile.tremor_m),
            self._joints_at,
            self._still_between,
        )
        self._pruned_k = 0
        self._los_key: tuple[bytes, bytes] | None = None
        self._los_blocked = False
        self._screen: tuple[RepositioningRequest | None, str] = (None, "")
        self._responding: tuple[RepositioningRequest | None, float] = (None, -math.inf)
        self.responses: list[Response] = []
        """Every request shown and what the person did with it."""

    # ------------------------------------------------------------------ time
    def frame_time(self, k: int) -> float:
        """Time [s] of frame k (30 Hz from the clock's time at construction)."""
        return self._frames.time(k)

    def _now(self) -> float:
        """Event time: the clock, but never before a frame already handed out."""
        return max(self.clock.now(), self._frames.last_time() + 1e-9)

    # ------------------------------------------------------------------ screen
    @_locked
    def show_request(self, request: RepositioningRequest | None, text: str | None = None) -> None:
        """Baxter's screen now shows ``request`` (None: a plain message or nothing)."""
        t = self._now()
        self._screen = (request, text if text is not None else (request.text if request else ""))
        if request is None:
            return
        current, until = self._responding
        if current is request and t < until:
            return  # already on it: the same prompt still on the screen
        followed = bool(self._rng.random() < self.profile.compliance)
        reaction = max(
            cal.REACTION_MIN_S, self._rng.normal(self.profile.reaction_mean_s, self.profile.reaction_sd_s)
        )
        t_start = t + reaction
        stop, duration = Stop(0.0, None), 0.0
        if followed:
            start = self._base.at(t_start)
            factor = float(np.clip(1.0 + self.profile.accuracy_sd * self._rng.standard_normal(), 0.5, 1.5))
            end, stops = start.copy(), []
            for part in request.parts:  # each its own move: an arm held at its limit holds the other not
                wanted = self._requested_state(request, start, request.signed_delta * factor, part)
                target = self.kin.clamp(wanted)
                one = furthest_allowed(self.kin, start, target, self.profile.limits)
                if one.blocked_by is None and not np.allclose(target, wanted):
                    one = Stop(1.0, "range of motion")
                end += one.fraction * (target - start)
                stops.append(one)
            stop = stops[0] if len(stops) == 1 else _joined(stops)
            duration = self._duration(start, end)
            self._schedule(t_start, duration, end)
        self._responding = (request, t_start + duration)
        self.responses.append(
            Response(t, request.action, request.part, request.amount, followed, t_start, duration, stop)
        )

    def show(self, request: RepositioningRequest | None, text: str) -> None:
        """The episode engine's UserSide port: same as :meth:`show_request`."""
        self.show_request(request, text)

    def _requested_state(
        self, request: RepositioningRequest, start: np.ndarray, delta: float, part: str | None = None
    ) -> np.ndarray:
        """The posture the person aims for: ``part`` (default the request's) ``delta`` [m or rad]
        along the request's axis."""
        part = request.part if part is None else part
        if request.axis == "z" and part.endswith("_arm"):
            return arm_state_for_height(self.kin, start, part.removesuffix("_arm"), delta)
        if request.axis == "z" and part == "head":  # knees or slump, then a lean
            return head_state_for_height(self.kin, start, delta)
        s = start.copy()
        s[{"x": X, "y": Y, "z": DZ, "yaw": YAW}[request.axis]] += delta
        return s

    # ------------------------------------------------------------------ operator
    @_locked
    def set_placement(self, placement: Placement, smooth: bool = True) -> None:
        """Operator: move the person to ``placement`` (hidden limits ignored, the robot not)."""
        t = self._now()
        start = self._base.at(t)
        target = self._base.end_state()  # keeps an operator's arm move under way
        target[[X, Y, YAW]] = (placement.x, placement.y, placement.yaw)
        self._operator_move(t, start, target, smooth)

    @_locked
    def set_arm_pose(self, side: str, arm: ArmPose, smooth: bool = True) -> None:
        """Operator: put one arm ("left" or "right") in ``arm``."""
        if side not in ARM_SLICE:
            raise InvalidInputError(f"unknown arm side {side!r} (valid: left, right)")
        t = self._now()
        start = self._base.at(t)
        target = self._base.end_state()  # keeps an operator's placement move under way
        target[ARM_SLICE[side]] = arm_angles(arm)
        self._operator_move(t, start, self.kin.clamp(target), smooth)

    def _operator_move(self, t: float, start: np.ndarray, target: np.ndarray, smooth: bool) -> None:
        stop = furthest_allowed(self.kin, start, target, ())
        end = start + stop.fraction * (target - start)
        self._schedule(t, self._duration(start, end) if smooth else 0.0, end)

    # ------------------------------------------------------------------ robot
    @_locked
    def set_robot_moving(self, moving: bool) -> None:
        """The robot's arms are moving (fidgets happen only then)."""
        self._fidgets.set_robot_moving(self._now(), bool(moving))

    @_locked
    def set_robot_gripper_positions(self, points: np.ndarray) -> None:
        """World points [m] (N, 3) on the robot's arms: an occluded head or torso may drop tracking."""
        head_torso = self._frames.last_world[_LOS_TARGETS]
        self._fidgets.grippers = np.asarray(points, dtype=float).reshape(-1, 3)
        key = (np.asarray(points, dtype=float).tobytes(), head_torso.tobytes())
        if key != self._los_key:  # robot or person moved since the last test
            self._los_key = key
            self._los_blocked = occludes(self._camera_xyz, head_torso, points, cal.OCCLUSION_RADIUS_M)
        self._dropouts.update(self._now(), self._los_blocked)

    @_locked
    def see_robot_arms(self, spheres_at: Callable[[float], tuple[np.ndarray, np.ndarray]]) -> None:
        """How the person sees the robot's whole arms: ``spheres_at(t)`` gives the centres (K, 3)
        [m] in world and radii (K,) [m] of spheres covering every link at time t. The person's own
        moves (fidgets and their returns) keep clear of them, not only of the grippers."""
        self._fidgets.arm_body = lambda: spheres_at(self._now())

    def robot_state(self, moving: bool, gripper_positions: np.ndarray) -> None:
        """The episode engine's UserSide port: both of the above."""
        self.set_robot_moving(moving)
        self.set_robot_gripper_positions(gripper_positions)

    # ------------------------------------------------------------------ frames
    def frames_until(self, t: float) -> list[dict[str, Any]]:
        """Tracker frames (DESIGN section 4 dicts, camera frame, metres) with times in (last, t]."""
        return self._emit(t, camera=True)

    def world_frames_until(self, t: float) -> list[SkeletonFrame]:
        """Fast path for batch runs: the same noisy frames as SkeletonFrames in world."""
        return self._emit(t, camera=False)

    def stream(self) -> Iterator[dict[str, Any]]:
        """Frames one by one in real (WallClock) or simulated time, sleeping on the clock between them."""
        while True:
            t = self._frames.time(self._frames.next_k)
            self.clock.sleep_until(t)
            yield from self.frames_until(t)

    @_locked
    def _emit(self, t: float, camera: bool) -> list[Any]:
        t_last = self._frames.time(self._frames.index_at(t))
        if self._fidgets.next_t is not None and self._fidgets.realise(t_last, self._base):
            self._frames.invalidate(self._fidgets.changed_from)
        held_from = self._fidgets.hold_back(t_last, t, self._base.at(t))
        if held_from < math.inf:
            self._frames.invalidate(held_from)
        out = self._frames.emit(t, camera, self._dropouts.lost)
        if self._frames.next_k - self._pruned_k >= 64:  # forget finished segments now and then
            self._pruned_k = self._frames.next_k
            self._base.prune(self._frames.last_time())
            self._fidgets.prune(self._frames.last_time())
        return out

    def _joints_at(self, ts: np.ndarray) -> np.ndarray:
        """(N, 15, 3) noise-free world joints at times ts."""
        return self.kin.joints(self._base.values(ts) + self._fidgets.values(ts))

    def _still_between(self, ta: float, tb: float) -> bool:
        return self._base.static_between(ta, tb) and self._fidgets.timeline.static_between(ta, tb)

    def _schedule(self, t_start: float, duration: float, end: np.ndarray) -> None:
        self._base.add(t_start, duration, end)
        self._frames.invalidate(t_start)

    def _duration(self, start: np.ndarray, end: np.ndarray) -> float:
        """Time [s] of a voluntary move at the person's mean speeds (at least ``min_move_s``)."""
        p = self.profile
        if np.allclose(start, end):
            return 0.0
        elbows = [JOINT_INDEX["left_elbow"], JOINT_INDEX["right_elbow"]]  # near each arm's centre of mass
        j = self.kin.joints(np.stack([start, end]))
        arm_d = float(np.max(np.linalg.norm(j[1, elbows] - j[0, elbows], axis=1)))
        walk = math.hypot(end[X] - start[X], end[Y] - start[Y]) / p.walking_mps
        turn = math.degrees(abs(end[YAW] - start[YAW])) / p.turning_dps
        limbs = max(abs(end[DZ] - start[DZ]), 0.0 if walk or turn else arm_d) / p.arm_mps
        return float(max(p.min_move_s, walk, turn, limbs))

    # ------------------------------------------------------------------ truth
    def state_at(self, t: float) -> np.ndarray:
        """(STATE_SIZE,) true posture at t (requests, operator and fidgets)."""
        value: np.ndarray = self._base.at(t) + self._fidgets.timeline.at(t)
        return value

    def moving_at(self, t: float) -> bool:
        """The truth at any time t: some joint faster than the moving threshold (for audits)."""
        with self._lock:
            return self._joint_speed(t) > cal.MOVING_SPEED_MPS

    def _joint_speed(self, t: float) -> float:
        """Upper bound [m/s] on the fastest joint's speed at t, from the state's rate of change.

        Lever arms: 1 for x, y and dz; the farthest joint's horizontal distance
        from the pivot below the pelvis for yaw; shoulder to palm for arm angles.
        """
        r = self._base.rate(t) + self._fidgets.timeline.rate(t)
        if not r.any():
            return 0.0
        j, p = self._frames.last_world, self.state_at(t)
        radius = float(np.max(np.hypot(j[:, 0] - p[X], j[:, 1] - p[Y])))
        reach = (UPPER_ARM + FOREARM_TO_PALM) * self.model.height_m
        arms = float(np.max(np.abs(r[ARMS])))
        trunk = (SHOULDER - HIP) * self.model.height_m + reach  # a lean swings the hands furthest
        sway = abs(r[YAW]) * radius + abs(r[LEAN]) * trunk
        return float(math.hypot(r[X], r[Y]) + sway + abs(r[DZ]) + arms * reach)

    @_locked
    def ground_truth(self) -> GroundTruth:
        """The truth at clock.now(), for tests and evaluation."""
        t = self.clock.now()
        cached = abs(t - self._frames.last_time()) < 1e-9  # the last frame's joints are the truth now
        return ground_truth_of(
            t,
            self.state_at(t),
            self.kin,
            self.profile,
            joints=self._frames.last_world.copy() if cached else None,
            moving=self._joint_speed(t) > cal.MOVING_SPEED_MPS,
            fidgeting=self._fidgets.moving(t),
            tracked=not self._dropouts.lost(t),
            screen_text=self._screen[1],
            responses=tuple(self.responses),
        )

    def occupancy_grid(self, frame: SkeletonFrame | None = None, resolution: float = 0.02) -> OccupancyGrid:
        """Voxels of the person (a world ``frame`` as tracked, or the truth) plus the wheelchair."""
        from app.body.capsules import skeleton_grid

        if frame is not None and frame.frame != "world":
            raise InvalidInputError(
                "occupancy_grid needs a frame in world (convert it with the camera model)"
            )
        truth = self.ground_truth()
        joints = truth.joints_world if frame is None else frame.joints
        boxes = wheelchair().boxes if self.model.seated else ()
        return skeleton_grid(joints, resolution, boxes=boxes, box_frame=truth.placement if boxes else None)
