"""Readable tables of the experiments beside the paper's figures, and the learning-curve plot."""

from __future__ import annotations

import math
from typing import Any

from app.experiments.protocols import PAPER_LEARNED, PAPER_TABLE1


def _pm(mean: float | None, sd: float | None, unit: str = "") -> str:
    if mean is None or (isinstance(mean, float) and math.isnan(mean)):
        return "-"
    return f"{mean:.1f}{unit}" + (f" ± {sd:.1f}{unit}" if sd is not None else "")


def _rows(cases: dict[str, Any], paper: dict[str, Any]) -> list[str]:
    head = (
        f"{'case':<8} {'trials':>6} {'success':>8}  {'time (sim s)':<16} {'paper time':<14} "
        f"{'requests':<12} {'paper req.':<10}"
    )
    lines = [head, "-" * len(head)]
    for name, c in cases.items():
        p = paper.get(name, {})
        ours_t = _pm(c["time_mean_s"], c["time_sd_s"])
        paper_t = _pm(p.get("time_mean_s"), p.get("time_sd_s"))
        ours_r = _pm(c["requests_mean"], c["requests_sd"])
        lines.append(
            f"{name:<8} {c['trials']:>6} {c['success_rate']:>8.0%}  {ours_t:<16} {paper_t:<14} "
            f"{ours_r:<12} {_pm(p.get('requests_mean'), None):<10}"
        )
    return lines


def _cm(v: float | None) -> str:
    return "-" if v is None else f"{v * 100:.1f} cm"


def _safety(out: dict[str, Any]) -> list[str]:
    s = out["safety"]
    return [
        "",
        f"safety over {s['episodes']} episodes: arm moved while the user moved: "
        f"{s['arm_moved_while_user_moving']}, collisions: {s['collisions']}, "
        f"arm started just as the user began to move (then halted): {s.get('coincident_starts', 0)}",
        f"safety monitor: least clearance {_cm(s.get('min_clearance_m'))}, "
        f"slowed {s.get('slowed_s', 0):.1f} s, protective stops {s.get('protective_stops', 0)}",
        f"{_preset(out)}policy: {out['policy']}; {_variants(out.get('variants', {}))}; "
        f"wall time {out['wall_s']:.1f} s",
    ]


def _preset(out: dict[str, Any]) -> str:
    parts = [f"preset {out['preset']}"] if out.get("preset") else []
    parts += ["taught a perfect model first"] if out.get("taught") else []
    return "".join(f"{p}; " for p in parts)


def _variants(v: dict[str, Any]) -> str:
    return ", ".join(f"{k.replace('_', ' ')} {val}" for k, val in v.items()) or "engine defaults"


def table1_table(out: dict[str, Any]) -> str:
    discarded = {c: v.get("discarded_draws", 0) for c, v in out["cases"].items()}
    note = []
    if out.get("first_pose") == "user-infeasible":
        counts = ", ".join(f"{c} {n}" for c, n in discarded.items() if n) or "none"
        note = [
            "cases C and D as the paper defines them: only trials whose first pose crosses a limit "
            f"(draws discarded at their first pose: {counts})"
        ]
    return "\n".join(
        [
            "Table 1 (simulated user) beside Klee et al. 2015",
            *_rows(out["cases"], PAPER_TABLE1),
            *note,
            *_safety(out),
        ]
    )


def learning_table(out: dict[str, Any]) -> str:
    lines = ["Section 4.2: trials with the learned model", *_rows(out["cases"], {"learned": PAPER_LEARNED})]
    lines.append("")
    for user, n in out["learning_episodes"].items():
        curve = out["curves"][user]
        status = out["learning_status"][user]
        when = "before the trials" if out.get("taught") else f"after {n} episodes"
        lines.append(f"{user}: {status} {when}; requests per episode {curve}")
    return "\n".join(lines + _safety(out))


def plot_learning(curves: dict[str, list[int]], learned_after: dict[str, int | None], path: str) -> None:
    """Requests per episode for each user, with the episode where the limits were learned marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for user, curve in curves.items():
        xs = list(range(1, len(curve) + 1))
        (line,) = ax.plot(xs, curve, marker="o", label=user)
        n = learned_after.get(user)
        if n is not None:
            ax.axvline(n + 0.5, color=line.get_color(), linestyle=":", alpha=0.7)
    ax.set_xlabel("episode")
    ax.set_ylabel("repositioning requests")
    ax.set_title("Learning a user's limits (dotted: limits learned)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
