"""The world an episode runs in, assembled once for the live app and for ``simulate``.

:class:`World` holds what every episode of a process shares: Baxter's model,
the camera, the planner (in process for batch runs, a worker process in the
app), and the feasible sets P per template and body size (built once, cached
on disk). :func:`simulated_episode` puts a simulated person and a simulated
Baxter in front of the engine; the live app and the experiments' trials both
start their episodes with it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from app.arms import ARMS
from app.body.person import Placement
from app.clock import Clock
from app.engine import events as ev
from app.engine.episode import Episode, EpisodeSettings
from app.engine.ports import ConstraintsPort, PlannerPort, RobotSide, UserSide
from app.engine.screens import Screen, WithScreens
from app.engine.simulated_robot import SimulatedBaxter
from app.feasible.placements import BodySize, FeasibleSet, FeasibleSetParams, feasible_set
from app.robot.model import default_baxter
from app.simuser.profile import UserProfile
from app.simuser.user import SimulatedUser
from app.skeleton import SkeletonFrame
from app.tasks.loader import load_template
from app.tasks.template import Template
from app.vision.camera import CameraModel, load_camera
from app.vision.pipeline import VisionPipeline

if TYPE_CHECKING:
    from app.engine.safety import ArmClearance, SafetyMonitor
    from app.robot.arm_body import ArmBody
    from app.robot.collision import CollisionChecker

EventSinks = tuple[Callable[[ev.EpisodeEvent], None], ...]
FrameSinks = tuple[Callable[[SkeletonFrame], None], ...]


class World:
    """Robot model, camera, planner and feasible sets shared by a process's episodes."""

    def __init__(
        self,
        params: FeasibleSetParams | None = None,
        show_progress: bool = False,
        planner: PlannerPort | None = None,
        on_build: Callable[[bool], None] | None = None,
        camera: CameraModel | None = None,
    ) -> None:
        self.baxter = default_baxter()
        if planner is None:
            from app.planning.planner import Planner

            planner = Planner(self.baxter)
        self.planner: PlannerPort = planner
        self.camera = camera if camera is not None else load_camera()
        """The tracker's CameraModel (T_world_camera); models/camera/kinect_head.toml by default."""
        self.params = params or FeasibleSetParams()
        self.show_progress = show_progress
        self.on_build = on_build
        """Called with True before a feasible set is built (slow) and False after."""
        self._sets: dict[tuple[str, BodySize], FeasibleSet] = {}
        self.last_set: FeasibleSet | None = None
        """The feasible set asked for last (the console draws its placements)."""
        self._audit: dict[str, CollisionChecker] = {}
        self._arm_body: ArmBody | None = None  # made when an episode first needs it
        self._files: dict[str, str] = {}  # template name -> the file it was loaded from
        self.safety = True
        """Run the safety monitor (app.engine.safety: speed and separation) in every episode."""
        self._clearance: dict[str, ArmClearance] | None = None

    def load_task(self, task: str) -> Template:
        """The template of a task name or file; that file is then the one its feasible sets come from.

        (``run --task PATH``: the engine asks by the template's name, which alone would
        mean ``models/tasks/<name>.toml``.)
        """
        template = load_template(task)
        self._files[template.name] = str(task)
        return template

    def template_file(self, template: str) -> str:
        """The file (or name) a template of this name was loaded from."""
        return self._files.get(template, template)

    def feasible_sets(self, template: str, body: BodySize) -> FeasibleSet:
        """The engine's feasible sets: from memory, the disk cache, or built (slow, once)."""
        key = (template, body)
        if key not in self._sets:
            if self.on_build:
                self.on_build(True)
            try:
                source = self.template_file(template)
                self._sets[key] = feasible_set(source, body, self.params, show_progress=self.show_progress)
            finally:
                if self.on_build:
                    self.on_build(False)
        self.last_set = self._sets[key]
        return self._sets[key]

    def safety_monitor(self) -> SafetyMonitor | None:
        """A fresh safety monitor for one episode (the arms' sphere models are built once); or None."""
        if not self.safety:
            return None
        from app.engine.safety import ArmClearance, SafetyMonitor

        if self._clearance is None:
            self._clearance = {
                a: ArmClearance(self.baxter, a, self.audit_checker(a)) for a in ("left", "right")
            }
        return SafetyMonitor(self.baxter, arms=self._clearance)

    def arm_spheres_of(self, robot: RobotSide) -> Callable[[float], tuple[np.ndarray, np.ndarray]]:
        """``spheres(t)``: spheres covering every link of both of ``robot``'s arms at time t (world)."""
        from app.robot.arm_body import ArmBody

        if self._arm_body is None:
            self._arm_body = ArmBody({arm: self.audit_checker(arm) for arm in ARMS})
        body = self._arm_body
        return lambda t: body.spheres({arm: robot.q(arm, t) for arm in ARMS})

    def audit_checker(self, arm: str) -> CollisionChecker:
        """A collision checker of the true scene (for the trials' audit), one per arm."""
        if arm not in self._audit:
            from app.robot.collision import CollisionChecker

            self._audit[arm] = CollisionChecker(self.baxter, arm)
        return self._audit[arm]


@dataclass
class SimulatedEpisode:
    """An engine with the simulated person and the Baxter it runs on."""

    episode: Episode
    user: SimulatedUser
    robot: RobotSide
    """A SimulatedBaxter, or the real robot given."""


def simulated_episode(
    world: World,
    profile: UserProfile,
    template: str,
    clock: Clock,
    start: Placement,
    constraints: ConstraintsPort,
    settings: EpisodeSettings,
    *,
    planner: PlannerPort | None = None,
    user_name: str | None = None,
    sinks: EventSinks = (),
    frame_sinks: FrameSinks = (),
    robot: RobotSide | None = None,
    screens: tuple[Screen, ...] = (),
) -> SimulatedEpisode:
    """One episode of ``template`` for the simulated person of ``profile`` at ``start``.

    ``robot``: a real robot instead of the simulated Baxter; ``screens``: more screens
    for the prompts (see :func:`episode_for`).
    """
    user = SimulatedUser(profile, world.camera, seed=settings.seed, clock=clock, start=start)
    episode, robot = episode_for(
        world,
        user,
        template,
        constraints,
        settings,
        planner=planner,
        user_name=profile.name if user_name is None else user_name,
        sinks=sinks,
        frame_sinks=frame_sinks,
        robot=robot,
        screens=screens,
    )
    if hasattr(robot, "q"):  # the person keeps clear of the whole arm, not only of its grippers
        user.see_robot_arms(world.arm_spheres_of(robot))
    return SimulatedEpisode(episode, user, robot)


def episode_for(
    world: World,
    user_side: UserSide,
    template: str,
    constraints: ConstraintsPort,
    settings: EpisodeSettings,
    *,
    planner: PlannerPort | None = None,
    user_name: str = "",
    sinks: EventSinks = (),
    frame_sinks: FrameSinks = (),
    robot: RobotSide | None = None,
    screens: tuple[Screen, ...] = (),
) -> tuple[Episode, RobotSide]:
    """An engine for any person's side (simulated, a live tracker, a recording) and a Baxter.

    The Baxter is simulated unless a real ``robot`` (a RobotSide, :mod:`app.hardware`) is given;
    ``screens`` (``screen(request, text)``, e.g. Baxter's head display) also show every prompt.
    """
    robot = robot if robot is not None else SimulatedBaxter(world.baxter)
    if screens:
        user_side = WithScreens(user_side, screens)
    episode = Episode(
        load_template(world.template_file(template)),
        user_side,
        robot,
        planner or world.planner,
        VisionPipeline(world.camera),
        world.feasible_sets,
        constraints,
        settings,
        user_name=user_name,
        sinks=sinks,
        frame_sinks=frame_sinks,
        safety=world.safety_monitor(),
    )
    return episode, robot
