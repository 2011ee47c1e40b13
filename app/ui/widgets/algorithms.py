"""Algorithms 1 and 2 as HTML, the line executing highlighted and the last event under it."""

from __future__ import annotations

import html

from app.engine.algorithms import ALGORITHM_1, ALGORITHM_2, INDENT

HIGHLIGHT = "#ffd54a"
_STYLE = (
    "font-family:monospace;font-size:13px;line-height:1.45;margin:0;padding:2px 0;"
    "white-space:pre-wrap;color:inherit"
)


def algorithms_html(line: str, last_event: str = "") -> str:
    """Both algorithms; ``line`` ("A2.6") is highlighted and ``last_event`` written under it."""
    parts = []
    for n, (title, lines) in enumerate((ALGORITHM_1, ALGORITHM_2), start=1):
        parts.append(
            f"<div style='font-weight:bold;margin-top:4px'>Algorithm {n}: {html.escape(title)}</div>"
        )
        for lid, text in lines:
            num = lid.split(".")[1]
            pad = "&nbsp;" * (2 * INDENT.get(lid, 0))
            row = f"{num:>2}: {pad}{html.escape(text)}"
            if lid == line:
                parts.append(
                    f"<div data-line='{lid}' class='current-line' style='background:{HIGHLIGHT};"
                    f"color:#000;font-weight:bold;border-radius:3px'>&#9654; {row}</div>"
                )
                if last_event:
                    parts.append(
                        f"<div class='last-event' style='margin-left:2.5em;color:#1565c0;font-size:12px'>"
                        f"{html.escape(last_event)}</div>"
                    )
            else:
                parts.append(f"<div data-line='{lid}'>&nbsp;&nbsp;{row}</div>")
    return f"<div style='{_STYLE}'>" + "".join(parts) + "</div>"
