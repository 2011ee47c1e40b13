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

from app.body.person import Placement
from app.clock import Clock
from app.engine.episode import Episode, EpisodeSettings
from app.engine.simulated_robot import SimulatedBaxter
from app.learning.constraints import ConstraintModel
from app.learning.feasible import BodySize, FeasibleSet, FeasibleSetParams, feasible_set
from app.robot.model import default_baxter
from app.simuser.profile import UserProfile
from app.simuser.user import SimulatedUser
from app.tasks.loader import load_template
from app.vision.camera import load_camera
from app.vision.pipeline import VisionPipeline


class World:
    """Robot model, camera, planner and feasible sets shared by a process's episodes."""

    def __init__(
        self,
        params: FeasibleSetParams | None = None,
        show_progress: bool = False,
        planner=None,
        on_build: Callable[[bool], None] | None = None,
    ):
        self.baxter = default_baxter()
        if planner is None:
            from app.planning.planner import Planner

            planner = Planner(self.baxter)
        self.planner = planner
        self.camera = load_camera()
        self.params = params or FeasibleSetParams()
        self.show_progress = show_progress
        self.on_build = on_build
        """Called with True before a feasible set is built (slow) and False after."""
        self._sets: dict[tuple[str, BodySize], FeasibleSet] = {}
        self._audit: dict = {}

    def feasible_sets(self, template: str, body: BodySize) -> FeasibleSet:
        """The engine's feasible sets: from memory, the disk cache, or built (slow, once)."""
        key = (template, body)
        if key not in self._sets:
            if self.on_build:
                self.on_build(True)
            try:
                self._sets[key] = feasible_set(template, body, self.params, show_progress=self.show_progress)
            finally:
                if self.on_build:
                    self.on_build(False)
        return self._sets[key]

    def audit_checker(self, arm: str):
        """A collision checker of the true scene (for the trials' audit), one per arm."""
        if arm not in self._audit:
            from app.robot.collision import CollisionChecker

            self._audit[arm] = CollisionChecker(self.baxter, arm)
        return self._audit[arm]


@dataclass
class SimulatedEpisode:
    """An engine with the simulated person and Baxter it runs on."""

    episode: Episode
    user: SimulatedUser
    robot: SimulatedBaxter


def simulated_episode(
    world: World,
    profile: UserProfile,
    template: str,
    clock: Clock,
    start: Placement,
    constraints: ConstraintModel,
    settings: EpisodeSettings,
    *,
    planner=None,
    user_name: str | None = None,
    sinks: tuple = (),
    frame_sinks: tuple = (),
) -> SimulatedEpisode:
    """One episode of ``template`` for the simulated person of ``profile`` at ``start``."""
    user = SimulatedUser(profile, world.camera, seed=settings.seed, clock=clock, start=start)
    robot = SimulatedBaxter(world.baxter)
    episode = Episode(
        load_template(template),
        user,
        robot,
        planner or world.planner,
        VisionPipeline(world.camera),
        world.feasible_sets,
        constraints,
        settings,
        user_name=profile.name if user_name is None else user_name,
        sinks=sinks,
        frame_sinks=frame_sinks,
    )
    return SimulatedEpisode(episode, user, robot)
