"""The console's words: events, status, constraints (plain text from snapshots, no viser)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from app.engine import events as ev

if TYPE_CHECKING:
    from app.hardware import HardwareStatus
    from app.session.runner import SessionState
    from app.snapshot import Snapshot


def _event_words(e: ev.EpisodeEvent) -> str:
    if isinstance(e, ev.RequestShown):
        return f'request {e.index}/{e.of}: "{e.text}"'
    if isinstance(e, ev.PlanAttempted):
        return f"plan to {e.goal}: {e.status}" + (f" ({e.reason})" if e.reason else "")
    if isinstance(e, ev.ExecutionStarted):
        return f"arm moves to {e.goal} ({e.duration_s:.1f} s)"
    if isinstance(e, ev.ExecutionHalted):
        return f"arm halted: {e.why.replace('_', ' ')}"
    if isinstance(e, ev.PlacementChosen):
        x, y, yaw = e.placement
        return f"new placement x {x:.2f} m, y {y:.2f} m, yaw {np.rad2deg(yaw):.0f} deg ({e.candidates} fit)"
    if isinstance(e, ev.ExpectationChecked):
        said = "done as asked" if e.met else "fell short" if e.answered else "no answer (asked twice)"
        return f"{e.action.replace('_', ' ')}: {said}"
    if isinstance(e, ev.ConstraintChanged):
        return f"constraint {e.change}: {e.constraint}"
    if isinstance(e, ev.ScreenShown):
        return f'screen: "{e.text}"'
    if isinstance(e, ev.PhaseChanged):
        return f"phase {e.phase.replace('_', ' ')}"
    if isinstance(e, ev.ModeChanged):
        return f"operator: {e.mode}"
    if isinstance(e, ev.StillnessWait):
        return f"operator: {e.text}"
    if isinstance(e, ev.NoPlacement):
        return f"no placement fits: {e.advice}"
    if isinstance(e, ev.RobotFault):
        return f"ROBOT STOPPED: {e.message}" + (" (waiting for it)" if e.transient else "")
    if isinstance(e, ev.EpisodeFinished):
        return f"finished: {e.outcome} ({e.message})"
    goal = getattr(e, "goal", "")
    return e.kind.replace("_", " ") + (f" {goal}" if goal else "")


def describe_event(e: ev.EpisodeEvent) -> str:
    """One line for the panel: time, algorithm line, what happened."""
    return f"{e.t:5.1f} s · {e.line} · {_event_words(e)}"


def status_markdown(state: SessionState) -> str:
    """Phase, algorithm line, mode, user, requests, time and outcome of a SessionState."""
    s = state.snapshot
    lines = []
    if state.status:
        lines.append(f"**{state.status}**")
    if s.phase:
        mode = "" if s.mode == "auto" else f" ({s.mode})"
        lines.append(f"phase **{s.phase.replace('_', ' ')}**{mode} · line {s.line}")
        lines.append(f"user {s.user or state.profile} · {state.task} · {state.policy}")
        lines.append(f"requests {s.requests} · {s.t:.0f} s · tracking: {s.tracking}")
    if s.message and not s.outcome:  # the engine's word while it waits (stillness_wait): large type
        lines.insert(0, f"## ⚠ {s.message}")
    if s.outcome:
        lines.append(f"outcome: **{s.outcome}**")
    if state.episode_id is not None:
        lines.append(f"recorded as episode {state.episode_id}")
    if state.storage_warning:
        lines.append(f"⚠ {state.storage_warning}")
    return "  \n".join(lines) or "Starting ..."


def events_markdown(events: Sequence[ev.EpisodeEvent]) -> str:
    """The recent events of a snapshot, described, newest last."""
    return "  \n".join(describe_event(e) for e in events) if events else "-"


def constraints_markdown(snapshot: Snapshot) -> str:
    """Each constraint with its confidence, evidence and whether it is active this round."""
    if not snapshot.constraints:
        return "none learned yet"
    rows = []
    for c in snapshot.constraints:
        lock = " (locked)" if c.locked else ""
        active = snapshot.is_active(c)
        state = "" if active is None else (" · **active**" if active else " · ignored this round")
        rows.append(f"`{c.text}` conf {c.confidence():.2f} (Ns {c.ns}, Nf {c.nf}){lock}{state}")
    return "  \n".join(rows)


def hardware_markdown(status: HardwareStatus | None) -> str:
    """The real robot and tracker (an app.hardware.HardwareStatus): ok, or what is wrong."""
    if status is None:
        return ""
    if status.robot == "ros":
        robot = (
            f"**robot: STOPPED, {status.robot_fault}**" if status.robot_fault else "robot: Baxter (ROS) ok"
        )
    else:
        robot = "robot: simulated"
    if status.tracker == "ros":
        if status.chosen is None:
            who = "nobody tracked"
        else:
            how = "chosen" if status.pinned else "nearest"
            who = f"user {status.chosen} ({how}) of {len(status.users)} seen"
        tracker = f"tracker: OpenNI on /tf, {who}"
        return f"{robot}  \n{tracker}"
    return robot


def source_markdown(state: SessionState) -> str:
    """The person source: what it is, frames/s, rejects with reasons, the last frame's age."""
    src = state.source
    lines = [f"**{src.label or '-'}**"]
    age = "-" if src.last_frame_age_s is None else f"{src.last_frame_age_s:.2f} s"
    lines.append(f"{src.fps:.1f} frames/s · {src.accepted} accepted · last frame {age} ago")
    if src.rejected:
        lines.append(
            "rejected: " + ", ".join(f"{reason.replace('_', ' ')} {n}" for reason, n in src.rejected)
        )
    else:
        lines.append("rejected: none")
    if state.screen_url:
        lines.append(f"person's screen: {state.screen_url}")
    return "  \n".join(lines)
