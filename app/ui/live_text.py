"""The live panel's words: events, status, constraints (plain text, no viser)."""

from __future__ import annotations

import numpy as np

from app.engine import events as ev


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
        return f"{e.action.replace('_', ' ')}: " + ("done as asked" if e.met else "fell short")
    if isinstance(e, ev.ConstraintChanged):
        return f"constraint {e.change}: {e.constraint}"
    if isinstance(e, ev.ModeChanged):
        return f"operator: {e.mode}"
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


def status_markdown(state) -> str:
    """Phase, algorithm line, mode, requests, time and outcome of a LiveState."""
    lines = []
    if state.status:
        lines.append(f"**{state.status}**")
    if state.phase:
        mode = "" if state.mode == "auto" else f" ({state.mode})"
        lines.append(f"phase **{state.phase.replace('_', ' ')}**{mode} · line {state.line}")
        lines.append(
            f"user {state.profile} · {state.policy} · requests {state.requests} · {state.elapsed_s:.0f} s"
        )
    if state.outcome:
        lines.append(f"outcome: **{state.outcome}**")
    if state.episode_id is not None:
        lines.append(f"recorded as episode {state.episode_id}")
    if state.storage_warning:
        lines.append(f"⚠ {state.storage_warning}")
    return "  \n".join(lines) or "Starting ..."


def events_markdown(events: tuple[str, ...]) -> str:
    return "  \n".join(events) if events else "-"


def constraints_markdown(constraints: tuple) -> str:
    """Each constraint with its confidence and evidence, or a note that none is known."""
    if not constraints:
        return "none learned yet"
    rows = []
    for c in constraints:
        lock = " (locked)" if c.locked else ""
        rows.append(f"`{c.text}` conf {c.confidence():.2f} (Ns {c.ns}, Nf {c.nf}){lock}")
    return "  \n".join(rows)
