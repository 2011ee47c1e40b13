"""The ``simulate`` options that choose between the paper's protocol and ours (no heavy imports).

``--failure-handling`` defaults to the paper's (``reselect``) with ``--policy
paper`` and to ours (``replan``) otherwise; ``--inference-rule`` to ours
(``shortfall``), ``--plan-time`` to ``none``. An explicit value always wins.
"""

from __future__ import annotations

import argparse

from app.errors import InvalidInputError

FAILURE_HANDLINGS = ("replan", "reselect")  # app.engine.variants checks them
INFERENCE_RULES = ("shortfall", "every-part")  # app.learning.constraints checks them


def add_protocol_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--failure-handling",
        choices=FAILURE_HANDLINGS,
        default=None,
        help="after the user stops short: replan where they stopped (ours) or reselect a new pose "
        "(the paper's, section 3.4); default reselect with --policy paper, else replan",
    )
    p.add_argument(
        "--inference-rule",
        choices=INFERENCE_RULES,
        default=None,
        help="a stop short teaches a constraint to the parts that fell short (shortfall, default) "
        "or to every part of the request (every-part, the paper's section 3.5)",
    )
    p.add_argument(
        "--plan-time",
        default=None,
        metavar="none|measured|SECONDS",
        help="simulated time the robot waits for each plan: none (default), the planner's "
        "measured time, or a modelled number of seconds per plan attempt",
    )
    p.add_argument(
        "--taught",
        action="store_true",
        default=None,
        help="learning: first teach the robot a perfect model of each person, then run the "
        "trials (section 4.2); default: learn from scratch",
    )


def plan_time_fields(text: str) -> dict:
    """``--plan-time`` as Variants fields: "none", "measured" or seconds (modelled)."""
    if text in ("none", "measured"):
        return {"plan_time": text}
    try:
        seconds = float(text)
    except ValueError:
        seconds = float("nan")
    if not (0.0 <= seconds < 600.0):
        raise InvalidInputError(
            f"--plan-time must be none, measured or a number of seconds in [0, 600); got {text!r}"
        )
    return {"plan_time": "modelled", "modelled_plan_s": seconds}


def variant_fields(args: argparse.Namespace) -> dict:
    """The engine's Variants fields the options ask for (the default by policy where not given)."""
    handling = getattr(args, "failure_handling", None)
    if handling is None:
        handling = "reselect" if args.policy == "paper" else "replan"
    fields = {"failure_handling": handling}
    if getattr(args, "inference_rule", None) is not None:
        fields["inference_rule"] = args.inference_rule
    if getattr(args, "plan_time", None) is not None:
        fields.update(plan_time_fields(args.plan_time))
    return fields
