"""``reduce(snapshot, item) -> snapshot``: the one way a console screen changes.

Items are the engine's events (:mod:`app.engine.events`), tracked skeleton
frames (world, clock time) and :class:`~app.snapshot.state.Tick` (time goes
on). The function is pure: the same items in the same order give the same
snapshots, whether they come live from an episode or from its stored record
(:mod:`app.snapshot.record`). The robot's joints are rebuilt from the timed
trajectories the execution events carry, the halts and the safety monitor's
speed scale changes, so they equal the simulated Baxter's at every tick.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import replace
from functools import singledispatch
from typing import Any

import numpy as np

from app.engine import events as ev
from app.engine.payloads import grid_from_payload, trajectory_from_payload
from app.engine.simulated_robot import STOPPED_SCALE
from app.engine.vocabulary import Phase
from app.errors import WrongTypeError
from app.frozen import freeze
from app.geometry import Pose
from app.learning.constraints import Constraint
from app.screen.state import ScreenState
from app.skeleton import SkeletonFrame
from app.snapshot.state import ARMS, N_RECENT, ArmMotion, PlannedPath, Snapshot, Tick
from app.tasks.goals import PoseGoal


def _ro(values: object) -> np.ndarray:
    a: np.ndarray = np.array(values, dtype=float)
    a.setflags(write=False)
    return a


def reduce(s: Snapshot, item: object) -> Snapshot:
    """The snapshot after ``item`` (an event, SkeletonFrame or Tick); other items raise WrongTypeError."""
    if isinstance(item, Tick):
        return _tick(s, float(item.t))
    if isinstance(item, SkeletonFrame):
        return _frame(s, item)
    if isinstance(item, ev.SpeedScaled):  # every tick while slowed: the arm's timing, not news for the list
        return _event(item, s)
    if isinstance(item, ev.EpisodeEvent):
        s = _event(item, s)
        return replace(s, last_event=item, recent=(*s.recent, item)[-N_RECENT:])
    raise WrongTypeError(f"reduce takes engine events, SkeletonFrames or Ticks; got {type(item).__name__}")


def reduce_all(s: Snapshot, items: Iterable[object]) -> Snapshot:
    for item in items:
        s = reduce(s, item)
    return s


def _tick(s: Snapshot, t: float) -> Snapshot:
    if not s.motions:
        return replace(s, t=t)
    q = freeze({a: m.q(t) for a, m in zip(ARMS, s.motions, strict=True)})
    moving = any(m.moving(t) for m in s.motions)
    return replace(s, t=t, q=q, robot_moving=moving)


def _frame(s: Snapshot, f: SkeletonFrame) -> Snapshot:
    if f.frame != "world":
        raise WrongTypeError("the snapshot takes world-frame skeletons (convert camera frames first)")
    tracking = "tracked" if s.tracking in ("none", "lost") else s.tracking
    return replace(
        s, skeleton=f.joints, skeleton_t=f.t - s.clock_t0, confidence=f.confidence, tracking=tracking
    )


def _motion(s: Snapshot, arm: str, m: ArmMotion) -> tuple[ArmMotion, ...]:
    return tuple(m if a == arm else old for a, old in zip(ARMS, s.motions, strict=True))


@singledispatch
def _event(e: ev.EpisodeEvent, s: Snapshot) -> Snapshot:
    return replace(s, line=e.line)  # events that change nothing drawn still move the line


@_event.register
def _(e: ev.EpisodeStarted, s: Snapshot) -> Snapshot:
    motions = tuple(ArmMotion(_ro(e.q0[a])) for a in ARMS) if e.q0 else ()
    fresh = Snapshot(
        t=e.t,
        started=True,
        user=e.user,
        task=e.task,
        policy=e.policy,
        seed=e.seed,
        clock_t0=e.clock_t0,
        phase=Phase.WAIT_STILL.value,
        line=e.line,
        mode=e.mode,
        motions=motions,
        constraints=tuple(Constraint.from_dict(d) for d in e.known),
    )
    return _tick(fresh, e.t)


@_event.register
def _(e: ev.PhaseChanged, s: Snapshot) -> Snapshot:
    return replace(s, phase=e.phase, line=e.line)


@_event.register
def _(e: ev.GoalsInstantiated, s: Snapshot) -> Snapshot:
    goals = tuple(
        PoseGoal(
            g["arm"],
            Pose(np.asarray(g["pose"][:3]), np.asarray(g["pose"][3:])),
            np.asarray(g.get("tolerance") or [1e-3] * 7),
            g.get("name", ""),
        )
        for g in e.goals
    )
    return replace(s, line=e.line, goals=goals, grid=grid_from_payload(e.grid))


@_event.register
def _(e: ev.PlanAttempted, s: Snapshot) -> Snapshot:
    return replace(s, line=e.line, path=None)  # a new plan replaces the last; a failed one has none


def _execute(s: Snapshot, e: ev.ArmMotionEvent, arm: str, payload: Mapping[str, Any]) -> Snapshot:
    if not payload or arm not in ARMS or not s.motions:
        return replace(s, line=e.line)
    traj = trajectory_from_payload(payload)
    scale = s.motions[ARMS.index(arm)].scale  # the robot keeps its speed scale from one motion to the next
    m = ArmMotion(traj.start_q, traj, e.t, 0.0, scale)
    return replace(
        s,
        line=e.line,
        motions=_motion(s, arm, m),
        path=PlannedPath(arm, traj, e.goal),
        robot_moving=True,
    )


@_event.register
def _(e: ev.ExecutionStarted, s: Snapshot) -> Snapshot:
    return _execute(replace(s, message=""), e, e.arm, e.trajectory)  # still after all: no more warning


@_event.register
def _(e: ev.StillnessWait, s: Snapshot) -> Snapshot:
    return replace(s, line=e.line, message=e.text)  # the operator's word (why the engine waits)


@_event.register
def _(e: ev.ExecutionResumed, s: Snapshot) -> Snapshot:
    return _execute(s, e, e.arm, e.trajectory)


def _halted(m: ArmMotion, t: float) -> ArmMotion:
    """The arm told to halt at t, as the robot halts it (``SimulatedBaxter.halt``)."""
    if m.trajectory is None:
        return m
    if m.scale < STOPPED_SCALE:  # held by a protective stop: at rest where it is
        return replace(m, q_rest=_ro(m.q(t)), trajectory=None)
    tau = m.tau(t)
    return replace(m, trajectory=m.trajectory.halt(tau), t0=t, tau0=tau)


@_event.register
def _(e: ev.ExecutionHalted, s: Snapshot) -> Snapshot:
    motions = tuple(_halted(m, e.t) for m in s.motions)
    phase = Phase.HALTED.value if s.phase == Phase.EXECUTE else s.phase
    return replace(s, line=e.line, motions=motions, phase=phase)


@_event.register
def _(e: ev.SpeedScaled, s: Snapshot) -> Snapshot:
    if e.arm not in ARMS or not s.motions:
        return replace(s, line=e.line)
    m = s.motions[ARMS.index(e.arm)]
    tau = m.tau(e.t) if e.tau is None or m.trajectory is None else float(e.tau)
    m = replace(m, t0=e.t, tau0=tau, scale=float(e.scale))
    return replace(s, line=e.line, motions=_motion(s, e.arm, m))


@_event.register
def _(e: ev.GoalReached, s: Snapshot) -> Snapshot:
    return replace(s, line=e.line, goal_index=s.goal_index + 1, path=None)


@_event.register
def _(e: ev.PlacementChosen, s: Snapshot) -> Snapshot:
    x, y, yaw = (float(v) for v in e.placement)
    s = replace(s, line=e.line, placement=(x, y, yaw), active=frozenset(e.active_uids))
    if e.feasible:  # a new P (else the previous selection's)
        p = np.asarray(e.feasible, dtype=float).reshape(-1, 3)
        p.setflags(write=False)
        s = replace(s, feasible=p)
    return s


@_event.register
def _(e: ev.RequestShown, s: Snapshot) -> Snapshot:
    return replace(s, line=e.line, requests=s.requests + 1)


@_event.register
def _(e: ev.ScreenShown, s: Snapshot) -> Snapshot:
    of = max(int(e.of), int(e.index))
    screen = ScreenState(e.text, e.action or None, e.part, float(e.amount), int(e.index), of)
    return replace(s, line=e.line, screen=screen)


@_event.register
def _(e: ev.TrackingEvent, s: Snapshot) -> Snapshot:  # user stopped or moving, tracker lost or back
    return replace(s, line=e.line, tracking=e.tracking)


@_event.register
def _(e: ev.ConstraintChanged, s: Snapshot) -> Snapshot:
    if not e.after:
        return replace(s, line=e.line)
    c = Constraint.from_dict(e.after)
    known = [old for old in s.constraints if old.uid != c.uid]
    at = next((i for i, old in enumerate(s.constraints) if old.uid == c.uid), len(known))
    known.insert(at, c)
    return replace(s, line=e.line, constraints=tuple(known))


@_event.register
def _(e: ev.ModeChanged, s: Snapshot) -> Snapshot:
    return replace(s, line=e.line, mode=e.mode or s.mode)


@_event.register
def _(e: ev.EpisodeFinished, s: Snapshot) -> Snapshot:
    return replace(s, line=e.line, phase=Phase.DONE.value, outcome=e.outcome, message=e.message, path=None)
