"""One simulated dressing episode, start to finish, with its safety audit.

A trial puts a :class:`~app.simuser.user.SimulatedUser` in front of a
:class:`~app.engine.simulated_robot.SimulatedBaxter`, runs the episode
engine on a simulated clock at the tracker's 30 Hz, and audits turn-taking
and collisions against the simulated person's ground truth:

- ``arm_moved_while_user_moving``: ticks at which the arm was moving on a
  trajectory that had not been halted while the vision module reported the
  user moving, or at which a motion *started* while the true user was moving
  and had been for ``ONSET_ALLOWANCE_S`` already.
- ``coincident_starts``: motions that started just as the person began to
  move (within ``ONSET_ALLOWANCE_S``); the arm then halts once vision sees it.
- ``collisions``: ticks at which the arm, at its true joint state, was in
  collision with the true (un-inflated) body and wheelchair.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from app.arms import other_arm
from app.body.capsules import skeleton_grid
from app.body.person import Placement, wheelchair
from app.clock import SimulatedClock
from app.engine.episode import Episode, EpisodeSettings
from app.engine.events import EpisodeEvent
from app.engine.simulated_robot import SimulatedBaxter
from app.engine.variants import Variants
from app.learning.constraints import ConstraintChange, ConstraintModel
from app.learning.selection import Policy
from app.session.world import World, simulated_episode
from app.simuser.profile import UserProfile
from app.simuser.truth import GroundTruth
from app.simuser.user import SimulatedUser
from app.skeleton import SkeletonFrame

FPS = 30.0  # [Hz] the tracker's rate: the engine ticks once per frame
ONSET_ALLOWANCE_S = 0.2  # [s] a person who began moving less than this before the arm started
# could not have been seen by any tracker yet: counted apart, as a coincident start


@dataclass(frozen=True)
class TrialSpec:
    case: str
    profile: UserProfile
    start: Placement
    seed: int
    policy: Policy = "fewest-requests"
    template: str = "hat"
    constraints: ConstraintModel = field(default_factory=ConstraintModel)
    variants: Variants = field(default_factory=Variants)
    """The paper's choices or ours (failure handling, ...): app/engine/variants.py."""
    first_pose: str = "any"
    """"user-infeasible": the paper's cases C and D (app/experiments/case_definition.py)."""
    still_m: float | None = None
    """The user's stillness tolerance [m]; None: the engine's default."""


@dataclass(frozen=True)
class TrialResult:
    case: str
    user: str
    seed: int
    outcome: str
    duration_s: float
    """Simulated episode time [s] from the start to the outcome."""
    requests: int
    arm_moved_while_user_moving: int
    collisions: int
    events: tuple[tuple[str, float, dict[str, Any]], ...]
    """(kind, t, payload) of every event, for storage."""
    constraints: ConstraintModel
    """The user's constraints after the episode."""
    changes: tuple[ConstraintChange, ...] = ()
    """ConstraintChange records the episode made, in order."""
    frames: tuple[SkeletonFrame, ...] = ()
    """Accepted skeleton frames (world), as the live app records them."""
    coincident_starts: int = 0
    collided_at: tuple[tuple[float, str, tuple[tuple[str, str], ...]], ...] = ()
    """(t, arm, pairs) of the first collisions, for diagnosis."""
    unsafe_at: tuple[tuple[float, str], ...] = ()
    """(t, why) of the first turn-taking violations, for diagnosis."""
    wall_s: float = 0.0
    discarded_draws: int = 0
    """Draws stopped at their first pose because it did not fit the case (case_definition.py)."""
    safety: dict[str, Any] = field(default_factory=dict)
    """The safety monitor's figures: min_clearance_m, slowed_s, protective_stops."""

    @property
    def success(self) -> bool:
        return self.outcome == "success"


class _Audit:
    """Turn-taking and collision audit against the simulated person's truth."""

    def __init__(self, world: World, user: SimulatedUser, robot: SimulatedBaxter, seated: bool):
        self.world, self.user, self.robot, self.seated = world, user, robot, seated
        self.unsafe = 0
        self.coincident_starts = 0
        self.collided_at: list[tuple[float, str, tuple[tuple[str, str], ...]]] = []
        self.unsafe_at: list[tuple[float, str]] = []
        self.collisions = 0
        self._grid_joints: np.ndarray | None = None
        self._was_moving = False
        self._ticks = 0

    def check(self, episode: Episode, t: float) -> None:
        moving = self.robot.is_moving(t)
        started = moving and not self._was_moving
        self._was_moving = moving
        if not moving:
            return
        halting = self.robot.is_halting(t)
        if not halting and not episode.user_stopped:
            self._flag(t, "vision_moving")  # the engine let the arm go on while vision saw the user moving
        self._ticks += 1
        if started or self._ticks % 5 == 0:  # the truth is costly: sample it at 6 Hz while the arm moves
            truth = self.user.ground_truth()
            if started and truth.moving:
                if self.user.moving_at(t - ONSET_ALLOWANCE_S):
                    self._flag(t, "truth_moving_at_start")  # started on a person already moving
                else:
                    self.coincident_starts += 1  # the person began to move just as the arm started
            self._refresh_grid(truth)
        for arm in ("left", "right"):
            q = self.robot.q(arm, t)
            if not self.robot.is_moving(t, arm):
                continue
            checker = self.world.audit_checker(arm)
            other = self.robot.q(other_arm(arm), t)  # the true other arm, where the plan had to keep clear
            if not np.array_equal(other, checker.other_arm_q):
                checker.set_other_arm(other)  # a rebuild (ms): the other arm stands still while one moves
            if not checker.is_valid(q):
                self.collisions += 1
                if len(self.collided_at) < 5:
                    self.collided_at.append(
                        (round(t, 3), arm, tuple(self.world.audit_checker(arm).collisions(q)[:3]))
                    )

    def _flag(self, t: float, why: str) -> None:
        self.unsafe += 1
        if len(self.unsafe_at) < 5:
            self.unsafe_at.append((round(t, 3), why))

    def _refresh_grid(self, truth: GroundTruth) -> None:
        j = truth.joints_world
        if self._grid_joints is not None and np.max(np.abs(j - self._grid_joints)) < 0.01:
            return
        boxes = wheelchair().boxes if self.seated else ()
        grid = skeleton_grid(j, 0.02, margin=0.0, boxes=boxes, box_frame=truth.placement if boxes else None)
        for arm in ("left", "right"):
            self.world.audit_checker(arm).set_environment(grid)
        self._grid_joints = j.copy()


def _settings(spec: TrialSpec, max_duration_s: float) -> EpisodeSettings:
    s = EpisodeSettings(
        policy=spec.policy, seed=spec.seed, max_duration_s=max_duration_s, variants=spec.variants
    )
    return s if spec.still_m is None else replace(s, still_m=spec.still_m)


def _model(episode: Episode) -> ConstraintModel:
    """The episode's constraints: the model it was given, as learned (every update is one)."""
    assert isinstance(episode.constraints, ConstraintModel)
    return episode.constraints


def run_trial(
    world: World,
    spec: TrialSpec,
    max_duration_s: float = 400.0,
    stop_if: Callable[[list[EpisodeEvent]], bool] | None = None,
) -> TrialResult:
    """Run one episode to its outcome on a simulated clock.

    ``stop_if(events)``, if given, is asked after every tick; True stops the episode there
    (the operator's stop: outcome "aborted").
    """
    wall0 = time.perf_counter()
    clock = SimulatedClock()
    events: list[tuple[str, float, dict[str, Any]]] = []
    frames: list[SkeletonFrame] = []
    sim = simulated_episode(
        world,
        spec.profile,
        spec.template,
        clock,
        spec.start,
        spec.constraints,
        _settings(spec, max_duration_s),
        user_name=spec.profile.name,
        sinks=(lambda e: events.append((e.kind, e.t, e.to_payload())),),
        frame_sinks=(frames.append,),
    )
    episode, user, robot = sim.episode, sim.user, sim.robot
    assert isinstance(robot, SimulatedBaxter)  # no real robot was given
    audit = _Audit(world, user, robot, spec.profile.seated)
    dt = 1.0 / FPS
    k = 0
    while not episode.done:
        k += 1
        clock.advance_to(k * dt)
        episode.tick(clock.now())
        audit.check(episode, clock.now())
        if stop_if is not None and not episode.done and stop_if(episode.events):
            episode.command("aborted")
    return TrialResult(
        case=spec.case,
        user=spec.profile.name,
        seed=spec.seed,
        outcome=episode.outcome or "",
        duration_s=episode.events[-1].t,
        requests=episode.n_requests,
        arm_moved_while_user_moving=audit.unsafe,
        collisions=audit.collisions,
        events=tuple(events),
        constraints=_model(episode),
        changes=tuple(episode.changes),
        frames=tuple(frames),
        unsafe_at=tuple(audit.unsafe_at),
        coincident_starts=audit.coincident_starts,
        collided_at=tuple(audit.collided_at),
        wall_s=time.perf_counter() - wall0,
        safety=episode.safety.figures() if episode.safety is not None else {},
    )
