"""The therapist page's tables as HTML (no viser): constraints and history, large enough to
read from 1-2 m."""

from __future__ import annotations

from collections.abc import Sequence
from html import escape

from app.workspace.history import HistoryRow
from app.workspace.limits import direction_of
from app.workspace.service import ConstraintView

STYLE = (
    "<style>.dt{border-collapse:collapse;font-size:13px;width:100%}"
    ".dt th,.dt td{border-bottom:1px solid #8884;padding:3px 4px;text-align:left;vertical-align:top}"
    ".dt th{font-weight:600}.dt tr.sel td{background:#ffd24d55}.lock{color:#b00;font-weight:700}"
    ".hc{font-size:13px;border-bottom:1px solid #8884;padding:4px 2px;overflow-wrap:anywhere}</style>"
)


SHORT = {
    "forwards": "nearer Baxter",
    "backwards": "away from Baxter",
    "left": "to the left",
    "right": "to the right",
    "up": "higher",
    "down": "lower",
    "turn_left": "turn left",
    "turn_right": "turn right",
}


def constraint_label(i: int, v: ConstraintView) -> str:
    """The dropdown's entry: ``1: head.x > 90.0 cm (therapist, locked)``."""
    c = v.constraint
    flags = ", ".join(f for f in (c.source, "locked" if c.locked else "") if f)
    return f"{i + 1}: {c.part}.{c.axis} {c.op} {v.value:.1f} {v.unit} ({flags})"


def constraints_html(views: Sequence[ConstraintView], selected_uid: str | None = None) -> str:
    """Body part, axis, direction (stacked to fit the panel), bound, confidence, Ns, Nf, source,
    locked, last change; the selected row highlighted."""
    if not views:
        return "<p style='font-size:15px'>No limits for this user yet.</p>"
    head = "".join(
        f"<th>{h}</th>"
        for h in ("#", "part, axis: cannot go", "bound", "conf", "Ns", "Nf", "source", "changed")
    )
    rows = []
    for i, v in enumerate(views):
        c = v.constraint
        when = "-" if v.last_change is None else f"{v.last_change:%m-%d %H:%M}<br>{escape(v.last_who)}"
        lock = "<br><span class='lock'>locked</span>" if c.locked else ""
        cells = (
            str(i + 1),
            f"<b>{escape(c.part.replace('_', ' '))}</b> {c.axis} {escape(c.op)}<br>{SHORT[direction_of(c)]}",
            f"<b>{v.value:.1f}</b> {v.unit}",
            f"{v.confidence:.2f}",
            str(c.ns),
            str(c.nf),
            f"{c.source}{lock}",
            when,
        )
        sel = " class='sel'" if c.uid == selected_uid else ""
        rows.append(f"<tr{sel}>" + "".join(f"<td>{x}</td>" for x in cells) + "</tr>")
    return f"{STYLE}<table class='dt'><tr>{head}</tr>{''.join(rows)}</table>"


def history_html(rows: Sequence[HistoryRow], limit: int = 30) -> str:
    """The newest ``limit`` changes first, one block each: when, who, what; before -> after; why."""
    if not rows:
        return "<p style='font-size:15px'>No changes yet.</p>"
    shown = list(rows)[::-1][:limit]
    blocks = "".join(
        "<div class='hc'>"
        f"<b>{r.when:%Y-%m-%d %H:%M:%S}</b> &middot; <b>{escape(r.who)}</b> &middot; {escape(r.what)}"
        + (f" &middot; episode {r.episode_id}" if r.episode_id is not None else "")
        + f"<br>before: {escape(r.before)}<br>after: {escape(r.after)}"
        + f"<br>why: <i>{escape(r.why) or '-'}</i></div>"
        for r in shown
    )
    more = f"<p>{len(rows) - limit} older changes in the CSV export.</p>" if len(rows) > limit else ""
    return f"{STYLE}{blocks}{more}"
